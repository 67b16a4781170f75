"""Choose each run's checkpoint on tuning episodes (:mod:`uavsearch.evaluation.selection`), then play it elsewhere.

    python -m uavsearch.analysis.select_checkpoint RUN [RUN ...] [--episodes 200] [--seed 10000] [--workers 2]
    python evaluate.py --runs RUN ... --load selected --episodes-block table8     # the chosen models, on fresh episodes

Every saved model of every run (its checkpoints and its final model) plays the same tuning episodes ``--seed ..
--seed + --episodes - 1`` (inside 10,000..89,999), on the game the run trained on, in blocks on ``--workers`` processes or a Ray cluster as
``evaluate.py``'s. Each run folder gets ``selection.csv``, ``selection.png`` and ``selected.yml``; the table of all
runs (the chosen model against the final one, paired on the same episodes) is printed and, with ``--out``, written
as ``selection.md`` and ``selection.csv``. A run already chosen on the same episodes and the same saved models is
kept as it is; on other episodes, or since other models were saved, it is refused unless ``--overwrite``.
"""

from __future__ import annotations

import csv
import io
import shlex
import sys
from pathlib import Path

import yaml

from uavsearch import cli
from uavsearch.config import ConfigError
from uavsearch.evaluation import blocks, executors, selection

PROG = "python -m uavsearch.analysis.select_checkpoint"
SUMMARY = ["run", "models", "chosen", "chosen_steps", "chosen_success", "final_success", "chosen_minus_final",
           "ci95_low", "ci95_high", "mcnemar_p", "episodes", "seed"]


def parser():
    p = cli.ArgumentParser(prog=PROG, description="Play every saved model of each run on tuning episodes and keep the "
                                                  "best (selected.yml; evaluate.py --load selected plays it).")
    p.add_argument("runs", nargs="+", metavar="RUN", help="run folders (or folders holding them), as evaluate.py --runs")
    p.add_argument("--episodes", type=cli.positive_int, default=200,
                   help="tuning episodes each model plays (default: %(default)s)")
    p.add_argument("--seed", type=cli.seed_int, default=blocks.BLOCKS["tuning"].start,
                   help="the first episode's seed, inside the tuning block 10,000..89,999 (default: %(default)s)")
    p.add_argument("--workers", type=cli.bounded_int(1, 256), default=1,
                   help="local processes playing blocks of episodes (default: %(default)s)")
    executors.add_arguments(p)
    p.add_argument("--threads", type=cli.threads_int, default=1, help="torch CPU threads (default: %(default)s)")
    p.add_argument("--out", type=cli.output_dir, default=None, help="also write the table of all runs here (selection.md, selection.csv)")
    p.add_argument("--overwrite", action="store_true",
                   help="choose again a run chosen before on other episodes or other saved models")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def _already(run: Path, cands, seed: int, episodes: int) -> bool | None:
    """True: the run was chosen on these episodes among these models (nothing to do); False: never chosen; None:
    chosen otherwise (refused without --overwrite)."""
    path = run / selection.SELECTED
    if not path.is_file():
        return False
    try:
        old = yaml.safe_load(path.read_text()) or {}
        table = list(csv.DictReader(io.StringIO((run / selection.TABLE).read_text())))
    except (OSError, yaml.YAMLError):
        return None
    same = old.get("seed") == seed and old.get("episodes") == episodes and \
        [r.get("model") for r in table] == [c.model for c in cands]
    return True if same else None


def _paired(chosen: list, final: list) -> tuple[float, float, float, float]:
    """(chosen minus final, its 95% interval, McNemar's exact p) on the same episodes."""
    import numpy as np

    from uavsearch.evaluation.stats import mcnemar_exact, paired_bootstrap_diff

    a = np.array([e.success for e in chosen], float)
    b = np.array([e.success for e in final], float)
    low, high = paired_bootstrap_diff(a, b)
    return float(a.mean() - b.mean()), low, high, mcnemar_exact(a, b)


def main(argv: list[str] | None = None) -> int:
    from tqdm.auto import tqdm

    from uavsearch.evaluation import find_runs, trained_scenario
    from uavsearch.evaluation.spread import Row, play_rows
    from uavsearch.training.checkpoints import atomic_write_files

    argv = sys.argv[1:] if argv is None else argv
    args = parser().parse_args(argv)
    command = " ".join(shlex.quote(a) for a in ["python", "-m", "uavsearch.analysis.select_checkpoint", *argv])
    try:
        blocks.check_inside("tuning", args.seed, args.episodes, "--seed/--episodes")
        executors.check_executor(args.executor)
        runs = find_runs(args.runs)
        todo, kept = [], []
        for run in runs:
            cands = selection.candidates(run)
            done = _already(run, cands, args.seed, args.episodes)
            if done is None and not args.overwrite:
                raise ConfigError(f"{run}: {selection.SELECTED} was chosen on other episodes or other saved models; "
                                  "nothing was overwritten (--overwrite chooses again)")
            (kept if done else todo).append((run, cands))
        if args.out and not args.overwrite and (old := [str(Path(args.out) / n) for n in ("selection.md", "selection.csv")
                                                        if (Path(args.out) / n).exists()]):
            raise ConfigError(f"--out: {', '.join(old)} exist; nothing was overwritten (--overwrite replaces them)")
        rows = [Row(sc, sc.level, run=str(run), model=c.model, threads=args.threads)
                for run, cands in todo for sc in [trained_scenario(run)] for c in cands]
    except (ConfigError, ValueError, OSError) as err:
        return cli.fail(PROG, err)
    for run, _ in kept:
        print(f"{run}: chosen before on these episodes and models: {run / selection.SELECTED}")
    played = []
    if rows:
        ex = executors.make_executor(args.executor, args.workers, args.ray_address, processes=True)
        try:
            with cli.sigterm_as_interrupt(), tqdm(total=len(rows) * args.episodes, desc="select", unit="ep",
                                                  disable=args.no_progress) as bar:
                played = play_rows(rows, args.seed, args.episodes, ex, bar)
        except ConfigError as err:
            return cli.fail(PROG, err)
        except KeyboardInterrupt:
            print(f"{PROG}: interrupted: nothing written (every run's files are as they were)", file=sys.stderr)
            return 130
        finally:
            ex.close()
    files, summary, k = {}, [], 0
    for run, cands in todo:
        eps = played[k:k + len(cands)]
        k += len(cands)
        table = selection.table_rows(cands, eps)
        chosen = selection.choose(table)
        final = next((r for r in table if r["model"] == selection.FINAL), None)
        files[run / selection.TABLE] = selection.csv_text(table)
        files[run / selection.SELECTED] = selection.selected_text(chosen, final, args.seed, command)
        files[run / selection.CURVE] = selection.curve_png(table, chosen, str(run))
        line = {"run": str(run), "models": len(cands), "chosen": chosen["model"], "chosen_steps": chosen["num_timesteps"],
                "chosen_success": chosen["success"], "episodes": args.episodes, "seed": args.seed}
        if final is not None:
            at = [r["model"] for r in table]
            diff, low, high, p = _paired(eps[at.index(chosen["model"])], eps[at.index(selection.FINAL)])
            line.update(final_success=final["success"], chosen_minus_final=diff, ci95_low=low, ci95_high=high,
                        mcnemar_p=p)
        summary.append(line)
    md = _markdown(summary)
    if args.out and summary:
        text = io.StringIO(newline="")
        w = csv.DictWriter(text, fieldnames=SUMMARY)
        w.writeheader()
        w.writerows(summary)
        files[Path(args.out) / "selection.md"] = md
        files[Path(args.out) / "selection.csv"] = text.getvalue()
    try:
        atomic_write_files(files)
    except OSError as err:
        return cli.fail(PROG, cli.no_space(err, args.out or runs[0]) or f"cannot write ({err.strerror or err})")
    if summary:
        print(md, end="")
    return 0


def _markdown(summary: list[dict]) -> str:
    def pct(v):
        return "" if v is None else f"{100 * v:.1f}%"

    lines = ["| run | models | chosen (agent-steps) | its success | final's | chosen minus final [95%] | McNemar p |",
             "|---|---|---|---|---|---|---|"]
    for s in summary:
        diff = "" if "chosen_minus_final" not in s else \
            f"{100 * s['chosen_minus_final']:+.1f} [{100 * s['ci95_low']:+.1f}, {100 * s['ci95_high']:+.1f}]"
        p = "" if "mcnemar_p" not in s else f"{s['mcnemar_p']:.2g}"
        lines.append(f"| {s['run']} | {s['models']} | {s['chosen']} ({s['chosen_steps']:,}) | {pct(s['chosen_success'])} "
                     f"| {pct(s.get('final_success'))} | {diff} | {p} |")
    if summary:
        lines += ["", f"On tuning episodes {summary[0]['seed']:,}..{summary[0]['seed'] + summary[0]['episodes'] - 1:,}, "
                      "the episodes that chose: the chosen model's lead here is biased up. Play it on others "
                      "(evaluate.py --load selected)."]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
