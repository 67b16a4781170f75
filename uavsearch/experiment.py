"""One training run: scenario + hparams -> a VecEnv of agent rows -> an SB3 algorithm -> a run folder.

The run folder (``<log_dir>/<algo>/<scenario>-<level>_s<seed>/``) holds:

- ``model.zip`` (SB3's ``save``) and ``replay_buffer.pkl`` (for ``--resume``);
- ``config.yml``: the command line, the arguments, the resolved hyperparameters and the resolved scenario;
- ``monitor.csv``: one row per team episode (team return r, length l, time t, detected, localized, neutralized,
  success, completion_min), SB3's monitor format (``resumed-<steps>.monitor.csv`` for a resumed part);
- ``tb/``: TensorBoard logs; ``checkpoints/``: model and replay buffer every ``save_freq`` agent-steps;
- with ``eval_freq``: SB3's EvalCallback output, ``evaluations.npz`` (timesteps; results and ep_lengths, one per
  agent per team episode; successes, one per team episode) and ``best_model.zip`` (the best mean agent return).
"""

from __future__ import annotations

import dataclasses
import json
import math
import platform
import shlex
import sys
from dataclasses import dataclass
from pathlib import Path

import yaml

from uavsearch.config import ConfigError, to_dict
from uavsearch.hparams import load_hparams
from uavsearch.scenario import load_scenario


@dataclass
class TrainArgs:
    """What ``train.py`` takes (see ``uavsearch.cli.train_parser`` for the help texts)."""

    algo: str = "madsac"
    scenario: str = "surveillance"
    level: int = 1
    timesteps: int | None = None  # agent-steps; None: the hparams' n_timesteps
    episodes: int | None = None  # stop after this many team episodes (on top of timesteps)
    seed: int = 0
    log_dir: str = "runs"
    hparams: str | None = None
    set: tuple[str, ...] = ()
    n_envs: int | None = None
    save_freq: int = 0  # agent-steps between checkpoints; 0 for none
    resume: str | None = None
    device: str = "cpu"
    progress: bool = True
    run_dir: str | None = None  # explicit run folder (else derived from algo, scenario, level, seed)
    eval_freq: int = 0  # agent-steps between deterministic evaluations (SB3's EvalCallback); 0 for none
    eval_episodes: int = 20  # team episodes per evaluation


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


def _replay_buffer_for(model_path: Path) -> Path | None:
    """The replay buffer saved next to a model: ``replay_buffer.pkl`` beside ``model.zip``, or SB3's checkpoint
    name ``<prefix>_replay_buffer_<steps>_steps.pkl`` beside ``<prefix>_<steps>_steps.zip``."""
    if model_path.name == "model.zip":
        cand = model_path.with_name("replay_buffer.pkl")
        return cand if cand.exists() else None
    stem = model_path.stem  # e.g. rl_model_1200_steps
    parts = stem.rsplit("_", 2)
    if len(parts) == 3 and parts[2] == "steps":
        cand = model_path.with_name(f"{parts[0]}_replay_buffer_{parts[1]}_steps.pkl")
        return cand if cand.exists() else None
    return None


def train(args: TrainArgs, argv: list[str] | None = None, callbacks=()) -> Path:
    """Train one run; returns its folder. Ctrl-C saves a checkpoint (model and replay buffer) and re-raises.

    :param callbacks: more SB3 callbacks for ``learn`` (an Optuna trial's evaluations, ``uavsearch.tune``); one that
        returns False stops training, and the run is saved as it stands
    """
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback, StopTrainingOnMaxEpisodes

    from uavsearch.config import parse_assignments
    from uavsearch.vec import make_vec_env

    algos = algorithms()
    if args.algo not in algos:
        raise ConfigError(f"unknown algorithm {args.algo!r}; allowed: {', '.join(algos)}")
    base = load_scenario(args.scenario, args.level)
    cfg = load_hparams(args.algo, base.name, args.hparams, parse_assignments(args.set))
    if args.n_envs is not None:
        cfg = dataclasses.replace(cfg, n_envs=args.n_envs)
    scenario = load_scenario(base, args.level, **cfg.env_kwargs) if cfg.env_kwargs else base
    device = resolve_device(args.device)
    run_dir = Path(args.run_dir) if args.run_dir else run_name(args, base.name)
    resume_from = None
    if args.resume:
        resume_from = Path(args.resume)
        if resume_from.is_dir():
            resume_from = resume_from / "model.zip"
        if not resume_from.exists():
            raise ConfigError(f"--resume {args.resume!r}: no model there (a run folder with model.zip, or a .zip)")
        if not args.run_dir:
            run_dir = resume_from.parent.parent if resume_from.parent.name == "checkpoints" else resume_from.parent
    run_dir.mkdir(parents=True, exist_ok=True)

    algo_cls = algos[args.algo]
    n_agents = scenario.n_uavs + scenario.n_helicopters
    if resume_from is not None:
        model = algo_cls.load(resume_from, device=device)
        start = model.num_timesteps
    else:
        model, start = None, 0
    # SB3's ResultsWriter appends ".monitor.csv" unless the name ends so; a resumed run keeps the first log
    monitor = run_dir / ("monitor.csv" if start == 0 else f"resumed-{start}.monitor.csv")
    with_state = getattr(cfg, "critic_observes", None) == "state"  # MADSAC's critic on state(): states in the infos
    env = make_vec_env(scenario, args.level, n_envs=cfg.n_envs, seed=args.seed, monitor_file=str(monitor),
                       with_state=with_state)
    kwargs = cfg.sb3_kwargs()
    if args.algo == "maddpg":
        kwargs.update(_maddpg_noise(cfg, env))
    policy = "MlpPolicy"
    if cfg.policy.advice_gain:
        policy = _advised(args.algo, cfg, scenario, kwargs)
    if model is None:
        model = algo_cls(policy, env, seed=args.seed, device=device, verbose=0,
                         tensorboard_log=str(run_dir / "tb"), **kwargs)
    else:
        model.set_env(env)
        buffer = _replay_buffer_for(resume_from)
        if buffer is not None:
            model.load_replay_buffer(buffer)
    total = args.timesteps if args.timesteps is not None else cfg.n_timesteps

    config = {
        "command": " ".join(shlex.quote(a) for a in ["python", "train.py", *(argv or [])]),
        "args": dataclasses.asdict(args), "algo": args.algo, "level": args.level, "seed": args.seed,
        "n_agents": n_agents, "hparams": to_dict(cfg), "scenario": to_dict(scenario),
        "resumed_from": str(resume_from) if resume_from else None, "start_timesteps": start,
        "versions": _versions(), "device": device,
    }
    with open(run_dir / "config.yml", "w") as fh:
        yaml.safe_dump(json.loads(json.dumps(config)), fh, sort_keys=False)

    extra, callbacks = list(callbacks), []
    if args.save_freq > 0:
        # CheckpointCallback counts calls (vec steps): one call is n_envs * n_agents agent-steps
        callbacks.append(CheckpointCallback(max(1, args.save_freq // env.num_envs), str(run_dir / "checkpoints"),
                                            save_replay_buffer=True, verbose=0))
    eval_env = None
    if args.eval_freq > 0:
        from stable_baselines3.common.callbacks import EvalCallback

        # one copy; SB3 counts an episode per finished row, and TeamMonitor's is_success sits on the copy's first row,
        # so success rates are per team episode and returns per agent. Not SB3's VecMonitor (its per-row episode
        # count would never finish): hence warn=False
        eval_env = make_vec_env(scenario, args.level, n_envs=1, seed=args.seed + EVAL_SEED_OFFSET)
        callbacks.append(EvalCallback(eval_env, n_eval_episodes=args.eval_episodes * n_agents,
                                      eval_freq=max(1, args.eval_freq // env.num_envs), log_path=str(run_dir),
                                      best_model_save_path=str(run_dir), deterministic=True, warn=False, verbose=0))
    if args.episodes:
        # SB3 counts one episode per finished row; a team episode finishes n_agents rows of one of n_envs copies
        callbacks.append(StopTrainingOnMaxEpisodes(math.ceil(args.episodes / cfg.n_envs), verbose=0))
    callbacks += extra
    try:
        model.learn(total_timesteps=max(total - start, 0) if resume_from else total, callback=CallbackList(callbacks),
                    progress_bar=args.progress, reset_num_timesteps=resume_from is None, tb_log_name="run")
    except KeyboardInterrupt:
        ckpt = run_dir / "checkpoints"
        ckpt.mkdir(exist_ok=True)
        model.save(ckpt / f"interrupted_{model.num_timesteps}_steps")
        model.save_replay_buffer(ckpt / f"interrupted_replay_buffer_{model.num_timesteps}_steps")
        print(f"\ninterrupted: saved {ckpt}/interrupted_{model.num_timesteps}_steps.zip (and its replay buffer); "
              f"continue with --resume {ckpt}/interrupted_{model.num_timesteps}_steps.zip", file=sys.stderr)
        env.close()
        raise
    model.save(run_dir / "model.zip")
    model.save_replay_buffer(run_dir / "replay_buffer.pkl")
    env.close()
    if eval_env is not None:
        eval_env.close()
    return run_dir


def _advised(algo: str, cfg, scenario, kwargs: dict):
    """The policy (class or alias) with the advised actor (``policy.advice_gain`` > 0); adds its kwargs."""
    from uavsearch.algos.advice import AdvisedSACPolicy
    from uavsearch.game.world import advice_columns

    if algo not in ("sac", "madsac"):
        raise ConfigError(f"policy.advice_gain = {cfg.policy.advice_gain}: the advised actor is for sac and madsac "
                          f"(a stochastic SAC actor), not {algo!r}; allowed: 0 for {algo}")
    if not scenario.obs_advice:
        raise ConfigError(f"policy.advice_gain = {cfg.policy.advice_gain} needs the advice in the observation: "
                          "set env_kwargs.obs_advice=true")
    kwargs["policy_kwargs"] = {**kwargs["policy_kwargs"], "advice_columns": list(advice_columns(scenario, True)),
                               "advice_gain": cfg.policy.advice_gain}
    return AdvisedSACPolicy if algo == "sac" else "MlpPolicy"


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

