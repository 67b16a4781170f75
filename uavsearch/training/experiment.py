"""One training run: scenario + hparams -> a VecEnv of agent rows -> an SB3 algorithm -> a run folder.

The run folder (``<log_dir>/<algo>/<scenario>-<level>_s<seed>/``) holds:

- ``model.zip`` (SB3's ``save``) and ``replay_buffer.pkl`` (for ``--resume``), then ``model.json`` naming both
  (``uavsearch.training.checkpoints``: every file written atomically, a model and its buffer a consistent pair);
- ``config.yml``: the command line, the arguments, the resolved hyperparameters and the resolved scenario;
- ``monitor.csv``: one row per team episode (team return r, length l, time t, detected, localized, neutralized,
  success, completion_min), SB3's monitor format (``resumed-<steps>.monitor.csv`` for a resumed part);
- ``tb/``: TensorBoard logs; ``checkpoints/``: a model and its manifest every ``save_freq`` agent-steps (and on
  Ctrl-C), the replay buffer with the newest complete one only;
- with ``eval_freq``: SB3's EvalCallback output, ``evaluations.npz`` (timesteps; results and ep_lengths, one per
  agent per team episode; successes, one per team episode) and ``best_model.zip`` (the best mean agent return).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import platform
import shlex
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from uavsearch.config import ConfigError, to_dict
from uavsearch.training.hparams import load_hparams
from uavsearch.scenario import load_scenario


@dataclass
class TrainArgs:
    """What ``train.py`` takes (see ``uavsearch.cli.train_parser`` for the help texts)."""

    algo: str = "madsac"
    scenario: str = "surveillance"
    level: int = 1
    timesteps: int | None = None  # agent-steps of the run in all (a resumed run's count on); None: hparams' n_timesteps
    episodes: int | None = None  # also stop once the run has this many team episodes in all
    seed: int = 0
    log_dir: str = "runs"
    hparams: str | None = None
    set: tuple[str, ...] = ()
    n_envs: int | None = None
    save_freq: int = 0  # agent-steps between checkpoints; 0 for none
    resume: str | None = None
    overwrite: bool = False  # a run folder that holds a run is moved aside (<run>.old-<time>), not refused
    device: str = "cpu"
    progress: bool = True
    run_dir: str | None = None  # explicit run folder (else derived from algo, scenario, level, seed)
    eval_freq: int = 0  # agent-steps between deterministic evaluations (SB3's EvalCallback); 0 for none
    eval_episodes: int = 20  # team episodes per evaluation


DISTILL_DATA = "distill_data.npz"  # a distilled run's labelled states (obs, labels), for distill.keep during PPO
EVAL_SEED_OFFSET = 1_000_000  # the evaluation copy's seed is the run's plus this: episodes unlike training's and
# unlike evaluate.py's (0, 1, ...)


def algorithms() -> dict:
    from uavsearch.algos import ALGOS

    return ALGOS


def resolve_device(device: str) -> str:
    import torch as th

    allowed = ("cpu", "cuda", "auto")
    if device not in allowed and not device.startswith("cuda:"):
        raise ConfigError(f"--device {device!r} is not allowed; allowed: {', '.join(allowed)} or cuda:N")
    if device == "auto":
        return "cuda" if th.cuda.is_available() else "cpu"
    if device.startswith("cuda") and not th.cuda.is_available():
        raise ConfigError(f"--device {device}: no CUDA device is available here; use --device cpu")
    return device


def run_name(args: TrainArgs, scenario_name: str) -> Path:
    return Path(args.log_dir) / args.algo / f"{scenario_name}-{args.level}_s{args.seed}"


@dataclass(frozen=True)
class TrainPlan:
    """A training run whose input is checked (:func:`prepare`): nothing of it is written yet."""

    args: TrainArgs
    cfg: Any  # the resolved hparams dataclass (uavsearch.training.hparams.CONFIGS[algo])
    scenario: Any  # the resolved Scenario (env_kwargs applied)
    device: str
    run_dir: Path
    resumed_dir: Path | None = None  # the run that --resume names (None without --resume)
    resume: Any = None  # its checkpoint (uavsearch.training.checkpoints.Checkpoint), None to train it from the start
    previous: dict = dataclasses.field(default_factory=dict)  # the resumed run's config.yml


def prepare(args: TrainArgs) -> TrainPlan:
    """Check everything a run needs before anything is written (ConfigError naming the argument, key or file):
    the algorithm, scenario, hparams and overrides, their combination, the device and the run to resume."""
    from uavsearch.algos.run_folder import read_run_config
    from uavsearch.config import _check_range, merge, parse_assignments
    from uavsearch.training import checkpoints

    algos = algorithms()
    if args.algo not in algos:
        raise ConfigError(f"unknown algorithm {args.algo!r}; allowed: {', '.join(algos)}")
    base = load_scenario(args.scenario, args.level)
    overrides = parse_assignments(args.set)
    cfg = load_hparams(args.algo, base.name, args.hparams, overrides)
    if args.n_envs is not None:
        n_envs = next(f for f in dataclasses.fields(cfg) if f.name == "n_envs")
        _check_range(args.n_envs, dict(n_envs.metadata), "--n-envs")
        cfg = load_hparams(args.algo, base.name, args.hparams, merge(overrides, {"n_envs": args.n_envs}))
    scenario = load_scenario(base, args.level, **cfg.env_kwargs) if cfg.env_kwargs else base
    _check_combination(args.algo, cfg, scenario)
    device = resolve_device(args.device)
    run_dir = Path(args.run_dir) if args.run_dir else run_name(args, base.name)
    if not args.resume:
        checkpoints.check_fresh(run_dir, args.overwrite)
        return TrainPlan(args, cfg, scenario, device, run_dir)
    resumed_dir, resume = checkpoints.checkpoint_to_resume(Path(args.resume))
    if resume is not None:
        checkpoints.check_model_file(resume.model)
    run_dir = Path(args.run_dir) if args.run_dir else resumed_dir
    config = resumed_dir / "config.yml"
    recorded = read_run_config(config) if config.is_file() else {}
    if run_dir.resolve() == resumed_dir.resolve():
        if args.overwrite:
            raise ConfigError(f"--overwrite with --resume {args.resume}: a resume continues the run in its own "
                              "folder; give one of them")
        previous = recorded  # the run's own history goes on
    else:  # a checkpoint continued into another folder: that one must not hold a run either
        checkpoints.check_fresh(run_dir, args.overwrite)
        previous = {}
    if resume is not None and "action_mode" not in overrides:
        # the checkpoint's own action mode, not the hparams file's default of today (madsac's became discrete; a
        # run saved before action_mode was an off-policy field is continuous)
        saved = (recorded.get("hparams") or {}).get("action_mode", "continuous")
        if saved != cfg.action_mode and saved in ("continuous", "discrete"):
            cfg = dataclasses.replace(cfg, action_mode=saved)
    if recorded:  # the checkpoint is the model of the run its config.yml records: continue that run, not another
        checkpoints.check_same_run(recorded, args.algo, args.level, cfg, scenario, f"--resume {args.resume}")
    return TrainPlan(args, cfg, scenario, device, run_dir, resumed_dir, resume, previous)


def _check_combination(algo: str, cfg, scenario) -> None:
    """Hparams that each pass on their own but not together, or not with this scenario."""
    if cfg.policy.advice_gain and algo not in ("sac", "madsac"):
        raise ConfigError(f"policy.advice_gain = {cfg.policy.advice_gain}: the advised actor is for sac and madsac "
                          f"(a stochastic SAC actor), not {algo!r}; allowed: 0 for {algo}")
    if cfg.policy.advice_gain and cfg.action_mode == "discrete":
        raise ConfigError(f"policy.advice_gain = {cfg.policy.advice_gain}: the advised actor is continuous; allowed "
                          "with action_mode discrete: 0")
    if cfg.policy.advice_gain and not scenario.obs_advice:
        raise ConfigError(f"policy.advice_gain = {cfg.policy.advice_gain} needs the advice in the observation: "
                          "set env_kwargs.obs_advice=true")
    per_agent = getattr(cfg, "advice_weight_per_agent", ())
    n_agents = scenario.n_uavs + scenario.n_helicopters
    if per_agent and len(per_agent) != n_agents:
        raise ConfigError(f"advice_weight_per_agent = {list(per_agent)}; allowed: one weight per agent of a copy "
                          f"({n_agents})")
    if (getattr(cfg, "advice_weight", 0) or any(per_agent)) and not cfg.policy.advice_gain:
        raise ConfigError("advice_weight > 0 needs the advised actor: set policy.advice_gain > 0 (and "
                          "env_kwargs.obs_advice=true); allowed without it: 0")
    _check_memory(algo, cfg, scenario)
    distill_cfg = getattr(cfg, "distill", None)
    if distill_cfg is not None and distill_cfg.teacher == "none" and distill_cfg.keep > 0.0:
        raise ConfigError(f"distill.keep = {distill_cfg.keep} keeps a teacher's labels during PPO, but distill.teacher "
                          "is none; set distill.teacher (greedy, rule, rollout, plan) or distill.keep=0")
    if distill_cfg is not None and distill_cfg.keep_relabel_every and not distill_cfg.keep > 0.0:
        raise ConfigError(f"distill.keep_relabel_every = {distill_cfg.keep_relabel_every} relabels the states that "
                          "distill.keep holds PPO to, but distill.keep is 0; set distill.keep > 0 or "
                          "distill.keep_relabel_every=0")
    if distill_cfg is not None and distill_cfg.teacher != "none":  # a bad teacher parameter fails before any file
        import uavsearch
        from uavsearch.teams import make_team

        try:
            make_team(distill_cfg.teacher, uavsearch.parallel_env(scenario, scenario.level), **distill_cfg.teacher_kwargs)
        except (ValueError, TypeError) as err:
            raise ConfigError(f"distill.teacher_kwargs: {err}") from None


def physical_memory() -> int | None:
    """This machine's memory in bytes (POSIX), or None where it cannot be read."""
    import os

    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):
        return None


def _check_memory(algo: str, cfg, scenario) -> None:
    """ConfigError when the learner's buffer alone would not fit in this machine's memory: the replay buffer of
    ``buffer_size`` transitions (off-policy), PPO's rollout of ``n_steps`` x rows. Estimated as SB3 stores them (float32
    observations, twice in a replay buffer, actions, rewards and flags; ``state()`` beside them for a critic on it),
    so that ``buffer_size=1000000000000`` is refused here rather than a MemoryError (or the OOM killer) later."""
    import uavsearch
    from uavsearch.algos import ON_POLICY

    mem = physical_memory()
    if mem is None:
        return
    env = uavsearch.parallel_env(scenario, scenario.level, getattr(cfg, "action_mode", "continuous"))
    n_agents = len(env.possible_agents)
    obs = 2 + max(env.observation_space(a).shape[0] for a in env.possible_agents)  # + the type flags (vec rows)
    act = max(math.prod(env.action_space(a).shape) for a in env.possible_agents)
    observes = getattr(cfg, "critic_observes", None)
    state = 0
    if observes in ("state", "privileged"):
        space = env.privileged_state_space if observes == "privileged" else env.state_space
        state = int(space.shape[0]) / n_agents  # one state a copy, its n_agents rows share it
    if algo in ON_POLICY:
        field, value = "n_steps", cfg.n_steps
        count = cfg.n_steps * cfg.n_envs * n_agents  # the rollout's agent samples
        per = 4 * (obs + act + 6 + state)  # observation, action, reward, start, value, log-prob, advantage, return
        what = f"PPO's rollout of n_steps x n_envs x {n_agents} agents = {count:,} samples"
    else:
        field, value, count = "buffer_size", cfg.buffer_size, cfg.buffer_size
        per = 4 * (2 * obs + act + 3 + 2 * state)  # observation and next, action, reward, done, timeout
        what = f"the replay buffer of {count:,} transitions"
    need = count * per
    if need > mem:
        most = mem // per // (1 if algo not in ON_POLICY else cfg.n_envs * n_agents)
        raise ConfigError(f"{field} = {value:,}: {what} would take ~{need / 2**30:,.0f} GiB ({per:,.0f} bytes each), "
                          f"more than this machine's {mem / 2**30:,.0f} GiB of memory; allowed: {field} at most "
                          f"{most:,} here")


def train(args: TrainArgs, argv: list[str] | None = None, callbacks=()) -> Path:
    """Train one run (:func:`prepare`, then :func:`run`); returns its folder."""
    return run(prepare(args), argv, callbacks)


def run(plan: TrainPlan, argv: list[str] | None = None, callbacks=()) -> Path:
    """Train the run that :func:`prepare` checked (:func:`_train`) under its run folder's exclusive lock; returns
    its folder. ConfigError when another process holds the lock (its pid named), or when the folder came to hold
    a run since :func:`prepare` looked (``--overwrite``: it is moved aside first)."""
    from uavsearch.training import checkpoints

    run_dir = Path(plan.run_dir)
    made = [p for p in (run_dir, *run_dir.parents) if not p.exists()]  # the folders this call creates
    monitors, config = set(run_dir.glob("*monitor.csv")), _stat(run_dir / "config.yml")
    try:
        with checkpoints.run_lock(run_dir):
            if plan.resumed_dir is None or run_dir.resolve() != plan.resumed_dir.resolve():
                checkpoints.check_fresh(run_dir, plan.args.overwrite)  # again, now that no one else can write
                if plan.args.overwrite and (aside := checkpoints.move_aside(run_dir)) is not None:
                    print(f"moved the run that was in {run_dir} to {aside}", file=sys.stderr)
            try:
                return _train(plan, argv, callbacks)
            except BaseException:
                if _stat(run_dir / "config.yml") == config:  # it failed before it began: leave no trace of it
                    for log in set(run_dir.glob("*monitor.csv")) - monitors:
                        if checkpoints.monitor_rows(log) == 0:
                            log.unlink()
                raise
    except BaseException:
        if made and _stat(run_dir / "config.yml") is None:  # a run folder this call made, and nothing in it
            _remove_empty(made, run_dir / checkpoints.LOCK_NAME)
        raise


def _stat(path: Path) -> tuple | None:
    """(size, modification time) of a file, None when there is none: whether a run wrote it since."""
    try:
        st = path.stat()
    except OSError:
        return None
    return st.st_size, st.st_mtime_ns


def _remove_empty(made: list[Path], lock: Path) -> None:
    """Remove the folders in ``made`` (deepest first) that hold nothing but, in the run folder, its lock file."""
    if lock.parent.is_dir() and [p.name for p in lock.parent.iterdir()] == [lock.name]:
        lock.unlink(missing_ok=True)
    for folder in made:
        try:
            folder.rmdir()  # only when empty
        except OSError:
            return


def _train(plan: TrainPlan, argv: list[str] | None = None, callbacks=()) -> Path:
    """Train the run that :func:`prepare` checked; returns its folder. Ctrl-C saves a checkpoint (model and replay
    buffer) and re-raises.

    With ``args.resume`` the run continues from its newest complete checkpoint up to its budget: ``timesteps``
    agent-steps and ``episodes`` team episodes in all, counting what it had done; a run whose budget is met is left
    as it is.

    :param callbacks: more SB3 callbacks for ``learn`` (an Optuna trial's evaluations, ``uavsearch.training.tune``); one that
        returns False stops training, and the run is saved as it stands
    """
    from stable_baselines3.common.callbacks import CallbackList, StopTrainingOnMaxEpisodes

    from uavsearch.training import checkpoints
    from uavsearch.algos import algo_class
    from uavsearch.envs.vec import TRAIN_SEED_STRIDE, make_vec_env

    args, cfg, scenario, device, run_dir = plan.args, plan.cfg, plan.scenario, plan.device, plan.run_dir
    resumed_dir, resume = plan.resumed_dir, plan.resume
    if args.resume and resume is None:
        print(f"{resumed_dir}: no complete checkpoint yet; training the run from the start", file=sys.stderr)
        checkpoints.remove_partial_files(resumed_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    total = args.timesteps if args.timesteps is not None else cfg.n_timesteps

    algo_cls = algo_class(args.algo, cfg.action_mode)  # with discrete actions the SAC family's discrete twins
    n_agents = scenario.n_uavs + scenario.n_helicopters
    model, start, done, part = None, 0, 0, 0  # done: team episodes before this part; part: 0 for the run's first
    if resume is not None:
        model = checkpoints.load_model(algo_cls, resume.model, device)
        start = model.num_timesteps
        done = resume.episodes if resume.episodes is not None else checkpoints.episodes_logged(resumed_dir)
        if run_dir == resumed_dir:  # what a killed process left: partial files, episodes played after the checkpoint
            checkpoints.remove_partial_files(run_dir)
            checkpoints.trim_monitor(resume)
        if start >= total or (args.episodes and done >= args.episodes):
            # killed in its final save: the checkpoint that met the budget becomes model.zip
            finish = run_dir == resumed_dir and resume.manifest is not None and resume.model.name != "model.zip"
            if finish:  # said once it is done (a full disk leaves the run as it was)
                checkpoints.finish_from(resume, run_dir)
            print(f"{run_dir}: budget met ({start} of {total} agent-steps, {done} of {args.episodes or '-'} team "
                  f"episodes); nothing to train" + (f"; model.zip copied from {resume.model}" if finish else ""),
                  file=sys.stderr)
            return run_dir
        print(f"resuming {run_dir} from {resume.model} ({start} agent-steps, {done} team episodes)", file=sys.stderr)
        part = resume.part + 1
    # SB3's ResultsWriter appends ".monitor.csv" unless the name ends so; a resumed run keeps the first log
    monitor = run_dir / ("monitor.csv" if start == 0 else f"resumed-{start}.monitor.csv")
    # the episodes of training are disjoint from evaluation's (0..) and tuning's (10,000..): TRAIN_SEED_BASE; a
    # resumed part starts its copies on seeds of their own, not on the run's first games again
    env = make_vec_env(scenario, args.level, n_envs=cfg.n_envs, seed=args.seed, monitor_file=str(monitor),
                       with_state=state_in_infos(cfg), seed_base=checkpoints.part_seed_base(part, cfg.n_envs),
                       seed_stride=TRAIN_SEED_STRIDE, action_mode=getattr(cfg, "action_mode", "continuous"))
    env, policy, kwargs = model_setup(args.algo, cfg, scenario, env)
    if model is None:
        model = algo_cls(policy, env, seed=args.seed, device=device, verbose=0,
                         tensorboard_log=str(run_dir / "tb"), **kwargs)
    else:
        if resume.vecnormalize is not None:
            from stable_baselines3.common.vec_env import VecNormalize

            with _damaged_file(resume.vecnormalize, "VecNormalize statistics"):
                env = VecNormalize.load(str(resume.vecnormalize), env.venv)  # the run's running return scale
        model.set_env(env)
        if resume.replay_buffer is not None:
            with _damaged_file(resume.replay_buffer, "replay buffer"):
                model.load_replay_buffer(resume.replay_buffer)
    if resume is None and getattr(cfg, "distill", None) is not None and cfg.distill.teacher != "none":
        from uavsearch.training.distill import distill, warm_value

        for row in distill(model, scenario, cfg.distill, args.seed, run_dir / "distill.csv",
                           run_dir / DISTILL_DATA):
            print(f"distill round {row['round']} ({row['played_by']} plays): {row['samples']} samples, loss "
                  f"{row['loss']:.4f}, heading agreement {row['heading_agreement']:.3f}, success {row['success']:.2f}",
                  file=sys.stderr)
        warm_value(model, cfg.distill.value_timesteps)
    if getattr(cfg, "distill", None) is not None and cfg.distill.keep > 0.0 and not (run_dir / DISTILL_DATA).exists():
        # a resume of a run distilled before its labelled states were saved: stop before config.yml is rewritten
        raise ConfigError(f"distill.keep = {cfg.distill.keep} needs the distilled states {run_dir / DISTILL_DATA}, "
                          "which this run does not have; resume it with --set distill.keep=0")

    command = " ".join(shlex.quote(a) for a in ["python", "train.py", *(argv or [])])
    previous = plan.previous
    config = {
        "command": previous.get("command", command),  # the run's own command; its resumes are listed below
        "args": dataclasses.asdict(args), "algo": args.algo, "level": args.level, "seed": args.seed,
        "n_agents": n_agents, "hparams": to_dict(cfg), "scenario": to_dict(scenario),
        "resumed_from": str(resume.model) if resume else None, "start_timesteps": start,
        "resumes": [*previous.get("resumes", []), {"command": command, "from": str(resume.model), "part": part,
                                                   "start_timesteps": start, "start_episodes": done}] if resume else [],
        "versions": _versions(), "device": device,
    }
    checkpoints.atomic_write_text(run_dir / "config.yml",
                                  yaml.safe_dump(json.loads(json.dumps(config)), sort_keys=False))

    extra, callbacks = list(callbacks), []
    if args.save_freq > 0:
        # CheckpointCallback counts calls (vec steps): one call is n_envs * n_agents agent-steps
        callbacks.append(checkpoints.AtomicCheckpointCallback(
            max(1, args.save_freq // env.num_envs), str(run_dir / checkpoints.CHECKPOINTS), start_episodes=done,
            part=part))
    eval_env = None
    if args.eval_freq > 0:
        from stable_baselines3.common.callbacks import EvalCallback

        # one copy; SB3 counts an episode per finished row, and TeamMonitor's is_success sits on the copy's first row,
        # so success rates are per team episode and returns per agent. Not SB3's VecMonitor (its per-row episode
        # count would never finish): hence warn=False
        eval_env = make_vec_env(scenario, args.level, n_envs=1, seed=args.seed + EVAL_SEED_OFFSET,
                                action_mode=getattr(cfg, "action_mode", "continuous"))
        callbacks.append(EvalCallback(eval_env, n_eval_episodes=args.eval_episodes * n_agents,
                                      eval_freq=max(1, args.eval_freq // env.num_envs), log_path=str(run_dir),
                                      best_model_save_path=str(run_dir), deterministic=True, warn=False, verbose=0))
    if args.episodes:
        # SB3 counts one episode per finished row; a team episode finishes n_agents rows of one of n_envs copies
        # (the run's episodes in all: those before this part are already played)
        callbacks.append(StopTrainingOnMaxEpisodes(math.ceil((args.episodes - done) / cfg.n_envs), verbose=0))
    distill_cfg = getattr(cfg, "distill", None)
    if distill_cfg is not None and distill_cfg.teacher != "none" and distill_cfg.keep > 0.0:
        from uavsearch.training.distill import keep_teacher

        callbacks.append(keep_teacher(distill_cfg, scenario, run_dir / DISTILL_DATA,
                                      getattr(cfg, "action_mode", "continuous"), seed=args.seed))
    callbacks += extra
    monitor_env = checkpoints.team_monitor(env)
    try:
        model.learn(total_timesteps=_whole_chunks(model, env, total - start), callback=CallbackList(callbacks),
                    progress_bar=args.progress,
                    reset_num_timesteps=resume is None, tb_log_name="run")
    except KeyboardInterrupt:
        ckpt = checkpoints.save_checkpoint(model, run_dir / checkpoints.CHECKPOINTS, "interrupted",
                                           done + monitor_env.episode_count, monitor_env, part)
        print(f"\ninterrupted: saved {ckpt.manifest} (model and replay buffer); continue with --resume {run_dir}",
              file=sys.stderr)
        env.close()
        raise
    checkpoints.save_final(model, run_dir, done + monitor_env.episode_count, monitor_env, part)
    env.close()
    if eval_env is not None:
        eval_env.close()
    return run_dir


@contextlib.contextmanager
def _damaged_file(path: Path, what: str):
    """A pickle of the run that does not load (cut, changed, another program's) as a ConfigError naming it; any
    error of the unpickling is the file's, so all are caught."""
    try:
        yield
    except Exception as err:  # noqa: BLE001 (UnpicklingError, EOFError, AttributeError, AssertionError ...)
        raise ConfigError(f"--resume: {path}: the {what} does not load ({type(err).__name__}: "
                          f"{' '.join(str(err).split())[:200]}): the file is damaged; allowed: the file as train.py "
                          "wrote it (put it back from a copy), or a new run (--overwrite moves this one aside)") from None


def state_in_infos(cfg) -> str | bool:
    """``make_vec_env``'s ``with_state`` for a config: a critic (or MAPPO's value) on ``state()`` or the privileged
    state needs the states in the infos."""
    observes = getattr(cfg, "critic_observes", None)
    return observes if observes in ("state", "privileged") else False


def model_setup(algo: str, cfg, scenario, env) -> tuple[Any, Any, dict]:
    """(env, policy, constructor kwargs) of ``algo``'s model on ``env`` (a VecEnv of agent rows from
    ``make_vec_env``): the env wrapped as the algorithm trains on it (MAPPO's state columns, PPO's VecNormalize),
    the policy class and its kwargs (masks, advice, the critic's state). Training builds its model from these, and
    :func:`uavsearch.training.rebuild.rebuild_model` a trained one's, so both have the same networks."""
    from uavsearch.algos import ON_POLICY

    kwargs = cfg.sb3_kwargs()
    if algo == "maddpg" and cfg.action_mode == "continuous":  # discrete MADDPG explores by sampling its actor
        kwargs.update(_maddpg_noise(cfg, env))
    policy = "MlpPolicy"
    if algo in ON_POLICY:
        env, policy = _on_policy(algo, cfg, scenario, env, kwargs)
    elif cfg.policy.advice_gain:
        policy = _advised(algo, cfg, scenario, kwargs)
    if getattr(cfg, "critic_observes", None) == "privileged" and algo not in ON_POLICY:
        # the critic module reads a state; the privileged one
        kwargs["policy_kwargs"] = {**kwargs["policy_kwargs"], "critic_observes": "state",
                                   "state_dim": int(env.get_attr("privileged_state_space", [0])[0].shape[0])}
    if algo not in ON_POLICY and cfg.mask_unused_actions:
        _mask_off_policy(algo, scenario, env, kwargs, cfg.action_mode)
        if algo == "sac" and policy == "MlpPolicy" and cfg.action_mode == "continuous":
            from uavsearch.algos.advice import AdvisedSACPolicy

            policy = AdvisedSACPolicy  # SB3's SACPolicy with the masked actor and critic
    return env, policy, kwargs


def _whole_chunks(model, env, steps: int) -> int:
    """``steps`` rounded up to what SB3 collects at once (PPO: a rollout of ``n_steps`` on every row; off-policy: a
    step of every row, ``train_freq`` steps at a time): SB3 stops only after such a chunk, so this is the number it
    trains, and its progress bar then ends at its total (not 30,720 of 30,000)."""
    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
    from stable_baselines3.common.type_aliases import TrainFrequencyUnit

    per = model.n_steps if isinstance(model, OnPolicyAlgorithm) else (
        model.train_freq.frequency if model.train_freq.unit == TrainFrequencyUnit.STEP else 1)
    chunk = env.num_envs * per
    return -(-steps // chunk) * chunk


def _advised(algo: str, cfg, scenario, kwargs: dict):
    """The policy (class or alias) with the advised actor (``policy.advice_gain`` > 0); adds its kwargs."""
    from uavsearch.algos.advice import AdvisedSACPolicy
    from uavsearch.game.world import advice_columns

    kwargs["policy_kwargs"] = {**kwargs["policy_kwargs"], "advice_columns": list(advice_columns(scenario, True)),
                               "advice_gain": cfg.policy.advice_gain}
    return AdvisedSACPolicy if algo == "sac" else "MlpPolicy"


def type_action_masks(action_dim: int, action_mode: str = "continuous") -> list[list[float]]:
    """Per agent-type flag column of a shared-space observation ([is_uav, is_helicopter]): the action dimensions
    that type uses (the heading's two in continuous mode, its one in discrete mode, then its switches: a UAV's one,
    the helicopter's two)."""
    from uavsearch.game.actions import n_switches

    heading = 1 if action_mode == "discrete" else 2
    return [[1.0 if d < heading + n_switches(is_uav) else 0.0 for d in range(action_dim)] for is_uav in (True, False)]


def _mask_off_policy(algo: str, scenario, env, kwargs: dict, action_mode: str = "continuous") -> None:
    """The SAC family with the unused action dimensions masked: the policy's ``action_masks``, and (SAC, MADSAC,
    continuous actions) a target entropy over the dimensions used, ``target_entropy x mean used dims / dim(A)`` over a
    copy's agents (with discrete actions the target is per row already: a fraction of log |A_i|, its valid actions)."""
    dim = env.action_space.shape[0]
    masks = type_action_masks(dim, action_mode)
    kwargs["policy_kwargs"] = {**kwargs["policy_kwargs"], "action_masks": masks}
    if algo in ("sac", "madsac") and action_mode == "continuous":
        target = kwargs.get("target_entropy", "auto")
        target = -float(dim) if target == "auto" else float(target)
        used = [sum(masks[0]) if i < scenario.n_uavs else sum(masks[1]) for i in range(len(scenario.agents))]
        kwargs["target_entropy"] = target * (sum(used) / len(used)) / dim


def _on_policy(algo: str, cfg, scenario, env, kwargs: dict):
    """IPPO / MAPPO: the (wrapped) VecEnv and the policy class; adds the policy's kwargs."""
    from stable_baselines3.common.vec_env import VecNormalize

    from uavsearch.algos.ppo import MAPPOPolicy, MaskedActorCriticPolicy
    from uavsearch.envs.vec import StateObservation

    extra = ({"action_masks": type_action_masks(env.action_space.shape[0], cfg.action_mode)}
             if cfg.mask_unused_actions else {})
    policy = MaskedActorCriticPolicy
    if algo == "mappo":
        extra["actor_obs_dim"] = int(env.observation_space.shape[0])
        env, policy = StateObservation(env), MAPPOPolicy
    if cfg.normalize_reward:  # the return's running scale; observations stay as the game gives them
        env = VecNormalize(env, norm_obs=False, norm_reward=True, gamma=cfg.gamma)
    kwargs["policy_kwargs"] = {**kwargs["policy_kwargs"], **extra}
    return env, policy


def _maddpg_noise(cfg, env) -> dict:
    import numpy as np
    from stable_baselines3.common.noise import NormalActionNoise

    dim = env.action_space.shape[0]
    return {"action_noise": NormalActionNoise(np.zeros(dim), cfg.exploration_noise * np.ones(dim))}


def _versions() -> dict:
    import gymnasium
    import pettingzoo
    import stable_baselines3
    import supersuit
    import torch

    import uavsearch

    return {"python": platform.python_version(), "uavsearch": uavsearch.__version__,
            "stable_baselines3": stable_baselines3.__version__, "supersuit": supersuit.__version__,
            "gymnasium": gymnasium.__version__, "pettingzoo": pettingzoo.__version__, "torch": torch.__version__}

