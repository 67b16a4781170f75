"""How much can any team detect? A search-theory upper bound for a scenario (Koopman; Stone, *Theory of Optimal
Search*), to tell a learner's shortfall from the game's own limit.

    python -m uavsearch.analysis.search_bound [--scenario NAME|YAML] [--level N] [--all]

The bound conditions only on the scenario: the force, T_max, the units' and the UUV's speeds, the sensors'
footprints and per-look pd, and the true spread of the UUV's start (``intel_error_km``, the truth's distribution,
which the team's own prior may understate). It knows nothing of an episode. Every input is taken in the team's favour:

- *Time.* All of T_max is search time, the transit included (the area a UAV sweeps on its way counts wherever it
  lies; the best place for it would be the densest ground).
- *Sensors.* The UAVs' sweep width W is measured in the game itself: a UAV flies a long track with the game's motion
  (``motion.move``) at the game's step length, its cells come from ``sensors.cell_of`` and its footprints from
  ``sensors.make_footprint`` (camera 9 cells, MAD 5 at the shipped radii), and every cell is detected with
  1 - prod (1 - pd) over the looks that cover it; W is the covered area per km of track. The MAD is always on. The
  track is the best of the straight tracks on the N_h headings and the periodic heading patterns of up to three
  steps (along the grid, on the shipped scenarios). That is the lateral-range integral of a real track, with
  its own overlaps between successive looks; :func:`glimpse_ceiling_km` gives the path-free ceiling (every look on
  fresh ground, which the 1.5 km step cannot give a 3 km footprint).
- *No overlap, best allocation.* Tracks never overlap each other, and their area lies where the target's
  distribution is densest. By the union bound and the bathtub principle, a swept area A (km^2, each part counted
  with its detection probability) then detects at most the mass of the disc of area A around the mean of a circular
  normal of sigma: 1 - exp(-A / (2 pi sigma^2)). The mass that the game clips onto the edges of the sea area (a
  start drawn outside it) is added whole.
- *Target motion in the team's favour.* In the frame of the UUV's start, a unit's footprint moves at most at the sum
  of its speed and the UUV's top speed (its sprint speed when it evades), so a UAV sweeps W (v_uav + v_uuv) per hour.
  Every buoy is laid at the start, on the densest ground, and keeps its footprint's area (13 cells at the shipped
  radius) plus the band that its widest extent (:func:`footprint_breadth_km`) sweeps at the UUV's top speed.

What it does not bound: the UUV's evasion depends on where the Red units are, which a frame argument cannot follow
(an evading UUV flees, so in the game evasion lowers detection; the bound credits it as speed). Koopman's
random-search law on the same area, 1 - (1 + sqrt(A / (pi sigma^2))) exp(-sqrt(...)), is what an uncoordinated
search of that area gets, for comparison.
"""

from __future__ import annotations

import functools
import itertools
import math

import numpy as np
from scipy.stats import norm

from uavsearch.game import motion, sensors
from uavsearch.scenario import MODES, Scenario

_FAR_KM = 1e6  # the simulated tracks fly in the middle of a sea area this wide: no edge


def track_cells(step_km: float, pattern: tuple[int, ...], n_steps: int, start_km: tuple[float, float],
                n_headings: int, cell_km: float) -> list[tuple[int, int]]:
    """The cells a unit is in after each of ``n_steps`` moves of ``step_km`` (the game's ``motion.move``) from
    ``start_km``, flying the heading indices of ``pattern`` in turn (one heading: a straight track)."""
    vectors = motion.heading_vectors(n_headings)
    n_cells = int(2 * _FAR_KM / cell_km)
    pos, heading, step, out = np.array([start_km], dtype=np.float64), np.zeros(1, dtype=np.int64), np.array([step_km]), []
    for k in range(n_steps):
        heading[0] = pattern[k % len(pattern)]
        motion.move(pos, heading, step, vectors, 2 * _FAR_KM, 2 * _FAR_KM, pos)
        out.append(sensors.cell_of(float(pos[0, 0]), float(pos[0, 1]), cell_km, n_cells, n_cells))
    return out


def covered_area_km2(cells: list[tuple[int, int]], footprints: list[sensors.Footprint], cell_km: float) -> float:
    """Sum over the grid of P(detected) x cell area, for a stationary target, when every footprint (with its own pd)
    looks once from each of ``cells``: a cell seen n_s times by footprint s is detected with 1 - prod_s (1 - pd_s)^n_s
    (independent looks, as in ``world._sense_uavs``)."""
    c = np.asarray(cells)
    half = max(fp.half for fp in footprints)
    lo = c.min(axis=0) - half
    log_miss = np.zeros(tuple(c.max(axis=0) + half + 1 - lo))
    for fp in footprints:
        log_pd_miss = -math.inf if fp.pd >= 1.0 else math.log1p(-fp.pd)  # a sure sensor: one look finds it
        kernel, h = np.where(fp.mask, log_pd_miss, 0.0), fp.half
        for i, j in c - lo:
            log_miss[i - h:i + h + 1, j - h:j + h + 1] += kernel
    return float((1.0 - np.exp(log_miss)).sum()) * cell_km**2


def sweep_width_km(step_km: float, footprints: list[sensors.Footprint], cell_km: float, pattern: tuple[int, ...] = (0,),
                   n_headings: int = 8, steps: tuple[int, int] = (60, 180), starts: int = 3) -> float:
    """Effective sweep width (km) of a unit flying ``pattern`` (heading indices, repeated) at ``step_km`` per look:
    the covered area (:func:`covered_area_km2`) per km flown, measured as the difference between two track lengths
    ``steps`` (so the ends' caps cancel), the best over ``starts`` x ``starts`` start points within a cell."""
    n1, n2 = steps
    best = 0.0
    for a, b in itertools.product(range(starts), repeat=2):
        start = (_FAR_KM + (a + 0.5) / starts * cell_km, _FAR_KM + (b + 0.5) / starts * cell_km)
        area = [covered_area_km2(track_cells(step_km, pattern, n, start, n_headings, cell_km), footprints, cell_km)
                for n in (n1, n2)]
        best = max(best, (area[1] - area[0]) / ((n2 - n1) * step_km))
    return best


def best_sweep_width_km(step_km: float, footprints: list[sensors.Footprint], cell_km: float, n_headings: int,
                        max_period: int = 3) -> tuple[float, tuple[int, ...]]:
    """The largest :func:`sweep_width_km` over the periodic heading patterns of 1 .. ``max_period`` steps, and that
    pattern. Patterns are taken up to a quarter turn (the grid's symmetry), so each starts with a heading below
    N_h / 4."""
    best, arg = -1.0, (0,)
    for period in range(1, max_period + 1):
        for pattern in itertools.product(range(n_headings), repeat=period):
            if pattern[0] >= max(n_headings // 4, 1):
                continue
            w = sweep_width_km(step_km, footprints, cell_km, pattern, n_headings, steps=(30, 90), starts=2)
            if w > best + 1e-9:
                best, arg = w, pattern
    # the winner measured again on longer tracks from more start points
    return sweep_width_km(step_km, footprints, cell_km, arg, n_headings), arg


@functools.lru_cache(maxsize=64)
def _uav_sweep(step_km: float, camera_km: float, camera_pd: float, mad_km: float, mad_pd: float, cell_km: float,
               n_headings: int) -> tuple[float, tuple[int, ...]]:
    """:func:`best_sweep_width_km` of a UAV's camera and MAD, remembered by their numbers (a pure function of them,
    and the costly part of a bound: the levels of a mode share it)."""
    footprints = [sensors.make_footprint(r, cell_km, pd, 0.0) for r, pd in ((camera_km, camera_pd), (mad_km, mad_pd))]
    return best_sweep_width_km(step_km, footprints, cell_km, n_headings)


def glimpse_ceiling_km(step_km: float, footprints: list[sensors.Footprint], cell_km: float) -> float:
    """The path-free ceiling of the sweep width: every look on fresh ground, each cell of the combined footprint
    detected with 1 - prod (1 - pd) of the sensors that cover it, per km flown."""
    half = max(fp.half for fp in footprints)
    miss = np.ones((2 * half + 1, 2 * half + 1))
    for fp in footprints:
        k = half - fp.half
        miss[k:k + 2 * fp.half + 1, k:k + 2 * fp.half + 1] *= np.where(fp.mask, 1.0 - fp.pd, 1.0)
    return float((1.0 - miss).sum()) * cell_km**2 / step_km


def footprint_breadth_km(fp: sensors.Footprint, cell_km: float, angles: int = 3600) -> float:
    """The footprint's widest extent (km) across any direction: the largest width of the union of its cells'
    squares projected on a line. A stationary footprint that a target crosses at any heading sweeps at most this
    width (pd 1 on every cell)."""
    di, dj = np.nonzero(fp.mask)
    corners = np.array([(i + a, j + b) for i, j in zip(di, dj) for a in (0.0, 1.0) for b in (0.0, 1.0)]) * cell_km
    th = np.linspace(0.0, math.pi, angles, endpoint=False)
    proj = corners @ np.stack([np.cos(th), np.sin(th)])
    return float((proj.max(axis=0) - proj.min(axis=0)).max())


def outside_mass(sc: Scenario) -> float:
    """Probability that the UUV's start, datum + N(0, intel_error^2) per axis, falls outside the sea area (the game
    clips it onto the edge; the bound counts that mass as found)."""
    s = max(sc.intel_error_km, 1e-9)
    (x, y), w, h = sc.datum_km, sc.width_km, sc.height_km
    return float(min(1.0, norm.cdf(-x / s) + norm.sf((w - x) / s) + norm.cdf(-y / s) + norm.sf((h - y) / s)))


def detection_bound(sc: Scenario) -> dict:
    """The upper bound for ``sc`` (see the module's docstring). Returns the UAVs' sweep width and the pattern that
    gives it, the glimpse ceiling, the buoy's breadth (km), the search time (min), the swept areas (km^2, UAVs and
    buoys), sigma (km), and as probabilities of detection within T_max: ``bound`` (every input generous),
    ``bound_transit_speed`` (the same with the UUV at its transit speed throughout: a UUV that never sprints) and
    ``random_search`` (Koopman's law on the bound's area)."""
    c = sc.cell_km
    camera = sensors.make_footprint(sc.uav.camera.radius_km, c, sc.uav.camera.pd, sc.uav.camera.pfa)
    mad = sensors.make_footprint(sc.uav.mad.radius_km, c, sc.uav.mad.pd, sc.uav.mad.pfa)
    buoy = sensors.make_footprint(sc.helicopter.buoy.radius_km, c, sc.helicopter.buoy.pd, sc.helicopter.buoy.pfa)
    step_km = sc.uav.speed_kmh * sc.step_min / 60.0
    width, pattern = _uav_sweep(step_km, sc.uav.camera.radius_km, sc.uav.camera.pd, sc.uav.mad.radius_km, sc.uav.mad.pd,
                                c, sc.n_headings)
    breadth = footprint_breadth_km(buoy, c)
    n_buoys = sc.n_helicopters * sc.helicopter.sonar_buoys
    sigma = max(sc.intel_error_km, 1e-9)
    edge = outside_mass(sc)
    top = max(sc.uuv.speed_kmh, sc.uuv.evasion_speed_kmh) if sc.uuv.evasion else sc.uuv.speed_kmh

    def areas(uuv_kmh: float) -> tuple[float, float]:
        uav = sc.n_uavs * width * (sc.uav.speed_kmh + uuv_kmh) / 60.0 * sc.t_max_min
        return uav, n_buoys * (buoy.n_cells * c**2 + breadth * uuv_kmh / 60.0 * sc.t_max_min)

    def disc_mass(area: float) -> float:
        return min(1.0, 1.0 - math.exp(-area / (2.0 * math.pi * sigma**2)) + edge)

    uav_area, buoy_area = areas(top)
    ratio = (uav_area + buoy_area) / (math.pi * sigma**2)
    ceiling = glimpse_ceiling_km(step_km, [camera, mad], c)
    return {"sweep_width_km": width, "sweep_pattern": pattern, "glimpse_ceiling_km": ceiling,
            "buoy_breadth_km": breadth, "search_min": sc.t_max_min, "uuv_top_kmh": top, "uav_area_km2": uav_area,
            "buoy_area_km2": buoy_area, "sigma_km": sigma, "outside_mass": edge,
            "bound": disc_mass(uav_area + buoy_area), "bound_transit_speed": disc_mass(sum(areas(sc.uuv.speed_kmh))),
            "random_search": 1.0 - (1.0 + math.sqrt(ratio)) * math.exp(-math.sqrt(ratio))}


_COLUMNS = ("sweep_width_km", "glimpse_ceiling_km", "buoy_breadth_km", "search_min", "uuv_top_kmh", "uav_area_km2",
            "buoy_area_km2", "sigma_km", "bound", "bound_transit_speed", "random_search")


def parser():
    from uavsearch.cli import ArgumentParser, add_scenario_arguments

    p = ArgumentParser(prog="python -m uavsearch.analysis.search_bound", description=__doc__.splitlines()[0])
    add_scenario_arguments(p)
    p.add_argument("--all", action="store_true", help="every shipped mode at levels 1, 2 and 3")
    return p


def main(argv: list[str] | None = None) -> int:
    """Print the bound as Markdown: one scenario (default), or ``--all`` shipped modes x levels 1-3."""
    from uavsearch.cli import fail
    from uavsearch.config import ConfigError
    from uavsearch.scenario import load_scenario

    p = parser()
    args = p.parse_args(argv)
    try:
        scenarios = ([load_scenario(m, lv) for m in MODES for lv in (1, 2, 3)] if args.all
                     else [load_scenario(args.scenario, args.level)])
    except (ConfigError, OSError) as err:  # OSError: a path the system refuses (a name too long, say)
        return fail(p.prog, err)
    print("| scenario | level | " + " | ".join(_COLUMNS) + " |")
    print("|---|---|" + "---|" * len(_COLUMNS))
    for sc in scenarios:
        b = detection_bound(sc)
        print(f"| {sc.name} | {sc.level} | " + " | ".join(f"{b[k]:.3f}" for k in _COLUMNS) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
