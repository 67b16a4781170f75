"""The paper's figures from run folders and evaluation tables (matplotlib's Agg canvas, PNG files).

- :func:`training_curves` (Fig. 3 analog): MADSAC's completion time and success rate over training episodes;
- :func:`return_curves` (Fig. 4 analog): the team return of several algorithms over training episodes, with each
  one's convergence episode (:func:`convergence_episode`) marked;
- :func:`table_bars`: Table 8 as a bar chart of success with its 95% intervals;
- :func:`episode_panels`: one episode per team on the same seed, one panel each (final belief, tracks, buoys,
  reports, the true UUV track);
- :func:`escalation_heatmap`: success per team and (mode, level) cell.

Curves come from a run's monitor logs (``monitor.csv`` and ``resumed-*.monitor.csv``: one row per team episode;
``r`` the team return, ``success`` 0/1, ``completion_min`` minutes or empty), smoothed by a trailing rolling mean
over ``window`` episodes; the band over seeds is the range (min to max) of the seeds' smoothed curves, cut to the
shortest seed.

Every figure is drawn on a private ``matplotlib.figure.Figure`` with the Agg canvas: no pyplot state, no display.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

WINDOW = 100  # team episodes in the rolling mean (the paper's curves are smoothed over about as many)
CONVERGENCE_TOL = 0.05  # a curve has converged once it stays within 5% of its final value
DPI = 110


def read_monitor(run_dir: str | Path) -> dict[str, np.ndarray]:
    """A run's team episodes in training order, every part's monitor log in turn (``monitor.csv``, then the
    ``resumed-<steps>.monitor.csv`` by step): columns ``r`` (team return), ``success`` (0/1) and ``completion_min``
    (minutes, NaN where the episode failed), each of shape (episodes,)."""
    run_dir = Path(run_dir)
    parts = sorted(run_dir.glob("resumed-*.monitor.csv"), key=lambda p: int(p.name.split("-")[1].split(".")[0]))
    rows = []
    for path in [run_dir / "monitor.csv", *parts]:
        if not path.is_file():
            continue
        with open(path) as fh:
            next(fh)  # SB3's '#{json}' header line
            rows += list(csv.DictReader(fh))

    def col(name: str, convert) -> np.ndarray:
        return np.array([convert(r.get(name, "")) for r in rows], dtype=np.float64)

    return {"r": col("r", float), "success": col("success", lambda v: 1.0 if v == "True" else 0.0),
            "completion_min": col("completion_min", lambda v: float(v) if v not in ("", "nan", "None") else math.nan)}


def rolling_mean(x: Sequence[float], window: int) -> np.ndarray:
    """Trailing mean over the last ``window`` values (fewer at the start), NaNs left out (NaN where a window holds
    none): point k is the mean of x[max(0, k - window + 1) .. k]."""
    x = np.asarray(x, dtype=np.float64)
    if window < 1:
        raise ValueError(f"window = {window} must be at least 1")
    ok = ~np.isnan(x)
    sums = np.concatenate([[0.0], np.cumsum(np.where(ok, x, 0.0))])
    counts = np.concatenate([[0], np.cumsum(ok)])
    hi = np.arange(1, len(x) + 1)
    lo = np.maximum(0, hi - window)
    n = counts[hi] - counts[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, (sums[hi] - sums[lo]) / np.maximum(n, 1), np.nan)


def convergence_episode(curve: Sequence[float], tol: float = CONVERGENCE_TOL) -> int | None:
    """The convergence episode of a smoothed training curve: the first episode (0-based index) from which the curve
    stays within ``tol`` x |final value| of its final value (its last point) to the end. Where the final value is 0
    the band is ``tol`` x the curve's range instead. None for an empty curve.

    The paper marks 1,350 episodes for MADSAC and 1,650 for MADDPG without a definition; this one is what its
    Fig. 4 shows: the point after which the curve no longer leaves a narrow band around where it ends.
    """
    c = np.asarray(curve, dtype=np.float64)
    valid = ~np.isnan(c)
    if not valid.any():
        return None
    final = c[valid][-1]
    band = tol * abs(final) if final != 0 else tol * float(np.nanmax(c) - np.nanmin(c))
    outside = np.flatnonzero(~(np.abs(c - final) <= band))  # NaN counts as outside
    return 0 if outside.size == 0 else int(outside[-1]) + 1


def seed_band(curves: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(mean, low, high) over the seeds' curves, cut to the shortest; NaNs (no value yet) left out."""
    n = min(len(c) for c in curves)
    m = np.stack([np.asarray(c[:n], dtype=np.float64) for c in curves])
    with np.errstate(all="ignore"):
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # an all-NaN column: no seed has a value there
            return np.nanmean(m, axis=0), np.nanmin(m, axis=0), np.nanmax(m, axis=0)


def _figure(width: float, height: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path: str | Path) -> Path:
    """Write ``fig`` as a PNG at ``path`` whole or not at all (a full disk leaves the old picture)."""
    import io

    from uavsearch.training.checkpoints import atomic_write

    path = Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    atomic_write(path, lambda fh: fh.write(buf.getvalue()))
    return path


def _band(ax, curves: Sequence[np.ndarray], label: str, color=None) -> np.ndarray:
    mean, low, high = seed_band(curves)
    x = np.arange(1, len(mean) + 1)
    line = ax.plot(x, mean, lw=1.4, label=f"{label} ({len(curves)} seed{'s' if len(curves) > 1 else ''})",
                   color=color)[0]
    if len(curves) > 1:
        ax.fill_between(x, low, high, color=line.get_color(), alpha=0.2, lw=0)
    return mean


def training_curves(runs: Sequence[str | Path], path: str | Path, window: int = WINDOW, title: str = "MADSAC") -> Path:
    """Fig. 3 analog: completion time (minutes, over the successful episodes of each window) and success rate over
    training episodes, mean over the runs (seeds) with the band from the lowest to the highest seed."""
    logs = [read_monitor(r) for r in runs]
    logs = [m for m in logs if len(m["r"])]
    if not logs:
        raise ValueError(f"no training episodes in the monitor logs of {[str(r) for r in runs]}")
    fig = _figure(9.0, 3.4)
    ax_t, ax_s = fig.subplots(1, 2)
    _band(ax_t, [rolling_mean(m["completion_min"], window) for m in logs], title)
    _band(ax_s, [100 * rolling_mean(m["success"], window) for m in logs], title)
    ax_t.set_ylabel("mission completion time (min)")
    ax_s.set_ylabel("detection success rate (%)")
    for ax in (ax_t, ax_s):
        ax.set_xlabel("training episode")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"{title} over training (rolling mean over {window} episodes; band: range over seeds)", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def return_curves(runs: dict[str, Sequence[str | Path]], path: str | Path, window: int = WINDOW,
                  tol: float = CONVERGENCE_TOL) -> tuple[Path, dict[str, int | None]]:
    """Fig. 4 analog: the team return over training episodes for each algorithm (``runs``: name -> its run
    folders), mean over seeds with the range band, and each one's convergence episode
    (:func:`convergence_episode` of the seed-mean curve) as a dashed line. Returns the path and the episodes."""
    fig = _figure(8.0, 4.0)
    ax = fig.subplots()
    marks: dict[str, int | None] = {}
    for name, folders in runs.items():
        logs = [m for m in map(read_monitor, folders) if len(m["r"])]
        if not logs:
            continue
        mean = _band(ax, [rolling_mean(m["r"], window) for m in logs], name)
        ep = convergence_episode(mean, tol)
        marks[name] = None if ep is None else ep + 1  # 1-based, as the x axis
        if ep is not None:
            color = ax.lines[-1].get_color()
            ax.axvline(ep + 1, color=color, ls="--", lw=1.0)
            ax.annotate(f"{ep + 1}", (ep + 1, mean[ep]), textcoords="offset points", xytext=(4, -12), fontsize=8,
                        color=color)
    if not marks:
        raise ValueError(f"no training episodes in any run of {list(runs)}")
    ax.set_xlabel("training episode")
    ax.set_ylabel("team episode return")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"Episode return over training (rolling mean over {window}; dashed: convergence, the curve within "
                 f"{100 * tol:g}% of its final value from there on)", fontsize=8)
    fig.tight_layout()
    return _save(fig, path), marks


def read_table(path: str | Path) -> list[dict]:
    """The rows of an ``evaluate.py`` ``table.csv``, numbers as floats."""
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    for r in rows:
        for k, v in r.items():
            try:
                r[k] = float(v) if k not in ("algorithm", "scenario", "ci95_method", "reference") else v
            except (TypeError, ValueError):
                r[k] = math.nan if v in ("", "nan") else v
    return rows


def table_bars(rows: Sequence[dict], path: str | Path, title: str = "Table 8: detection success rate, "
               "surveillance level 1", reference: str = "greedy") -> Path:
    """Success rate per team with its primary 95% interval (t over seeds, or Wilson for one seed), the reference
    team drawn in another colour and as a dotted line across."""
    fig = _figure(max(5.0, 0.9 * len(rows) + 2), 4.0)
    ax = fig.subplots()
    names = [r["algorithm"] for r in rows]
    rate = np.array([100 * r["detection_rate"] for r in rows])
    err = np.array([[100 * (r["detection_rate"] - r["detection_rate_ci95_low"]) for r in rows],
                    [100 * (r["detection_rate_ci95_high"] - r["detection_rate"]) for r in rows]])
    colors = ["tab:green" if n == reference else ("0.6" if n in ("rule", "random") else "tab:blue") for n in names]
    ax.bar(range(len(rows)), rate, yerr=err, capsize=4, color=colors)
    for k, r in enumerate(rows):
        ax.text(k, rate[k] + err[1, k] + 1.0, f"{rate[k]:.1f}", ha="center", fontsize=8)
    if reference in names:
        ax.axhline(rate[names.index(reference)], color="tab:green", ls=":", lw=1.0)
    ax.set_xticks(range(len(rows)), [f"{n}\n{int(r['seeds'])} x {int(r['episodes'] // max(r['seeds'], 1))}"
                                     for n, r in zip(names, rows)], fontsize=8)
    ax.set_ylabel("success (%), 95% interval")
    ax.set_ylim(0, 108)  # room for the label of a bar (or interval) at 100%
    ax.grid(axis="y", alpha=0.3)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def escalation_heatmap(cells: dict[str, dict[str, float]], path: str | Path,
                       title: str = "Success (%) as the threat escalates") -> Path:
    """``cells``: team -> {``mode-level``: success rate in [0, 1] (NaN where not played)} as a team x cell heat
    map with the percentages written in."""
    teams = list(cells)
    columns = list(dict.fromkeys(c for row in cells.values() for c in row))
    m = np.array([[100 * cells[t].get(c, math.nan) for c in columns] for t in teams])
    fig = _figure(1.0 * len(columns) + 2.5, 0.5 * len(teams) + 1.6)
    ax = fig.subplots()
    im = ax.imshow(m, cmap="viridis", vmin=0, vmax=100, aspect="auto")
    for i in range(len(teams)):
        for j in range(len(columns)):
            if not math.isnan(m[i, j]):
                ax.text(j, i, f"{m[i, j]:.0f}", ha="center", va="center", fontsize=8,
                        color="w" if m[i, j] < 60 else "k")
    ax.set_xticks(range(len(columns)), columns, rotation=30, ha="right", fontsize=8)
    ax.set_yticks(range(len(teams)), teams, fontsize=8)
    fig.colorbar(im, ax=ax, label="success (%)")
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def play_episode(env, policy, seed: int) -> dict:
    """One episode of ``policy`` (anything :func:`uavsearch.evaluation.recording.as_policy` takes) on ``env`` with ``seed``;
    returns what :func:`episode_panels` draws: ``red`` (steps + 1, n, 2) km, ``uuv`` (steps + 1, 2) km,
    ``reports`` [(kind, x, y)], ``buoys`` (k, 2) km, ``belief`` (nx, ny) at the end, ``info`` (the last infos)."""
    from uavsearch.evaluation.recording import as_policy

    act = as_policy(policy, env)
    obs, infos = env.reset(seed=seed)
    g = env.game
    red, uuv, reports = [g.red_pos.copy()], [(g.uuv.x, g.uuv.y)], []
    info = next(iter(infos.values()))
    while env.agents:
        obs, _, _, _, infos = env.step(act({a: obs[a] for a in env.agents}))
        g = env.game
        red.append(g.red_pos.copy())
        uuv.append((g.uuv.x, g.uuv.y))
        reports += [(kind, x, y) for kind, _, x, y in g.reports]
        info = next(iter(infos.values()))
    return {"red": np.array(red), "uuv": np.array(uuv), "reports": reports,
            "buoys": np.array([(b.x, b.y) for b in g.buoys]).reshape(-1, 2), "belief": g.belief(env.model).copy(),
            "info": info, "scenario": env.scenario}


_REPORT_STYLE = {"camera": ("x", "tab:red", "camera report"), "mad": ("D", "tab:red", "MAD report"),
                 "buoy": ("P", "tab:purple", "buoy report")}


def episode_panels(episodes: dict[str, dict], path: str | Path, columns: int = 2) -> Path:
    """One panel per team (``episodes``: team -> :func:`play_episode`), all on the same seed: the final belief as a
    heat map, each unit's full track (UAVs red, helicopter orange; a circle at the start), the buoys with their
    range, every sensor report, and the UUV's true track (dashed, star at the end)."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle

    names = list(episodes)
    rows = math.ceil(len(names) / columns)
    sc = next(iter(episodes.values()))["scenario"]
    w = 5.2 * columns
    fig = _figure(w, rows * (5.2 * sc.height_km / sc.width_km + 0.9) + 1.0)
    axes = np.atleast_1d(fig.subplots(rows, columns, squeeze=False)).ravel()
    for ax, name in zip(axes, names):
        ep = episodes[name]
        sc, info = ep["scenario"], ep["info"]
        ax.imshow(ep["belief"].T, origin="lower", extent=[0, sc.width_km, 0, sc.height_km], cmap="Blues",
                  interpolation="nearest")
        nu = sc.n_uavs
        for k in range(ep["red"].shape[1]):
            color = "tab:red" if k < nu else "tab:orange"
            ax.plot(ep["red"][:, k, 0], ep["red"][:, k, 1], "-", lw=1.0, color=color)
            ax.plot(*ep["red"][0, k], "o", ms=3, color=color)
        ax.plot(ep["uuv"][:, 0], ep["uuv"][:, 1], "--", lw=1.0, color="k")
        ax.plot(*ep["uuv"][-1], "*", ms=11, mfc="yellow", mec="k")
        for x, y in ep["buoys"]:
            ax.add_patch(Circle((x, y), sc.helicopter.buoy.radius_km, fill=False, ec="tab:purple", lw=0.8))
            ax.plot(x, y, "o", ms=3, color="tab:purple")
        for kind, (marker, color, _) in _REPORT_STYLE.items():
            pts = [(x, y) for kd, x, y in ep["reports"] if kd == kind]
            if pts:
                ax.plot(*np.array(pts).T, marker, ms=5, mfc="none", mec=color, ls="none")
        outcome = (f"success at {info['completion_min']:.1f} min" if info["success"]
                   else "no success in T_max")
        ax.set_title(f"{name}: {outcome}, {len(ep['reports'])} reports", fontsize=9)
        ax.set_xlim(0, sc.width_km)
        ax.set_ylim(0, sc.height_km)
        ax.tick_params(labelsize=7)
    for ax in axes[len(names):]:
        ax.set_axis_off()
    handles = [Line2D([], [], color="tab:red", label="UAV track"), Line2D([], [], color="tab:orange",
               label="helicopter track"), Line2D([], [], color="k", ls="--", label="UUV true track"),
               Line2D([], [], marker="o", color="tab:purple", ls="none", label="buoy (and range)")]
    handles += [Line2D([], [], marker=m, mfc="none", mec=c, ls="none", label=lab) for m, c, lab in _REPORT_STYLE.values()]
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=7, frameon=False)
    fig.suptitle(f"One episode per team, the same seed ({sc.name} level {sc.level}); final belief in blue",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0.06, 1, 0.96))
    return _save(fig, path)
