"""The search-theory upper bound (uavsearch/analysis/search_bound.py): sweep widths and hulls against hand counts of
the game's footprints, the bound against the best single look and the best blind release the game allows, the cases
it concedes or does not cover, and a blind release that neutralizes in the game."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import norm

import uavsearch
from uavsearch.analysis.search_bound import (best_sweep_width_km, covered_area_km2, detection_bound, footprint_breadth_km,
                                             footprint_hull_km2, glimpse_ceiling_km, main, sweep_width_km, track_cells)
from uavsearch.game import motion, sensors
from uavsearch.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]

CAMERA = sensors.make_footprint(1.5, 1.0, 0.3, 0.0)  # the 3 x 3 box
MAD = sensors.make_footprint(1.0, 1.0, 0.8, 0.0)  # the centre and its 4 neighbours
BUOY = sensors.make_footprint(2.0, 1.0, 0.8, 0.0)


def test_the_shipped_footprints_hold_the_game_cells():
    assert (CAMERA.n_cells, MAD.n_cells, BUOY.n_cells) == (9, 5, 13)


def test_a_track_along_the_grid_moves_cell_by_cell():
    cells = track_cells(1.0, (0,), 4, (10.5, 20.5), 8, 1.0)
    assert cells == [(11, 20), (12, 20), (13, 20), (14, 20)]
    assert track_cells(1.0, (0, 2), 4, (10.5, 20.5), 8, 1.0) == [(11, 20), (11, 21), (12, 21), (12, 22)]


@pytest.mark.parametrize("pd", [0.3, 0.6])
def test_sweep_width_matches_a_hand_count_along_the_grid(pd):
    box, plus = (sensors.make_footprint(r, 1.0, pd, 0.0) for r in (1.5, 1.0))
    # one cell per look along x: each cell of the box's 3 rows is looked at 3 times
    assert sweep_width_km(1.0, [box], 1.0) == pytest.approx(3 * (1 - (1 - pd) ** 3))
    # the plus: its centre row 3 looks per cell, the rows beside it one each
    assert sweep_width_km(1.0, [plus], 1.0) == pytest.approx(1 - (1 - pd) ** 3 + 2 * pd)
    # two cells per look: the box's columns alternate 2 looks and 1 look
    assert sweep_width_km(2.0, [box], 1.0) == pytest.approx(3 * ((1 - (1 - pd) ** 2) + pd) / 2)


def test_a_sure_sensor_sweeps_its_breadth_along_the_grid():
    sure = sensors.make_footprint(1.5, 1.0, 1.0, 0.0)
    assert sweep_width_km(1.0, [sure], 1.0) == pytest.approx(3.0)
    assert sweep_width_km(1.5, [sure], 1.0) == pytest.approx(3.0)  # 1 or 2 cells per look: the box still tiles the row


def test_two_sensors_on_one_unit_miss_independently():
    both = covered_area_km2([(0, 0)], [CAMERA, MAD], 1.0)
    # the 5 cells both see are missed with 0.7 x 0.2, the 4 corners with 0.7
    assert both == pytest.approx(5 * (1 - 0.7 * 0.2) + 4 * 0.3)
    assert glimpse_ceiling_km(1.5, [CAMERA, MAD], 1.0) == pytest.approx(both / 1.5)


def test_the_uav_sweep_width_is_the_game_track_not_a_disc():
    width, pattern = best_sweep_width_km(1.5, [CAMERA, MAD], 1.0, 8)
    diagonal = sweep_width_km(1.5, [CAMERA, MAD], 1.0, (1,))
    assert width >= diagonal and pattern == (0,)  # along the grid is best, the diagonal a little less
    # more than the discs' lateral-range curve gave (2.08 km), less than every look on fresh ground
    assert 2.08 < diagonal <= width < glimpse_ceiling_km(1.5, [CAMERA, MAD], 1.0)


def _uav_footprints(sc):
    return [sensors.make_footprint(s.radius_km, sc.cell_km, s.pd, s.pfa) for s in (sc.uav.camera, sc.uav.mad)]


def test_the_bound_sweeps_the_path_free_ceiling_not_a_track():
    """The bound must hold for every path, so it takes every look on fresh ground, not the best track it measured
    (which another path might beat): the sweep width is the glimpse ceiling, above the best heading pattern's."""
    sc = load_scenario("surveillance", 1)
    b, fps, step_km = detection_bound(sc), _uav_footprints(sc), sc.uav.speed_kmh * sc.step_min / 60.0
    track, _ = best_sweep_width_km(step_km, fps, sc.cell_km, sc.n_headings)
    assert b["sweep_width_km"] == pytest.approx(glimpse_ceiling_km(step_km, fps, sc.cell_km)) and b["sweep_width_km"] > track
    # one footprint a look, one look a step: the UUV's speed adds nothing to a count per look
    assert b["uav_area_km2"] == pytest.approx(sc.n_uavs * sc.n_steps * b["look_area_km2"])
    assert b["look_area_km2"] == pytest.approx(covered_area_km2([(0, 0)], fps, sc.cell_km))


def test_the_bound_holds_and_nearly_binds_on_one_look_at_the_datum():
    """One UAV, one step, no helicopter, a UUV that barely moves: the best the team can do is to look once at the
    datum's cell, and the game lets it (the UAV starts one step west of it). The bound must be at least that look's
    exact detection (the cells' masses of the start's normal x 1 - the miss of both sensors), and at most a factor
    exp(r^2 / 2 sigma^2) above it (the disc's mass <= area x the peak density; every covered point within r of the
    datum has at least the peak x exp(-r^2 / 2 sigma^2)). A sweep width or area counted too small or too large fails."""
    sigma, step_min = 20.0, 0.5
    fields = dict(width_km=400.0, height_km=400.0, datum_km=[200.5, 200.5], intel_error_km=sigma, n_uavs=1,
                  n_helicopters=0, t_max_min=step_min, step_min=step_min, uuv={"speed_kmh": 1e-6, "evasion": False})
    sc = load_scenario("surveillance", 1, **fields)
    step_km = sc.uav.speed_kmh * step_min / 60.0
    env = uavsearch.parallel_env("surveillance", 1, red_start_km=[200.5 - step_km, 200.5], **fields)
    env.reset(seed=0)
    env.step({"uav_0": env.encode_action("uav_0", 0, [True])})  # heading 0 is east; the MAD on
    ci, cj = (int(v) for v in env.game.cells[0])
    assert (ci, cj) == sensors.cell_of(*sc.datum_km, sc.cell_km, sc.nx, sc.ny)  # the look is the team's to make
    both = sensors.combine(*_uav_footprints(sc))  # the game's own miss of the camera and the MAD together

    def mass(lo_km: float, mean_km: float) -> float:  # P(the start's coordinate falls in [lo, lo + cell))
        return norm.cdf((lo_km + sc.cell_km - mean_km) / sigma) - norm.cdf((lo_km - mean_km) / sigma)

    exact, r = 0.0, 0.0
    for di, dj in zip(*np.nonzero(both.mask)):
        i, j = ci + di - both.half, cj + dj - both.half
        exact += mass(i * sc.cell_km, sc.datum_km[0]) * mass(j * sc.cell_km, sc.datum_km[1]) * (1.0 - float(both.miss[di, dj]))
        r = max(r, math.hypot(abs(di - both.half) + 0.5, abs(dj - both.half) + 0.5) * sc.cell_km)  # its far corner
    b = detection_bound(sc)
    assert b["excluded"] == []  # no evasion: the figure is a bound here
    assert exact <= b["bound"] <= exact * math.exp(r**2 / (2 * sigma**2)) + b["edge_mass"] + b["protected_mass"]


def test_the_buoy_breadth_is_its_widest_extent():
    # the 13-cell diamond spans 5 cells along an axis, a little more on the slant through opposite corners
    assert footprint_breadth_km(BUOY, 1.0) == pytest.approx(2 * (2.5 * 5 + 0.5) / math.sqrt(26), rel=1e-4)
    assert footprint_breadth_km(CAMERA, 1.0) == pytest.approx(3 * math.sqrt(2), rel=1e-4)


def test_the_buoy_hull_is_counted_by_hand():
    # the diamond (rows of 1, 3, 5, 3, 1 cells): a 5 x 5 square less four corner triangles of legs 2, 17 cells,
    # more than its 13: a moving target's band is swept by the hull, not by the cells alone
    assert footprint_hull_km2(BUOY, 1.0) == pytest.approx(25 - 4 * 2)
    assert footprint_hull_km2(CAMERA, 1.0) == pytest.approx(9) and footprint_hull_km2(BUOY, 0.5) == pytest.approx(17 / 4)


def test_the_bound_grows_with_time_and_force_and_falls_with_the_spread():
    base = detection_bound(load_scenario("surveillance", 1))
    assert 0.0 < base["random_search"] < base["bound"] < 1.0
    for change in ({"t_max_min": 60.0}, {"n_uavs": 4}, {"helicopter": {"sonar_buoys": 12}}):
        assert detection_bound(load_scenario("surveillance", 1, **change))["bound"] > base["bound"], change
    assert detection_bound(load_scenario("surveillance", 1, intel_error_km=9.0))["bound"] < base["bound"]
    area = base["uav_area_km2"] + base["buoy_area_km2"]
    expected = 1 - math.exp(-area / (2 * math.pi * base["sigma_km"] ** 2)) + base["edge_mass"] + base["protected_mass"]
    assert base["bound"] == pytest.approx(expected)
    assert base["edge_mass"] >= base["outside_mass"]  # a start outside the sea is one of the starts the edge clips


@pytest.mark.filterwarnings("ignore:Scenario.uuv.routes leave the sea")  # on purpose: the edge is what is tested
def test_mass_clipped_onto_the_edge_counts_as_found():
    near = load_scenario("surveillance", 1, datum_km=[3.0, 25.0])
    def tail(d):  # P(N(0, 5.8^2) > d)
        return 0.5 * math.erfc(d / 5.8 / math.sqrt(2))

    # 3 km from the west edge, 97 from the east, 25 from the south and north edges
    assert detection_bound(near)["outside_mass"] == pytest.approx(tail(3.0) + tail(97.0) + 2 * tail(25.0), rel=1e-9)


def test_a_route_clipped_by_the_sea_edge_counts_as_found():
    """One route straight north: its first waypoint is steered by from the start, its second never within T_max (the
    UUV travels less than the first leg), so only a start whose first waypoint the northern edge clips counts."""
    first, second = 10.0, 40.0
    sc = load_scenario("surveillance", 1, uuv={"routes": [[[0.0, first], [0.0, second]]]})
    assert sc.uuv.speed_kmh * sc.t_max_min / 60.0 < first
    s, (x, y) = sc.intel_error_km, sc.datum_km
    kept = ((norm.cdf((sc.width_km - x) / s) - norm.cdf(-x / s))
            * (norm.cdf((sc.height_km - first - y) / s) - norm.cdf(-y / s)))
    b = detection_bound(sc)
    assert b["edge_mass"] == pytest.approx(1.0 - kept, rel=1e-9) and b["protected_mass"] == 0.0
    assert b["conceded"] and b["conceded"][0].startswith("sea's edge:")


def test_evasion_is_named_where_the_bound_does_not_cover_it():
    on = detection_bound(load_scenario("surveillance", 1))
    assert len(on["excluded"]) == 1 and on["excluded"][0].startswith("evasion:")
    assert detection_bound(load_scenario("surveillance", 1, uuv={"evasion": False}))["excluded"] == []
    assert detection_bound(load_scenario("surveillance", 1, uuv={"detect_radius_km": 0.0}))["excluded"] == []  # hears none


def test_interception_concedes_its_protected_point():
    """Every interception route is shorter than the UUV's travel in the cue's age and T_max (one step spare), so every
    UUV turns for the fixed protected point in time, the translation fails on all of them, and the bound says nothing
    there (1). Evasion is not covered either."""
    sc = load_scenario("interception", 1)
    step_km = sc.uuv.speed_kmh * sc.step_min / 60.0
    for route in sc.uuv.routes:
        legs = np.diff(np.vstack([[0.0, 0.0], route]), axis=0)
        assert np.hypot(*legs.T).sum() + step_km <= sc.uuv.speed_kmh * (sc.cue_age_min + sc.t_max_min) / 60.0
    b = detection_bound(sc)
    assert b["edge_mass"] + b["protected_mass"] == pytest.approx(1.0) and b["bound"] == 1.0
    assert any(c.startswith("protected point:") for c in b["conceded"])
    assert len(b["excluded"]) == 1 and b["excluded"][0].startswith("evasion:")


def _best_release_kill(pk_max: float, weapon_sigma_km: float, sigma_km: float, n: int = 20000) -> float:
    """E[P_kill] of one release at the mean of the UUV's circular normal of ``sigma_km``: the game's kill_probability
    integrated over the distance's Rayleigh density (midpoint rule out to 12 sigma)."""
    dr = 12.0 * sigma_km / n
    r = (np.arange(n) + 0.5) * dr
    density = r / sigma_km**2 * np.exp(-r**2 / (2 * sigma_km**2))
    return float(sum(sensors.kill_probability(float(d), pk_max, weapon_sigma_km) * w for d, w in zip(r, density)) * dr)


def test_success_in_countermeasures_adds_the_best_blind_releases():
    """A kill needs no detection, so in countermeasures success is bounded by detection plus every weapon released
    blind at the best point (the UUV's mean): the term is T x that release's kill chance, exactly."""
    sc = load_scenario("countermeasures", 1, t_max_min=5.0)  # short: the detection bound well below 1
    b = detection_bound(sc)
    hp = sc.helicopter
    best = _best_release_kill(hp.weapon_pk_max, hp.weapon_sigma_km, sc.intel_error_km)
    assert b["blind_release"] == pytest.approx(sc.n_helicopters * hp.torpedoes * best, rel=1e-4)
    assert b["success_bound"] == pytest.approx(b["bound"] + b["blind_release"]) and b["success_bound"] > b["bound"]
    assert any(c.startswith("blind release:") for c in b["conceded"])
    plain = detection_bound(load_scenario("surveillance", 1, t_max_min=5.0))  # there success is a buoy's detection
    assert plain["blind_release"] == 0.0 and plain["success_bound"] == plain["bound"]


@pytest.mark.filterwarnings("ignore:Scenario.uuv.routes leave the sea")  # the small sea: a test of the release
def test_a_blind_release_neutralizes_in_countermeasures(small):
    """The game pins the exception: no sensor detects the UUV (the UAVs fly away west, no buoy is laid), the
    helicopter (slow enough to sit on it; the test reads the truth) releases over the UUV's true position, and the
    UUV is neutralized: success without a detection."""
    env = small("countermeasures", helicopter={"speed_kmh": 40.0, "weapon_pk_max": 1.0})
    sc = env.scenario
    heli, step_km, vectors = sc.n_uavs, sc.helicopter.speed_kmh * sc.step_min / 60.0, motion.heading_vectors(sc.n_headings)
    env.reset(seed=0)
    infos, released = {}, 0
    while env.agents:
        u, (hx, hy) = env.game.uuv, env.game.units[heli, :2]  # ground truth, read by the test only
        ends = [(math.hypot(hx + vx * step_km - u.x, hy + vy * step_km - u.y), k) for k, (vx, vy) in enumerate(vectors)]
        d, heading = min(ends)
        release = d < 0.2
        acts = {a: env.encode_action(a, sc.n_headings // 2, []) for a in env.agents if a.startswith("uav")}
        acts["helicopter_0"] = env.encode_action("helicopter_0", heading, [release, False])
        _, _, _, _, infos = env.step(acts)
        released += release
    i = infos["helicopter_0"]
    assert released >= 1 and i["neutralized"] and i["success"]
    assert not i["detected"] and i["first_detection_min"] is None and env.game.buoys == []
    assert detection_bound(sc)["blind_release"] > 0.0  # and the bound counts it


def test_the_docs_state_the_exception_and_no_draft_headers():
    results, bound = (ROOT / "docs" / name for name in ("results.md", "search_bound.md"))
    for page in (results, bound):
        text = page.read_text()
        assert "Success needs a detection" not in text and "Proposed README text" not in text, page.name
    assert "(proposal for the README)" not in (ROOT / "docs" / "evaluation_statistics.md").read_text().splitlines()[0]


def test_cli_prints_a_markdown_table(capsys):
    assert main(["--scenario", "surveillance", "--level", "2"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("| scenario | level | sweep_width_km") and out[2].startswith("| surveillance | 2 |")
    # below the table, the scenario's cases: evasion is not covered (the shipped scenarios evade)
    assert out[4] == "surveillance 2:" and out[5].startswith("- not covered, evasion:")
    assert main(["--scenario", "harbour"]) == 2
    assert "unknown scenario 'harbour'" in capsys.readouterr().err
