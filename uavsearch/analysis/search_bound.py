"""How much can any team detect? A search-theory upper bound for a scenario (Koopman; Stone, *Theory of Optimal
Search*), and the cases it does not cover.

    python -m uavsearch.analysis.search_bound [--scenario NAME|YAML] [--level N] [--all]

The bound conditions only on the scenario: the force, T_max, the units' and the UUV's speeds and routes, the sensors'
footprints and per-look pd, the weapons, and the true spread of the UUV's start (``intel_error_km``, the truth's
distribution, which the team's own prior may understate). It knows nothing of an episode. It is a relaxation: each
step below gives the team at least what the game gives it, and says why.

1. *The team's looks do not depend on the UUV before the first true detection.* A report is a true detection or
   an independent false alarm (``sensors.look``), so until a true detection a team, learned or not, flies one fixed
   path per history of false alarms and of its own draws (tested in ``tests/test_parallel_env.py::
   test_before_a_true_detection_the_team_sees_nothing_of_the_uuv``). The steps below hold for every fixed path,
   so for their average.
2. *The UUV's track is its start translated, on the starts that the argument keeps.* Without evasion the UUV
   follows its route, waypoint offsets from its start, at a constant speed (``evasion.move``), so its position after
   step k is x0 + d_r(k), with d_r the same for every start x0 (up to rounding) on route r. That fails where the
   sea's edge clips the start, a waypoint it steers by or its track (within the cue's age and T_max), and, with a
   protected point, from the step a route's UUV turns for that fixed point. The mass of those starts
   (``edge_mass``, ``protected_mass``, from :func:`route_masses`: the game's own ``move`` replayed on every route)
   is counted as detected.
3. *Every UAV look on fresh ground (the path-free sweep width).* A look detects a UUV in cell c with
   1 - (1 - pd_camera) (1 - pd_MAD) (0 outside the footprints, the MAD always on). By the union bound over looks,
   a UUV start's detection probability is at most the sum of its looks', and in the frame of the start (step 2) each
   look's sum over starts is the footprint's (:func:`glimpse_ceiling_km` x step), wherever the UAV flies and however
   its looks overlap. So n_UAV x n_steps looks sweep at most that many footprints, the transit included. The UUV's
   speed adds nothing here: the count is per look, not per km of relative track (an earlier version credited
   W (v_UAV + v_UUV), more than needed). No real track reaches this: along the grid a UAV's successive footprints
   overlap (:func:`best_sweep_width_km`, the best heading pattern of up to three steps, gives the real track's width
   for comparison).
4. *Every buoy at minute 0 and sure.* A buoy looks at the same cells each step; in the start's frame its footprint
   moves along -d_r, so the starts it can ever detect lie in the footprint's convex hull swept along a path of the
   UUV's length: at most the hull's area (:func:`footprint_hull_km2`) plus its widest extent
   (:func:`footprint_breadth_km`) x the UUV's travel, each counted with pd 1.
5. *Best allocation.* A swept area A (km^2, each part counted with its detection probability, at most 1 per start)
   detects at most the mass of the densest region of area A of the start's circular normal (the bathtub principle):
   the disc around the datum, 1 - exp(-A / (2 pi sigma^2)). Adding steps 2-4: ``bound`` = that + edge_mass +
   protected_mass.
6. *Success.* In surveillance and interception success is a buoy's true detection, so ``success_bound`` =
   ``bound``. In countermeasures success is a kill, and a weapon released without any detection can kill
   (``world._helicopter_stores`` needs none): each of the helicopters' T releases made before a detection is at a
   point fixed by step 1, and kills with E[pk] <= pk_max s^2 / (s^2 + sigma^2) (the game's pk_max exp(-d^2 / 2 s^2)
   averaged over the UUV's normal, largest at its mean), so ``success_bound`` adds ``blind_release``, T times that.

Not covered, listed per scenario in ``excluded``: the UUV's *evasion* (it runs from the Red units it hears, so its
track depends on the team's path, and step 2 fails). With evasion on, every figure here is the bound for the same
scenario with ``uuv.evasion: false``, not for the scenario. The shipped scenarios all evade.

The bound is loose on purpose, and on the shipped scenarios it is near 99% or 100%: it constrains no team there.
To inform, it would need the real tracks' overlaps (a track cannot put every look on fresh ground), the buoys' laying
times and pd, the UAVs' transit to the datum, and evasion. Koopman's random-search law on the same area,
1 - (1 + sqrt(A / (pi sigma^2))) exp(-sqrt(...)), is what an uncoordinated search of that area gets, for comparison.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.spatial import ConvexHull
from scipy.stats import norm

from uavsearch.game import evasion, motion, sensors
from uavsearch.scenario import MODES, Scenario

_FAR_KM = 1e6  # the simulated tracks fly in the middle of a sea area this wide: no edge
_ROUTE_ORIGIN_KM = 1e4  # a UUV's route replayed from here in a sea twice as wide: no edge, rounding below 1e-11 km
_NO_RED = np.zeros((0, 2))  # the replayed UUV hears no Red unit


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


def footprint_hull_km2(fp: sensors.Footprint, cell_km: float) -> float:
    """Area (km^2) of the convex hull of the footprint's cells' squares: the swept set of step 4 holds the hull
    moved along the UUV's path, not just the cells (the 13-cell diamond's hull is 17 cells)."""
    di, dj = np.nonzero(fp.mask)
    corners = np.array([(i + a, j + b) for i, j in zip(di, dj) for a in (0.0, 1.0) for b in (0.0, 1.0)]) * cell_km
    return float(ConvexHull(corners).volume)  # a 2-d hull's "volume" is its area


def route_track(sc: Scenario, offsets) -> tuple[np.ndarray, int, int | None]:
    """The UUV's displacement (km, shape (steps + 1, 2), row 0 the start) after each step of the cue's age and of
    T_max on the route of waypoint ``offsets`` (km from its start), with no Red unit heard, replayed by the game's
    own ``evasion.move`` far from any edge; how many of the route's waypoints it steers by in that time (the first
    ones: a waypoint beyond them is never looked at, so the edge clipping it changes nothing); and the first step
    (0-based) at which it has passed its last waypoint, or None. From that step the game's UUV turns for the
    protected point where there is one."""
    o = _ROUTE_ORIGIN_KM
    route = np.array([[o + dx, o + dy] for dx, dy in offsets], dtype=np.float64).reshape(-1, 2)
    n_cue = int(round(sc.cue_age_min / sc.step_min))  # as world.new_game counts the cue's steps
    x, y, waypoint, until, cx, cy, direction = o, o, 0, -math.inf, 0.0, 0.0, 0
    heading = math.atan2(route[0, 1] - y, route[0, 0] - x)  # world.new_game's first heading: at waypoint 0
    track, used, ended = [(0.0, 0.0)], 1, None
    for k in range(n_cue + sc.n_steps):
        x, y, heading, waypoint, until, cx, cy, direction = evasion.move(
            x, y, heading, waypoint, until, cx, cy, direction, route, _NO_RED, 0.0, sc.step_min,
            sc.uuv.speed_kmh, sc.uuv.evasion_speed_kmh, False, 0.0, sc.uuv.evasion_radius_km, 0.0, 2 * o, 2 * o)
        track.append((x - o, y - o))
        used = max(used, min(waypoint + 1, route.shape[0]))  # route_heading looked at waypoints 0 .. waypoint
        if ended is None and waypoint >= route.shape[0]:
            ended = k
    return np.array(track), used, ended


def _interval_mass(lo: float, hi: float, mean: float, sigma: float) -> float:
    """P(lo <= X <= hi) for X ~ N(mean, sigma^2) (sigma 0: a point)."""
    if hi < lo:
        return 0.0
    if sigma <= 0.0:
        return float(lo <= mean <= hi)
    return float(norm.cdf((hi - mean) / sigma) - norm.cdf((lo - mean) / sigma))


def route_masses(sc: Scenario) -> tuple[float, float]:
    """``(edge_mass, protected_mass)``: the probabilities (over the start's normal and the route drawn uniformly, as
    ``world.new_game`` draws them) that the UUV's track is not its start translated (step 2 of the module's
    docstring). *edge*: the start, a waypoint that the UUV steers by or its track within the cue's age and T_max
    leaves the sea area (the game clips each onto the edge); *protected*: on a start that the edge keeps, the route
    passes its last waypoint within that time and turns for the protected point."""
    (mx, my), w, h, s = sc.datum_km, sc.width_km, sc.height_km, sc.intel_error_km
    kept = protected = 0.0
    for offsets in sc.uuv.routes:
        track, used, ended = route_track(sc, offsets)
        ext = np.vstack([track, np.asarray(offsets, dtype=np.float64).reshape(-1, 2)[:used]])  # row 0: the start
        inside = (_interval_mass(-ext[:, 0].min(), w - ext[:, 0].max(), mx, s)
                  * _interval_mass(-ext[:, 1].min(), h - ext[:, 1].max(), my, s))
        kept += inside
        if sc.protected_point_km is not None and ended is not None:
            protected += inside
    n = len(sc.uuv.routes)
    return 1.0 - kept / n, protected / n


def blind_release(sc: Scenario) -> float:
    """The most that weapons released before any detection can add to success (step 6 of the module's docstring): the
    helicopters' T releases x pk_max s^2 / (s^2 + sigma^2), with s the weapon's sigma and sigma the start's spread
    (km). 0 outside countermeasures, where a kill is not success."""
    if sc.mode != "countermeasures":
        return 0.0
    s2, sigma2 = sc.helicopter.weapon_sigma_km**2, sc.intel_error_km**2
    return sc.n_helicopters * sc.helicopter.torpedoes * sc.helicopter.weapon_pk_max * s2 / (s2 + sigma2)


def excluded_cases(sc: Scenario) -> list[str]:
    """The cases of ``sc`` that the bound does not cover (where they hold its figures are not bounds), one line each."""
    out = []
    if sc.uuv.evasion and sc.uuv.detect_radius_km > 0.0:  # nearest_threat hears nothing at radius 0
        out.append(f"evasion: the UUV runs from a Red unit within uuv.detect_radius_km = {sc.uuv.detect_radius_km:g}, "
                   "so its track depends on the team's path; the figures bound this scenario with uuv.evasion: false")
    return out


def conceded_cases(b: dict) -> list[str]:
    """What the bound ``b`` (of :func:`detection_bound`) counts as found without a search, one line each."""
    out = []
    if b["edge_mass"] > 0.0:
        out.append(f"sea's edge: {b['edge_mass']:.4f} of the starts (a start, waypoint or track that the edge clips "
                   "within the cue's age and T_max) counted as detected")
    if b["protected_mass"] > 0.0:
        out.append(f"protected point: {b['protected_mass']:.4f} of the starts (a route that turns for it within the "
                   "cue's age and T_max) counted as detected")
    if b["blind_release"] > 0.0:
        out.append(f"blind release: success_bound adds {b['blind_release']:.4f} for weapons released before any "
                   "detection (a kill needs none)")
    return out


def detection_bound(sc: Scenario) -> dict:
    """The upper bound for ``sc`` (see the module's docstring). Returns:

    - ``sweep_width_km``: the UAV's path-free sweep width (km, :func:`glimpse_ceiling_km`), ``look_area_km2`` one
      look's (km^2), ``looks`` per UAV;
    - ``buoy_hull_km2``, ``buoy_breadth_km`` (km), ``uuv_travel_km`` (the UUV's travel after the first step, km);
    - ``search_min`` (min), ``uav_area_km2``, ``buoy_area_km2`` (km^2), ``sigma_km`` (km);
    - as probabilities: ``outside_mass`` (a start outside the sea area, part of ``edge_mass``), ``edge_mass``,
      ``protected_mass`` (:func:`route_masses`), ``blind_release`` (:func:`blind_release`), ``bound`` (of a true
      detection within T_max), ``success_bound`` (of success; each a bound only where ``excluded`` is empty) and
      ``random_search`` (Koopman's law on the bound's area, not a bound);
    - ``excluded``: the cases not covered (:func:`excluded_cases`; an empty list: the figures are bounds), and
      ``conceded``: what is counted as found (:func:`conceded_cases`)."""
    c = sc.cell_km
    camera = sensors.make_footprint(sc.uav.camera.radius_km, c, sc.uav.camera.pd, sc.uav.camera.pfa)
    mad = sensors.make_footprint(sc.uav.mad.radius_km, c, sc.uav.mad.pd, sc.uav.mad.pfa)
    buoy = sensors.make_footprint(sc.helicopter.buoy.radius_km, c, sc.helicopter.buoy.pd, sc.helicopter.buoy.pfa)
    step_km = sc.uav.speed_kmh * sc.step_min / 60.0
    width = glimpse_ceiling_km(step_km, [camera, mad], c)
    looks = sc.n_steps  # one look per step, after the move (world.advance); none at minute 0
    uav_area = sc.n_uavs * looks * width * step_km
    # a buoy laid at the earliest after the first step's move looks on from there: the UUV moves n_steps - 1 steps
    travel = sc.uuv.speed_kmh * sc.step_min / 60.0 * max(looks - 1, 0)
    hull, breadth = footprint_hull_km2(buoy, c), footprint_breadth_km(buoy, c)
    buoy_area = sc.n_helicopters * sc.helicopter.sonar_buoys * (hull + breadth * travel)
    sigma = max(sc.intel_error_km, 1e-9)
    edge, protected = route_masses(sc)
    blind = blind_release(sc)
    area = uav_area + buoy_area
    bound = min(1.0, 1.0 - math.exp(-area / (2.0 * math.pi * sigma**2)) + edge + protected)
    ratio = area / (math.pi * sigma**2)
    out = {"sweep_width_km": width, "look_area_km2": width * step_km, "looks": looks, "buoy_hull_km2": hull,
           "buoy_breadth_km": breadth, "uuv_travel_km": travel, "search_min": sc.t_max_min, "uav_area_km2": uav_area,
           "buoy_area_km2": buoy_area, "sigma_km": sigma, "outside_mass": outside_mass(sc), "edge_mass": edge,
           "protected_mass": protected, "blind_release": blind, "bound": bound,
           "success_bound": min(1.0, bound + blind),
           "random_search": 1.0 - (1.0 + math.sqrt(ratio)) * math.exp(-math.sqrt(ratio)),
           "excluded": excluded_cases(sc)}
    out["conceded"] = conceded_cases(out)
    return out


_COLUMNS = ("sweep_width_km", "search_min", "uav_area_km2", "buoy_area_km2", "sigma_km", "edge_mass",
            "protected_mass", "blind_release", "bound", "success_bound", "random_search")


def parser():
    from uavsearch.cli import ArgumentParser, add_scenario_arguments

    p = ArgumentParser(prog="python -m uavsearch.analysis.search_bound", description=__doc__.splitlines()[0])
    add_scenario_arguments(p)
    p.add_argument("--all", action="store_true", help="every shipped mode at levels 1, 2 and 3")
    return p


def main(argv: list[str] | None = None) -> int:
    """Print the bound as Markdown: one scenario (default), or ``--all`` shipped modes x levels 1-3; then, per
    scenario, the cases it does not cover and what it counts as found."""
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
    bounds = [(sc, detection_bound(sc)) for sc in scenarios]
    print("| scenario | level | " + " | ".join(_COLUMNS) + " |")
    print("|---|---|" + "---|" * len(_COLUMNS))
    for sc, b in bounds:
        print(f"| {sc.name} | {sc.level} | " + " | ".join(f"{b[k]:.3f}" for k in _COLUMNS) + " |")
    print()
    for sc, b in bounds:
        print(f"{sc.name} {sc.level}:")
        for line in b["excluded"]:
            print(f"- not covered, {line}")
        for line in b["conceded"]:
            print(f"- {line}")
        if not b["excluded"]:
            print("- every case covered: the figures are bounds")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
