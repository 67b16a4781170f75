"""Run teams on a scenario and make the paper's table (Table 8): detection success rate and completion time.

Rates are fractions in [0, 1]; detection_rate is the fraction of episodes whose mode goal is met within T_max
(localized; neutralized in countermeasures); completion_min is over successful episodes. Every team plays the same
evaluation episodes (seeds SEED .. SEED + K - 1) and a trained algorithm plays them once per training seed, so its
K episodes x S seeds are not S x K independent episodes: the primary interval of a row with several seeds is the
Student t interval over its seeds' values, and the pooled Wilson interval is kept as a secondary column. (The t
interval does not count the shared episodes' own sampling error: when the seeds agree it is too narrow; see
docs/evaluation_statistics.md.)

Columns of ``table.csv`` / ``table.md`` (:data:`COLUMNS`):

- ``algorithm, scenario, level, seeds, episodes`` (``episodes`` counts all seeds' episodes);
- ``detection_rate`` (over all episodes), ``detection_rate_ci95_low``, ``detection_rate_ci95_high``: its primary
  95% interval, of the kind ``ci95_method`` names: ``wilson`` (one seed: Wilson over the episodes) or ``t_seeds``
  (several seeds: Student t over the per-seed rates, clipped to [0, 1]);
- ``detection_rate_wilson_low``, ``detection_rate_wilson_high``: Wilson over all episodes pooled (for one seed, the
  primary interval again; for several, too narrow, shown for comparison);
- ``completion_min_mean``, ``completion_min_ci95`` (minutes; Student t half-width: one seed, the mean and interval
  over its successful episodes; several seeds, the mean of the seeds' means and t over them);
- ``neutralization_rate``, ``neutralization_rate_ci95_low``, ``neutralization_rate_ci95_high`` (as detection);
- ``reference, diff_vs_reference, diff_ci95_low, diff_ci95_high, mcnemar_p``: with a reference team, the difference
  in detection rate to it on the same episodes, its 95% paired bootstrap interval over episodes and seeds
  (:func:`uavsearch.evaluation.stats.paired_bootstrap_diff`) and McNemar's exact p-value
  (:func:`uavsearch.evaluation.stats.mcnemar_exact`); the reference's own row reads 0, 0, 0, 1; empty without a reference.

``episodes.csv`` (:func:`write_episodes`) keeps every episode's outcome, for pairing rows of different calls.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from uavsearch.evaluation.play import Episode
from uavsearch.evaluation.stats import mcnemar_exact, paired_bootstrap_diff, t_halfwidth, t_interval, wilson_interval

COLUMNS = ["algorithm", "scenario", "level", "seeds", "episodes",
           "detection_rate", "detection_rate_ci95_low", "detection_rate_ci95_high", "ci95_method",
           "detection_rate_wilson_low", "detection_rate_wilson_high", "completion_min_mean", "completion_min_ci95",
           "neutralization_rate", "neutralization_rate_ci95_low", "neutralization_rate_ci95_high",
           "reference", "diff_vs_reference", "diff_ci95_low", "diff_ci95_high", "mcnemar_p"]
REFERENCE_COLUMNS = COLUMNS[-5:]


def outcome_matrix(runs: dict, field: str = "success") -> tuple[list[int], np.ndarray]:
    """The episodes of each seed (``runs``: seed key -> episodes) as a (seeds, episodes) 0/1 matrix of ``field``,
    its columns in the order of the episode seeds (returned too), so that column k of two teams' matrices is the
    same episode. Every seed must have played the same episode seeds, once each."""
    keys = list(runs)
    seeds = sorted(e.seed for e in runs[keys[0]])
    for key in keys:
        got = [e.seed for e in runs[key]]
        if len(set(got)) != len(got) or sorted(got) != seeds:
            raise ValueError(f"run {key}: its episode seeds {sorted(got)[:5]}... differ from {seeds[:5]}...: "
                             f"the episodes cannot be paired")
    m = np.array([[float(getattr(e, field)) for e in sorted(runs[key], key=lambda e: e.seed)] for key in keys])
    return seeds, m


def _rate_interval(m: np.ndarray) -> tuple[float, float]:
    """Primary 95% interval of the rate of a (seeds, episodes) 0/1 matrix: Wilson for one seed, else Student t
    over the seeds' rates (clipped to [0, 1], where a rate lies)."""
    if m.shape[0] == 1:
        return wilson_interval(int(m.sum()), m.shape[1])
    low, high = t_interval(m.mean(axis=1))
    return max(0.0, low), min(1.0, high)


def _completion_times(eps: list[Episode]) -> list[float]:
    return [e.completion_min for e in eps if e.success and not math.isnan(e.completion_min)]


def summarize(algorithm: str, scenario: str, level: int, runs: dict[int, list[Episode]]) -> dict:
    """One table row (:data:`COLUMNS`) from the episodes of each seed (``runs``: seed key -> episodes, each seed on
    the same episode seeds); the reference columns are left empty (:func:`compare_to_reference` fills them)."""
    _, succ = outcome_matrix(runs, "success")
    _, neut = outcome_matrix(runs, "neutralized")
    if len(runs) == 1:
        times = _completion_times(next(iter(runs.values())))
    else:  # one mean per seed (a seed with no success has none)
        times = [float(np.mean(t)) for t in map(_completion_times, runs.values()) if t]
    low, high = _rate_interval(succ)
    w_low, w_high = wilson_interval(int(succ.sum()), succ.size)
    n_low, n_high = _rate_interval(neut)
    row = {
        "algorithm": algorithm, "scenario": scenario, "level": level, "seeds": len(runs), "episodes": succ.size,
        "detection_rate": float(succ.mean()), "detection_rate_ci95_low": low, "detection_rate_ci95_high": high,
        "ci95_method": "wilson" if len(runs) == 1 else "t_seeds",
        "detection_rate_wilson_low": w_low, "detection_rate_wilson_high": w_high,
        "completion_min_mean": float(np.mean(times)) if times else math.nan, "completion_min_ci95": t_halfwidth(times),
        "neutralization_rate": float(neut.mean()), "neutralization_rate_ci95_low": n_low,
        "neutralization_rate_ci95_high": n_high,
    }
    return row | dict.fromkeys(REFERENCE_COLUMNS)


def paired_difference(team: dict, reference: dict, seed: int = 0, n_resamples: int = 9999) -> dict:
    """``diff_vs_reference, diff_ci95_low, diff_ci95_high, mcnemar_p`` of a team's episodes against a reference's
    (each: seed key -> episodes), paired by episode seed: the difference in success rate, its paired bootstrap
    interval over episodes and seeds, and McNemar's exact p-value (:mod:`uavsearch.evaluation.stats`)."""
    eps_t, t = outcome_matrix(team)
    eps_r, r = outcome_matrix(reference)
    if eps_t != eps_r:
        raise ValueError(f"the team and the reference played different episodes ({eps_t[:3]}... vs {eps_r[:3]}...)")
    low, high = (paired_bootstrap_diff(t, r, n_resamples=n_resamples, seed=seed) if len(eps_t) >= 2
                 else (math.nan, math.nan))
    return {"diff_vs_reference": float(t.mean() - r.mean()), "diff_ci95_low": low, "diff_ci95_high": high,
            "mcnemar_p": mcnemar_exact(t, r)}


def compare_to_reference(rows: list[dict], episodes: dict[str, dict], reference: str, seed: int = 0) -> None:
    """Fill the reference columns of every row (``episodes``: row name -> its ``runs`` as given to
    :func:`summarize`) against the row named ``reference``; the reference's own row reads 0, 0, 0, 1."""
    if reference not in episodes:
        raise ValueError(f"--reference: unknown team {reference!r}; allowed: {', '.join(episodes)}")
    for row in rows:
        name = row["algorithm"]
        row["reference"] = reference
        if name == reference:
            row.update(diff_vs_reference=0.0, diff_ci95_low=0.0, diff_ci95_high=0.0, mcnemar_p=1.0)
        else:
            row.update(paired_difference(episodes[name], episodes[reference], seed))


SEED_COLUMNS = ["algorithm", "seed", "run", "episodes", "detection_rate", "detection_rate_ci95_low",
                "detection_rate_ci95_high", "completion_min_mean", *REFERENCE_COLUMNS]


def seed_rows(algorithm: str, runs: dict, reference: dict | None = None, reference_name: str = "",
              seed: int = 0) -> list[dict]:
    """One row per trained run (``runs``: (seed, run folder) -> episodes) with its Wilson interval, then, for two
    runs or more, a row ``seed = "mean"`` whose rate is the mean of the runs' rates with the Student t interval over
    them: the spread between seeds that the pooled Wilson interval leaves out.

    With ``reference`` (its seed key -> episodes), each run's row also holds its own paired difference to it
    (:func:`paired_difference`: a bootstrap over episodes only, and McNemar over independent episodes), and the
    mean row the mean difference with the Student t interval over the runs' differences."""
    rows = []
    for (train_seed, run), eps in runs.items():
        times = _completion_times(eps)
        succ = sum(e.success for e in eps)
        low, high = wilson_interval(succ, len(eps))
        row = {"algorithm": algorithm, "seed": train_seed, "run": run, "episodes": len(eps),
               "detection_rate": succ / len(eps), "detection_rate_ci95_low": low, "detection_rate_ci95_high": high,
               "completion_min_mean": float(np.mean(times)) if times else math.nan} | dict.fromkeys(REFERENCE_COLUMNS)
        if reference is not None:
            row |= {"reference": reference_name} | paired_difference({train_seed: eps}, reference, seed)
        rows.append(row)
    if len(rows) < 2:  # one seed: no spread to report
        return rows
    rates = [r["detection_rate"] for r in rows]
    times = [r["completion_min_mean"] for r in rows if not math.isnan(r["completion_min_mean"])]
    low, high = t_interval(rates)
    mean = {"algorithm": algorithm, "seed": "mean", "run": "t interval over the seeds",
            "episodes": sum(r["episodes"] for r in rows), "detection_rate": float(np.mean(rates)),
            "detection_rate_ci95_low": max(0.0, low), "detection_rate_ci95_high": min(1.0, high),
            "completion_min_mean": float(np.mean(times)) if times else math.nan} | dict.fromkeys(REFERENCE_COLUMNS)
    if reference is not None:
        diffs = [r["diff_vs_reference"] for r in rows]
        d_low, d_high = t_interval(diffs)
        mean |= {"reference": reference_name, "diff_vs_reference": float(np.mean(diffs)), "diff_ci95_low": d_low,
                 "diff_ci95_high": d_high, "mcnemar_p": None}
    return rows + [mean]


def _fmt(v, column: str = "") -> str:
    if v is None:  # a column that does not apply to this row (e.g. no reference)
        return ""
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        return f"{v:.4g}" if column == "mcnemar_p" else f"{v:.4f}"  # p-values span decades
    return str(v)


def write_table(rows: list[dict], out_dir: str | Path, columns: list[str] = COLUMNS,
                stem: str = "table") -> tuple[Path, Path]:
    """Write ``<stem>.csv`` and ``<stem>.md`` (``columns`` of ``rows``) into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    csv_path, md_path = out / f"{stem}.csv", out / f"{stem}.md"
    cells = [[_fmt(r[k], k) for k in columns] for r in rows]
    with open(csv_path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        w.writerows(cells)
    if columns is COLUMNS:  # the team table: readable, intervals as [low, high] (the CSV keeps every column)
        header, cells = _readable(rows)
    else:
        header = columns
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(c) + " |" for c in cells]
    md_path.write_text("\n".join(lines) + "\n")
    return csv_path, md_path


EPISODE_COLUMNS = ["algorithm", "run", "seed", "episode_seed", "success", "detected", "localized", "neutralized",
                   "completion_min", "first_detection_min", "team_return", "steps"]


def write_episodes(episodes: dict[str, dict], out_dir: str | Path) -> Path:
    """Write ``episodes.csv``: one line per row, training seed and episode (:data:`EPISODE_COLUMNS`; ``seed`` and
    ``run`` are empty for a non-learned team), so that rows of different calls on the same episode seeds can be
    paired afterwards. ``episodes``: row name -> {seed key: episodes}, the seed key ``(seed, run)`` for a trained run."""
    path = Path(out_dir) / "episodes.csv"
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(EPISODE_COLUMNS)
        for name, per_seed in episodes.items():
            for key, eps in per_seed.items():
                seed, run = key if isinstance(key, tuple) else ("", "")
                for e in eps:
                    w.writerow([name, run, seed, e.seed, int(e.success), int(e.detected), int(e.localized),
                                int(e.neutralized), _fmt(e.completion_min), _fmt(e.first_detection_min),
                                _fmt(float(e.team_return)), e.steps])
    return path


def _readable(rows: list[dict]) -> tuple[list[str], list[list[str]]]:
    """The team table's Markdown: success with its primary 95% interval (t over training seeds, or Wilson), the
    completion time, and the paired difference to the reference with its interval and McNemar's p."""
    ref = next((r["reference"] for r in rows if r.get("reference")), "")
    header = ["team", "scenario", "level", "seeds x episodes", "success [95%]", "interval", "completion (min)",
              "neutralized [95%]"] + ([f"vs {ref} [95%]", "McNemar p"] if ref else [])
    cells = []
    for r in rows:
        n = int(r["seeds"])
        row = [str(r["algorithm"]), str(r["scenario"]), str(r["level"]), f"{n} x {int(r['episodes']) // max(n, 1)}",
               f"{100 * r['detection_rate']:.1f}% {_pct_interval(r['detection_rate_ci95_low'], r['detection_rate_ci95_high'])}",
               "t over seeds" if r["ci95_method"] == "t_seeds" else "Wilson",
               f"{r['completion_min_mean']:.1f} +- {r['completion_min_ci95']:.1f}",
               f"{100 * r['neutralization_rate']:.1f}% "
               f"{_pct_interval(r['neutralization_rate_ci95_low'], r['neutralization_rate_ci95_high'])}"]
        if ref:
            row += [f"{100 * r['diff_vs_reference']:+.1f} {_pct_interval(r['diff_ci95_low'], r['diff_ci95_high'])}",
                    f"{r['mcnemar_p']:.3g}"] if r.get("reference") else ["", ""]
        cells.append(row)
    return header, cells


def _pct_interval(low: float, high: float) -> str:
    return f"[{100 * low:.1f}, {100 * high:.1f}]"


def format_summary(rows: list[dict]) -> str:
    """A short human-readable form of the table: rates in percent with their primary 95% interval as [low, high],
    times in minutes with their Student t half-width, and the paired difference to the reference when there is one."""
    out = []
    for r in rows:
        line = (f"{r['algorithm']:>8}: success {100 * r['detection_rate']:5.1f}% "
                f"{_pct_interval(r['detection_rate_ci95_low'], r['detection_rate_ci95_high'])} ({r['ci95_method']})"
                f" | completion {r['completion_min_mean']:5.2f} +- {r['completion_min_ci95']:4.2f} min"
                f" | neutralized {100 * r['neutralization_rate']:5.1f}% ({r['episodes']} episodes, {r['seeds']} seeds)")
        if r["reference"] and r["algorithm"] != r["reference"]:
            line += (f" | vs {r['reference']} {100 * r['diff_vs_reference']:+.1f} points "
                     f"{_pct_interval(r['diff_ci95_low'], r['diff_ci95_high'])}, McNemar p {r['mcnemar_p']:.3g}")
        out.append(line)
    return "\n".join(out)
