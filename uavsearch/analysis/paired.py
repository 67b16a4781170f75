"""Rows of separate ``evaluate.py`` calls compared on their shared episodes: each row against a reference row,
both possibly of several training seeds (the paper's order of learners, MADSAC > MADDPG > SAC > rule, is such a
comparison).

    python -m uavsearch.analysis.paired out/a/episodes.csv out/b/episodes.csv ... --reference madsac [--rows sac,...] --out DIR

Each ``episodes.csv`` (written by every ``evaluate.py`` call) holds one line per row, training seed and episode. A row
is its ``algorithm`` name; a name met in several files must hold the same outcomes there (greedy played twice on the
same episodes does), else it is an error. Every compared row must have played exactly the reference's episodes.

The difference ``mean(row) - mean(reference)`` in success rate (points) gets the wider of two 95% intervals:
the crossed bootstrap over episodes and both rows' seeds (:func:`uavsearch.evaluation.stats.paired_bootstrap_diff`,
the pairing over episodes kept) and the seed term (:func:`seeds_interval`: where both rows have two or more seeds,
Welch's t over the two sets of per-seed rates, ``scipy.stats.ttest_ind(equal_var=False)``, since training seeds of
two learners are independent, not paired; where one has, Student t over its seeds). McNemar's exact p is the median over every pair of seeds (never on
pooled copies of an episode). Writes ``DIR/paired.md`` and ``DIR/paired.csv``; refuses to overwrite them unless
``--overwrite``.

``--matched-seeds``: the rows' training seeds are the reference's, each sharing its randomness with the
reference's run of that seed (one run played two ways; two settings that train the same live policy, as
``actor_average`` does), so the seeds are paired too: the interval is
:func:`~uavsearch.evaluation.stats.matched_seeds_diff` and McNemar's p the median over the matched seeds. A row
whose seeds are not the reference's is refused.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

import numpy as np
from scipy import stats as sps

from uavsearch import cli
from uavsearch.config import ConfigError
from uavsearch.evaluation.stats import (
    matched_seeds_diff, mcnemar_exact, mcnemar_per_seed, paired_bootstrap_diff, rate_interval, t_interval)

COLUMNS = ("row", "seeds", "episodes", "success", "success_ci95_low", "success_ci95_high", "success_ci95_method",
           "reference", "diff", "diff_ci95_low", "diff_ci95_high", "diff_ci95_method", "mcnemar_p",
           "mcnemar_method", "per_seed_success")


def read_rows(paths) -> dict[str, dict[str, dict[int, int]]]:
    """{row: {training seed ("" for a non-learned team): {episode seed: success 0/1}}} from ``episodes.csv`` files;
    ConfigError when a row met twice disagrees, or a file lacks the columns."""
    rows: dict[str, dict[str, dict[int, int]]] = {}
    for path in paths:
        found: dict[str, dict[str, dict[int, int]]] = {}
        with open(path, newline="") as fh:
            reader = csv.DictReader(fh)
            missing = {"algorithm", "seed", "episode_seed", "success"} - set(reader.fieldnames or ())
            if missing:
                raise ConfigError(f"{path}: not an evaluate.py episodes.csv (missing columns {sorted(missing)}); "
                                  "allowed: the episodes.csv that evaluate.py writes")
            for line in reader:
                found.setdefault(line["algorithm"], {}).setdefault(line["seed"], {})[int(line["episode_seed"])] = \
                    int(float(line["success"]))
        for name, seeds in found.items():
            if name in rows and rows[name] != seeds:
                raise ConfigError(f"{path}: row {name!r} differs from the row of that name in an earlier file; "
                                  "allowed: one name per team (rename a row with evaluate.py's LABEL=)")
            rows[name] = seeds
    return rows


def matrix(seeds: dict[str, dict[int, int]], episodes: list[int]) -> np.ndarray:
    """(seeds, episodes) 0/1 outcomes, seeds in sorted order, columns in ``episodes``' order."""
    return np.array([[seeds[s][e] for e in episodes] for s in sorted(seeds)], dtype=float)


def seeds_interval(team: np.ndarray, reference: np.ndarray, confidence: float = 0.95) -> tuple[float, float, str]:
    """The seed term's interval of the difference of mean rates: Welch's t over the two sets of per-seed rates where
    both rows have two or more seeds (independent seeds, not paired), Student t over the one multi-seed side's rates
    minus the other side's rate where only one has; NaN when neither has, or every seed plays at one rate."""
    a, b = team.mean(axis=1), reference.mean(axis=1)
    if len(a) >= 2 and len(b) >= 2 and (a.std() > 0 or b.std() > 0):
        ci = sps.ttest_ind(a, b, equal_var=False).confidence_interval(confidence)
        return float(ci.low), float(ci.high), "welch_t_seeds"
    if len(a) >= 2 and len(b) == 1:
        return (*t_interval(a - b[0], confidence), "t_seeds")
    if len(b) >= 2 and len(a) == 1:
        return (*t_interval(a[0] - b, confidence), "t_seeds")
    return math.nan, math.nan, ""


def _matched(rows: dict, name: str, reference: str) -> bool | None:
    """With ``--matched-seeds``: True where row ``name`` has the reference's training seeds, False where it has
    others, None where either side is a non-learned team (no training seed: compared as without the option)."""
    if name == reference or "" in rows[name] or "" in rows[reference]:
        return None
    return sorted(rows[name]) == sorted(rows[reference])


def compare(rows: dict, reference: str, names: list[str] | None = None, seed: int = 0,
            n_resamples: int = 9999, matched_seeds: bool = False) -> list[dict]:
    """One dict per row (the reference first) with the columns of :data:`COLUMNS` (rates as fractions);
    ``matched_seeds``: each row's seeds paired with the reference's of the same training seed (see the module; a
    non-learned team is compared as without it)."""
    if reference not in rows:
        raise ConfigError(f"--reference {reference!r}: no such row; allowed: {', '.join(rows)}")
    names = [n for n in (names or rows) if n != reference]
    if bad := [n for n in names if n not in rows]:
        raise ConfigError(f"--rows: unknown row(s) {bad}; allowed: {', '.join(rows)}")
    ref_eps = sorted(next(iter(rows[reference].values())))
    for name in [reference, *names]:
        for s, eps in rows[name].items():
            if sorted(eps) != ref_eps:
                raise ConfigError(f"row {name!r} (seed {s or '-'}) played other episodes than the reference "
                                  f"{reference!r} ({len(eps)} vs {len(ref_eps)}); allowed: rows of the same episodes")
        if matched_seeds and _matched(rows, name, reference) is False:
            raise ConfigError(f"--matched-seeds: row {name!r} has training seeds {sorted(rows[name])}, the reference "
                              f"{reference!r} {sorted(rows[reference])}; allowed: the same seeds")
    ref = matrix(rows[reference], ref_eps)
    out = []
    for name in [reference, *names]:
        m = matrix(rows[name], ref_eps)
        low, high, method = rate_interval(m, seed=seed, n_resamples=n_resamples)
        row = {"row": name, "seeds": m.shape[0], "episodes": m.shape[1], "success": m.mean(),
               "success_ci95_low": low, "success_ci95_high": high, "success_ci95_method": method,
               "reference": reference, "per_seed_success": ";".join(f"{v:.4f}" for v in m.mean(axis=1))}
        if name == reference:
            row |= {"diff": 0.0, "diff_ci95_low": 0.0, "diff_ci95_high": 0.0, "diff_ci95_method": "",
                    "mcnemar_p": 1.0, "mcnemar_method": ""}
        elif matched_seeds and _matched(rows, name, reference):  # sorted seeds on both sides: row k is one seed
            low, high, method = matched_seeds_diff(m, ref, seed=seed, n_resamples=n_resamples)
            ps = [mcnemar_exact(a, b) for a, b in zip(m, ref)]
            row |= {"diff": m.mean() - ref.mean(), "diff_ci95_low": low, "diff_ci95_high": high,
                    "diff_ci95_method": method, "mcnemar_p": float(np.median(ps)),
                    "mcnemar_method": "exact" if len(ps) == 1 else "median_over_matched_seeds"}
        else:
            boot = paired_bootstrap_diff(m, ref, n_resamples=n_resamples, seed=seed)
            *seeds_iv, seeds_method = seeds_interval(m, ref)
            wider = not math.isnan(seeds_iv[0]) and seeds_iv[1] - seeds_iv[0] > boot[1] - boot[0]
            ps = mcnemar_per_seed(m, ref)
            low, high = seeds_iv if wider else boot
            row |= {"diff": m.mean() - ref.mean(), "diff_ci95_low": low, "diff_ci95_high": high,
                    "diff_ci95_method": seeds_method if wider else "crossed_bootstrap",
                    "mcnemar_p": float(np.median(ps)), "mcnemar_method": "exact" if len(ps) == 1 else
                    "median_over_seed_pairs"}
        out.append(row)
    return out


def markdown(table: list[dict]) -> str:
    pct = lambda v: f"{100 * v:.1f}"  # noqa: E731
    lines = [f"Each row against {table[0]['reference']} on the same {table[0]['episodes']} episodes (success in %, "
             "differences in points, 95% intervals).", "",
             "| row | seeds | per seed | success [95%] | minus the reference [95%] | McNemar p |", "|---|---|---|---|---|---|"]
    for r in table:
        seeds = " / ".join(pct(float(v)) for v in r["per_seed_success"].split(";"))
        diff = "" if r["row"] == r["reference"] else (
            f"{100 * r['diff']:+.1f} [{100 * r['diff_ci95_low']:+.1f}, {100 * r['diff_ci95_high']:+.1f}] "
            f"({r['diff_ci95_method']})")
        p = "" if r["row"] == r["reference"] else f"{r['mcnemar_p']:.2g} ({r['mcnemar_method']})"
        lines.append(f"| {r['row']} | {r['seeds']} | {seeds} | {pct(r['success'])} [{pct(r['success_ci95_low'])}, "
                     f"{pct(r['success_ci95_high'])}] ({r['success_ci95_method']}) | {diff} | {p} |")
    return "\n".join(lines) + "\n"


def parser() -> argparse.ArgumentParser:
    p = cli.ArgumentParser(prog="python -m uavsearch.analysis.paired",
                           description="Compare rows of separate evaluate.py calls on their shared episodes, each "
                                       "against a reference row (seeds on both sides: the wider of the crossed "
                                       "bootstrap and Welch's t over seeds).")
    p.add_argument("episodes", nargs="+", help="episodes.csv files written by evaluate.py")
    p.add_argument("--reference", required=True, help="the row every other row is compared with")
    p.add_argument("--rows", default=None, help="comma-separated rows to compare (default: all)")
    p.add_argument("--out", type=cli.output_dir, required=True, help="folder for paired.md and paired.csv")
    p.add_argument("--overwrite", action="store_true", help="replace paired.md and paired.csv if they exist")
    p.add_argument("--seed", type=cli.seed_int, default=0, help="bootstrap generator seed (default 0)")
    p.add_argument("--matched-seeds", action="store_true",
                   help="pair each row's training seeds with the reference's of the same seed (runs that share "
                        "their randomness, e.g. one run played two ways); refused where the seeds differ")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    prog = "python -m uavsearch.analysis.paired"
    out = Path(args.out)
    targets = [out / "paired.md", out / "paired.csv"]
    if not args.overwrite and (existing := [str(t) for t in targets if t.exists()]):
        return cli.fail(prog, f"--out: {', '.join(existing)} exist; nothing was overwritten (--overwrite replaces them)")
    try:
        for path in args.episodes:
            if not Path(path).is_file():
                raise ConfigError(f"episodes: {path} is not a file; allowed: the episodes.csv that evaluate.py writes")
        names = None if args.rows is None else [s.strip() for s in args.rows.split(",") if s.strip()]
        table = compare(read_rows(args.episodes), args.reference, names, seed=args.seed,
                        matched_seeds=args.matched_seeds)
    except ConfigError as err:
        return cli.fail(prog, err)
    out.mkdir(parents=True, exist_ok=True)
    text = markdown(table)
    with open(targets[1], "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(table)
    targets[0].write_text(text)
    print(text, end="")
    print(f"wrote {targets[0]} and {targets[1]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
