"""A study: storage, sampler, pruner and worker processes; what it leaves in ``<log-dir>/optuna/<study>/``.

Storage:

- default: a journal file in the study folder (``JournalStorage(JournalFileBackend)``), safe for several worker
  processes on one machine (it locks the file), nothing to start;
- ``--storage FILE.log``: a journal file elsewhere (a shared disk);
- ``--storage postgresql+psycopg2://...`` (or ``mysql...``): Optuna's RDB storage for workers on many machines, each
  running the same command. A running trial beats a heartbeat every ``--heartbeat-interval`` s; one silent for twice
  that (a worker killed, a machine lost) is failed by the next worker to start a trial and retried
  (``RetryHeartbeatStaleTrialCallback``, while each try gets further than the last: :func:`retry_callback`);
- ``--storage sqlite:///...``: one worker only (SQLite's locking is not safe for parallel writers, Optuna's FAQ says).

Workers (``--n-jobs``) are processes, each running its own ``optimize`` loop against the storage; the parent draws
the progress bar and prints one line per finished trial, from the storage (so trials of other machines show too).

Faults, on a storage without heartbeats (the journal file, SQLite): every trial records its worker
(``host:pid``). When a worker process dies (``kill -9``, out of memory), the parent fails its RUNNING trials, queues
each again with the same parameters (the heartbeat's retry callback, :func:`retry_callback`) and starts
a worker in its place; a study opened again fails and queues the RUNNING trials of this machine whose worker is gone
(its parent was killed too). Ctrl-C, or SIGTERM, stops the workers with their trials failed, not left RUNNING; a
worker whose parent dies stops itself. Whatever ends the run, the parent writes ``trials.csv``, ``best.yml`` and
the plots for what completed. A study opened again draws from a sampler seeded anew (the seed, the worker and the
trials already there), so that it does not replay an earlier run's draws.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
import multiprocessing
import os
import signal
import socket
import sys
import threading
import time
import typing
import warnings
from dataclasses import dataclass
from pathlib import Path

import yaml

from uavsearch.config import ConfigError, merge, parse_assignments, to_dict
from uavsearch.training.tune import OBJECTIVES, TUNE_SEED, worker_name
from uavsearch.training.tune.space import nested

if typing.TYPE_CHECKING:
    from uavsearch.training.tune.objective import TrialSetup

SAMPLERS = ("tpe", "random", "nsgaii", "grid")
PRUNERS = ("median", "halving", "hyperband", "none")
MAX_RETRY = 3  # retries in a row that got no further: a trial that keeps killing its worker (out of memory, say)
CSV_ATTRS = ("base_trial", "queued", "best_success", "best_evaluation", "last_success", "success_ci95", "seed_success", "seed_sd",
             "last_completion_min", "train_seeds", "tune_seeds", "run_dir", "worker", "pruned_reason", "fail_reason")


@dataclass(frozen=True)
class StudySpec:
    """Everything a worker needs (plain values: it is pickled into each worker process).

    :param setup: what every trial shares (training arguments, space, evaluation)
    :param study_name: the study's name in the storage
    :param study_dir: ``<log-dir>/optuna/<study>``: journal, trials, trials.csv, best.yml, plots
    :param storage: a URL or journal file path; None for the study folder's ``journal.log``
    :param n_trials: trials per worker (None: until ``max_total_trials``)
    :param max_total_trials: finished trials (complete or pruned) of the whole study, every worker and machine
    :param n_jobs: worker processes on this machine
    :param sampler: one of SAMPLERS
    :param pruner: one of PRUNERS
    :param n_startup_trials: random trials before TPE models, and trials the pruners wait for
    :param min_resource: the first evaluation at which a trial may be pruned (the median pruner's warm-up, the
        smallest rung of halving and Hyperband); None: :func:`first_rung`'s default, the first at or past a third of
        the budget
    :param heartbeat_interval: seconds between an RDB trial's heartbeats
    :param threads: torch CPU threads per worker
    :param seed: the sampler's seed (worker k uses seed + k; on a shared RDB storage each process its own)
    :param command: the study's command line (a study user attribute)
    :param base_trial: the untuned recipe's values of the searched parameters (Optuna's params,
        :func:`~uavsearch.training.tune.space.base_values`), queued as a trial unless one with them exists (so once,
        however often the study is opened again); empty: none queued. ``base_trial_outside``: the searched
        parameters it leaves to the sampler (``path=value``: the recipe's value is not in the space)
    :param queue: trials to queue after it (``--enqueue FILE``, :func:`~uavsearch.training.tune.space.load_queue`),
        each once however often the study is opened again; ``queue_source``: the file, for messages
    """

    setup: TrialSetup
    study_name: str
    study_dir: str
    storage: str | None = None
    n_trials: int | None = None
    max_total_trials: int | None = None
    n_jobs: int = 1
    sampler: str = "tpe"
    pruner: str = "median"
    n_startup_trials: int = 5
    min_resource: int | None = None
    heartbeat_interval: int = 60
    threads: int = 1
    seed: int = 0
    command: str = ""
    base_trial: dict = dataclasses.field(default_factory=dict)
    base_trial_outside: tuple[str, ...] = ()
    queue: tuple = ()
    queue_source: str = ""

    @property
    def directions(self) -> list[str]:
        return [OBJECTIVES[o] for o in self.setup.objectives]

    @property
    def remote(self) -> bool:
        return self.storage is not None and "://" in self.storage and not self.storage.startswith("sqlite")


def check_spec(spec: StudySpec) -> None:
    """Refuse combinations that cannot work, with the flag and what is allowed."""
    if spec.sampler not in SAMPLERS:
        raise ConfigError(f"--sampler {spec.sampler!r}; allowed: {', '.join(SAMPLERS)}")
    if spec.pruner not in PRUNERS:
        raise ConfigError(f"--pruner {spec.pruner!r}; allowed: {', '.join(PRUNERS)}")
    if len(spec.setup.objectives) > 1 and spec.pruner != "none":
        raise ConfigError(f"--pruner {spec.pruner}: Optuna cannot prune a multi-objective trial (--objectives "
                          f"{','.join(spec.setup.objectives)}); allowed: --pruner none")
    if spec.n_trials is None and spec.max_total_trials is None:
        raise ConfigError("--optimize needs --n-trials (per worker) or --max-total-trials (whole study)")
    for name in ("n_trials", "max_total_trials"):
        v = getattr(spec, name)
        if v is not None and v < 1:
            raise ConfigError(f"--{name.replace('_', '-')} must be at least 1, got {v}")
    for name, low in (("n_jobs", 1), ("n_startup_trials", 0), ("heartbeat_interval", 1)):
        if getattr(spec, name) < low:
            raise ConfigError(f"--{name.replace('_', '-')} must be at least {low}, got {getattr(spec, name)}")
    if spec.setup.n_evaluations < 1 or spec.setup.eval_episodes < 1:
        raise ConfigError("--n-evaluations and --eval-episodes must be at least 1")
    if spec.queue and spec.sampler == "grid":
        raise ConfigError(f"--enqueue {spec.queue_source} with --sampler grid: a grid runs its own points only; "
                          f"allowed: --sampler tpe, random or nsgaii")
    if spec.setup.trial_seeds < 1:
        raise ConfigError(f"--trial-seeds must be at least 1, got {spec.setup.trial_seeds}")
    n, low = spec.setup.n_evaluations, earliest_rung(spec.setup.n_evaluations)
    if spec.min_resource is not None and not low <= spec.min_resource <= n:
        why = ("nothing may be pruned before a third of the budget (MADSAC's early dip), and evaluation "
               f"{spec.min_resource} of {n} is before it") if spec.min_resource < low else \
            f"evaluation {spec.min_resource} of {n} is past the last"
        raise ConfigError(f"--min-resource {spec.min_resource} with --n-evaluations {n}: {why}; allowed: {low}..{n}")
    if spec.storage and spec.storage.startswith("sqlite") and spec.n_jobs > 1:
        raise ConfigError(f"--storage {spec.storage} with --n-jobs {spec.n_jobs}: SQLite is not safe for parallel "
                          f"workers; allowed: --n-jobs 1 on sqlite, or the default journal file, or postgresql://")
    tr = spec.setup.train
    if tr.resume or tr.run_dir:
        raise ConfigError("--resume and --run-dir do not go with --optimize (each trial has its own folder, "
                          "<log-dir>/optuna/<study>/trials/)")


def furthest_evaluation(trial) -> int:
    """The last evaluation round a trial reported (0: none)."""
    return max(trial.intermediate_values, default=0)


def stalled_tries(trial, earlier: list) -> int:
    """How many tries of a retried trial in a row, ending with ``trial`` (``earlier``: the tries before it, the
    first one first), reported no evaluation round past every try before them."""
    stalled, furthest = 0, 0
    for t in [*earlier, trial]:
        reach = furthest_evaluation(t)
        stalled = 0 if reach > furthest else stalled + 1
        furthest = max(furthest, reach)
    return stalled


def retry_callback():
    """Optuna's retry of a dead worker's trial (``RetryHeartbeatStaleTrialCallback``: WAITING again, the same
    parameters, its ``retry_history``), with ``MAX_RETRY`` counting only the tries in a row that got no further
    (:func:`stalled_tries`): a trial killed at every session's end while each try trains on from its seeds'
    checkpoints (a study resumed in pieces) is retried until it finishes; one that keeps dying where it stands
    (out of memory, say) stops as Optuna's would after ``MAX_RETRY`` retries."""
    import optuna

    base = getattr(optuna.storages, "RetryHeartbeatStaleTrialCallback", None)  # optuna >= 4.9
    base = base or optuna.storages.RetryFailedTrialCallback

    class RetryWhileProgressing(base):
        def __call__(self, study, trial) -> None:
            by_number = {t.number: t for t in study.get_trials(deepcopy=False)}
            earlier = [by_number[n] for n in trial.system_attrs.get("retry_history", []) if n in by_number]
            if stalled_tries(trial, earlier) > MAX_RETRY:
                return
            super().__call__(study, trial)

    with warnings.catch_warnings():  # experimental since Optuna 2.8, and the study's own retry all along
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return RetryWhileProgressing(max_retry=None)  # the count is the class's own


def make_storage(spec: StudySpec):
    import optuna
    from optuna.storages import RDBStorage
    from optuna.storages.journal import JournalFileBackend, JournalStorage

    url = spec.storage
    if url is None or "://" not in url:
        path = Path(url) if url else Path(spec.study_dir) / "journal.log"
        path.parent.mkdir(parents=True, exist_ok=True)
        return JournalStorage(JournalFileBackend(str(path)))
    from sqlalchemy.exc import SQLAlchemyError

    if not url.startswith(("postgresql", "mysql", "sqlite")):
        raise ConfigError(f"--storage {url!r}; allowed: a journal file path, postgresql+psycopg2://..., "
                          "mysql+pymysql://... or sqlite:///... (one worker)")
    kwargs = ({"heartbeat_stale_trial_callback": retry_callback()}  # optuna >= 4.9
              if hasattr(optuna.storages, "RetryHeartbeatStaleTrialCallback")
              else {"failed_trial_callback": retry_callback()})
    try:
        if url.startswith("sqlite"):
            return RDBStorage(url)
        return RDBStorage(url, heartbeat_interval=spec.heartbeat_interval, grace_period=2 * spec.heartbeat_interval,
                          **kwargs)
    except ModuleNotFoundError as err:
        raise ConfigError(f"--storage {url.split('://')[0]}://...: its driver is not installed ({err})") from None
    except (SQLAlchemyError, ValueError) as err:  # a malformed URL, an unknown host, a database that refuses us
        reason = " ".join(str(err).split("\n")[0].split())
        raise ConfigError(f"--storage {url!r}: cannot open it ({reason})") from None


def make_sampler(spec: StudySpec, worker: int = 0, previous: int = 0):
    """The sampler of worker ``worker``, on a study that already holds ``previous`` trials."""
    import numpy as np
    import optuna

    # machines sharing a storage must not draw the same trials; numpy's seeds lie below 2**32. A study opened
    # again (previous > 0) seeds anew: the first run's seed would draw the first run's trials again
    seed = None if spec.remote else (spec.seed + worker) % 2**32 if not previous else \
        int(np.random.SeedSequence([spec.seed, worker, previous]).generate_state(1)[0])
    if spec.sampler == "random":
        return optuna.samplers.RandomSampler(seed=seed)
    if spec.sampler == "tpe":
        return optuna.samplers.TPESampler(n_startup_trials=spec.n_startup_trials, multivariate=True, seed=seed,
                                          constant_liar=spec.n_jobs > 1 or spec.remote)
    if spec.sampler == "nsgaii":
        # Optuna's default generation of 50 would leave a study of a few dozen trials at its random first one
        return optuna.samplers.NSGAIISampler(population_size=nsga_population(spec), seed=seed)
    from uavsearch.training.tune.space import encode_choice

    grid = {p.path: [encode_choice(v) for v in p.values()] for p in spec.setup.space.params}
    return optuna.samplers.GridSampler(grid, seed=seed)


def nsga_population(spec: StudySpec) -> int:
    """NSGA-II's generation size: max(10, 2 x --n-startup-trials)."""
    return max(10, 2 * spec.n_startup_trials)


def earliest_rung(n_evaluations: int) -> int:
    """The first of ``n_evaluations`` evenly spaced evaluations (1, 2, ...) at or past a third of the budget: the
    earliest a trial may be pruned. MADSAC dips early (docs/tuning.md: trials at 0% after a third of 600 episodes
    ended at 29-33%), so a rate from before that says little about the end."""
    return math.ceil(n_evaluations / 3)


def first_rung(spec: StudySpec) -> int:
    """The evaluation from which the study's pruner may prune (``--min-resource``, by default :func:`earliest_rung`)."""
    return spec.min_resource if spec.min_resource is not None else earliest_rung(spec.setup.n_evaluations)


def make_pruner(spec: StudySpec):
    """The pruner, none of whose pruning points comes before :func:`first_rung` (the step reported is the
    evaluation's number, 1..n): the median pruner's warm-up is that many steps (Optuna prunes from
    ``step == n_warmup_steps`` on), halving's and Hyperband's ``min_resource`` is their smallest rung. The last
    evaluation is never put to the pruner (objective.py): a trial that trained its whole budget is complete."""
    import optuna

    n_eval, first = spec.setup.n_evaluations, first_rung(spec)
    if spec.pruner == "median":
        return optuna.pruners.MedianPruner(n_startup_trials=spec.n_startup_trials, n_warmup_steps=first)
    if spec.pruner == "halving":
        return optuna.pruners.SuccessiveHalvingPruner(min_resource=first)
    if spec.pruner == "hyperband":
        return optuna.pruners.HyperbandPruner(min_resource=first, max_resource=n_eval)
    return optuna.pruners.NopPruner()


def open_study(spec: StudySpec, worker: int = 0):
    """Create the study or load it (another worker or machine made it first); checks its directions."""
    import optuna

    storage = make_storage(spec)
    kwargs = dict(study_name=spec.study_name, storage=storage, sampler=make_sampler(spec, worker),
                  pruner=make_pruner(spec))
    try:
        study = optuna.create_study(directions=spec.directions, load_if_exists=True, **kwargs)
    except optuna.exceptions.DuplicatedStudyError:  # two machines created it at once
        study = optuna.load_study(**kwargs)
    if [d.name.lower() for d in study.directions] != spec.directions:
        raise ConfigError(f"study {spec.study_name!r} in this storage has directions "
                          f"{[d.name.lower() for d in study.directions]}, not {spec.directions} (--objectives "
                          f"{','.join(spec.setup.objectives)}); use another --study-name")
    if previous := len(study.get_trials(deepcopy=False)):
        study.sampler = make_sampler(spec, worker, previous)
    return study


def scoring(spec: StudySpec) -> dict:
    """What makes two trials' values comparable: the flags that set a trial's budget and score."""
    s, tr = spec.setup, spec.setup.train
    return {"--trial-seeds": s.trial_seeds, "--eval-episodes": s.eval_episodes, "--n-evaluations": s.n_evaluations,
            "--timesteps": tr.timesteps, "--episodes": tr.episodes, "--seed": tr.seed}


def check_scoring(spec: StudySpec, study) -> None:
    """A study resumed in pieces must score every piece's trials alike: the first run's :func:`scoring` is a study
    user attribute, and a later command that differs is refused (naming the flag) before any trial starts."""
    now, was = scoring(spec), study.user_attrs.get("scoring")
    if was is None:
        study.set_user_attr("scoring", now)
        return
    for flag, value in now.items():
        if flag in was and was[flag] != value:
            raise ConfigError(f"{flag} {value}: study {spec.study_name!r} scores its trials with {flag} {was[flag]} "
                              f"(its first command: {study.user_attrs.get('command', '?')}); allowed: {flag} "
                              f"{was[flag]}, or another --study-name")


def _gone(worker: str) -> bool:
    """Whether ``worker`` (:func:`worker_name`) is a process of this machine that no longer exists (one of another
    machine may be alive: it is not ours to judge)."""
    host, _, pid = worker.rpartition(":")
    if host != socket.gethostname() or not pid.isdigit():
        return False
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return True
    except PermissionError:  # another user's process of that pid
        return False
    return False


def recover_trials(study, dead, reason: str, retry: bool = True) -> list[int]:
    """Fail the RUNNING trials whose worker ``dead(worker)`` says is gone, their ``fail_reason`` ``reason``, and
    (``retry``) queue each again with its parameters (:func:`retry_callback`, the heartbeat's retry on the
    RDB storage); returns their numbers. What a heartbeat does where the storage has none."""
    import optuna
    from optuna.trial import TrialState

    storage, out = study._storage, []  # Optuna's public API cannot fail another process's trial
    again = retry_callback()
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        if not dead(t.user_attrs.get("worker", "")):
            continue
        try:  # the reason first: a finished trial takes no more attributes
            storage.set_trial_user_attr(t._trial_id, "fail_reason", reason)
            if not storage.set_trial_state_values(t._trial_id, state=TrialState.FAIL):
                continue
        except optuna.exceptions.UpdateFinishedTrialError:  # it finished meanwhile
            continue
        if retry:
            again(study, storage.get_trial(t._trial_id))
        out.append(t.number)
    return out


class TrialBudget:
    """When a worker may start another trial: the study's finished (complete or pruned) and running trials have not
    reached ``max_total``, so that the workers together run exactly ``max_total`` (two workers can still both start
    the last one in the same instant). A waiting trial (a retry) is started before any new one. With heartbeats (RDB
    storage) a worker that has nothing to start waits for the running trials rather than leaving: one of them may be
    a dead worker's, which the heartbeat will fail and queue again."""

    def __init__(self, max_total: int | None, grid_size: int | None = None):
        self.max_total = min(v for v in (max_total, grid_size) if v is not None) if (max_total or grid_size) else None

    def counts(self, study) -> tuple[int, int]:
        """(finished, running) trials, after failing the stale ones."""
        import optuna
        from optuna.trial import TrialState

        optuna.storages.fail_stale_trials(study)
        finished = len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.PRUNED)))
        return finished, len(study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)))


def run_worker(spec: StudySpec, worker: int = 0, callbacks=()) -> int:
    """One worker's optimize loop (in this process): trials until ``n_trials`` of its own or the study's
    ``max_total_trials``; returns how many it ran."""
    import optuna
    import torch

    from uavsearch.training.tune.objective import Objective

    torch.set_num_threads(spec.threads)
    optuna.logging.set_verbosity(optuna.logging.WARNING)  # the parent prints one line per trial
    study = open_study(spec, worker)
    grid = math.prod(len(p.values()) for p in spec.setup.space.params) if spec.sampler == "grid" else None
    budget = TrialBudget(spec.max_total_trials, grid)
    heartbeat = spec.remote  # RDB storage, opened with a heartbeat
    objective, ran = Objective(spec.setup), 0
    while spec.n_trials is None or ran < spec.n_trials:
        if budget.max_total is not None:
            finished, running = budget.counts(study)
            if finished >= budget.max_total:
                break
            if finished + running >= budget.max_total:  # the rest is running elsewhere
                if not heartbeat:
                    break
                time.sleep(spec.heartbeat_interval)
                continue
        study.optimize(objective, n_trials=1, callbacks=list(callbacks),
                       catch=(ValueError, RuntimeError, FloatingPointError), gc_after_trial=True)
        ran += 1
    return ran


def _interrupt(signum, frame):
    raise KeyboardInterrupt  # SIGTERM as Ctrl-C: Optuna fails the running trial instead of leaving it RUNNING


def _stop_with_parent(poll_s: float = 1.0) -> None:
    """End this worker (as SIGTERM does) once its parent is gone: a killed parent leaves no worker training on for a
    study whose outputs no one will write."""
    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(poll_s)
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=watch, name="stop-with-parent", daemon=True).start()


def _worker_process(spec: StudySpec, worker: int) -> None:
    import optuna

    signal.signal(signal.SIGTERM, _interrupt)
    signal.signal(signal.SIGINT, _interrupt)
    _stop_with_parent()
    # heartbeats, their retry callback and the plots are marked experimental: one warning per worker is noise
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    try:
        run_worker(spec, worker)
    except KeyboardInterrupt:
        sys.exit(130)  # stopped: its trial is failed already, a traceback would be noise


class Reporter:
    """The progress bar over trials and one line per finished trial (number, state, value, params), read from the
    storage, so that every worker's and every machine's trials show."""

    def __init__(self, spec: StudySpec, total: int | None, progress: bool = True):
        from tqdm.auto import tqdm

        self.spec, self.seen = spec, set()
        self.bar = tqdm(total=total, desc=f"study {spec.study_name}", unit="trial", disable=not progress)

    def __call__(self, study, _trial=None) -> None:
        for t in study.get_trials(deepcopy=False):
            if t.state.is_finished() and t.number not in self.seen:
                self.seen.add(t.number)
                self.bar.write(format_trial(t, self.spec.setup.objectives))
                self.bar.update(1)

    def close(self) -> None:
        self.bar.close()


def _fmt(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def format_trial(t, objectives) -> str:
    """``trial 3 COMPLETE success=0.42 (its best evaluation 0.46) 12s | target_entropy=-1.2 ...``: the value is the
    trial's (its last evaluation), the best evaluation its own, not the study's best."""
    if t.values:
        value = " ".join(f"{o}={_fmt(v)}" for o, v in zip(objectives, t.values))
    elif t.intermediate_values:
        step = max(t.intermediate_values)
        value = f"success={_fmt(t.intermediate_values[step])} at evaluation {step}"
    else:
        value = "no value"
    extra = ""
    if t.user_attrs.get("best_success") is not None:
        extra = f" (its best evaluation {_fmt(t.user_attrs['best_success'])})"
    reason = t.user_attrs.get("pruned_reason") or t.user_attrs.get("fail_reason")
    if t.state.name == "FAIL" and not reason:  # no error of its own: the heartbeat failed it
        reason = "its worker stopped: failed by the heartbeat"
    if reason:
        extra += f" [{reason}]"
    secs = f" {t.duration.total_seconds():.0f}s" if t.duration else ""
    params = " ".join(f"{k.removeprefix('env_kwargs.')}={_fmt(v)}" for k, v in t.params.items())
    return f"trial {t.number} {t.state.name} {value}{extra}{secs} | {params}"


def optimize(spec: StudySpec, progress: bool = True) -> Path:
    """Run the study (``spec.n_jobs`` workers here), then write its outputs; returns the study folder."""
    import optuna

    check_spec(spec)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)  # see _worker_process
        return _optimize(spec, progress)


def _optimize(spec: StudySpec, progress: bool) -> Path:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = open_study(spec)  # first: a storage that cannot be opened leaves no study folder behind
    check_scoring(spec, study)
    if not spec.remote:  # a run killed before (parent and workers): its trials are RUNNING for ever otherwise
        for n in recover_trials(study, _gone, "its worker was gone when the study was opened again (killed)"):
            print(f"trial {n}: its worker is gone; failed, and queued again with its parameters", file=sys.stderr)
    if spec.base_trial and queue_base_trial(spec, study):
        left = (f"; the sampler draws {', '.join(spec.base_trial_outside)} (not in the space)"
                if spec.base_trial_outside else "")
        print(f"queued the untuned recipe as a trial{left}", file=sys.stderr)
    if spec.queue:
        say_queued(spec, queue_trials(spec, study))
    study_dir = Path(spec.study_dir)
    study_dir.mkdir(parents=True, exist_ok=True)
    for key, value in (("command", spec.command), ("search_space", spec.setup.space.to_dict()),
                       ("search_space_file", spec.setup.space.source), ("objectives", list(spec.setup.objectives)),
                       ("tune_seeds", f"{TUNE_SEED}..{TUNE_SEED + spec.setup.eval_episodes - 1}")):
        if key not in study.user_attrs:  # the first machine's command stays
            study.set_user_attr(key, value)
    total = spec.max_total_trials or (spec.n_trials * spec.n_jobs)
    reporter = Reporter(spec, total, progress)
    reporter(study)
    main = threading.current_thread() is threading.main_thread()  # where Python lets a signal handler be set
    previous = signal.signal(signal.SIGTERM, _interrupt) if main else None  # SIGTERM stops it as Ctrl-C does
    try:
        if spec.n_jobs == 1:
            run_worker(spec, 0, callbacks=[reporter])
        else:
            _run_processes(spec, study, reporter)
    finally:  # Ctrl-C, a worker's error: the trials so far are still a study worth its files
        if main:
            signal.signal(signal.SIGTERM, previous)
        reporter.close()
        write_outputs(spec, study)
    return study_dir


def queue_base_trial(spec: StudySpec, study) -> bool:
    """Queue the untuned recipe (``spec.base_trial``) as a trial, marked ``base_trial``, unless a trial with its
    values is there already (Optuna's ``skip_if_exists``: any state; a failed one is retried by the study's own
    rule); whether it was queued."""
    before = len(study.get_trials(deepcopy=False))
    study.enqueue_trial(spec.base_trial, user_attrs={"base_trial": True}, skip_if_exists=True)
    return len(study.get_trials(deepcopy=False)) > before


def say_queued(spec: StudySpec, numbers: list[int]) -> None:
    print(f"--enqueue {spec.queue_source}: queued {len(numbers)} of its {len(spec.queue)} trials"
          + (f" (trials {', '.join(map(str, numbers))})" if numbers else "")
          + ("; the others are in the study already" if len(numbers) < len(spec.queue) else ""), file=sys.stderr)


def queue_trials(spec: StudySpec, study) -> list[int]:
    """Queue ``spec.queue`` in its order, each marked ``queued`` with its ``why``, unless a trial with the same values
    is there already (Optuna's ``skip_if_exists``, as for the base trial); returns the numbers queued. Every
    ``from_trial`` is checked first, so a bad one queues nothing."""
    names = {p.path for p in spec.setup.space.params}
    trials = {t.number: t for t in study.get_trials(deepcopy=False)}
    resolved = []
    for k, q in enumerate(spec.queue):
        params = dict(q.params)
        if q.from_trial is not None:
            base = trials.get(q.from_trial)
            # a queued trial not yet run holds its values as Optuna's fixed_params (the base trial, say)
            given = (base.params or base.system_attrs.get("fixed_params") or {}) if base is not None else {}
            if not given:
                raise ConfigError(f"--enqueue {spec.queue_source}: trials[{k}].from_trial = {q.from_trial}: study "
                                  f"{spec.study_name!r} has no trial {q.from_trial} with parameters; allowed: one of "
                                  f"its trials, 0..{max(trials, default=-1)}")
            params = {**{n: v for n, v in given.items() if n in names}, **params}
        resolved.append((params, q.why))
    numbers = []
    for params, why in resolved:
        before = {t.number for t in study.get_trials(deepcopy=False)}
        study.enqueue_trial(params, user_attrs={"queued": why}, skip_if_exists=True)
        numbers += sorted({t.number for t in study.get_trials(deepcopy=False)} - before)
    return numbers


STOP_WAIT_S = 30.0  # how long stopped workers may take to fail their trials and save (a Ctrl-C checkpoint)


def _run_processes(spec: StudySpec, study, reporter: Reporter) -> None:
    """The workers, watched: one killed is replaced (its trials failed and queued again, :func:`recover_trials`),
    at most ``MAX_RETRY`` times a worker; one that fails with an error is a RuntimeError once all have ended."""
    # spawn, not fork: a forked child would inherit the parent's torch threads and storage connections
    ctx = multiprocessing.get_context("spawn")
    started = 0

    def start(worker_spec: StudySpec):
        nonlocal started
        # a new worker index for a replacement: its sampler does not replay the dead worker's draws
        p = ctx.Process(target=_worker_process, args=(worker_spec, started), name=f"optuna-worker-{started}")
        started += 1
        p.start()
        return p

    procs, errors, replaced = [start(spec) for _ in range(spec.n_jobs)], [], 0
    try:
        while procs:
            reporter(study)
            time.sleep(1.0)
            for p in [p for p in procs if not p.is_alive()]:
                procs.remove(p)
                if p.exitcode == 0:
                    continue
                name = worker_name(p.pid)
                lost = recover_trials(study, lambda w, name=name: w == name,
                                      f"its worker (pid {p.pid}) died (exit code {p.exitcode})")
                if p.exitcode > 0:  # an error of its own, printed by it: not a fault that another try mends
                    errors.append(p.exitcode)
                elif replaced < MAX_RETRY * spec.n_jobs:
                    done = len([t for t in study.get_trials(deepcopy=False) if t.user_attrs.get("worker") == name
                                and t.state.is_finished() and t.number not in lost])
                    rest = None if spec.n_trials is None else max(1, spec.n_trials - done)
                    print(f"worker pid {p.pid} died (exit code {p.exitcode}); trial(s) {lost} failed and queued "
                          "again; a new worker takes its place", file=sys.stderr)
                    procs.append(start(dataclasses.replace(spec, n_trials=rest)))
                    replaced += 1
    finally:  # Ctrl-C or an error here: the workers stop, their trials failed (not RUNNING), no orphans
        for p in procs:
            if p.is_alive():
                p.terminate()  # SIGTERM: a KeyboardInterrupt in the worker, which fails its trial
        deadline = time.monotonic() + STOP_WAIT_S
        for p in procs:
            p.join(max(0.0, deadline - time.monotonic()))
            if p.is_alive():
                p.kill()
                p.join()
        names = {worker_name(p.pid) for p in procs}
        recover_trials(study, lambda w: w in names, "stopped (Ctrl-C or SIGTERM)", retry=False)
    reporter(study)
    if errors:
        raise RuntimeError(f"{len(errors)} worker process(es) exited with codes {errors}; see their errors above")


# ---------------------------------------------------------------------------------------------------------------------
# What a study leaves


def best_trial(study, objectives):
    """The best complete trial: the highest success; with two objectives, the Pareto trial with the highest success
    (the shorter completion time on a tie). None when no trial completed."""
    from optuna.trial import TrialState

    if not study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)):
        return None
    if len(objectives) == 1:
        return study.best_trial
    k = objectives.index("success") if "success" in objectives else 0
    sign = [1 if OBJECTIVES[o] == "maximize" else -1 for o in objectives]
    return max(study.best_trials, key=lambda t: (sign[k] * t.values[k], *(s * v for s, v in zip(sign, t.values))))


def best_hparams(spec: StudySpec, trial) -> dict:
    """The complete hparams file (``hparams/<algo>.yml``'s format) that trains ``trial`` as it was tuned."""
    from uavsearch.training.hparams import load_hparams
    from uavsearch.scenario import load_scenario
    from uavsearch.training.tune.space import decode_choice

    tr = spec.setup.train
    base = load_scenario(tr.scenario, tr.level)
    params = {k: decode_choice(v) for k, v in trial.params.items()}
    overrides = merge(parse_assignments(tr.set), nested(params))
    if tr.n_envs is not None:
        overrides["n_envs"] = tr.n_envs
    if tr.timesteps is not None:
        overrides["n_timesteps"] = tr.timesteps
    cfg = load_hparams(tr.algo, base.name, tr.hparams, overrides)
    return {"default": to_dict(cfg), base.name: {}}


def write_best(spec: StudySpec, study, path: Path) -> Path | None:
    """``best.yml`` (atomically): the best trial's hparams file; None (nothing written) when no trial completed."""
    from uavsearch.training.checkpoints import atomic_write_text

    text = best_text(spec, study, path)
    if text is None:
        return None
    atomic_write_text(path, text)
    return path


def best_text(spec: StudySpec, study, path: Path) -> str | None:
    """The text of ``best.yml`` at ``path`` (its retrain command names it), or None when no trial completed."""
    trial = best_trial(study, spec.setup.objectives)
    return None if trial is None else trial_text(spec, trial, path)


def trial_text(spec: StudySpec, trial, path: Path, what: str = "best trial") -> str:
    """An hparams file's text (``best.yml``'s format, at ``path``) that trains ``trial`` as it was tuned."""
    tr = spec.setup.train
    values = ", ".join(f"{o} {_fmt(v)}" for o, v in zip(spec.setup.objectives, trial.values or ()))
    head = [f"# {what} {trial.number} of study {spec.study_name!r}: {values} on tuning episodes "
            f"{trial.user_attrs.get('tune_seeds', '')}",
            f"# params: {trial.params}",
            f"# retrain: python train.py --algo {tr.algo} --scenario {tr.scenario} --level {tr.level} "
            f"--hparams {path}" + (f" --episodes {tr.episodes}" if tr.episodes else "") + " --seed SEED",
            f"# study command: {spec.command}"]
    body = yaml.safe_dump(best_hparams(spec, trial), sort_keys=False, default_flow_style=None)
    return "\n".join(head) + "\n" + body


def write_trials_csv(spec: StudySpec, study, path: Path) -> Path:
    """``trials.csv`` (atomically): one row per trial."""
    from uavsearch.training.checkpoints import atomic_write_text

    atomic_write_text(path, trials_csv_text(spec, study))
    return path


def trials_csv_text(spec: StudySpec, study) -> str:
    trials = study.get_trials(deepcopy=False)
    params = list(dict.fromkeys(k for p in spec.setup.space.params for k in [p.path]))
    cols = ["number", "state", *spec.setup.objectives, "duration_s", "datetime_start", "retried_from", *params,
            *CSV_ATTRS, "evaluations"]
    with io.StringIO(newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        for t in trials:
            row = {"number": t.number, "state": t.state.name,
                   "duration_s": f"{t.duration.total_seconds():.1f}" if t.duration else "",
                   "datetime_start": t.datetime_start.isoformat() if t.datetime_start else "",
                   "retried_from": t.system_attrs.get("failed_trial"),  # RetryHeartbeatStaleTrialCallback's mark
                   "evaluations": ";".join(f"{e['index']}:{e['success']:.4f}" for e in
                                           t.user_attrs.get("evaluations") or [])}
            row.update({o: v for o, v in zip(spec.setup.objectives, t.values or ())})
            row.update({k: t.params.get(k, "") for k in params})
            row.update({k: _cell(t.user_attrs.get(k, "")) for k in CSV_ATTRS})
            w.writerow({k: ("" if v is None else v) for k, v in row.items()})
        return fh.getvalue()


def _cell(value):
    """A user attribute as one CSV cell: a list (each seed's) joined by ';'."""
    if isinstance(value, list):
        return ";".join(f"{v:.4f}" if isinstance(v, float) else str(v) for v in value)
    return value


def write_plots(spec: StudySpec, study, out: Path) -> dict[str, str]:
    """PNG plots with Optuna's matplotlib backend, each written atomically; returns {file: 'written' or why not}."""
    from uavsearch.training.checkpoints import atomic_write_files

    done, images = plot_images(spec, study)
    atomic_write_files({Path(out) / name: data for name, data in images.items()})
    return done


def plot_images(spec: StudySpec, study) -> tuple[dict[str, str], dict[str, bytes]]:
    """The PNG plots ({file: its bytes}) and what became of each ({file: 'written' or why not})."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import optuna
    from optuna.importance import PedAnovaImportanceEvaluator
    from optuna.visualization import matplotlib as ovm

    objectives = spec.setup.objectives
    multi = len(objectives) > 1
    study = _short_names(study)
    target = {"target": (lambda t: t.values[0]), "target_name": objectives[0]} if multi else {"target_name":
                                                                                              objectives[0]}
    # PED-ANOVA: no scikit-learn needed (fANOVA, Optuna's default, needs it)
    plots = {"optimization_history.png": lambda: ovm.plot_optimization_history(study, **target),
             "param_importances.png": lambda: ovm.plot_param_importances(
                 study, evaluator=PedAnovaImportanceEvaluator(), **target),
             "parallel_coordinate.png": lambda: ovm.plot_parallel_coordinate(study, **target),
             # one panel per parameter, the most important first: a study of 18 parameters reads here, not above
             "slice.png": lambda: ovm.plot_slice(study, params=_most_important(study, target, SLICE_PARAMS), **target)}
    if len(objectives) == 2:
        plots["pareto_front.png"] = lambda: ovm.plot_pareto_front(study, target_names=list(objectives))
    done, images = {}, {}
    if best_trial(study, objectives) is None:
        return {name: "skipped: no trial completed" for name in plots}, {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        warnings.simplefilter("ignore", UserWarning)
        for name, make in plots.items():
            try:
                ax = make()
                fig = ax.figure if hasattr(ax, "figure") else ax.flat[0].figure
                if name == "slice.png":  # Optuna places its colour bar itself: tight_layout would lay it on a panel
                    fig.set_size_inches(15, 5)
                else:
                    fig.set_size_inches(10, 6)
                    fig.tight_layout()
                png = io.BytesIO()
                fig.savefig(png, format="png", dpi=100)
                plt.close(fig)
                images[name], done[name] = png.getvalue(), "written"
            except (ValueError, RuntimeError, ZeroDivisionError, IndexError) as err:
                done[name] = f"skipped: {err}"
    return done, images


SLICE_PARAMS = 6  # panels of slice.png


def _most_important(study, target: dict, n: int) -> list[str]:
    """The ``n`` parameters PED-ANOVA ranks first (all of them, in the study's order, if it cannot rank them)."""
    import optuna
    from optuna.importance import PedAnovaImportanceEvaluator

    names = list(dict.fromkeys(k for t in study.trials for k in t.params))
    try:
        ranked = list(optuna.importance.get_param_importances(
            study, evaluator=PedAnovaImportanceEvaluator(), target=target.get("target")))
    except (ValueError, RuntimeError, ZeroDivisionError, IndexError):
        ranked = names
    return ranked[:n]


def _short_names(study):
    """An in-memory copy of ``study`` whose parameters drop their ``env_kwargs.`` and ``reward.`` prefixes where the
    short name stays unique: Optuna's plots cut a label at 20 characters, and ``env_kwargs.reward.*`` would all read
    ``env_kwargs.reward...``."""
    import optuna

    names = sorted({k for t in study.trials for k in t.params})
    short = {k: k.removeprefix("env_kwargs.").removeprefix("reward.") for k in names}
    if len(set(short.values())) != len(short):
        short = {k: k.removeprefix("env_kwargs.") for k in names}
    copy = optuna.create_study(directions=study.directions)
    for t in study.trials:
        if t.state.is_finished():
            copy.add_trial(optuna.trial.create_trial(
                state=t.state, values=t.values, params={short[k]: v for k, v in t.params.items()},
                distributions={short[k]: d for k, d in t.distributions.items()}, user_attrs=t.user_attrs,
                intermediate_values=t.intermediate_values))
    return copy


def report(spec: StudySpec) -> Path:
    """``--report``: the study's outputs (:func:`write_outputs`) as its storage holds it now, no trial run or failed
    (a study still running in another process is only read, its workers left alone); with ``--enqueue`` the file's
    trials are queued first, for the running workers to take. Returns the study folder."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    if "://" not in (spec.storage or "") and not (journal := Path(spec.storage or Path(spec.study_dir) / "journal.log")).is_file():
        raise ConfigError(f"--report: no journal {str(journal)!r}; allowed: a study this command ran (its "
                          "--study-name, --log-dir and --storage)")  # before make_storage, which would make one
    try:
        study = optuna.load_study(study_name=spec.study_name, storage=make_storage(spec))
    except KeyError:
        raise ConfigError(f"--report: no study {spec.study_name!r} in its storage; allowed: a study this command "
                          "ran (its --study-name, --log-dir and --storage)") from None
    check_scoring(spec, study)
    if spec.queue:
        say_queued(spec, queue_trials(spec, study))
    write_outputs(spec, study)
    return Path(spec.study_dir)


def write_outputs(spec: StudySpec, study) -> dict[str, str]:
    """trials.csv, best.yml and the plots into the study folder, all at once (a full disk leaves the old ones as they
    were: OSError ENOSPC); prints where they are."""
    from uavsearch.training.checkpoints import atomic_write_files

    out = Path(spec.study_dir)
    files: dict[Path, str | bytes] = {out / "trials.csv": trials_csv_text(spec, study)}
    written = {"trials.csv": str(out / "trials.csv")}
    best = best_text(spec, study, out / "best.yml")
    if best is not None:
        files[out / "best.yml"] = best
    written["best.yml"] = str(out / "best.yml") if best is not None else "skipped: no trial completed"
    done, images = plot_images(spec, study)
    files.update({out / name: data for name, data in images.items()})
    written.update(done)
    atomic_write_files(files)
    from optuna.trial import TrialState

    counts = {s.name: len(study.get_trials(deepcopy=False, states=(s,))) for s in TrialState}
    print(f"study {spec.study_name}: " + ", ".join(f"{n} {k.lower()}" for k, n in counts.items() if n), file=sys.stderr)
    trial = best_trial(study, spec.setup.objectives)
    if trial is not None:
        print(f"best: {format_trial(trial, spec.setup.objectives)}", file=sys.stderr)
    for name, what in written.items():
        print(f"  {name}: {what}", file=sys.stderr)
    return written
