"""A reproduction as data: a list of training runs (``train.py`` commands with their seeds) and evaluations
(``evaluate.py`` commands), each resumable from its own folder, executed by a pool of workers.

- :class:`RunSpec` is one ``train.py`` command; it lives in ``RUNS_DIR/<label>/<scenario>-<level>_s<seed>/``.
- :func:`run_status` says what a run needs: ``done`` (its ``model.zip`` has a complete ``model.json`` and its budget
  is met), ``resume`` (its folder has the ``config.yml`` of this very command but no final model: ``train.py
  --resume``), ``reuse`` (a finished run of the same command found elsewhere: under ``RUNS_DIR`` or a ``--reuse``
  folder, matched on :func:`run_identity`), ``train`` (nothing yet), ``busy`` (another process holds its lock), or
  ``conflict`` (its folder holds another command's run: an error, nothing is overwritten).
- :func:`execute` trains, resumes or skips every run on ``workers`` threads, each waiting on a ``train.py``
  subprocess (one run per subprocess: a crash of one does not kill the rest; the threads only wait, so the GIL does
  not matter), then runs the evaluations the same way. A run is trained under the run folder's exclusive lock
  (:func:`uavsearch.training.checkpoints.take_lock`, the one ``train.py`` takes), handed to its ``train.py``, so two
  ``reproduce`` processes on one runs folder never train the same run twice: the second skips a locked run, trains
  the others, then waits for the lock and takes the run as the first left it (done, or resumed if the first died).
"""

from __future__ import annotations

import contextlib
import functools
import os
import shlex
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from uavsearch.config import ConfigError, to_dict

REPO = Path(__file__).resolve().parents[2]
TRAIN_SCRIPT = REPO / "train.py"
EVAL_SCRIPT = REPO / "evaluate.py"
LOG_NAME = "train.log"  # train.py's stdout and stderr (SB3's progress bar included), appended per part
STATUSES = ("done", "reuse", "resume", "train", "busy", "conflict")


@dataclass(frozen=True)
class RunSpec:
    """One ``train.py`` run: algorithm, scenario, level, seed, ``--set`` overrides and budget.

    :param label: the run family's name (a table row, e.g. ``mappo-distill``); its folder is ``<label>/...``
    :param timesteps: ``--timesteps``, agent-steps (None: the hparams' ``n_timesteps``)
    :param episodes: ``--episodes``, team episodes (None: no episode limit)
    :param save_freq: ``--save-freq``, agent-steps between crash-safe checkpoints (0: none)
    """

    label: str
    algo: str
    scenario: str = "surveillance"
    level: int = 1
    seed: int = 0
    sets: tuple[str, ...] = ()
    timesteps: int | None = None
    episodes: int | None = None
    save_freq: int = 0
    hparams: str | None = None  # ``--hparams``: a recipe file (``hparams/recipes/<name>.yml``), relative to the repo

    def run_dir(self, runs_dir: str | Path) -> Path:
        return Path(runs_dir) / self.label / f"{self.scenario}-{self.level}_s{self.seed}"

    def train_argv(self, run_dir: str | Path) -> list[str]:
        """``train.py``'s arguments for this run in ``run_dir``."""
        argv = ["--algo", self.algo, "--scenario", self.scenario, "--level", str(self.level), "--seed", str(self.seed)]
        if self.hparams is not None:
            argv += ["--hparams", str(REPO / self.hparams)]
        if self.timesteps is not None:
            argv += ["--timesteps", str(self.timesteps)]
        if self.episodes is not None:
            argv += ["--episodes", str(self.episodes)]
        for s in self.sets:
            argv += ["--set", s]
        if self.save_freq:
            argv += ["--save-freq", str(self.save_freq)]
        return argv + ["--run-dir", str(run_dir)]


def _normal(data):
    from uavsearch.training.checkpoints import as_recorded  # lazily: SB3 loads only when a run is looked at

    return as_recorded(data)


def run_identity(spec: RunSpec) -> dict:
    """What makes two runs the same run, resolved as ``train.py`` resolves it: algorithm, level, seed, budget
    (agent-steps in all, team episodes), every hyperparameter and every scenario field. A fresh copy each call."""
    return _normal(_identity(spec))


@functools.cache
def _identity(spec: RunSpec) -> dict:
    """:func:`run_identity`, resolved once per spec (it reads the hparams and scenario YAML files)."""
    from uavsearch.config import parse_assignments
    from uavsearch.training.hparams import load_hparams
    from uavsearch.scenario import load_scenario

    base = load_scenario(spec.scenario, spec.level)
    cfg = load_hparams(spec.algo, base.name, None if spec.hparams is None else REPO / spec.hparams,
                       parse_assignments(list(spec.sets)))
    sc = load_scenario(base, spec.level, **cfg.env_kwargs) if cfg.env_kwargs else base
    return _normal({"algo": spec.algo, "level": spec.level, "seed": spec.seed,
                    "timesteps": spec.timesteps if spec.timesteps is not None else cfg.n_timesteps,
                    "episodes": spec.episodes, "hparams": to_dict(cfg), "scenario": to_dict(sc)})


def config_identity(run_dir: Path) -> dict | None:
    """:func:`run_identity` of a run folder, from its ``config.yml`` (None without one, or unreadable)."""
    try:
        # libyaml's loader where there is one: a runs folder holds hundreds of configs of ~200 fields each
        loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
        cfg = yaml.load((Path(run_dir) / "config.yml").read_text(), Loader=loader) or {}
        args = cfg.get("args") or {}
        return _normal({"algo": cfg["algo"], "level": cfg["level"], "seed": cfg["seed"],
                        "timesteps": args.get("timesteps") or cfg["hparams"]["n_timesteps"],
                        "episodes": args.get("episodes"), "hparams": cfg["hparams"], "scenario": cfg["scenario"]})
    except (OSError, yaml.YAMLError, KeyError, TypeError):
        return None


def same_run(spec_identity: dict, found: dict | None, algo: str) -> bool:
    """Whether a run folder's identity (:func:`config_identity`) is the run ``spec_identity`` describes."""
    if found is None:
        return False
    from uavsearch.training.checkpoints import recorded_defaults, recorded_difference

    defaults = recorded_defaults(algo)
    return all(k in found and not recorded_difference(v, found[k], defaults.get(k)) for k, v in spec_identity.items())


def budget_met(run_dir: Path, identity: dict) -> bool:
    """Whether the run's final model met its budget (agent-steps, or team episodes where it has a limit)."""
    from uavsearch.training.checkpoints import final_progress

    got = final_progress(run_dir)
    if got is None:
        return False
    steps, episodes = got
    return steps >= identity["timesteps"] or (identity["episodes"] is not None and episodes >= identity["episodes"])


def index_runs(folders: Sequence[str | Path]) -> list[tuple[Path, dict]]:
    """Every run folder (``config.yml`` and ``model.zip``) at or below ``folders``, with its identity."""
    out, seen = [], set()
    for folder in map(Path, folders):
        if not folder.is_dir():
            continue
        for config in sorted(folder.rglob("config.yml")):
            run = config.parent
            if run.resolve() in seen or not (run / "model.zip").is_file():
                continue
            seen.add(run.resolve())
            ident = config_identity(run)
            if ident is not None:
                out.append((run, ident))
    return out


@dataclass(frozen=True)
class Status:
    """What a run needs (one of :data:`STATUSES`) and the folder it is (or will be) in."""

    kind: str
    run_dir: Path
    note: str = ""


def run_status(spec: RunSpec, runs_dir: str | Path, found: list[tuple[Path, dict]] = (),
               identity: dict | None = None, check_lock: bool = True) -> Status:
    """What ``spec`` needs in ``runs_dir`` (see the module's docstring); ``found``: :func:`index_runs` of the
    folders to reuse finished runs from."""
    from uavsearch.training.checkpoints import locked_elsewhere

    own = spec.run_dir(runs_dir)
    identity = identity if identity is not None else run_identity(spec)
    if check_lock and locked_elsewhere(own):
        return Status("busy", own, "another process is training it")
    if (own / "config.yml").is_file():
        if not same_run(identity, config_identity(own), spec.algo):
            return Status("conflict", own, "its config.yml is another run's (algorithm, seed, budget, hyperparameters "
                                           "or scenario differ): move it away or give --runs-dir another folder")
        if budget_met(own, identity):
            return Status("done", own)
        return Status("resume", own)
    for run, ident in found:
        if run.resolve() != own.resolve() and same_run(identity, ident, spec.algo) and budget_met(run, identity):
            return Status("reuse", run, "the same command, trained elsewhere")
    return Status("train", own)


@dataclass(frozen=True)
class EvalSpec:
    """One ``evaluate.py`` call: non-learned teams and trained runs, rows labelled, on one scenario and level.

    :param name: its output folder under ``OUT/evals/`` (``table8``, ``escalation/interception-2`` ...)
    :param runs: (row label, run) pairs; the runs of one label are pooled over their seeds
    :param on_trained_scenario: every run plays the scenario it trained on (``evaluate.py --on-trained-scenario``)
    """

    name: str
    baselines: tuple[str, ...]
    runs: tuple[tuple[str, RunSpec], ...]
    scenario: str = "surveillance"
    level: int = 1
    episodes: int = 200
    seed: int = 0
    reference: str | None = "greedy"
    on_trained_scenario: bool = False

    def argv(self, folders: dict[RunSpec, Path], out: Path) -> list[str]:
        """``evaluate.py``'s arguments, the runs in the folders they were trained (or found) in."""
        argv = ["--baselines", ",".join(self.baselines)]
        if self.runs:
            argv += ["--runs", *[f"{label}={folders[spec]}" for label, spec in self.runs]]
        argv += ["--scenario", self.scenario, "--level", str(self.level), "--episodes", str(self.episodes),
                 "--seed", str(self.seed), "--out", str(out / "evals" / self.name), "--no-progress"]
        if self.reference:
            argv += ["--reference", self.reference]
        if self.on_trained_scenario:
            argv.append("--on-trained-scenario")
        return argv


def eval_command(argv: list[str]) -> str:
    """What ``evaluate.py`` writes into ``command.txt`` for ``argv``."""
    return " ".join(shlex.quote(a) for a in ["python", "evaluate.py", *argv])


def eval_done(argv: list[str], folders: Sequence[Path]) -> bool:
    """An evaluation is done when its folder holds ``table.csv`` from this very command, newer than every run's
    model (a run trained again since is evaluated again)."""
    out = Path(argv[argv.index("--out") + 1])
    table, command = out / "table.csv", out / "command.txt"
    if not (table.is_file() and command.is_file()) or command.read_text().strip() != eval_command(argv):
        return False
    return all((Path(f) / "model.zip").stat().st_mtime <= table.stat().st_mtime for f in folders)


@dataclass
class Outcome:
    """What :func:`execute` did with one run or evaluation: its status before, the exit code, seconds."""

    spec: RunSpec | EvalSpec | None
    name: str
    status: str
    folder: Path
    returncode: int = 0
    seconds: float = 0.0
    timesteps: int | None = None
    note: str = ""


@dataclass
class Plan:
    """The runs and evaluations of a piece (or several), deduplicated."""

    runs: list[RunSpec] = field(default_factory=list)
    evals: list[EvalSpec] = field(default_factory=list)

    def __add__(self, other: Plan) -> Plan:
        return Plan(list(dict.fromkeys(self.runs + other.runs)), list(dict.fromkeys(self.evals + other.evals)))


def plan_status(plan: Plan, runs_dir: Path, reuse: Sequence[Path] = ()) -> dict[RunSpec, Status]:
    """What every run of ``plan`` needs (:func:`run_status`), finished runs reused from ``runs_dir`` and ``reuse``."""
    found = index_runs([runs_dir, *reuse])
    return {spec: run_status(spec, runs_dir, found) for spec in plan.runs}


def format_plan(plan: Plan, statuses: dict[RunSpec, Status], out: Path) -> str:
    """The plan as text: every run with what it needs, then every evaluation."""
    lines = []
    counts = {k: sum(s.kind == k for s in statuses.values()) for k in STATUSES}
    lines.append(f"{len(plan.runs)} runs: " + ", ".join(f"{v} {k}" for k, v in counts.items() if v))
    for spec, st in statuses.items():
        lines.append(f"  {st.kind:8} {spec.label} {spec.scenario}-{spec.level} seed {spec.seed}: {st.run_dir}"
                     + (f" ({st.note})" if st.note else ""))
        if st.kind in ("train", "resume"):
            argv = spec.train_argv(st.run_dir) if st.kind == "train" else ["--resume", str(st.run_dir)]
            lines.append("           python train.py " + " ".join(shlex.quote(a) for a in argv))
    lines.append(f"{len(plan.evals)} evaluations (into {out / 'evals'}):")
    for ev in plan.evals:
        lines.append(f"  {ev.name}: {ev.scenario} level {ev.level}, {ev.episodes} episodes, "
                     f"{', '.join(ev.baselines) or 'no baselines'}; runs {', '.join(dict.fromkeys(l for l, _ in ev.runs))}")
    return "\n".join(lines)


def _python() -> list[str]:
    return [sys.executable]


def train_one(spec: RunSpec, runs_dir: Path, found: list[tuple[Path, dict]] = (), blocking: bool = False,
              train_cmd: Sequence[str] | None = None) -> Outcome:
    """Train, resume or skip one run under its lock (see the module's docstring); returns what happened.

    :param found: :func:`index_runs` of the folders to reuse finished runs from
    :param blocking: wait for a lock another process holds (else return status ``busy`` at once)
    :param train_cmd: the command before ``train.py``'s arguments (default: this Python and the repository's
        ``train.py``; tests put a fake trainer there)
    """
    from uavsearch.training.checkpoints import LOCK_FD_ENV, final_progress, take_lock

    identity = run_identity(spec)
    own = spec.run_dir(runs_dir)
    st = run_status(spec, runs_dir, found, identity, check_lock=False)
    if st.kind in ("done", "reuse", "conflict"):  # nothing to train: no lock, and no folder made for a reused run
        return Outcome(spec, spec.label, st.kind, st.run_dir, 1 if st.kind == "conflict" else 0, note=st.note)
    fd = take_lock(own, blocking)
    if fd is None:
        return Outcome(spec, spec.label, "busy", own, note="locked by another process")
    try:
        # under the lock: the run as whoever held it last left it
        st = run_status(spec, runs_dir, found, identity, check_lock=False)
        if st.kind in ("done", "reuse", "conflict"):
            return Outcome(spec, spec.label, st.kind, st.run_dir, 1 if st.kind == "conflict" else 0, note=st.note)
        argv = ["--resume", str(own)] if st.kind == "resume" else spec.train_argv(own)
        cmd = [*(train_cmd or [*_python(), str(TRAIN_SCRIPT)]), *argv]
        start = time.monotonic()
        with open(own / LOG_NAME, "ab") as log:
            log.write(f"\n$ {' '.join(shlex.quote(c) for c in cmd)}\n".encode())
            log.flush()
            # the lock's descriptor goes to train.py too: the lock holds while it trains, even if we die, and
            # train.py knows it as the lock of its run folder (LOCK_FD_ENV), not another process's
            rc = _child(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, pass_fds=(fd,),
                        env={**os.environ, LOCK_FD_ENV: str(fd)})
        seconds = time.monotonic() - start
        got = final_progress(own)
        note = "" if rc == 0 else f"train.py exited {rc}; see {own / LOG_NAME}"
        return Outcome(spec, spec.label, st.kind, own, rc, seconds, got[0] if got else None, note)
    finally:
        os.close(fd)


_CHILDREN: set[subprocess.Popen] = set()  # the train.py and evaluate.py processes running now
_CHILDREN_LOCK = threading.Lock()
_STOPPING = threading.Event()  # set by a SIGTERM: no child is started after it


def _child(cmd: Sequence[str], **popen) -> int:
    """``subprocess.run(cmd, **popen).returncode``, the child known to :func:`_terminate_children` while it runs
    (-SIGTERM, nothing started, once the work is being stopped)."""
    with _CHILDREN_LOCK:
        if _STOPPING.is_set():
            return -signal.SIGTERM
        proc = subprocess.Popen(cmd, **popen)
        _CHILDREN.add(proc)
    try:
        return proc.wait()
    finally:
        with _CHILDREN_LOCK:
            _CHILDREN.discard(proc)


@contextlib.contextmanager
def _terminate_children():
    """A SIGTERM to this process (``kill``, a scheduler's stop) goes on to every child running, as Ctrl-C reaches
    them from the terminal: each train.py saves its checkpoint and a rerun resumes it. No child starts after it,
    and KeyboardInterrupt is raised in the main thread once they have been told. Without this the default action
    ended this process alone, and its children trained on, orphaned, holding their runs' locks."""
    from uavsearch import cli

    def terminate() -> None:
        with _CHILDREN_LOCK:
            _STOPPING.set()
            for proc in _CHILDREN:
                with contextlib.suppress(ProcessLookupError):
                    proc.send_signal(signal.SIGTERM)

    try:
        with cli.sigterm_as_interrupt(terminate):
            yield
    finally:
        _STOPPING.clear()


def evaluate_one(ev: EvalSpec, argv: list[str], folders: Sequence[Path],
                 eval_cmd: Sequence[str] | None = None) -> Outcome:
    """Run one ``evaluate.py`` call unless it is done (:func:`eval_done`); its output goes to ``evaluate.log``."""
    out = Path(argv[argv.index("--out") + 1])
    if eval_done(argv, folders):
        return Outcome(ev, ev.name, "done", out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.monotonic()
    cmd = [*(eval_cmd or [*_python(), str(EVAL_SCRIPT)]), *argv]
    with open(out / "evaluate.log", "wb") as log:
        rc = _child(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    return Outcome(ev, ev.name, "evaluate", out, rc, time.monotonic() - start,
                   note="" if rc == 0 else f"evaluate.py exited {rc}; see {out / 'evaluate.log'}")


# what a task of train_one or evaluate_one imports: a Ray worker imports it once, ahead (RayExecutor.run's warm)
TASK_IMPORTS = ("uavsearch.training.checkpoints",)


def _pool(executor, fn: Callable[..., Outcome], arglist: list[tuple], desc: str, progress: bool) -> list[Outcome]:
    """``fn(*args)`` for every ``args`` of ``arglist`` on ``executor``, with a progress bar; outcomes as they finish."""
    from tqdm.auto import tqdm

    out = []
    with tqdm(total=len(arglist), desc=desc, unit="job", disable=not progress or not arglist) as bar:
        for _, res in executor.run(fn, arglist, warm=TASK_IMPORTS):
            bar.set_postfix_str(f"{res.name}: {res.status}")
            bar.update(1)
            out.append(res)
    return out


def execute(plan: Plan, runs_dir: str | Path, out: str | Path, workers: int = 1, reuse: Sequence[Path] = (),
            progress: bool = True, train_cmd: Sequence[str] | None = None,
            eval_cmd: Sequence[str] | None = None, executor=None) -> tuple[list[Outcome], list[Outcome]]:
    """Every run of ``plan`` (trained, resumed, skipped or reused), then every evaluation whose runs all finished.
    Returns (run outcomes, evaluation outcomes); a run that failed has a non-zero ``returncode``, and the
    evaluations that need it are left out (status ``skipped``).

    :param executor: where each run and evaluation runs, one task each
        (:mod:`uavsearch.evaluation.executors`; default: ``workers`` local threads). On a Ray cluster a task whose
        worker died is run again: its run, found unfinished, is resumed (or, while an orphaned ``train.py`` still
        holds the run's lock, waited for as a run of another process is)."""
    from uavsearch.evaluation.executors import LocalExecutor

    executor = executor or LocalExecutor(workers)
    with _terminate_children():
        return _execute(plan, Path(runs_dir), Path(out), reuse, progress, train_cmd, eval_cmd, executor)


def _execute(plan: Plan, runs_dir: Path, out: Path, reuse: Sequence[Path], progress: bool,
             train_cmd: Sequence[str] | None, eval_cmd: Sequence[str] | None, executor) -> tuple[list, list]:
    found = index_runs([runs_dir, *reuse])
    statuses = {spec: run_status(spec, runs_dir, found) for spec in plan.runs}
    if conflicts := [s for s in statuses.values() if s.kind == "conflict"]:
        raise ConfigError("; ".join(f"{s.run_dir}: {s.note}" for s in conflicts))
    by_spec = {r.spec: r for r in _pool(executor, train_one, [(spec, runs_dir, found, False, train_cmd)
                                                              for spec in plan.runs], "runs", progress)}
    if busy := [spec for spec, r in by_spec.items() if r.status == "busy"]:
        # trained by another process: wait for its lock, then take the run as it was left (done, or resumed here)
        for r in _pool(executor, train_one, [(spec, runs_dir, found, True, train_cmd) for spec in busy],
                       "runs of other processes", progress):
            by_spec[r.spec] = r
    folders = {spec: r.folder for spec, r in by_spec.items()}
    ok = {spec for spec, r in by_spec.items() if r.returncode == 0}
    jobs, skipped = [], []
    for ev in plan.evals:
        needs = [spec for _, spec in ev.runs]
        if all(spec in ok for spec in needs):
            jobs.append((ev, ev.argv(folders, out), [folders[s] for s in needs], eval_cmd))
        else:
            skipped.append(Outcome(ev, ev.name, "skipped", out / "evals" / ev.name, 1, note="a run it needs failed"))
    evals = {r.spec: r for r in _pool(executor, evaluate_one, jobs, "evaluations", progress) + skipped}
    return [by_spec[spec] for spec in plan.runs], [evals[ev] for ev in plan.evals]


def write_timings(outcomes: Sequence[Outcome], path: Path) -> Path:
    """One CSV row per run or evaluation: name, status before, exit code, seconds, agent-steps, folder."""
    import csv
    import io

    from uavsearch.training.checkpoints import atomic_write_text

    fh = io.StringIO(newline="")
    w = csv.writer(fh)
    w.writerow(["name", "status", "returncode", "seconds", "timesteps", "folder"])
    for o in outcomes:
        w.writerow([o.name, o.status, o.returncode, f"{o.seconds:.1f}", "" if o.timesteps is None else o.timesteps,
                    o.folder])
    atomic_write_text(path, fh.getvalue())  # whole or not at all: a full disk leaves the old file
    return path


__all__ = ["EvalSpec", "Outcome", "Plan", "RunSpec", "Status", "evaluate_one", "execute", "format_plan", "index_runs",
           "plan_status", "run_identity", "run_status", "same_run", "train_one", "write_timings"]
