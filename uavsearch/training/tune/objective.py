"""One Optuna trial = ``--trial-seeds`` K ``experiment.train()`` runs (training seeds ``--seed``, ``--seed`` + 1, ...),
trained in lockstep (:class:`Lockstep`) and scored on tuning episodes by the mean over the K seeds.

:class:`TrialEvalCallback` (after rl-baselines3-zoo's) evaluates the policy ``n_evaluations`` times over the budget
with ``uavsearch.evaluation.evaluate`` (``TrainedTeam``: each agent from its own observation, deterministic), reports
each success rate to the trial and stops training when the pruner says so. The tuning episodes are seeds
``TUNE_SEED, TUNE_SEED + 1, ...``: disjoint from the final table's (0..199), from training's
(``uavsearch.envs.vec.TRAIN_SEED_BASE`` on) and from ``--eval-freq``'s (``--seed`` + 1,000,000); every trial plays the
same ones, so two trials' rates are a paired comparison. A trial whose losses or weights go non-finite is pruned, its reason in the user attribute
``pruned_reason``.

The objective is the last evaluation (the mean over the seeds); the best one is stored beside it (user attributes
``best_success``, ``best_evaluation``), with every evaluation under ``evaluations`` and each seed's under
``seed_evaluations`` (``seed_success``: each seed's last success; ``seed_sd``: their standard deviation).

*A trial survives its worker.* At each evaluation but the last a seed writes its evaluations so far
(``trial_evaluations.json``) and then a checkpoint (model and replay buffer, ``checkpoints/evaluation_<N>_steps.*``)
into its run folder. A trial run again after its worker died (the study's retry of a failed RUNNING trial, which
inherits its user attributes) continues each seed from the newest complete checkpoint in the dead trial's folders
(``train.py --resume``'s own continuation), its evaluations up to that checkpoint kept and the rounds all its seeds
had reached reported again: a session that ends mid-trial loses at most what a seed trained since its last
evaluation, where it lost the whole trial. A seed with no checkpoint there starts afresh in the new trial's folder.
(A resumed seed is not bit for bit the uninterrupted one: its envs start new episodes at the checkpoint.)
"""

from __future__ import annotations

import dataclasses
import json
import math
import random
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from uavsearch.training import checkpoints
from uavsearch.training.experiment import TrainArgs
from uavsearch.training.tune import TUNE_SEED, wilson_halfwidth, worker_name
from uavsearch.training.tune.space import SearchSpace, set_items


EVALUATIONS_FILE = "trial_evaluations.json"  # a seed's evaluations so far, beside its checkpoints (a resume reads it)
CHECKPOINT_PREFIX = "evaluation"  # checkpoints/evaluation_<N>_steps.*: the seed at an evaluation
# the user attributes that describe one run of a trial (a retry inherits its original's and clears these)
RUN_ATTRS = ("fail_reason", "pruned_reason", "evaluations", "seed_evaluations", "resumed_from", "last_success",
             "success_ci95", "last_completion_min", "best_success", "best_evaluation", "seed_success", "seed_sd")


@dataclass
class Evaluation:
    index: int  # 1, 2, ... (the step reported to the pruner)
    timesteps: int  # agent-steps trained
    success: float  # fraction of the tuning episodes
    completion_min: float  # mean over the successful episodes; T_max when none succeeded
    successes: int
    episodes: int


class TrialEvalCallback(BaseCallback):
    """Evaluate on the tuning episodes ``n_evaluations`` times (evenly over the agent-step budget, or over the
    team-episode budget when ``episodes`` is given), report to ``trial``, prune and watch for divergence.

    :param trial: the Optuna trial (None: evaluate and record only)
    :param run_dir: the trial's run folder (its ``config.yml``, written before learning, gives the scenario)
    :param n_evaluations: evaluations over the budget (at least 1; the last one at the end of training)
    :param eval_episodes: team episodes per evaluation (seeds TUNE_SEED, TUNE_SEED + 1, ...)
    :param episodes: the run's team-episode budget (``--episodes``), or None to schedule on agent-steps
    :param prune: report each evaluation to the trial and ask its pruner (Optuna takes neither for a
        multi-objective trial: there the evaluations are only kept in the user attributes)
    :param seat: this seed's place in a :class:`Lockstep` (then ``trial`` is None: the lockstep's coordinator
        reports the mean over the seeds); at each evaluation the seed waits there for the others
    :param resumed: the evaluations the run made before the checkpoint it resumes from (:func:`resume_point`)
    :param checkpoint: at each evaluation but the last, write the evaluations and a checkpoint for a resume
    """

    def __init__(self, trial, run_dir: str | Path, n_evaluations: int, eval_episodes: int, episodes: int | None = None,
                 prune: bool = True, seat: Seat | None = None, resumed: list[Evaluation] | None = None,
                 checkpoint: bool = False):
        super().__init__(verbose=0)
        self.trial, self.run_dir, self.seat = trial, Path(run_dir), seat
        self.n_evaluations, self.eval_episodes, self.episodes, self.prune = n_evaluations, eval_episodes, episodes, prune
        self.evaluations: list[Evaluation] = list(resumed or [])
        self.checkpoint = checkpoint
        self.is_pruned = False
        self.diverged: str | None = None
        self.team_episodes = 0

    def _on_training_start(self) -> None:
        import yaml

        from uavsearch.evaluation import trained_scenario

        self.scenario = trained_scenario(self.run_dir)
        self.n_agents = self.scenario.n_uavs + self.scenario.n_helicopters
        # a resumed part (train.py records it in config.yml before learning): its episodes and steps go on counting
        resumes = (yaml.safe_load((self.run_dir / "config.yml").read_text()) or {}).get("resumes") or []
        self.part, self.start_episodes = (resumes[-1]["part"], resumes[-1]["start_episodes"]) if resumes else (0, 0)
        self.team_episodes = self.start_episodes
        budget = self.episodes if self.episodes else self.model._total_timesteps
        self.marks = [budget * k / self.n_evaluations for k in range(1, self.n_evaluations + 1)]

    def _progress(self) -> float:
        return self.team_episodes if self.episodes else self.num_timesteps

    def _on_step(self) -> bool:
        if self.seat is not None:
            self.seat.check()  # Ctrl-C or SIGTERM reached the coordinator: KeyboardInterrupt here too
        dones = self.locals.get("dones")
        if dones is not None:  # a team episode finishes all its agents' rows together
            self.team_episodes += int(np.sum(dones)) // self.n_agents
        self.diverged = self._nonfinite_losses()
        if self.diverged:
            return False
        if len(self.evaluations) < len(self.marks) and self._progress() >= self.marks[len(self.evaluations)]:
            return self._evaluate_and_report()
        return True

    def _on_training_end(self) -> None:
        # stopped by the other budget (agent-steps or episodes) before the last mark: the last evaluation is still
        # of the final policy, so that the objective scores what the run folder holds
        done = self.evaluations and self.evaluations[-1].timesteps == self.num_timesteps
        if not (self.is_pruned or self.diverged or done):
            self._evaluate_and_report(ask_pruner=False)

    def _evaluate_and_report(self, ask_pruner: bool = True) -> bool:
        ev = self.evaluate()
        if ev is None:
            return False
        if self.checkpoint:  # not at the end of training (ask_pruner False): the run's final save follows
            self._save_for_resume(checkpoint=ask_pruner)
        if self.seat is not None:  # the others' turn; False: the trial is pruned (or another seed failed)
            if ask_pruner and not self.seat.arrive():
                self.is_pruned = True
                return False
            return True
        if self.trial is not None:
            self.trial.set_user_attr("evaluations", [dataclasses.asdict(e) for e in self.evaluations])
            if self.prune:
                self.trial.report(ev.success, ev.index)
            if ask_pruner and self.prune and self.trial.should_prune():
                self.is_pruned = True
                return False
        return True

    def evaluate(self) -> Evaluation | None:
        """One evaluation of the current policy (None, with ``diverged`` set, when its weights are not finite)."""
        from uavsearch import evaluation
        from uavsearch.envs.parallel import SearchParallelEnv

        self.diverged = self._nonfinite_parameters()
        if self.diverged:
            return None
        sc = self.scenario
        eps = evaluation.evaluate(lambda: evaluation.model_env(self.model, sc, sc.level),
                                  lambda env, _seed: evaluation.TrainedTeam(self.model, env), self.eval_episodes,
                                  TUNE_SEED)
        succ = sum(e.success for e in eps)
        times = [e.completion_min for e in eps if e.success and not math.isnan(e.completion_min)]
        ev = Evaluation(len(self.evaluations) + 1, int(self.num_timesteps), succ / len(eps),
                        float(np.mean(times)) if times else float(sc.t_max_min), succ, len(eps))
        self.evaluations.append(ev)
        return ev

    def _save_for_resume(self, checkpoint: bool = True) -> None:
        """The evaluations, then (not at the last) a checkpoint at them: a resume keeps the evaluations up to its
        checkpoint, so a kill between the two writes makes it evaluate this point again."""
        checkpoints.atomic_write_text(self.run_dir / EVALUATIONS_FILE,
                                      json.dumps([dataclasses.asdict(e) for e in self.evaluations]) + "\n")
        if checkpoint and len(self.evaluations) < self.n_evaluations:
            monitor = checkpoints.team_monitor(self.training_env)
            checkpoints.save_checkpoint(self.model, self.run_dir / checkpoints.CHECKPOINTS, CHECKPOINT_PREFIX,
                                        self.start_episodes + (monitor.episode_count if monitor else 0), monitor,
                                        self.part)

    def _nonfinite_losses(self) -> str | None:
        for key, value in self.model.logger.name_to_value.items():
            try:
                v = float(value)
            except (TypeError, ValueError):
                continue
            if not math.isfinite(v):
                return f"{key} = {v} at {self.num_timesteps} agent-steps"
        return None

    def _nonfinite_parameters(self) -> str | None:
        import torch as th

        for name, p in self.model.policy.named_parameters():
            if not bool(th.isfinite(p).all()):
                return f"non-finite weights in {name} at {self.num_timesteps} agent-steps"
        return None

    def divergence(self) -> str | None:
        """Why the run diverged (non-finite losses or weights), or None."""
        if self.diverged:
            return self.diverged
        if getattr(self, "model", None) is None:
            return None
        return self._nonfinite_losses() or self._nonfinite_parameters()


def resume_point(run_dir: Path) -> tuple[checkpoints.Checkpoint, list[Evaluation]] | None:
    """(newest complete checkpoint, the evaluations made up to it) of a trial seed's folder, or None when it has no
    checkpoint to continue from (or is not a seed's folder)."""
    run_dir = Path(run_dir)
    if not (run_dir / "config.yml").is_file():
        return None
    ckpt = checkpoints.newest_complete(run_dir)
    if ckpt is None:
        return None
    steps = checkpoints.num_timesteps(ckpt)
    try:
        rows = json.loads((run_dir / EVALUATIONS_FILE).read_text())
    except (OSError, ValueError):
        rows = []
    return ckpt, [Evaluation(**r) for r in rows if r["timesteps"] <= steps]


def train_argv(args: TrainArgs) -> list[str]:
    """The ``train.py`` command line that runs ``args`` (a trial, rerunnable as it was tuned)."""
    out = ["--algo", args.algo, "--scenario", str(args.scenario), "--level", str(args.level), "--seed", str(args.seed)]
    for flag, value in (("--timesteps", args.timesteps), ("--episodes", args.episodes), ("--hparams", args.hparams),
                        ("--n-envs", args.n_envs), ("--run-dir", args.run_dir)):
        if value is not None:
            out += [flag, str(value)]
    for item in args.set:
        out += ["--set", item]
    if args.save_freq:
        out += ["--save-freq", str(args.save_freq)]
    if args.eval_freq:
        out += ["--eval-freq", str(args.eval_freq), "--eval-episodes", str(args.eval_episodes)]
    if args.device != "cpu":
        out += ["--device", args.device]
    return out


STOP_WAIT_S = 30.0  # how long the seeds may take to save their checkpoints once the trial is stopped (Ctrl-C)


class Seat:
    """One seed's place in a :class:`Lockstep` (what its :class:`TrialEvalCallback` calls, in that seed's thread)."""

    def __init__(self, lockstep: Lockstep, k: int):
        self.lockstep, self.k = lockstep, k

    def arrive(self) -> bool:
        """At an evaluation: hand over to the next seed and wait for this one's next turn; False when the trial
        stops there (pruned, or another seed failed)."""
        self.lockstep.hand_back(self.k)
        return self.lockstep.wait_turn(self.k)

    def check(self) -> None:
        if self.lockstep.stop == "interrupt":
            raise KeyboardInterrupt


class Lockstep:
    """The K training seeds of one trial, trained in lockstep: each from one evaluation to the next in turn, so that
    what is reported to the pruner at evaluation ``r`` is the mean over the K seeds at the same point of the budget.

    Each seed is a whole ``experiment.train()`` run (its folder, config.yml, monitor, checkpoints, final save) in a
    thread of its own, and one baton passes between them: only the seed holding it runs, from one evaluation to the
    next, then waits (in its :class:`TrialEvalCallback`) while the others catch up; the coordinator (the trial's
    thread) reports the round's mean and asks the pruner. Threads rather than K models stepped by
    ``model.learn(chunk, reset_num_timesteps=False)``: ``train()`` owns a run from its folder to its final save and
    its Ctrl-C checkpoint, and a learn() stopped and called again would restart its callbacks' schedules, its
    episode budget and its TensorBoard log; the baton keeps a worker on one core, as a 1-seed trial is. Torch's,
    numpy's and Python's global random states are saved when a seed hands the baton back and restored when it takes
    it again, so a seed trains as it would alone (``tests/test_tune.py`` compares the weights)."""

    def __init__(self, n_seeds: int):
        self.n = n_seeds
        self.cond = threading.Condition()
        self.turn: int | None = None  # the seed holding the baton
        self.stop: str | None = None  # None, "prune", "stop" (a seed failed) or "interrupt" (Ctrl-C, SIGTERM)
        self.done = [False] * n_seeds
        self.errors: list[BaseException | None] = [None] * n_seeds
        self._rng: list[tuple | None] = [None] * n_seeds

    def seat(self, k: int) -> Seat:
        return Seat(self, k)

    # the seeds' side (their threads)

    def wait_turn(self, k: int) -> bool:
        with self.cond:
            while self.turn != k and self.stop != "interrupt":
                self.cond.wait()
        if self.stop == "interrupt":
            raise KeyboardInterrupt
        if self._rng[k] is not None:
            import torch

            torch_state, np_state, py_state = self._rng[k]
            torch.set_rng_state(torch_state)
            np.random.set_state(np_state)
            random.setstate(py_state)
        return self.stop is None

    def hand_back(self, k: int) -> None:
        import torch

        self._rng[k] = (torch.get_rng_state(), np.random.get_state(), random.getstate())
        with self.cond:
            self.turn = None
            self.cond.notify_all()

    def _seed(self, k: int, job: Callable[[], object]) -> None:
        try:
            if self.wait_turn(k):  # not stopped before it began
                job()
        except BaseException as err:  # noqa: BLE001 (handed to the coordinator, which raises or reports it)
            self.errors[k] = err
        finally:
            with self.cond:
                self.done[k] = True
                self.turn = None
                self.cond.notify_all()

    # the coordinator's side (the trial's thread)

    def _give(self, k: int) -> None:
        with self.cond:
            self.turn = k
            self.cond.notify_all()
            while self.turn == k:
                self.cond.wait(timeout=1.0)  # a timeout: Ctrl-C and SIGTERM reach this thread without delay

    def run(self, jobs: list[Callable[[], object]], decide: Callable[[int, bool], str | None], first_round: int = 1,
            ahead: Callable[[int, int], bool] | None = None) -> None:
        """Run the seeds' ``jobs`` in lockstep; after round ``r`` (every seed at its ``r``-th evaluation, or done),
        ``decide(r, all_done)`` returns None to go on, or "prune" / "stop" to stop every seed at its next turn.
        A resumed trial starts at ``first_round``; ``ahead(k, r)``: seed ``k`` already has round ``r``'s evaluation
        (it resumed from a later checkpoint than the others), so it waits that round out.
        KeyboardInterrupt (Ctrl-C, SIGTERM) stops every seed as Ctrl-C stops a run (a checkpoint saved) and is
        raised again here."""
        threads = [threading.Thread(target=self._seed, args=(k, job), name=f"trial-seed-{k}", daemon=True)
                   for k, job in enumerate(jobs)]
        for t in threads:
            t.start()
        try:
            r = first_round - 1
            while not all(self.done):
                r += 1
                for k in range(self.n):
                    if self.stop is None and any(self.errors):  # one seed failed: the others stop at their turn
                        self.stop = "stop"
                    if not self.done[k] and not (ahead is not None and self.stop is None and ahead(k, r)):
                        self._give(k)
                if self.stop is None:
                    self.stop = decide(r, all(self.done))
        except KeyboardInterrupt:
            with self.cond:
                self.stop = "interrupt"
                self.cond.notify_all()
            deadline = time.monotonic() + STOP_WAIT_S  # the study's parent waits as long for the whole worker
            for t in threads:
                t.join(max(0.0, deadline - time.monotonic()))
            raise
        for t in threads:
            t.join()


def mean_evaluation(index: int, evs: list[Evaluation]) -> Evaluation:
    """The mean over the seeds of one round's evaluations (successes and episodes summed)."""
    return Evaluation(index, int(round(float(np.mean([e.timesteps for e in evs])))),
                      float(np.mean([e.success for e in evs])), float(np.mean([e.completion_min for e in evs])),
                      sum(e.successes for e in evs), sum(e.episodes for e in evs))


@dataclass(frozen=True)
class TrialSetup:
    """What every trial of a study shares.

    :param train: the base training arguments (every train.py flag of the study's command)
    :param space: the search space
    :param trials_dir: trial ``k`` trains in ``trials_dir/trial_<k>`` (with several seeds, seed ``s`` in
        ``trial_<k>/seed_<s>``)
    :param n_evaluations: evaluations per trial (reported to the pruner)
    :param eval_episodes: tuning episodes per evaluation
    :param objectives: names from ``OBJECTIVES`` (one: the success rate; two: success and completion time)
    :param trial_seeds: training seeds per trial (``train.seed``, ``train.seed`` + 1, ...), scored by their mean
    """

    train: TrainArgs
    space: SearchSpace
    trials_dir: str
    n_evaluations: int = 5
    eval_episodes: int = 100
    objectives: tuple[str, ...] = ("success",)
    trial_seeds: int = 1

    @property
    def seeds(self) -> list[int]:
        return [self.train.seed + k for k in range(self.trial_seeds)]


class Objective:
    """``Objective(setup)(trial)`` trains and scores one trial: the last evaluation's success rate (and completion
    minutes, for two objectives), each the mean over the trial's training seeds."""

    def __init__(self, setup: TrialSetup):
        self.setup = setup

    def __call__(self, trial):
        import optuna

        from uavsearch.training.experiment import train

        s = self.setup
        # a retry of a trial whose worker died inherits its user attributes, its seeds' folders among them; what
        # described the dead run (its failure, its scores) is cleared, not shown as this trial's
        inherited = trial.user_attrs.get("run_dirs") or []
        for key in RUN_ATTRS:
            if trial.user_attrs.get(key) is not None:
                trial.set_user_attr(key, None)
        values = s.space.suggest(trial)
        items = set_items(values)
        trial_dir = Path(s.trials_dir) / f"trial_{trial.number:04d}"
        runs = [dataclasses.replace(s.train, seed=seed, set=tuple(s.train.set) + tuple(items),
                                    run_dir=str(trial_dir if s.trial_seeds == 1 else trial_dir / f"seed_{seed}"),
                                    progress=False, resume=None) for seed in s.seeds]
        olds = inherited if len(inherited) == len(runs) else [None] * len(runs)
        points = [None if d is None else resume_point(Path(d)) for d in olds]
        runs = [a if pt is None else dataclasses.replace(a, run_dir=d, resume=d)  # on in the dead trial's folder
                for a, pt, d in zip(runs, points, olds)]
        if any(pt is not None for pt in points):
            trial.set_user_attr("resumed_from", [None if pt is None else str(pt[0].model) for pt in points])
        argvs = [train_argv(a) for a in runs]
        commands = ["python train.py " + " ".join(argv) for argv in argvs]
        first_dir = Path(runs[0].run_dir)  # the trial's folder (a resumed trial's: the dead trial's)
        for key, value in (("set", items), ("run_dir", str(first_dir.parent if s.trial_seeds > 1 else first_dir)),
                           ("run_dirs", [a.run_dir for a in runs]),
                           ("train_seeds", s.seeds),
                           ("tune_seeds", f"{TUNE_SEED}..{TUNE_SEED + s.eval_episodes - 1}"),
                           ("worker", worker_name()), ("command", commands[0]), ("commands", commands)):
            trial.set_user_attr(key, value)
        lockstep = Lockstep(s.trial_seeds)
        prune = len(s.objectives) == 1
        cbs = [TrialEvalCallback(None, a.run_dir, s.n_evaluations, s.eval_episodes, s.train.episodes, prune=prune,
                                 seat=lockstep.seat(k), resumed=None if pt is None else pt[1], checkpoint=True)
               for k, (a, pt) in enumerate(zip(runs, points))]
        finished = [len(cb.evaluations) >= s.n_evaluations for cb in cbs]  # a seed that had trained its budget
        rounds: list[Evaluation] = []
        done_rounds = min(len(cb.evaluations) for cb in cbs)
        for r in range(1, done_rounds + 1):  # the rounds every seed had reached: reported again, not pruned again
            rounds.append(mean_evaluation(r, [cb.evaluations[r - 1] for cb in cbs]))
            if prune:
                trial.report(rounds[-1].success, r)
        if rounds:
            trial.set_user_attr("evaluations", [dataclasses.asdict(e) for e in rounds])

        def decide(r: int, done: bool) -> str | None:
            if any(cb.diverged for cb in cbs) or any(lockstep.errors):
                return "stop"
            if not all(len(cb.evaluations) >= min(r, 1) for cb in cbs) or \
                    not any(len(cb.evaluations) >= r for cb in cbs):
                return None  # nothing new this round (the seeds only finished)
            # a seed that ended by its other budget (agent-steps or episodes) before this round counts its last one
            ev = mean_evaluation(r, [cb.evaluations[min(r, len(cb.evaluations)) - 1] for cb in cbs])
            rounds.append(ev)
            trial.set_user_attr("evaluations", [dataclasses.asdict(e) for e in rounds])
            trial.set_user_attr("seed_evaluations", [[dataclasses.asdict(e) for e in cb.evaluations] for cb in cbs])
            if prune:
                trial.report(ev.success, r)
                # a trial that trained its whole budget is complete: the pruner is asked only before the last one
                if not done and r < s.n_evaluations and trial.should_prune():
                    return "prune"
            return None

        try:
            lockstep.run([(lambda: None) if fin else (lambda a=a, argv=argv, cb=cb: train(a, argv, callbacks=[cb]))
                          for a, argv, cb, fin in zip(runs, argvs, cbs, finished)], decide, done_rounds + 1,
                         lambda k, r: not finished[k] and len(cbs[k].evaluations) >= r)
        except KeyboardInterrupt:  # Optuna fails the trial; the reason says it was stopped, not broken
            trial.set_user_attr("fail_reason", "stopped (Ctrl-C or SIGTERM)")
            raise
        for seed, cb, err in zip(s.seeds, cbs, lockstep.errors):
            if err is None:
                continue
            if isinstance(err, KeyboardInterrupt):
                trial.set_user_attr("fail_reason", "stopped (Ctrl-C or SIGTERM)")
                raise err
            # a NaN action reaches the env (which refuses it) before any callback sees the NaN loss behind it
            reason = cb.divergence() if isinstance(err, (ValueError, RuntimeError, FloatingPointError)) else None
            if reason is None:
                trial.set_user_attr("fail_reason", f"{type(err).__name__}: {err}"
                                    + (f" (seed {seed})" if s.trial_seeds > 1 else ""))
                raise err
            cb.diverged = f"{reason} ({type(err).__name__}: {err})"
        for seed, cb in zip(s.seeds, cbs):
            if cb.diverged:
                reason = f"diverged: {f'seed {seed}: ' if s.trial_seeds > 1 else ''}{cb.diverged}"
                trial.set_user_attr("pruned_reason", reason)
                raise optuna.TrialPruned(reason)
        if lockstep.stop == "prune":
            ev = rounds[-1]
            trial.set_user_attr("pruned_reason", f"pruner at evaluation {ev.index}: success {ev.success:.3f}"
                                + (f" (mean of {s.trial_seeds} seeds)" if s.trial_seeds > 1 else ""))
            raise optuna.TrialPruned()
        lasts = [cb.evaluations[-1] for cb in cbs]
        last = mean_evaluation(len(rounds), lasts)
        best = max(rounds, key=lambda e: (e.success, -e.completion_min))
        seed_success = [e.success for e in lasts]
        for key, value in (("last_success", last.success), ("success_ci95", wilson_halfwidth(last.successes,
                           last.episodes)), ("last_completion_min", last.completion_min),
                           ("best_success", best.success), ("best_evaluation", best.index),
                           ("seed_success", seed_success),
                           ("seed_sd", float(np.std(seed_success, ddof=1)) if len(lasts) > 1 else None)):
            trial.set_user_attr(key, value)
        scores = {"success": last.success, "completion": last.completion_min}
        out = tuple(scores[o] for o in s.objectives)
        return out[0] if len(out) == 1 else out
