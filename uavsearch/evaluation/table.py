"""Run teams on a scenario and make the paper's table (Table 8): detection success rate and completion time.

Rates are fractions in [0, 1]; detection_rate is the fraction of episodes whose mode goal is met within T_max
(localized; neutralized in countermeasures); completion_min is over successful episodes. Every team plays the same
evaluation episodes (seeds SEED .. SEED + K - 1) and a trained algorithm plays them once per training seed, so its
K episodes x S seeds are not S x K independent episodes. The primary interval of a row with several seeds is the
wider of the Student t interval over its seeds' values and the crossed bootstrap over seeds and episodes: t alone
leaves out the shared episodes' own sampling error, and is of zero width when the seeds play alike. The pooled
Wilson interval is kept as a secondary column (too narrow for several seeds). See docs/evaluation_statistics.md.

Columns of ``table.csv`` / ``table.md`` (:data:`COLUMNS`):

- ``algorithm, scenario, level, seeds, episodes`` (``episodes`` counts all seeds' episodes);
- ``detection_rate`` (over all episodes), ``detection_rate_ci95_low``, ``detection_rate_ci95_high``: its primary
  95% interval, of the kind ``ci95_method`` names: ``wilson`` (one seed: Wilson over the episodes); for several
  seeds ``t_seeds`` (Student t over the per-seed rates, clipped to [0, 1]) or ``crossed_bootstrap`` (episodes and
  seeds resampled independently), whichever is wider (:func:`uavsearch.evaluation.stats.rate_interval`);
- ``detection_rate_wilson_low``, ``detection_rate_wilson_high``: Wilson over all episodes pooled (for one seed, the
  primary interval again; for several, too narrow, shown for comparison);
- ``completion_min_mean``, ``completion_min_ci95`` (minutes; Student t half-width: one seed, the mean and interval
  over its successful episodes; several seeds, the mean of the seeds' means and t over them);
- ``neutralization_rate``, ``neutralization_rate_ci95_low``, ``neutralization_rate_ci95_high`` (as detection);
- ``reference, diff_vs_reference, diff_ci95_low, diff_ci95_high, diff_ci95_method, mcnemar_p, mcnemar_method``:
  with a reference team, the difference in detection rate to it on the same episodes, its 95% interval
  (:func:`uavsearch.evaluation.stats.diff_interval`: the paired bootstrap over episodes and seeds, or Student t over
  the team's seeds where that is wider; the method named) and McNemar's exact p-value
  (:func:`uavsearch.evaluation.stats.mcnemar_exact`: ``exact`` with one seed a side, ``median_over_seeds`` the
  median of each pair of seeds' p-values); the reference's own row reads 0, 0, 0, 1; empty without a reference.

``episodes.csv`` (:func:`write_episodes`) keeps every episode's outcome, for pairing rows of different calls.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from uavsearch.evaluation.play import Episode
from uavsearch.evaluation.stats import diff_interval, mcnemar_per_seed, rate_interval, t_halfwidth, wilson_interval

COLUMNS = ["algorithm", "scenario", "level", "seeds", "episodes",
           "detection_rate", "detection_rate_ci95_low", "detection_rate_ci95_high", "ci95_method",
           "detection_rate_wilson_low", "detection_rate_wilson_high", "completion_min_mean", "completion_min_ci95",
           "neutralization_rate", "neutralization_rate_ci95_low", "neutralization_rate_ci95_high",
           "reference", "diff_vs_reference", "diff_ci95_low", "diff_ci95_high", "diff_ci95_method", "mcnemar_p",
           "mcnemar_method"]
REFERENCE_COLUMNS = COLUMNS[COLUMNS.index("reference"):]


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
    low, high, method = rate_interval(succ)
    w_low, w_high = wilson_interval(int(succ.sum()), succ.size)
    n_low, n_high, _ = rate_interval(neut)
    row = {
        "algorithm": algorithm, "scenario": scenario, "level": level, "seeds": len(runs), "episodes": succ.size,
        "detection_rate": float(succ.mean()), "detection_rate_ci95_low": low, "detection_rate_ci95_high": high,
        "ci95_method": method,
        "detection_rate_wilson_low": w_low, "detection_rate_wilson_high": w_high,
        "completion_min_mean": float(np.mean(times)) if times else math.nan, "completion_min_ci95": t_halfwidth(times),
        "neutralization_rate": float(neut.mean()), "neutralization_rate_ci95_low": n_low,
        "neutralization_rate_ci95_high": n_high,
    }
    return row | dict.fromkeys(REFERENCE_COLUMNS)


def paired_difference(team: dict, reference: dict, seed: int = 0, n_resamples: int = 9999) -> dict:
    """``diff_vs_reference, diff_ci95_low, diff_ci95_high, diff_ci95_method, mcnemar_p, mcnemar_method`` of a team's
    episodes against a reference's (each: seed key -> episodes), paired by episode seed: the difference in success
    rate, its primary interval (:func:`uavsearch.evaluation.stats.diff_interval`: the crossed bootstrap over episodes
    and seeds, or Student t over the team's seeds where wider) and McNemar's exact p-value, per pair of seeds
    (``exact`` for one seed a side, else ``median_over_seeds``: the median of the pairs' p-values; never a test on
    concatenated copies of one episode)."""
    eps_t, t = outcome_matrix(team)
    eps_r, r = outcome_matrix(reference)
    if eps_t != eps_r:
        raise ValueError(f"the team and the reference played different episodes ({eps_t[:3]}... vs {eps_r[:3]}...)")
    low, high, method = diff_interval(t, r, seed=seed, n_resamples=n_resamples)
    ps = mcnemar_per_seed(t, r)
    return {"diff_vs_reference": float(t.mean() - r.mean()), "diff_ci95_low": low, "diff_ci95_high": high,
            "diff_ci95_method": method, "mcnemar_p": float(np.median(ps)),
            "mcnemar_method": "exact" if len(ps) == 1 else "median_over_seeds"}


def compare_to_reference(rows: list[dict], episodes: dict[str, dict], reference: str, seed: int = 0) -> None:
    """Fill the reference columns of every row (``episodes``: row name -> its ``runs`` as given to
    :func:`summarize`) against the row named ``reference``; the reference's own row reads 0, 0, 0, 1."""
    if reference not in episodes:
        raise ValueError(f"--reference: unknown team {reference!r}; allowed: {', '.join(episodes)}")
    for row in rows:
        name = row["algorithm"]
        row["reference"] = reference
        if name == reference:
            row.update(diff_vs_reference=0.0, diff_ci95_low=0.0, diff_ci95_high=0.0, diff_ci95_method="",
                       mcnemar_p=1.0, mcnemar_method="")
        else:
            row.update(paired_difference(episodes[name], episodes[reference], seed))


SEED_COLUMNS = ["algorithm", "seed", "run", "episodes", "detection_rate", "detection_rate_ci95_low",
                "detection_rate_ci95_high", "completion_min_mean", *REFERENCE_COLUMNS]


def seed_rows(algorithm: str, runs: dict, reference: dict | None = None, reference_name: str = "",
              seed: int = 0) -> list[dict]:
    """One row per trained run (``runs``: (seed, run folder) -> episodes) with its Wilson interval, then, for two
    runs or more, a row ``seed = "mean"`` with the row's primary interval (:func:`uavsearch.evaluation.stats.
    rate_interval`: the wider of Student t over the seeds and the crossed bootstrap; its ``run`` names which).

    With ``reference`` (its seed key -> episodes), each run's row also holds its own paired difference to it
    (:func:`paired_difference`: a bootstrap over episodes only, and McNemar over independent episodes), and the
    mean row the difference of all seeds with its primary interval and the median of the seeds' McNemar p."""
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
    _, succ = outcome_matrix(runs)
    low, high, method = rate_interval(succ)
    times = [r["completion_min_mean"] for r in rows if not math.isnan(r["completion_min_mean"])]
    mean = {"algorithm": algorithm, "seed": "mean", "run": f"all seeds ({method})",
            "episodes": sum(r["episodes"] for r in rows), "detection_rate": float(succ.mean()),
            "detection_rate_ci95_low": low, "detection_rate_ci95_high": high,
            "completion_min_mean": float(np.mean(times)) if times else math.nan} | dict.fromkeys(REFERENCE_COLUMNS)
    if reference is not None:
        mean |= {"reference": reference_name} | paired_difference(runs, reference, seed)
    return rows + [mean]


def _fmt(v, column: str = "") -> str:
    if v is None:  # a column that does not apply to this row (e.g. no reference)
        return ""
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        return f"{v:.4g}" if column == "mcnemar_p" else f"{v:.4f}"  # p-values span decades
    return str(v)


def table_files(rows: list[dict], out_dir: str | Path, columns: list[str] = COLUMNS,
                stem: str = "table") -> dict[Path, str]:
    """``<stem>.csv`` and ``<stem>.md`` (``columns`` of ``rows``) in ``out_dir``: {path: text}, written by
    :func:`write_table` (or with the other outputs of a call, all at once)."""
    out = Path(out_dir)
    cells = [[_fmt(r[k], k) for k in columns] for r in rows]
    text = io.StringIO(newline="")
    w = csv.writer(text)
    w.writerow(columns)
    w.writerows(cells)
    if columns is COLUMNS:  # the team table: readable, intervals as [low, high] (the CSV keeps every column)
        header, cells = _readable(rows)
    else:
        header = columns
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(c) + " |" for c in cells]
    return {out / f"{stem}.csv": text.getvalue(), out / f"{stem}.md": "\n".join(lines) + "\n"}


def write_table(rows: list[dict], out_dir: str | Path, columns: list[str] = COLUMNS,
                stem: str = "table") -> tuple[Path, Path]:
    """Write ``<stem>.csv`` and ``<stem>.md`` (``columns`` of ``rows``) into ``out_dir``, both or neither (a full disk
    leaves the old ones); returns their paths."""
    from uavsearch.training.checkpoints import atomic_write_files

    files = table_files(rows, out_dir, columns, stem)
    atomic_write_files(files)
    csv_path, md_path = files
    return csv_path, md_path


EPISODE_COLUMNS = ["algorithm", "run", "seed", "episode_seed", "success", "detected", "localized", "neutralized",
                   "completion_min", "first_detection_min", "team_return", "steps"]


def episodes_file(episodes: dict[str, dict], out_dir: str | Path) -> dict[Path, str]:
    """``episodes.csv`` in ``out_dir``: {path: text} (:func:`write_episodes`)."""
    text = io.StringIO(newline="")
    w = csv.writer(text)
    w.writerow(EPISODE_COLUMNS)
    for name, per_seed in episodes.items():
        for key, eps in per_seed.items():
            seed, run = key if isinstance(key, tuple) else ("", "")
            for e in eps:
                w.writerow([name, run, seed, e.seed, int(e.success), int(e.detected), int(e.localized),
                            int(e.neutralized), _fmt(e.completion_min), _fmt(e.first_detection_min),
                            _fmt(float(e.team_return)), e.steps])
    return {Path(out_dir) / "episodes.csv": text.getvalue()}


def write_episodes(episodes: dict[str, dict], out_dir: str | Path) -> Path:
    """Write ``episodes.csv`` (atomically): one line per row, training seed and episode (:data:`EPISODE_COLUMNS`;
    ``seed`` and ``run`` are empty for a non-learned team), so that rows of different calls on the same episode seeds
    can be paired afterwards. ``episodes``: row name -> {seed key: episodes}, the seed key ``(seed, run)`` for a
    trained run."""
    from uavsearch.training.checkpoints import atomic_write_files

    files = episodes_file(episodes, out_dir)
    atomic_write_files(files)
    return next(iter(files))


def _readable(rows: list[dict]) -> tuple[list[str], list[list[str]]]:
    """The team table's Markdown: success with its primary 95% interval and its method, the completion time (over
    successful episodes only), and the paired difference to the reference with its interval and McNemar's p (the
    median over seeds marked as such)."""
    ref = next((r["reference"] for r in rows if r.get("reference")), "")
    header = ["team", "scenario", "level", "seeds x episodes", "success [95%]", "interval",
              "completion (min, successful episodes)",
              "neutralized [95%]"] + ([f"vs {ref} [95%]", "McNemar p"] if ref else [])
    cells = []
    for r in rows:
        n = int(r["seeds"])
        row = [str(r["algorithm"]), str(r["scenario"]), str(r["level"]), f"{n} x {int(r['episodes']) // max(n, 1)}",
               f"{100 * r['detection_rate']:.1f}% {_pct_interval(r['detection_rate_ci95_low'], r['detection_rate_ci95_high'])}",
               _METHOD_NAMES.get(r["ci95_method"], r["ci95_method"]),
               f"{r['completion_min_mean']:.1f} +- {r['completion_min_ci95']:.1f}",
               f"{100 * r['neutralization_rate']:.1f}% "
               f"{_pct_interval(r['neutralization_rate_ci95_low'], r['neutralization_rate_ci95_high'])}"]
        if ref:
            row += [f"{100 * r['diff_vs_reference']:+.1f} {_pct_interval(r['diff_ci95_low'], r['diff_ci95_high'])}",
                    _mcnemar_cell(r)] if r.get("reference") else ["", ""]
        cells.append(row)
    return header, cells


def _mcnemar_cell(r: dict) -> str:
    return f"{r['mcnemar_p']:.3g}" + (" (median over seeds)" if r.get("mcnemar_method") == "median_over_seeds" else "")


_METHOD_NAMES = {"wilson": "Wilson", "t_seeds": "t over seeds", "crossed_bootstrap": "bootstrap, seeds x episodes",
                 "bootstrap": "bootstrap"}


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
                     f"{_pct_interval(r['diff_ci95_low'], r['diff_ci95_high'])} ({r['diff_ci95_method']}), "
                     f"McNemar p {_mcnemar_cell(r)}")
        out.append(line)
    return "\n".join(out)
