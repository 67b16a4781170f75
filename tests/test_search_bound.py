"""The search-theory upper bound (uavsearch/analysis/search_bound.py): sweep widths against hand counts of the game's
footprints, and the bound against the detection rate the shipped teams measure."""

from __future__ import annotations

import math

import pytest

import uavsearch
from uavsearch.evaluation import run_episode
from uavsearch.game import sensors
from uavsearch.scenario import load_scenario
from uavsearch.analysis.search_bound import (best_sweep_width_km, covered_area_km2, detection_bound, footprint_breadth_km,
                                    glimpse_ceiling_km, main, sweep_width_km, track_cells)
from uavsearch.teams import TEAMS, make_team
from uavsearch.teams.plan import PLANS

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


def test_the_buoy_breadth_is_its_widest_extent():
    # the 13-cell diamond spans 5 cells along an axis, a little more on the slant through opposite corners
    assert footprint_breadth_km(BUOY, 1.0) == pytest.approx(2 * (2.5 * 5 + 0.5) / math.sqrt(26), rel=1e-4)
    assert footprint_breadth_km(CAMERA, 1.0) == pytest.approx(3 * math.sqrt(2), rel=1e-4)


def test_the_bound_grows_with_time_and_force_and_falls_with_the_spread():
    base = detection_bound(load_scenario("surveillance", 1))
    assert 0.0 < base["random_search"] < base["bound_transit_speed"] < base["bound"] < 1.0
    for change in ({"t_max_min": 60.0}, {"n_uavs": 4}, {"helicopter": {"sonar_buoys": 12}}):
        assert detection_bound(load_scenario("surveillance", 1, **change))["bound"] > base["bound"], change
    assert detection_bound(load_scenario("surveillance", 1, intel_error_km=9.0))["bound"] < base["bound"]
    area = base["uav_area_km2"] + base["buoy_area_km2"]
    expected = 1 - math.exp(-area / (2 * math.pi * base["sigma_km"] ** 2)) + base["outside_mass"]
    assert base["bound"] == pytest.approx(expected)


def test_mass_clipped_onto_the_edge_counts_as_found():
    near = load_scenario("surveillance", 1, datum_km=[3.0, 25.0])
    def tail(d):  # P(N(0, 5.8^2) > d)
        return 0.5 * math.erfc(d / 5.8 / math.sqrt(2))

    # 3 km from the west edge, 97 from the east, 25 from the south and north edges
    assert detection_bound(near)["outside_mass"] == pytest.approx(tail(3.0) + tail(97.0) + 2 * tail(25.0), rel=1e-9)


@pytest.mark.parametrize("mode, level", [
    ("surveillance", 1),
    *[pytest.param(m, lv, marks=pytest.mark.slow) for m, lv in
      [("surveillance", 2), ("surveillance", 3), ("interception", 1), ("countermeasures", 1), ("countermeasures", 3)]],
])
def test_no_shipped_team_detects_more_than_the_bound(mode, level):
    env = uavsearch.parallel_env(mode, level)
    bound = detection_bound(env.scenario)["bound"]
    rates = {}
    for team in TEAMS:  # every shipped team, a new one included
        episodes = 200
        if team == "rollout":  # the planner costs ~2 s an episode: 50 episodes, on the fast cell only
            if level != 1 or mode != "surveillance":
                continue
            episodes = 50
        if team == "plan" and not (PLANS / f"{mode}-{level}.yml").is_file():
            continue  # no plan ships for this scenario
        detected = [run_episode(env, make_team(team, env, 0), seed).detected for seed in range(10000, 10000 + episodes)]
        rates[team] = sum(detected) / len(detected)
        assert rates[team] <= bound, (team, rates[team], bound)
    assert rates["greedy"] > 0.1  # the teams do detect: the check has something to bound


@pytest.mark.usefixtures("one_torch_thread")
def test_the_best_shipped_student_detects_less_than_the_bound():
    """The shipped learned team that detects most (the student of the 4-buoy plan with late buoys, 77% success over
    5,000 tuning episodes) on its own observation fields: the bound holds for it as for the non-learned teams."""
    from pathlib import Path

    from uavsearch import evaluation

    run = Path(__file__).resolve().parents[1] / "models" / "mappo-plan4-advised"
    _, _, model = evaluation.load_run(run)
    sc = evaluation.trained_scenario(run)
    env = evaluation.model_env(model, sc, sc.level)
    team = evaluation.TrainedTeam(model, env)
    detected = [evaluation.run_episode(env, team, seed).detected for seed in range(10000, 10200)]
    rate, bound = sum(detected) / len(detected), detection_bound(sc)["bound"]
    assert 0.7 < rate <= bound, (rate, bound)


def test_cli_prints_a_markdown_table(capsys):
    assert main(["--scenario", "surveillance", "--level", "2"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("| scenario | level | sweep_width_km") and out[2].startswith("| surveillance | 2 |")
    assert main(["--scenario", "harbour"]) == 2
    assert "unknown scenario 'harbour'" in capsys.readouterr().err
