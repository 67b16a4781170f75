"""One Optuna trial = one ``experiment.train()`` run in the trial's folder, scored on tuning episodes.

:class:`TrialEvalCallback` (after rl-baselines3-zoo's) evaluates the policy ``n_evaluations`` times over the budget
with ``uavsearch.evaluation.evaluate`` (``TrainedTeam``: each agent from its own observation, deterministic), reports
each success rate to the trial and stops training when the pruner says so. The tuning episodes are seeds
``TUNE_SEED, TUNE_SEED + 1, ...``: disjoint from the final table's (0..199), from training's
(``uavsearch.envs.vec.TRAIN_SEED_BASE`` on) and from ``--eval-freq``'s (``--seed`` + 1,000,000); every trial plays the
same ones, so two trials' rates are a paired comparison. A trial whose losses or weights go non-finite is pruned, its reason in the user attribute
``pruned_reason``.

The objective is the last evaluation; the best one is stored beside it (user attributes ``best_success``,
``best_evaluation``), with every evaluation under ``evaluations``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from uavsearch.training.experiment import TrainArgs
from uavsearch.training.tune import TUNE_SEED, wilson_halfwidth, worker_name
from uavsearch.training.tune.space import SearchSpace, set_items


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
    """

    def __init__(self, trial, run_dir: str | Path, n_evaluations: int, eval_episodes: int, episodes: int | None = None,
                 prune: bool = True):
        super().__init__(verbose=0)
        self.trial, self.run_dir = trial, Path(run_dir)
        self.n_evaluations, self.eval_episodes, self.episodes, self.prune = n_evaluations, eval_episodes, episodes, prune
        self.evaluations: list[Evaluation] = []
        self.is_pruned = False
        self.diverged: str | None = None
        self.team_episodes = 0

    def _on_training_start(self) -> None:
        from uavsearch.evaluation import trained_scenario

        self.scenario = trained_scenario(self.run_dir)
        self.n_agents = self.scenario.n_uavs + self.scenario.n_helicopters
        budget = self.episodes if self.episodes else self.model._total_timesteps
        self.marks = [budget * k / self.n_evaluations for k in range(1, self.n_evaluations + 1)]

    def _progress(self) -> float:
        return self.team_episodes if self.episodes else self.num_timesteps

    def _on_step(self) -> bool:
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


@dataclass(frozen=True)
class TrialSetup:
    """What every trial of a study shares.

    :param train: the base training arguments (every train.py flag of the study's command)
    :param space: the search space
    :param trials_dir: trial ``k`` trains in ``trials_dir/trial_<k>``
    :param n_evaluations: evaluations per trial (reported to the pruner)
    :param eval_episodes: tuning episodes per evaluation
    :param objectives: names from ``OBJECTIVES`` (one: the success rate; two: success and completion time)
    """

    train: TrainArgs
    space: SearchSpace
    trials_dir: str
    n_evaluations: int = 5
    eval_episodes: int = 100
    objectives: tuple[str, ...] = ("success",)


class Objective:
    """``Objective(setup)(trial)`` trains and scores one trial: the last evaluation's success rate (and completion
    minutes, for two objectives)."""

    def __init__(self, setup: TrialSetup):
        self.setup = setup

    def __call__(self, trial):
        import optuna

        from uavsearch.training.experiment import train

        s = self.setup
        values = s.space.suggest(trial)
        items = set_items(values)
        run_dir = Path(s.trials_dir) / f"trial_{trial.number:04d}"
        args = dataclasses.replace(s.train, set=tuple(s.train.set) + tuple(items), run_dir=str(run_dir),
                                   progress=False, resume=None)
        argv = train_argv(args)
        for key, value in (("set", items), ("run_dir", str(run_dir)), ("train_seed", args.seed),
                           ("tune_seeds", f"{TUNE_SEED}..{TUNE_SEED + s.eval_episodes - 1}"),
                           ("worker", worker_name()), ("command", "python train.py " +
                                                                                   " ".join(argv))):
            trial.set_user_attr(key, value)
        cb = TrialEvalCallback(trial, run_dir, s.n_evaluations, s.eval_episodes, s.train.episodes,
                               prune=len(s.objectives) == 1)
        try:
            train(args, argv, callbacks=[cb])
        except KeyboardInterrupt:  # Optuna fails the trial; the reason says it was stopped, not broken
            trial.set_user_attr("fail_reason", "stopped (Ctrl-C or SIGTERM)")
            raise
        except (ValueError, RuntimeError, FloatingPointError) as err:
            # a NaN action reaches the env (which refuses it) before any callback sees the NaN loss behind it
            reason = cb.divergence()
            if reason is None:
                trial.set_user_attr("fail_reason", f"{type(err).__name__}: {err}")
                raise
            cb.diverged = f"{reason} ({type(err).__name__}: {err})"
        if cb.diverged:
            trial.set_user_attr("pruned_reason", f"diverged: {cb.diverged}")
            raise optuna.TrialPruned(f"diverged: {cb.diverged}")
        if cb.is_pruned:
            ev = cb.evaluations[-1]
            trial.set_user_attr("pruned_reason", f"pruner at evaluation {ev.index}: success {ev.success:.3f}")
            raise optuna.TrialPruned()
        last = cb.evaluations[-1]
        best = max(cb.evaluations, key=lambda e: (e.success, -e.completion_min))
        for key, value in (("last_success", last.success), ("success_ci95", wilson_halfwidth(last.successes,
                           last.episodes)), ("last_completion_min", last.completion_min),
                           ("best_success", best.success), ("best_evaluation", best.index)):
            trial.set_user_attr(key, value)
        scores = {"success": last.success, "completion": last.completion_min}
        out = tuple(scores[o] for o in s.objectives)
        return out[0] if len(out) == 1 else out
