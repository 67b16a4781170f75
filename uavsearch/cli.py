"""Command lines behind the thin top-level scripts ``train.py`` and ``evaluate.py``, and the argument types that
every entry point of the package shares.

Bad input is one line on stderr, ``PROG: error: MESSAGE`` naming the argument or file and what is allowed, and exit
status 2, as argparse gives: the argument types below check what argparse can, :mod:`uavsearch.config` the YAML
files and values. Each entry point first checks all of its input (``prepare_train``, ``prepare_evaluate``, ...: they
write nothing) and returns either that exit status or a :data:`Job` that does the work, so that nothing is written
to an output or run folder before the input is known to be good.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import json
import math
import os
import shlex
import sys
import time
from collections.abc import Callable
from pathlib import Path

from uavsearch.config import ConfigError, merge, parse_assignments, to_dict
from uavsearch.evaluation import executors
from uavsearch.evaluation.blocks import BLOCKS, check_inside
from uavsearch.scenario import load_scenario

Job = Callable[[], int]  # the work of a checked command line; returns the exit status
MAX_SEED = 2**32 - 1  # numpy's legacy seeding (SB3's set_random_seed) takes seeds below 2**32


class ArgumentParser(argparse.ArgumentParser):
    """argparse's parser with a one-line error: ``PROG: error: MESSAGE`` on stderr and exit status 2 (argparse's
    own error also prints the usage block; the message already names the argument and what it allows)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def fail(prog: str, message: object) -> int:
    """Print ``PROG: error: MESSAGE`` on stderr, on one line; returns exit status 2."""
    print(f"{prog}: error: {' '.join(str(message).splitlines())}", file=sys.stderr)
    return 2


def no_space(err: OSError, where: object, then: str = "free some space and run it again") -> str | None:
    """The one-line message for a full disk (``err`` ENOSPC or EDQUOT; None for any other OSError): the outputs are
    written to temporary names and renamed, so what was there is as it was."""
    if err.errno not in (errno.ENOSPC, errno.EDQUOT):
        return None
    return (f"no space left on the device of {err.filename or where} ({err.strerror or os.strerror(err.errno)}; "
            f"nothing was overwritten): {then}")


@contextlib.contextmanager
def sigterm_as_interrupt(first: Callable[[], None] | None = None):
    """SIGTERM raises KeyboardInterrupt in the main thread for the block, so that a ``kill`` (a scheduler's, a
    timeout's) stops the work as Ctrl-C does: training saves its checkpoint, evaluation writes nothing half.
    ``first`` is called before it is raised (passing the signal on to child processes, say)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():  # where Python lets a handler be set
        yield
        return

    def interrupt(signum, frame):
        if first is not None:
            first()
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)


def bounded_int(low: int, high: int | None = None) -> Callable[[str], int]:
    """An argparse ``type``: a decimal integer in [low, high] (high None: no upper bound)."""
    allowed = f"an integer >= {low}" if high is None else f"an integer in [{low}, {high}]"

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer; allowed: {allowed}") from None
        if value < low or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"{value} is out of range; allowed: {allowed}")
        return value

    parse.__name__ = f"int_{low}_{high}"
    return parse


positive_int = bounded_int(1)
non_negative_int = bounded_int(0)
seed_int = bounded_int(0, MAX_SEED)
threads_int = bounded_int(1, 1024)  # torch's intra-op threads: more than a machine has cores only slows it


def bounded_float(low: float, high: float) -> Callable[[str], float]:
    """An argparse ``type``: a finite number in [low, high] (no NaN, no inf)."""
    allowed = f"a number in [{low}, {high}]"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number; allowed: {allowed}") from None
        if not (math.isfinite(value) and low <= value <= high):
            raise argparse.ArgumentTypeError(f"{text!r} is out of range; allowed: {allowed}")
        return value

    parse.__name__ = f"float_{low}_{high}"
    return parse


def _system_refuses(text: str) -> str | None:
    """Why the system refuses path ``text`` outright (a name too long, say), or None."""
    try:
        Path(text).exists()
    except OSError as err:
        return err.strerror or str(err)
    return None


def yaml_file(text: str) -> str:
    """An argparse ``type``: a readable file (its content is checked by the loader that reads it)."""
    path = Path(text)
    if reason := _system_refuses(text):
        raise argparse.ArgumentTypeError(f"{text!r}: {reason}; allowed: a YAML file")
    if not path.exists():
        raise argparse.ArgumentTypeError(f"{text!r} does not exist; allowed: a YAML file")
    if not path.is_file() or not os.access(path, os.R_OK):
        raise argparse.ArgumentTypeError(f"{text!r} is not a readable file; allowed: a YAML file")
    return text


def output_dir(text: str) -> str:
    """An argparse ``type``: a folder that is or can be made here (nothing is created yet): not an existing file, and
    under a writable folder."""
    if not text:
        raise argparse.ArgumentTypeError("'' is empty; allowed: a folder path")
    if reason := _system_refuses(text):
        raise argparse.ArgumentTypeError(f"{text!r}: {reason}; allowed: a folder path")
    path = Path(text).absolute()
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a file, not a folder; allowed: a folder path")
    parent = next(p for p in (path, *path.parents) if p.exists())
    if not parent.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r}: {str(parent)!r} is a file, not a folder; allowed: a folder path")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"{text!r}: {str(parent)!r} is not writable; allowed: a folder path here")
    return text


def device_name(text: str) -> str:
    """An argparse ``type``: ``cpu``, ``cuda``, ``cuda:N`` or ``auto`` (whether CUDA is there is checked later)."""
    index = text.removeprefix("cuda:")
    if text not in ("cpu", "cuda", "auto") and not (text.startswith("cuda:") and index.isascii() and index.isdigit()):
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed; allowed: cpu, cuda, cuda:N or auto")
    return text


def storage_url(text: str) -> str:
    """An argparse ``type`` for ``--storage``: a URL (``scheme://...``, checked when the study opens it) or a
    journal file path, which must not be a folder and must lie under a writable one."""
    if "://" in text:
        return text
    return file_to_write(text, "FILE.log, or a database URL")


def file_to_write(text: str, allowed: str) -> str:
    """A file path that is not a folder and lies under a folder that is, or can be made, writable here; the error
    names ``allowed``."""
    if reason := _system_refuses(text):
        raise argparse.ArgumentTypeError(f"{text!r}: {reason}; allowed: {allowed}")
    if not text or Path(text).is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is not a file path; allowed: {allowed}")
    try:
        output_dir(str(Path(text).parent))
    except argparse.ArgumentTypeError as err:
        raise argparse.ArgumentTypeError(f"{text!r}: its folder: {err}") from None
    return text


def add_scenario_arguments(p: argparse.ArgumentParser) -> None:
    """``--scenario`` (a shipped name or a YAML path) and ``--level``, as every tool that plays one scenario takes them."""
    p.add_argument("--scenario", default="surveillance", help="a shipped scenario name or a YAML path")
    p.add_argument("--level", type=positive_int, default=1)


def name_part(text: str) -> str:
    """An argparse ``type``: a name that becomes one folder name (a study's): no '/', not empty, '.' or '..'."""
    if text in ("", ".", "..") or "/" in text or os.sep in text or len(os.fsencode(text)) > 255:
        raise argparse.ArgumentTypeError(f"{text!r} is not a name; allowed: a non-empty name without '/', of at most "
                                         "255 bytes (a folder name)")
    return text


def _labelled(items: list[str]) -> list[tuple[str | None, list[str]]]:
    """``["a=runs/x", "runs/y"]`` -> ``[("a", ["runs/x"]), (None, ["runs/y"])]`` (a label only before a '=')."""
    out = []
    for item in items:
        label, sep, path = item.partition("=")
        out.append((label, [path]) if sep and label and "/" not in label else (None, [item]))
    return out


def _model_files(load: list[str], runs: list[tuple[str | None, Path]]) -> list[str]:
    """Each run's model file for ``--load [LABEL=]WHICH ...`` (:func:`uavsearch.evaluation.selection.model_file`): a
    bare WHICH for every run, LABEL=WHICH for that label's runs. ConfigError naming the item otherwise."""
    from uavsearch.evaluation.selection import LOADS, model_file

    default, by_label = None, {}
    labels = {label for label, _ in runs if label is not None}
    for item in load:
        label, sep, which = item.rpartition("=") if "=" in item else (None, "", item)
        if which not in LOADS:
            raise ConfigError(f"--load {item!r}; allowed: {' or '.join(LOADS)}, as WHICH or LABEL=WHICH")
        if not sep:
            if default is not None:
                raise ConfigError(f"--load {item!r}: a second WHICH for every run; allowed: one, and LABEL=WHICH for "
                                  "the others")
            default = which
        elif label not in labels or label in by_label:
            raise ConfigError(f"--load {item!r}: {label!r} is not a --runs LABEL of this call, or is given twice; "
                              f"allowed: {', '.join(sorted(labels)) or 'no labels (write --runs LABEL=DIR)'}")
        else:
            by_label[label] = which
    return [model_file(run, by_label.get(label, default or "final")) for label, run in runs]


def _parse_list(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def evaluate_parser() -> argparse.ArgumentParser:
    from uavsearch.teams import TEAMS

    p = ArgumentParser(prog="evaluate.py", description="Evaluate Red teams; writes OUT/table.md and OUT/table.csv.")
    p.add_argument("--baselines", default="rule,greedy,random",
                   help=f"comma-separated non-learned teams, from: {', '.join(TEAMS)}, or '' for none; "
                        f"LABEL=TEAM names the row (two settings of one team: planner=rollout,joint=rollout, each "
                        f"set with --team-set LABEL.PARAM=VALUE) (default: %(default)s)")
    p.add_argument("--runs", nargs="+", default=[], metavar="[LABEL=]DIR",
                   help="trained run folders (or folders holding them); runs share a row only when they are seeds "
                        "of one recipe (the same config.yml but the seed), else each run folder is its own row, "
                        "named after its folder; LABEL=DIR names the row")
    p.add_argument("--reference", default=None, metavar="NAME",
                   help="a row of this call (a --baselines team, or a --runs label or algorithm) that every row is "
                        "compared with on the same episodes: the difference in success, its 95%% paired bootstrap "
                        "interval over episodes and seeds, and McNemar's exact p-value (default: none)")
    p.add_argument("--team-set", nargs="+", default=[], metavar="TEAM.PARAM=VALUE",
                   help="a --baselines row's constructor parameter, e.g. rollout.horizon=40 rollout.samples=16 "
                        "(TEAM is the row's name, its LABEL if it has one; values as YAML scalars)")
    p.add_argument("--scenario", default=None,
                   help="a shipped scenario name or a YAML path (default: the game the --runs trained on, all of them "
                        "the same; surveillance without runs)")
    p.add_argument("--level", type=positive_int, default=None, help="(default: the runs' own level; 1 without runs)")
    p.add_argument("--episodes", type=positive_int, default=None,
                   help="episodes per team (and per seed); default 200, or the whole --episodes-block")
    p.add_argument("--seed", type=seed_int, default=None, help="episode k runs with seed SEED + k (default 0)")
    p.add_argument("--episodes-block", choices=list(BLOCKS), default=None,
                   help="play episodes of one block from its first seed: table8 (0..199), tuning (10,000..89,999: "
                        "for choosing), confirmation (90,000..94,999: final claims only, all 5,000 by default); "
                        "instead of --seed")
    p.add_argument("--action-mode", default="continuous", choices=["continuous", "discrete"])
    p.add_argument("--out", type=output_dir, default="out/eval", help="output folder")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--threads", type=threads_int, default=1,
                   help="torch CPU threads for the trained runs (default 1: small nets run fastest single-threaded)")
    p.add_argument("--on-trained-scenario", action="store_true",
                   help="each run plays the scenario it trained on (its config.yml: prior, belief update, reward ...) "
                        "at --level, not --scenario with only its observation fields; for ablations that change the "
                        "game (the baselines still play --scenario)")
    p.add_argument("--trust-model", action="store_true",
                   help="load the --runs' models with SB3's full load, which unpickles each model.zip's data and so "
                        "runs any code put there: UNSAFE on a model you did not train yourself. By default a model "
                        "is rebuilt from its config.yml and only its weights are read, as tensors")
    p.add_argument("--load", nargs="+", default=["final"], metavar="[LABEL=]WHICH",
                   help="which saved model of each run plays: final (its model.zip) or selected (the checkpoint "
                        "python -m uavsearch.analysis.select_checkpoint chose on tuning episodes, its selected.yml); "
                        "LABEL=WHICH for the runs of one --runs LABEL (the same folders under two labels compare "
                        "the two on the same episodes) (default: final)")
    p.add_argument("--workers", type=bounded_int(1, 256), default=1,
                   help="local processes playing blocks of episodes (default 1: all here; the tables are the same)")
    executors.add_arguments(p)
    return p


def _resolve_episodes(args: argparse.Namespace) -> str | None:
    """Fill ``args.seed`` and ``args.episodes`` from ``--episodes-block`` (or their defaults, 0 and 200); the error
    text when they conflict or leave the block."""
    block = args.episodes_block
    if block is None:
        args.seed = 0 if args.seed is None else args.seed
        args.episodes = 200 if args.episodes is None else args.episodes
        return None
    if args.seed is not None:
        return f"--seed {args.seed} with --episodes-block {block}: give one of them (the block starts at its own seed)"
    r = BLOCKS[block]
    args.seed = r.start
    args.episodes = (200 if block == "tuning" else len(r)) if args.episodes is None else args.episodes
    try:
        check_inside(block, args.seed, args.episodes, "--episodes")
    except ValueError as err:
        return str(err)
    return None


def evaluate_main(argv: list[str]) -> int:
    job = prepare_evaluate(argv)
    if isinstance(job, int):
        return job
    with sigterm_as_interrupt():  # a kill as Ctrl-C: one line, exit status 130, no file half written
        return job()


def prepare_evaluate(argv: list[str]) -> Job | int:
    """Check ``evaluate.py``'s command line (teams, scenario, run folders, reference) and write nothing: exit status 2
    after a one-line error, or the job that evaluates and writes the table."""
    import uavsearch
    from uavsearch import evaluation
    from uavsearch.evaluation.play import DifferentGames
    from uavsearch.teams import TEAMS, make_team, team_parameters

    args = evaluate_parser().parse_args(argv)
    if (err := _resolve_episodes(args)) is not None:
        return fail("evaluate.py", err)
    try:
        executors.check_executor(args.executor)
    except ConfigError as err:
        return fail("evaluate.py", err)
    # LABEL=TEAM rows (two settings of one team, compared on the same episodes); a bare TEAM is its own label
    kinds = {}
    for item in _parse_list(args.baselines):
        label, sep, kind = (s.strip() for s in item.partition("="))
        label, kind = (label, kind) if sep else (item, item)
        if not label or "." in label or label in kinds or (label in TEAMS and label != kind):
            return fail("evaluate.py", f"--baselines: {item!r}: a row name must be non-empty, without '.', used "
                                       f"once, and not another team's name; write TEAM or LABEL=TEAM")
        kinds[label] = kind
    teams = list(kinds)
    bad = [k for k in kinds.values() if k not in TEAMS]
    if bad or not (teams or args.runs):
        return fail("evaluate.py", f"--baselines: unknown team(s) {bad}; allowed: {', '.join(TEAMS)} "
                                   f"(each as TEAM or LABEL=TEAM)")
    try:
        runs = [(label, run) for label, paths in _labelled(args.runs) for run in evaluation.find_runs(paths)]
        # each run's row name, from its config.yml alone: --reference is checked before anything is evaluated
        for _, run in runs:
            evaluation.run_algorithm(run)
        run_rows = evaluation.row_names(runs)
        if args.scenario is None and runs:  # by default the game the runs trained on (the baselines play it too)
            try:
                sc = evaluation.evaluation_scenario([run for _, run in runs], args.level)
            except DifferentGames as err:  # runs of several games: one scenario for all, said (--scenario to choose)
                sc = load_scenario("surveillance", args.level or 1)
                print(f"evaluate.py: {err}; playing them all on {sc.name} level {sc.level}", file=sys.stderr)
        else:
            sc = load_scenario(args.scenario or "surveillance", args.level or 1)
    except (ConfigError, OSError) as err:  # OSError: a path the system refuses, a folder that cannot be listed
        return fail("evaluate.py", err)
    try:
        team_params = parse_assignments(args.team_set, "--team-set")
    except ConfigError as err:
        return fail("evaluate.py", err)
    for name in teams:  # every team is built once here: a bad value or a missing file is an error before any run
        if name not in team_params:
            try:
                make_team(kinds[name], uavsearch.parallel_env(sc, sc.level))
            except (ValueError, TypeError, ConfigError) as err:
                return fail("evaluate.py", f"--baselines {name}: {err}")
    for name, params in team_params.items():
        if name not in teams or not isinstance(params, dict):
            return fail("evaluate.py", f"--team-set: {name!r} is not a --baselines team of this call; write "
                                       f"TEAM.PARAM=VALUE with TEAM one of: {', '.join(teams) or 'none'}")
        if bad := sorted(set(params) - set(team_parameters(kinds[name]))):
            return fail("evaluate.py", f"--team-set: team {name!r} has no parameter(s) {bad}; allowed: "
                                       f"{', '.join(team_parameters(kinds[name])) or 'none'}")
        try:  # a bad value is an error before anything is evaluated
            make_team(kinds[name], uavsearch.parallel_env(sc, sc.level), **params)
        except (ValueError, TypeError, ConfigError) as err:
            return fail("evaluate.py", f"--team-set {name}: {err}")
    from uavsearch.training.checkpoints import check_model_file

    try:
        model_files = _model_files(args.load, runs)
    except ConfigError as err:
        return fail("evaluate.py", err)
    run_scenarios = []  # the evaluation scenario with the observation each run's policy trained on
    for (_, run), model_file in zip(runs, model_files):
        try:
            check_model_file(run / model_file)
            # the observation as the policy saw it; or, --on-trained-scenario, the run's own training game
            run_scenarios.append(evaluation.trained_scenario(run, sc.level) if args.on_trained_scenario
                                 else evaluation.scenario_for_run(run, sc, sc.level))
        except (ConfigError, OSError, ValueError) as err:
            return fail("evaluate.py", f"{run}: {err}")
    models = []  # every model loaded and checked against its env before any episode is played
    for (_, run), run_sc, model_file in zip(runs, run_scenarios, model_files):
        try:
            _, seed, model = evaluation.load_run(run, trust=args.trust_model, model=model_file)
            evaluation.TrainedTeam(model, evaluation.model_env(model, run_sc, sc.level))
        except (ConfigError, ValueError) as err:
            return fail("evaluate.py", f"{run}: {err}")
        models.append((seed, model, model_file))
    if clash := sorted(set(teams) & set(run_rows)):
        return fail("evaluate.py", f"--runs: the row name(s) {clash} are also --baselines teams; give the runs "
                                   "another LABEL=")
    row_names = list(dict.fromkeys(teams + run_rows))
    if args.reference is not None and args.reference not in row_names:
        return fail("evaluate.py", f"--reference: unknown team {args.reference!r}; allowed (the rows of this call): "
                                   f"{', '.join(row_names)}")
    return lambda: _evaluate(args, argv, sc, kinds, team_params, runs, run_rows, run_scenarios, models)


def _evaluate(args: argparse.Namespace, *rest) -> int:
    """Play every row's episodes, then write the tables (:func:`_play_and_write`); Ctrl-C (or SIGTERM) is one line and
    exit status 130, and leaves the output folder as it was: its files are written all at once at the end."""
    try:
        return _play_and_write(args, *rest)
    except KeyboardInterrupt:
        print(f"evaluate.py: interrupted: nothing written to {args.out} (its files are as they were)", file=sys.stderr)
        return 130


def _play_and_write(args: argparse.Namespace, argv: list[str], sc, kinds: dict, team_params: dict, runs: list,
                    run_rows: list[str], run_scenarios: list, models: list) -> int:
    from tqdm.auto import tqdm

    import uavsearch
    from uavsearch import evaluation
    from uavsearch.teams import make_team
    from uavsearch.teams.rollout import plays_trained_actor

    # a trained model, or a team that plays one (a rollout on a learned base), runs torch on --threads
    if args.runs or any(plays_trained_actor(p) for p in team_params.values()):
        import torch

        torch.set_num_threads(args.threads)

    def make_env(scenario=sc):
        return uavsearch.parallel_env(scenario, sc.level, args.action_mode)

    episodes: dict[str, dict] = {}  # row name -> {seed key: episodes}, for the paired comparison
    total = args.episodes * (len(kinds) + len(runs))
    with tqdm(total=total, desc="evaluate", unit="ep", disable=args.no_progress) as bar:
        if args.executor != "local" or args.workers > 1:  # blocks of episodes on a pool or a cluster, same tables
            try:
                episodes = _play_spread(args, sc, kinds, team_params, runs, run_rows, run_scenarios, models, bar)
            except ConfigError as err:
                return fail("evaluate.py", err)
        else:
            for name, kind in kinds.items():
                bar.set_postfix_str(name)
                episodes[name] = {args.seed: evaluation.evaluate(
                    make_env, lambda env, seed, name=name, kind=kind: make_team(kind, env, seed,
                                                                                **team_params.get(name, {})),
                    args.episodes, args.seed,
                    progress=bar)}
            for (label, run), row, run_sc, (seed, model, _) in zip(runs, run_rows, run_scenarios, models):
                try:
                    bar.set_postfix_str(f"{row} s{seed}")
                    eps = evaluation.evaluate(lambda run_sc=run_sc, model=model: evaluation.model_env(model, run_sc,
                                                                                                       sc.level),
                                              lambda env, _seed, model=model: evaluation.TrainedTeam(model, env),
                                              args.episodes, args.seed, progress=bar)
                except (ValueError, ConfigError) as err:
                    return fail("evaluate.py", f"{run}: {err}")
                episodes.setdefault(row, {})[(seed, str(run))] = eps
    rows = [evaluation.summarize(name, sc.name, sc.level, per_seed) for name, per_seed in episodes.items()]
    reference = episodes.get(args.reference)
    if reference is not None:
        evaluation.compare_to_reference(rows, episodes, args.reference)
    per_seed = [r for name in dict.fromkeys(run_rows)
                for r in evaluation.seed_rows(name, episodes[name], reference, args.reference or "")]
    from uavsearch.training.checkpoints import atomic_write_files

    out = Path(args.out)
    files = {**evaluation.table_files(rows, out), **evaluation.episodes_file(episodes, out)}
    if per_seed:  # trained runs: each seed's rate, and the t interval over seeds
        files.update(evaluation.table_files(per_seed, out, evaluation.SEED_COLUMNS, "seeds"))
    files[out / "command.txt"] = " ".join(shlex.quote(a) for a in ["python", "evaluate.py", *argv]) + "\n"
    files[out / "args.json"] = json.dumps(vars(args), indent=2) + "\n"
    try:  # all or none: staged under temporary names, then renamed (Ctrl-C held until they are)
        atomic_write_files(files)
    except KeyboardInterrupt:
        print(f"evaluate.py: interrupted once the table was written to {out}", file=sys.stderr)
        return 130
    except OSError as err:
        return fail("evaluate.py", no_space(err, out) or f"{out}: cannot write ({err.strerror or err})")
    if per_seed:
        print("\n".join(f"{r['algorithm']:>8} seed {r['seed']}: success {100 * r['detection_rate']:5.1f}% "
                        f"[{100 * r['detection_rate_ci95_low']:.1f}, {100 * r['detection_rate_ci95_high']:.1f}]"
                        + (" (t over seeds)" if r["seed"] == "mean" else " (Wilson)") for r in per_seed))
    print(evaluation.format_summary(rows))
    print(f"wrote {out / 'table.md'} and {out / 'table.csv'}")
    return 0


def _play_spread(args: argparse.Namespace, sc, kinds: dict, team_params: dict, runs: list, run_rows: list[str],
                 run_scenarios: list, models: list, bar) -> dict[str, dict]:
    """:func:`_play_and_write`'s episodes, played in blocks on ``--workers`` processes or a Ray cluster
    (:mod:`uavsearch.evaluation.spread`): the same rows, keys and order."""
    from uavsearch.evaluation.spread import Row, play_rows

    rows = [Row(sc, sc.level, team=kind, params=tuple(sorted(team_params.get(name, {}).items())),
                action_mode=args.action_mode, threads=args.threads) for name, kind in kinds.items()]
    rows += [Row(run_sc, sc.level, run=str(run), trust=args.trust_model, threads=args.threads, model=model_file)
             for (_, run), run_sc, (_, _, model_file) in zip(runs, run_scenarios, models)]
    ex = executors.make_executor(args.executor, args.workers, args.ray_address, processes=True)
    try:
        played = play_rows(rows, args.seed, args.episodes, ex, bar)
    finally:
        ex.close()
    episodes: dict[str, dict] = {name: {args.seed: eps} for name, eps in zip(kinds, played)}
    for (_, run), row, (seed, _, _), eps in zip(runs, run_rows, models, played[len(kinds):]):
        episodes.setdefault(row, {})[(seed, str(run))] = eps
    return episodes


def train_parser() -> argparse.ArgumentParser:
    from uavsearch.training.hparams import CONFIGS

    p = ArgumentParser(prog="train.py", description="Train a Red team on a scenario; writes a run folder "
                                "(model.zip, config.yml, monitor.csv, tb/, checkpoints/).")
    p.add_argument("--algo", default="madsac", help=f"one of: {', '.join(CONFIGS)} (default: %(default)s)")
    add_scenario_arguments(p)
    p.add_argument("--timesteps", type=positive_int, default=None,
                   help="agent-steps to train (one step of one game copy = n_agents agent-steps); "
                        "default: the hparams' n_timesteps")
    p.add_argument("--episodes", type=positive_int, default=None, help="also stop after this many team episodes")
    p.add_argument("--seed", type=seed_int, default=0)
    p.add_argument("--log-dir", type=output_dir, default="runs", help="runs go to LOG_DIR/ALGO/SCENARIO-LEVEL_sSEED/")
    p.add_argument("--run-dir", type=output_dir, default=None, help="an explicit run folder instead")
    p.add_argument("--hparams", type=yaml_file, default=None, help="hyperparameter YAML (default: hparams/ALGO.yml)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a hyperparameter, e.g. --set batch_size=64 --set policy.net_arch=[64,64] "
                        "--set env_kwargs.reward.target=2 (repeatable)")
    p.add_argument("--n-envs", type=positive_int, default=None, help="game copies (overrides the hparams' n_envs)")
    p.add_argument("--save-freq", type=non_negative_int, default=0, help="checkpoint every this many agent-steps (0: never)")
    p.add_argument("--eval-freq", type=non_negative_int, default=0,
                   help="evaluate deterministically every this many agent-steps (SB3's EvalCallback: "
                        "evaluations.npz, best_model.zip, TensorBoard eval/; 0: never)")
    p.add_argument("--eval-episodes", type=positive_int, default=None,
                   help="team episodes per evaluation (default 20; with --optimize, per tuning evaluation, default "
                        f"{TUNE_EPISODES}: {halfwidth_note(TUNE_EPISODES)})")
    p.add_argument("--resume", default=None, metavar="RUN_FOLDER",
                   help="continue a run: from its newest complete checkpoint (model.zip or checkpoints/, model and "
                        "replay buffer as one pair), with the arguments in its config.yml unless given again, up to "
                        "its budget: --timesteps and --episodes count the whole run. A checkpoint .zip resumes "
                        "from that one. A run whose budget is met is left as it is (exit 0). The algorithm, "
                        "hyperparameters and scenario must be the run's (its config.yml). Unsafe on a folder you did "
                        "not write: the model's data, its replay buffer and VecNormalize statistics are pickles, "
                        "which can run any code when loaded")
    p.add_argument("--overwrite", action="store_true",
                   help="a run folder that already holds a run (config.yml, a model or checkpoints) is moved aside "
                        "to RUN.old-TIME (nothing is deleted) and a new run trains there; without it such a folder "
                        "is refused")
    p.add_argument("--device", type=device_name, default="cpu", help="cpu (default), cuda, cuda:N or auto")
    p.add_argument("--threads", type=threads_int, default=1,
                   help="torch CPU threads (default 1: small nets on a few cores run fastest single-threaded)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    _optimize_arguments(p)
    return p


TUNE_EPISODES = 100  # tuning episodes per evaluation (see halfwidth_note)


def halfwidth_note(episodes: int) -> str:
    from uavsearch.training.tune import success_halfwidth

    return f"one trial's success rate is within +-{100 * success_halfwidth(episodes):.1f} points (95%%, Wilson, at 50%%)"


def _optimize_arguments(p: argparse.ArgumentParser) -> None:
    from uavsearch.training.tune import OBJECTIVES, TUNE_SEED
    from uavsearch.training.tune.study import PRUNERS, SAMPLERS

    g = p.add_argument_group(
        "Optuna studies (--optimize)",
        "Tune the hyperparameters of hparams/search/ALGO.yml. Every other flag keeps its meaning for each trial; a "
        f"trial is scored on tuning episodes (seeds {TUNE_SEED}, {TUNE_SEED + 1}, ...: not the final table's 0..199, "
        "the same for every trial). A study goes to LOG_DIR/optuna/STUDY/: trials/, trials.csv, best.yml (train.py "
        "--hparams best.yml trains the winner as tuned), PNG plots.")
    g.add_argument("--optimize", action="store_true", help="run an Optuna study instead of one training run")
    g.add_argument("--n-trials", type=positive_int, default=None, help="trials per worker process")
    g.add_argument("--max-total-trials", type=positive_int, default=None,
                   help="trials of the whole study (every worker and machine): workers stop when it is reached")
    g.add_argument("--n-jobs", type=bounded_int(1, 256), default=1, help="worker processes on this machine (default 1)")
    g.add_argument("--sampler", default=None, choices=SAMPLERS,
                   help="default: tpe (nsgaii with two objectives, in generations of max(10, 2 x --n-startup-trials) "
                        "trials); grid needs choices or steps")
    g.add_argument("--pruner", default=None, choices=PRUNERS,
                   help="on the intermediate evaluations; default: median (none with two objectives: Optuna cannot "
                        "prune a multi-objective trial, so any other is refused there)")
    g.add_argument("--n-startup-trials", type=non_negative_int, default=5,
                   help="random trials before TPE models, and trials the pruner waits for (default 5)")
    g.add_argument("--n-evaluations", type=positive_int, default=5,
                   help="evaluations per trial, evenly over the budget (agent-steps, or --episodes if given); each is "
                        "reported to the pruner, the last is the objective, the best is kept beside it (default 5)")
    g.add_argument("--trial-seeds", type=positive_int, default=None,
                   help="training seeds per trial (--seed, --seed + 1, ...), trained in lockstep; every evaluation "
                        "and the score are their mean (default 1; 2 or more to score a configuration, not a seed)")
    g.add_argument("--min-resource", type=positive_int, default=None,
                   help="the first evaluation at which a trial may be pruned (median: its warm-up; halving, "
                        "hyperband: the smallest rung); default and least: the first at or past a third of the budget")
    g.add_argument("--objectives", default="success",
                   help=f"comma-separated, from: {', '.join(f'{k} ({v})' for k, v in OBJECTIVES.items())}; "
                        "success,completion is the paper's pair, multi-objective with NSGA-II and no pruning "
                        "(completion: mean minutes over the successful tuning episodes, T_max if none) "
                        "(default: %(default)s)")
    g.add_argument("--no-base-trial", action="store_true",
                   help="do not queue the untuned recipe (the --hparams and --set values of the searched parameters) "
                        "as a trial; by default it is queued once, so the study holds the reference its tuned trials "
                        "are compared with")
    g.add_argument("--enqueue", type=yaml_file, default=None, metavar="FILE",
                   help="trials to queue before the sampler's draws (Optuna's enqueue_trial), each once however "
                        "often the study is opened: {trials: [{why: TEXT, from_trial: N, params: {PATH: VALUE}}]}, "
                        "from_trial (optional) a trial of this study whose parameters params change; a parameter "
                        "left out is the sampler's")
    g.add_argument("--search-space", type=yaml_file, default=None,
                   help="search space YAML (default: hparams/search/ALGO.yml)")
    g.add_argument("--retrain-best", type=positive_int, default=None, metavar="K",
                   help="run no trial: retrain the study's K best complete trials and its untuned recipe on "
                        "--retrain-seeds at the study's budget, --n-jobs at a time, into STUDY/retrain/ (resumable)")
    g.add_argument("--report", action="store_true",
                   help="run no trial: write trials.csv, best.yml and the plots of the study as its storage holds it "
                        "now (a study running elsewhere is only read), with the study's own command; with --enqueue, "
                        "queue the file's trials first, for the running workers to take")
    g.add_argument("--retrain-seeds", default="100,101,102",
                   help="comma-separated training seeds for --retrain-best, none a trial's (default: %(default)s)")
    g.add_argument("--study-name", type=name_part, default=None, help="default: ALGO-SCENARIO-LEVEL")
    g.add_argument("--storage", type=storage_url, default=None,
                   help="default: a journal file in the study folder (several workers on one machine); FILE.log: a "
                        "journal file there; postgresql+psycopg2://USER@HOST/DB for workers on many machines (each "
                        "runs the same command); sqlite:///FILE (one worker only)")
    g.add_argument("--heartbeat-interval", type=positive_int, default=60,
                   help="PostgreSQL/MySQL: seconds between a running trial's heartbeats; a trial silent for twice "
                        "that (its worker killed) is failed and retried (default 60)")


def _retrain_seeds(text: str) -> list[int]:
    """``--retrain-seeds``: distinct training seeds, comma-separated; ConfigError naming the flag otherwise."""
    try:
        seeds = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        seeds = []
    if not seeds or len(set(seeds)) != len(seeds) or any(not 0 <= s <= MAX_SEED for s in seeds):
        raise ConfigError(f"--retrain-seeds {text!r}; allowed: distinct integers 0..{MAX_SEED}, comma-separated")
    return seeds


def _train_args(a: argparse.Namespace, **changes):
    from uavsearch.training.experiment import TrainArgs

    fields = dict(algo=a.algo, scenario=a.scenario, level=a.level, timesteps=a.timesteps, episodes=a.episodes,
                  seed=a.seed, log_dir=a.log_dir, hparams=a.hparams, set=tuple(a.set), n_envs=a.n_envs,
                  save_freq=a.save_freq, resume=a.resume, overwrite=a.overwrite, device=a.device,
                  progress=not a.no_progress,
                  run_dir=a.run_dir, eval_freq=a.eval_freq, eval_episodes=a.eval_episodes or 20)
    return TrainArgs(**{**fields, **changes})


def study_spec(a: argparse.Namespace, argv: list[str]):
    """The checked :class:`uavsearch.training.tune.study.StudySpec` of ``train.py --optimize ...`` (ConfigError otherwise):
    objectives, hparams, the search space at every range end and choice, and the study's flags."""
    from uavsearch.training.hparams import load_hparams
    from uavsearch.training.tune import OBJECTIVES, TUNE_SEED
    from uavsearch.training.tune.objective import TrialSetup
    from uavsearch.training.tune.space import base_values, check_values, load_queue, load_space
    from uavsearch.training.tune.study import StudySpec, check_spec

    objectives = tuple(_parse_list(a.objectives))
    if not objectives or any(o not in OBJECTIVES for o in objectives) or len(set(objectives)) != len(objectives):
        raise ConfigError(f"--objectives {a.objectives!r}; allowed: distinct names from {', '.join(OBJECTIVES)}")
    multi = len(objectives) > 1
    episodes = a.eval_episodes or TUNE_EPISODES
    try:  # trials choose: they are scored on tuning episodes only, never on the confirmation block
        check_inside("tuning", TUNE_SEED, episodes, "--eval-episodes")
    except ValueError as err:
        raise ConfigError(str(err)) from None
    args = _train_args(a, progress=False, eval_episodes=episodes)
    name = a.study_name or f"{a.algo}-{Path(str(a.scenario)).stem}-{a.level}"
    base = load_scenario(a.scenario, a.level)
    user = parse_assignments(a.set)

    def build(overrides: dict):  # the config (and scenario) a trial with these values would train
        cfg = load_hparams(a.algo, base.name, a.hparams, merge(user, overrides))
        return load_scenario(base, a.level, **cfg.env_kwargs) if cfg.env_kwargs else base

    space = load_space(a.algo, a.search_space)
    check_values(space, build)
    base_trial, outside = {}, []
    if not a.no_base_trial and (a.sampler or "tpe") != "grid":  # a grid runs its own points only
        base_trial, outside = base_values(space, to_dict(load_hparams(a.algo, base.name, a.hparams, user)),
                                          to_dict(build({})))
    setup = TrialSetup(train=args, space=space, trials_dir=str(Path(a.log_dir) / "optuna" / name / "trials"),
                       n_evaluations=a.n_evaluations, eval_episodes=episodes, objectives=objectives,
                       trial_seeds=a.trial_seeds or 1)
    spec = StudySpec(setup=setup, study_name=name, study_dir=str(Path(a.log_dir) / "optuna" / name),
                     storage=a.storage, n_trials=a.n_trials, max_total_trials=a.max_total_trials, n_jobs=a.n_jobs,
                     sampler=a.sampler or ("nsgaii" if multi else "tpe"),
                     pruner=a.pruner or ("none" if multi else "median"), n_startup_trials=a.n_startup_trials,
                     min_resource=a.min_resource,
                     heartbeat_interval=a.heartbeat_interval, threads=a.threads, seed=a.seed,
                     command=" ".join(shlex.quote(x) for x in ["python", "train.py", *argv]),
                     base_trial=base_trial, base_trial_outside=tuple(outside),
                     queue=load_queue(a.enqueue, space) if a.enqueue else (), queue_source=a.enqueue or "")
    check_spec(spec)
    from uavsearch.training.experiment import prepare

    prepare(args)  # what every trial trains, besides the search space's values (device, combinations ...)
    return spec


def training_summary(run_dir: Path, seconds: float, start: int = 0, last: int = 100) -> str:
    """One line on what a finished run did: its agent-steps, the minutes this call took and its agent-steps per
    second (those past ``start``, where a resumed run began), and its training success over its last ``last`` team
    episodes (``monitor.csv``)."""
    import csv

    from uavsearch.training.checkpoints import final_progress

    steps, episodes = final_progress(run_dir) or (0, 0)
    success = []
    for monitor in sorted(Path(run_dir).glob("*monitor.csv")):
        with open(monitor, newline="") as fh:
            next(fh, None)  # SB3's '#{...}' header line
            success += [r.get("success") == "True" for r in csv.DictReader(fh)]
    tail = success[-last:]
    rate = f"{100 * sum(tail) / len(tail):.1f}% over its last {len(tail)}" if tail else "no team episode logged"
    return (f"trained {steps:,} agent-steps ({episodes:,} team episodes), {steps - start:,} of them in "
            f"{seconds / 60:.1f} min, {(steps - start) / max(seconds, 1e-9):,.0f} agent-steps/s; training success "
            f"{rate} team episodes")


def train_main(argv: list[str]) -> int:
    job = prepare_train(argv)
    return job if isinstance(job, int) else job()


def _saved_defaults(p: argparse.ArgumentParser, saved: dict, where: str) -> dict:
    """A resumed run's saved arguments, each checked by its flag's own type: a config.yml edited by hand cannot
    smuggle a value past the command line's checks."""
    out = {}
    for action in p._actions:  # argparse keeps no public list of its arguments
        if action.dest not in saved or saved[action.dest] is None:
            continue
        value = saved[action.dest]
        if isinstance(action, argparse._AppendAction):  # --set: checked as a list by saved_train_args
            out[action.dest] = value
            continue
        if isinstance(value, bool) or not isinstance(value, (str, int)):
            raise ConfigError(f"{where}: args.{action.dest} = {value!r}; allowed: what train.py writes there")
        try:
            out[action.dest] = action.type(str(value)) if action.type is not None else str(value)
        except argparse.ArgumentTypeError as err:
            raise ConfigError(f"{where}: args.{action.dest} = {value!r}: {err}") from None
        if action.choices is not None and out[action.dest] not in action.choices:
            raise ConfigError(f"{where}: args.{action.dest} = {value!r}; allowed: {', '.join(action.choices)}")
    return out


def prepare_train(argv: list[str]) -> Job | int:
    """Check ``train.py``'s command line (with ``--resume``, the run's saved arguments too; with ``--optimize``, the
    study) and write nothing: exit status 2 after a one-line error, or the job that trains (or tunes)."""
    p = train_parser()
    a = p.parse_args(argv)
    try:
        if a.resume:  # the run's own arguments are the defaults: `train.py --resume RUN` is the same run, continued
            from uavsearch.training.checkpoints import saved_train_args

            p.set_defaults(**_saved_defaults(p, saved_train_args(a.resume), f"--resume {a.resume!r}: config.yml"))
            a = p.parse_args(argv)
        optimize_only = [f for f in ("n_trials", "max_total_trials", "search_space", "study_name", "storage",
                                     "sampler", "pruner", "trial_seeds", "min_resource") if getattr(a, f) is not None]
        if optimize_only and not a.optimize:
            raise ConfigError(f"--{optimize_only[0].replace('_', '-')} needs --optimize")
        for flag in ("retrain_best", "report"):
            if getattr(a, flag) not in (None, False) and not a.optimize:
                raise ConfigError(f"--{flag.replace('_', '-')} needs --optimize (the study's own command)")
        if a.report and a.retrain_best is not None:
            raise ConfigError("--report with --retrain-best; allowed: one of them (each runs no trial)")
        if a.optimize:
            spec = study_spec(a, argv)
            if a.retrain_best is not None:
                seeds = _retrain_seeds(a.retrain_seeds)
        else:
            from uavsearch.training.experiment import prepare

            plan = prepare(_train_args(a))
    except (ConfigError, OSError) as err:  # OSError: a path the system refuses (a name too long, say)
        return fail("train.py", err)

    def job() -> int:
        import torch

        from uavsearch.training.experiment import run
        from uavsearch.training.tune.study import optimize

        torch.set_num_threads(a.threads)
        started = time.monotonic()
        where = spec.study_dir if a.optimize else plan.run_dir
        try:
            with sigterm_as_interrupt():  # a kill saves a checkpoint as Ctrl-C does
                if a.optimize and a.retrain_best is not None:
                    from uavsearch.training.tune.retrain import retrain

                    out = retrain(spec, a.retrain_best, seeds, progress=not a.no_progress)
                elif a.optimize and a.report:
                    from uavsearch.training.tune.study import report

                    out = report(spec)
                else:
                    out = optimize(spec, progress=not a.no_progress) if a.optimize else run(plan, argv)
        except ConfigError as err:  # found only on the way (a study's storage, a damaged replay buffer, say)
            return fail("train.py", err)
        except KeyboardInterrupt:
            return 130
        except MemoryError:
            return fail("train.py", f"{where}: out of memory (the replay buffer, the networks or the games do not fit "
                                    "in this machine's memory); allowed: a smaller buffer_size, policy.net_arch, "
                                    "n_envs or scenario")
        except OSError as err:
            started_run = not a.optimize and (plan.run_dir / "config.yml").is_file()
            then = f"free some space and continue with --resume {plan.run_dir}" if started_run else \
                "free some space and run it again"
            if (message := no_space(err, where, then)) is None:
                raise
            return fail("train.py", message)
        if not a.optimize:
            start = plan.resume.num_timesteps if getattr(plan.resume, "num_timesteps", None) else 0
            print(training_summary(out, time.monotonic() - started, start))
        print(f"wrote {out}")
        return 0

    return job
