"""The search-theory upper estimate (uavsearch/search_bound.py)."""

from __future__ import annotations

import math

import pytest

import uavsearch
from uavsearch.evaluation import run_episode
from uavsearch.scenario import load_scenario
from uavsearch.search_bound import detection_bound, main, sweep_width_km
from uavsearch.teams import make_team


def test_a_sure_sensor_glimpsing_often_sweeps_its_diameter():
    assert sweep_width_km(0.01, [(1.5, 1.0)]) == pytest.approx(3.0, rel=1e-3)
    # a weak sensor sweeps less, and two sensors more than either alone
    weak = sweep_width_km(1.5, [(1.5, 0.3)])
    both = sweep_width_km(1.5, [(1.5, 0.3), (1.0, 0.8)])
    assert weak < 3.0 and both > max(weak, sweep_width_km(1.5, [(1.0, 0.8)]))


def test_the_bound_grows_with_time_and_force_and_falls_with_the_spread():
    base = detection_bound(load_scenario("surveillance", 1))
    assert 0.0 < base["random_search"] < base["cookie_cutter"] < 1.0
    assert detection_bound(load_scenario("surveillance", 1, t_max_min=60.0))["cookie_cutter"] > base["cookie_cutter"]
    assert detection_bound(load_scenario("surveillance", 1, n_uavs=4))["cookie_cutter"] > base["cookie_cutter"]
    assert detection_bound(load_scenario("surveillance", 1, intel_error_km=9.0))["cookie_cutter"] < base["cookie_cutter"]
    area = base["uav_area_km2"] + base["buoy_area_km2"]
    assert base["cookie_cutter"] == pytest.approx(1 - math.exp(-area / (2 * math.pi * base["sigma_km"] ** 2)))


def test_the_greedy_team_detects_no_more_than_the_bound():
    env = uavsearch.parallel_env("surveillance", 1)
    detected = [run_episode(env, make_team("greedy", env, 0), seed).detected for seed in range(30)]
    assert sum(detected) / len(detected) <= detection_bound(env.scenario)["cookie_cutter"]


def test_cli_prints_a_markdown_table(capsys):
    assert main(["--scenario", "surveillance", "--level", "2"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("| quantity | value |") and "cookie_cutter" in out
