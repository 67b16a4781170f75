"""Scenario loading and validation: every error names the bad key and says what is allowed."""

from __future__ import annotations

import re
import warnings

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import uavsearch
from uavsearch.config import ConfigError, from_dict, parse_assignments, to_dict
from uavsearch.scenario import MODES, AdvisorSpec, Scenario, UAVSpec, available_scenarios, load_scenario


def test_available_scenarios_are_the_modes():
    assert available_scenarios() == sorted(MODES)


@pytest.mark.parametrize("name", MODES)
@pytest.mark.parametrize("level", [1, 2, 3])
def test_every_shipped_scenario_and_level_loads(name, level):
    sc = load_scenario(name, level)
    assert isinstance(sc, Scenario)
    assert sc.mode == name and sc.name == name and sc.level == level
    assert sc.n_steps >= 1 and sc.nx >= 1 and sc.ny >= 1
    if name == "interception":
        assert sc.protected_point_km is not None


def test_levels_get_harder():
    for name in MODES:
        l1, l2, l3 = (load_scenario(name, k) for k in (1, 2, 3))
        assert l1.intel_error_km < l2.intel_error_km < l3.intel_error_km or l1.cue_age_min < l2.cue_age_min < l3.cue_age_min
        assert l1.uuv.detect_radius_km < l2.uuv.detect_radius_km < l3.uuv.detect_radius_km
    # nested overrides merge into the level-1 values instead of replacing them
    l1, l3 = load_scenario("surveillance", 1), load_scenario("surveillance", 3)
    assert l3.uav.camera.pfa > l1.uav.camera.pfa  # level 3 overrides only the camera's pfa ...
    assert l3.uav.camera.pd == l1.uav.camera.pd and l3.uav.camera.radius_km == l1.uav.camera.radius_km  # ... not these
    assert l3.helicopter.buoy.pd == l1.helicopter.buoy.pd and l3.helicopter.speed_kmh == l1.helicopter.speed_kmh


def test_level_1_surveillance_is_the_papers_setup():
    sc = load_scenario("surveillance", 1)
    assert (sc.width_km, sc.height_km, sc.cell_km) == (100.0, 50.0, 1.0)
    assert (sc.nx, sc.ny) == (100, 50)
    assert sc.n_uavs == 2 and sc.n_helicopters == 1
    assert sc.agents == ["uav_0", "uav_1", "helicopter_0"]
    assert sc.n_steps == round(sc.t_max_min / sc.step_min)


def test_n_steps_rounds_up():
    assert load_scenario("surveillance", t_max_min=10.0, step_min=3.0).n_steps == 4
    assert load_scenario("surveillance", t_max_min=10.0, step_min=2.5).n_steps == 4


# -- errors ----------------------------------------------------------------------------------------------------------
def _error(**kw) -> str:
    with pytest.raises(ConfigError) as info:
        load_scenario("surveillance", **kw)
    return str(info.value)


def test_unknown_top_level_key():
    msg = _error(bogus=1)
    assert "'bogus'" in msg and "allowed keys" in msg
    assert "width_km" in msg and "n_uavs" in msg


def test_unknown_nested_key():
    msg = _error(uav={"bogus": 1})
    assert "'bogus'" in msg and "Scenario.uav" in msg
    assert "speed_kmh" in msg and "endurance_min" in msg
    msg = _error(uav={"camera": {"range_km": 2}})
    assert "'range_km'" in msg and "Scenario.uav.camera" in msg and "radius_km" in msg and "pfa" in msg


def test_bad_literal():
    msg = _error(mode="patrol")
    assert "Scenario.mode" in msg and "'patrol'" in msg
    for m in MODES:
        assert repr(m) in msg


@pytest.mark.parametrize(
    "kw, key, allowed",
    [({"uav": {"camera": {"pd": 1.5}}}, "Scenario.uav.camera.pd", "[0.0, 1.0]"),
     ({"uav": {"speed_kmh": -5.0}}, "Scenario.uav.speed_kmh", "(0.0, 10000.0]"),
     ({"helicopter": {"speed_kmh": 0.0}}, "Scenario.helicopter.speed_kmh", "(0.0, 10000.0]"),
     ({"uuv": {"speed_kmh": 1e200}}, "Scenario.uuv.speed_kmh", "(0.0, 10000.0]"),
     ({"n_uavs": 99}, "Scenario.n_uavs", "[0, 16]"),
     ({"reward": {"pheromone_evaporation_per_min": 1.0}}, "Scenario.reward.pheromone_evaporation_per_min", "[0.0, 1.0)"),
     ({"helicopter": {"buoy": {"pfa": -0.1}}}, "Scenario.helicopter.buoy.pfa", "[0.0, 1.0]")],
)
def test_out_of_range(kw, key, allowed):
    msg = _error(**kw)
    assert key in msg and "out of range" in msg and allowed in msg


@pytest.mark.parametrize(
    "kw, key",
    [({"width_km": "wide"}, "Scenario.width_km"),
     ({"n_uavs": 1.5}, "Scenario.n_uavs"),
     ({"n_uavs": True}, "Scenario.n_uavs"),
     ({"collision_avoidance": "yes"}, "Scenario.collision_avoidance"),
     ({"uav": 3}, "Scenario.uav"),
     ({"datum_km": 5.0}, "Scenario.datum_km"),
     ({"datum_km": [1.0, 2.0, 3.0]}, "Scenario.datum_km"),
     ({"datum_km": [1.0, "x"]}, "Scenario.datum_km[1]"),
     ({"uuv": {"speed_kmh": float("nan")}}, "Scenario.uuv.speed_kmh"),
     ({"name": 5}, "Scenario.name")],
)
def test_wrong_type(kw, key):
    assert key in _error(**kw)


def test_validate_cross_field_rules():
    assert "obs_patch_cells" in _error(obs_patch_cells=10)
    assert "datum_km" in _error(datum_km=[150.0, 10.0])
    assert "n_uavs + n_helicopters" in _error(n_uavs=0, n_helicopters=0)
    with pytest.raises(ConfigError, match="protected_point_km"):
        load_scenario("interception", protected_point_km=None)
    assert "routes" in _error(uuv={"routes": []})


def test_unknown_scenario_name():
    with pytest.raises(ConfigError) as info:
        load_scenario("patrol")
    msg = str(info.value)
    assert "'patrol'" in msg
    for name in MODES:
        assert name in msg


def test_unknown_level():
    with pytest.raises(ConfigError) as info:
        load_scenario("countermeasures", 7)
    assert "level 7" in str(info.value) and "[1, 2, 3]" in str(info.value)
    with pytest.raises(ConfigError, match=r"level 0 .*\[1, 2, 3\]"):
        load_scenario("surveillance", 0)
    with pytest.raises(ConfigError):
        load_scenario("surveillance", "2")


def test_missing_yaml_path(tmp_path):
    path = tmp_path / "nope.yml"
    with pytest.raises(ConfigError) as info:
        load_scenario(str(path))
    assert "nope.yml" in str(info.value) and "does not exist" in str(info.value)


# -- user YAML and overrides ------------------------------------------------------------------------------------------
def test_user_yaml_by_path_loads(tmp_path):
    path = tmp_path / "mine.yml"
    path.write_text(yaml.safe_dump({
        "mode": "countermeasures", "width_km": 30.0, "height_km": 20.0, "datum_km": [15.0, 10.0],
        "red_start_km": [5.0, 10.0], "helicopter": {"torpedoes": 4},
        "levels": {1: {}, 2: {"uuv": {"speed_kmh": 15.0}}},
    }))
    sc = load_scenario(path)
    assert sc.name == "mine" and sc.mode == "countermeasures" and (sc.nx, sc.ny) == (30, 20)
    assert sc.helicopter.torpedoes == 4 and sc.helicopter.sonar_buoys == 6  # the rest are defaults
    assert load_scenario(str(path), 2).uuv.speed_kmh == 15.0
    env = uavsearch.parallel_env(str(path))
    obs, _ = env.reset(seed=0)
    assert set(obs) == {"uav_0", "uav_1", "helicopter_0"}


def test_user_yaml_without_levels_has_only_level_1(tmp_path):
    path = tmp_path / "flat.yaml"
    path.write_text("width_km: 30.0\nheight_km: 20.0\ndatum_km: [15.0, 10.0]\nred_start_km: [5.0, 10.0]\n")
    assert load_scenario(path).width_km == 30.0
    with pytest.raises(ConfigError, match=r"allowed: \[1\]"):
        load_scenario(path, 2)


def test_user_yaml_errors_name_the_key(tmp_path):
    path = tmp_path / "bad.yml"
    path.write_text("uav:\n  camera:\n    pd: 2.0\n")
    with pytest.raises(ConfigError, match=r"Scenario\.uav\.camera\.pd"):
        load_scenario(path)
    path.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="mapping"):
        load_scenario(path)


def test_overrides_through_parallel_env_apply_and_merge():
    env = uavsearch.parallel_env("surveillance", uav={"speed_kmh": 200.0}, t_max_min=10.0)
    sc = env.scenario
    assert sc.uav.speed_kmh == 200.0
    assert sc.uav.endurance_min == 120.0 and sc.uav.camera.pd == 0.3  # the rest of uav is the scenario's
    assert sc.t_max_min == 10.0 and sc.n_steps == 20
    assert env.model.step_km[0] == pytest.approx(200.0 * sc.step_min / 60.0)
    # the override changes the game: a UAV flies 200 km/h
    env.reset(seed=0)
    x0 = env.state()[0] * sc.width_km
    env.step({a: env.encode_action(a, 0, []) for a in env.agents})
    assert env.state()[0] * sc.width_km - x0 == pytest.approx(200.0 * sc.step_min / 60.0, rel=1e-5)


def test_overrides_through_parallel_env_are_validated():
    with pytest.raises(ConfigError, match=r"Scenario\.uav\.speed_kmh"):
        uavsearch.parallel_env("surveillance", uav={"speed_kmh": -1.0})
    with pytest.raises(ConfigError, match="'warp'"):
        uavsearch.parallel_env("surveillance", uav={"warp": 9})
    with pytest.raises(ConfigError, match="'patrol'"):
        uavsearch.parallel_env("patrol")


def test_a_scenario_object_round_trips():
    sc = load_scenario("interception", 2)
    again = load_scenario(sc)
    assert again.protected_point_km == sc.protected_point_km and again.uuv == sc.uuv
    assert from_dict(Scenario, to_dict(sc)) == sc
    assert load_scenario(sc, n_uavs=3).n_uavs == 3


def test_from_dict_defaults_and_errors():
    assert from_dict(UAVSpec, {}) == UAVSpec()
    with pytest.raises(ConfigError, match="must be a mapping"):
        from_dict(UAVSpec, [1, 2])


def test_parse_assignments():
    out = parse_assignments(["uav.speed_kmh=200", "reward.target=2.5", "mode=interception", "uav.camera.pd=0.4",
                             "collision_avoidance=false", "datum_km=[10, 5]", "reported_course_deg=null"])
    assert out == {"uav": {"speed_kmh": 200, "camera": {"pd": 0.4}}, "reward": {"target": 2.5}, "mode": "interception",
                   "collision_avoidance": False, "datum_km": [10, 5], "reported_course_deg": None}
    sc = load_scenario("surveillance", **parse_assignments(["uav.speed_kmh=200", "uav.camera.pd=0.4"]))
    assert sc.uav.speed_kmh == 200.0 and sc.uav.camera.pd == 0.4
    with pytest.raises(ConfigError, match="key=value"):
        parse_assignments(["uav.speed_kmh"])
    assert parse_assignments(["name=a=b"]) == {"name": "a=b"}


def test_a_partial_nested_override_keeps_the_fields_own_defaults():
    """countermeasures level 3 sets only the UAV camera's pfa; its radius and pd stay the UAV camera's (1.5 km, 0.3),
    not a bare SensorSpec's (pd 0.5)."""
    from uavsearch.scenario import SensorSpec, UAVSpec

    cam = load_scenario("countermeasures", 3).uav.camera
    assert (cam.radius_km, cam.pd, cam.pfa) == (UAVSpec().camera.radius_km, UAVSpec().camera.pd, 0.01)
    assert SensorSpec().pd != cam.pd  # the bare default differs, so the test would catch the old merge
    assert load_scenario("countermeasures", 1, uav={"mad": {"pd": 0.9}}).uav.mad.radius_km == UAVSpec().mad.radius_km


@pytest.mark.parametrize("advisor, match", [
    ({"buoy_drop": "centre"}, r"Scenario\.advisor\.buoy_drop = 'centre' is not allowed; allowed values: 'peak', 'cover'"),
    ({"helicopter_waits": "peak"}, r"Scenario\.advisor\.helicopter_waits .*'centre', 'uav'"),
    ({"search_buoys": 7}, r"Scenario\.advisor\.search_buoys = 7; allowed: a whole number in \[0, 6\]"),
    ({"late_buoys": [28, 26]},
     r"Scenario\.advisor\.late_buoys = \[28\.0, 26\.0\]; allowed: ascending minutes in \(0, 30\.0\]"),
    ({"late_buoys": [0]}, r"Scenario\.advisor\.late_buoys .*ascending minutes in \(0, 30\.0\]"),
    ({"late_buoys": [31]}, r"Scenario\.advisor\.late_buoys .*ascending minutes in \(0, 30\.0\]"),
    ({"search_buoys": 5, "late_buoys": [26, 28]}, r"at most 1 \(the buoys not laid to search\)"),
    ({"kept": 2}, r"unknown key\(s\) 'kept' in Scenario\.advisor; allowed keys: search_buoys, helicopter_waits"),
])
def test_the_advisors_settings_are_validated(advisor, match):
    with pytest.raises(ConfigError, match=match):
        load_scenario("surveillance", 1, obs_advice=True, advisor=advisor)


def test_the_advisors_settings_load_typed_and_default_to_greedys():
    assert load_scenario("surveillance", 1).advisor == AdvisorSpec(0, "centre", "peak", ())
    sc = load_scenario("surveillance", 1, advisor={"search_buoys": 4, "late_buoys": [26, 28]})
    assert sc.advisor == AdvisorSpec(4, "centre", "peak", (26.0, 28.0))


def test_an_advisor_without_a_helicopter_has_no_late_buoys():
    """The rule GreedyTeam applies when it is built (``late_buoys_fit``) rejects the scenario when it loads."""
    with pytest.raises(ConfigError, match=r"Scenario\.advisor\.late_buoys = \[26\.0\]; .*at most 0"):
        load_scenario("surveillance", 1, n_helicopters=0, advisor={"late_buoys": [26]})
    assert load_scenario("surveillance", 1, n_helicopters=0).advisor.late_buoys == ()


def test_a_six_line_file_starts_from_a_shipped_scenario(tmp_path):
    """`base: surveillance`: only the changed fields, every other field (and each level) the shipped scenario's,
    not the code's defaults (prior_sigma_km 5.8, not 4.0)."""
    yml = tmp_path / "harbour.yml"
    yml.write_text("base: surveillance\nwidth_km: 60.0\nheight_km: 40.0\ndatum_km: [30.0, 20.0]\n"
                   "red_start_km: [20.0, 20.0]\nuav: {speed_kmh: 150.0}\n")
    for level in (1, 2, 3):
        mine, shipped = load_scenario(yml, level), load_scenario("surveillance", level)
        assert (mine.name, mine.width_km, mine.uav.speed_kmh) == ("harbour", 60.0, 150.0)
        assert mine.uav.camera == shipped.uav.camera and mine.uuv == shipped.uuv  # merged, not replaced
        assert (mine.prior_sigma_km, mine.intel_error_km) == (shipped.prior_sigma_km, shipped.intel_error_km)
    at = tmp_path / "at.yml"
    at.write_text("base: {scenario: surveillance, level: 3}\nt_max_min: 20.0\n")
    three = load_scenario("surveillance", 3)
    got = load_scenario(at)
    assert got.prior_sigma_km == three.prior_sigma_km and got.t_max_min == 20.0
    with pytest.raises(ConfigError, match="defines no levels"):
        load_scenario(at, 2)  # its base's levels are not its own


@pytest.mark.parametrize("text, message", [
    ("base: harbour\n", "base 'harbour' is not a shipped scenario; allowed: countermeasures, interception"),
    ("base: {scenario: surveillance, level: 7}\n", "base level = 7; allowed: [1, 2, 3]"),
    ("base: {name: surveillance}\n", "allowed: a shipped scenario name or a YAML path"),
    ("base: me.yml\n", "leads back to itself"),
])
def test_a_bad_base_is_named(tmp_path, text, message):
    yml = tmp_path / "me.yml"
    yml.write_text(text)
    with pytest.raises(ConfigError, match=re.escape(message)):
        load_scenario(yml)


def test_routes_that_leave_the_sea_are_said(tmp_path):
    yml = tmp_path / "small.yml"
    yml.write_text("base: surveillance\nwidth_km: 8.0\nheight_km: 8.0\ndatum_km: [4.0, 4.0]\n"
                   "red_start_km: [2.0, 4.0]\n")
    # route 0 heads east: 4 km + 9.26 km/h x 0.5 h = 8.6 km, past the 8 km edge
    with pytest.warns(UserWarning, match=r"routes leave the sea: .* route 0 to \(8.6, 4.0\) km, route 1 to"):
        load_scenario(yml)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the shipped scenarios keep their UUV on the sea
        for name in ("surveillance", "interception", "countermeasures"):
            for level in (1, 2, 3):
                load_scenario(name, level)


# -- limits (issue 30, item 3): what a game would cost, and derived quantities, refused when the scenario loads --------
@pytest.mark.parametrize("kw, message", [
    # 5.4 GB in 42 s before a MemoryError, on 556e07b
    ({"width_km": 10000.0, "height_km": 10000.0},
     ("Scenario.cell_km = 1 makes 100,000,000 cells of the 10000 x 10000 km sea (width_km / cell_km x height_km / "
      "cell_km); allowed: at most 1,000,000 cells: cell_km in [10, 10000] here")),
    ({"width_km": 100000.0, "height_km": 100000.0}, "allowed: at most 1,000,000 cells: cell_km in [100, 100000]"),
    ({"cell_km": 1e-5}, "Scenario.cell_km = 1e-05 makes 50,000,000,000,000 cells"),  # tracebacks
    ({"step_min": 1e-7},  # hung
     ("Scenario.step_min = 1e-07 makes 300,000,000 steps an episode (t_max_min / step_min = 30 / 1e-07); allowed: "
      "at most 100,000 steps: step_min in [0.0003, 30]")),
    ({"t_max_min": 1e5, "step_min": 1e6},  # hung
     "Scenario.step_min = 1e+06 is longer than an episode; allowed: (0, 100000] (t_max_min)"),
    ({"t_max_min": 1e5, "step_min": 1e5},  # 10^9 sub-steps of the prediction
     ("Scenario.t_max_min = 100000 with uuv.speed_kmh = 9.26 and cell_km = 1 makes an episode update the belief's "
      "cells ~8.3e+12 times")),
    ({"width_km": 1.0, "height_km": 1.0, "cell_km": 0.001, "datum_km": [0.5, 0.5], "red_start_km": [0.5, 0.5]},
     "Scenario.cell_km = 0.001 with helicopter.buoy.radius_km = 2 makes one game take ~1,718 MiB"),
    ({"cell_km": 1000.0},
     "Scenario.cell_km = 1000 is larger than the 100 x 50 km sea (width_km x height_km); allowed: (0, 50]"),
    # 147 NaNs an agent from reset(), then a crash inside torch
    ({"prior_sigma_km": 1e-6},
     ("Scenario.prior_sigma_km = 1e-06 puts no prior mass on the sea: the cell centre nearest the datum (datum_km = "
      "[50.0, 25.0], cell_km = 1) is 0.707 km from it")),
    ({"cell_km": 50.0, "prior_sigma_km": 0.1}, "allowed: prior_sigma_km >= 0.676 here, or a datum nearer a cell centre"),
])
def test_a_game_too_large_or_without_prior_mass_is_refused_naming_the_field(kw, message):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # routes leaving a small sea
        msg = _error(**kw)
    assert message in msg and len(msg.splitlines()) == 1, msg


def _alias_bomb(levels: int) -> str:
    """A YAML "billion laughs" inside the real field ``red_start_km`` (a 400-byte file): item k of the list is 9
    aliases of item k - 1, so the list expands to 9 + 9^2 + ... + 9^levels values."""
    items = [f"  - &l1 [{', '.join(['1.0'] * 9)}]"]
    items += [f"  - &l{k} [{', '.join([f'*l{k - 1}'] * 9)}]" for k in range(2, levels + 1)]
    return "red_start_km:\n" + "\n".join(items) + "\n"


def test_an_alias_bomb_is_refused_at_once_and_messages_cut_long_values(tmp_path):
    """9^7 values through aliases: refused before anything walks them, naming the file and the line; on 556e07b the
    error message repr()ed the expanded value (here 30 MB; the issue's 9^9 took 2.9 GB and 45 s)."""
    import time

    path = tmp_path / "bomb.yml"
    path.write_text(_alias_bomb(7))
    started = time.monotonic()
    msg = _file_error(path)
    assert time.monotonic() - started < 2.0 and len(msg) < 400, msg[:400]
    assert msg.startswith(f"{path}:8: it holds more than 1,000,000 values once its aliases (*name) are expanded; "
                          "allowed: a scenario"), msg
    path.write_text(_alias_bomb(5))  # 66,429 values: within the bound, and the message shows their start only
    msg = _file_error(path)
    assert msg.startswith(f"{path}: Scenario.red_start_km must have 2 entries, got 5: [[1.0, 1.0, 1.0, "), msg
    assert len(msg) - len(str(path)) < 150, msg
    path.write_text(f"red_start_km: {list(range(5000))}\n")  # a long value that is no bomb
    msg = _file_error(path)
    assert msg.startswith(f"{path}: Scenario.red_start_km must have 2 entries, got 5000: [0, 1, 2, 3, 4, 5, 6, 7, ...]")
    assert len(msg) - len(str(path)) < 150, msg


def _file_error(path) -> str:
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    return str(info.value)


def test_a_key_given_twice_is_refused_with_the_key_and_line(tmp_path):
    """PyYAML keeps the last of a key given twice, without a word (556e07b loaded a 20 km sea here)."""
    path = tmp_path / "twice.yml"
    path.write_text("width_km: 30.0\nheight_km: 20.0\nuav:\n  speed_kmh: 100.0\n  speed_kmh: 200.0\n")
    assert _file_error(path).startswith(f"{path}:5: the key 'speed_kmh' appears twice in one mapping (first on line "
                                        "4); allowed: a scenario")
    with pytest.raises(ConfigError, match="the key 'a' appears twice"):
        parse_assignments(["uav={a: 1, a: 2}"])


FIELDS = {f.name for f in __import__("dataclasses").fields(Scenario)}


@pytest.fixture(scope="module")
def warm_game():
    """The game's compiled kernels, loaded (compiled on a cold cache) before the timed examples."""
    env = uavsearch.parallel_env("surveillance", 1, width_km=20.0, height_km=10.0, datum_km=[10.0, 5.0],
                                 red_start_km=[5.0, 5.0])
    env.reset(seed=0)
    env.step({a: env.action_space(a).sample() for a in env.agents})


# A scenario of sizes that play, with up to two fields set to an absurd or edge value (the among them)
TYPICAL = {"width": st.floats(2.0, 120.0), "height": st.floats(2.0, 60.0), "cell": st.floats(0.25, 4.0),
           "step": st.sampled_from([0.25, 0.5, 1.0, 2.0]), "t_max": st.sampled_from([1.0, 3.0, 5.0]),
           "sigma": st.floats(0.05, 20.0), "fx": st.floats(0.0, 1.0), "fy": st.floats(0.0, 1.0)}
ABSURD = {"width": [1e-3, 0.3, 1e4, 1e5, 1e300], "height": [1e-3, 0.3, 1e4, 1e300], "cell": [1e-5, 1e-3, 0.05, 1e3, 1e6],
          "step": [1e-7, 1e-4, 5.0, 1e5, 1e6], "t_max": [1e-3, 1e5], "sigma": [1e-9, 1e-6, 1e-3, 1e9],
          "fx": [-0.1, 0.0, 1.0, 1.2], "fy": [-1e-3, 0.0, 1.0, 1.5]}  # fx, fy: the datum in fractions of the sea


@st.composite
def scenario_fields(draw) -> dict:
    values = {k: draw(s) for k, s in TYPICAL.items()}
    for k in draw(st.lists(st.sampled_from(list(ABSURD)), max_size=2, unique=True)):
        values[k] = draw(st.sampled_from(ABSURD[k]))
    return values


@settings(max_examples=40, deadline=5000, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(mode=st.sampled_from(MODES), f=scenario_fields())
def test_any_scenario_is_a_named_error_or_plays_finite(warm_game, mode, f):
    """Sizes, cell, step, prior and datum drawn (absurd ones among them): the scenario is refused with a one-line
    ConfigError naming a Scenario field, or its observations and rewards are finite from reset() and a few steps
    (on 556e07b a 1e-6 km prior gave NaN observations or no belief mass at all)."""
    import numpy as np

    w, h = f["width"], f["height"]
    kw = {"width_km": w, "height_km": h, "cell_km": f["cell"], "step_min": f["step"], "t_max_min": f["t_max"],
          "prior_sigma_km": f["sigma"], "datum_km": [f["fx"] * w, f["fy"] * h], "red_start_km": [w / 2, h / 2]}
    if mode == "interception":
        kw["protected_point_km"] = [0.8 * w, h / 2]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # routes leaving a small sea
        try:
            env = uavsearch.parallel_env(mode, 1, **kw)
        except ConfigError as err:
            text = str(err)
            named = re.match(r"Scenario\.(\w+)", text) or re.search(r"Scenario\.(\w+)", text)
            assert len(text.splitlines()) == 1 and named and named.group(1) in FIELDS, text
            return
    obs, _ = env.reset(seed=0)
    assert all(np.isfinite(o).all() for o in obs.values()), kw
    for k in range(3):
        if not env.agents:
            break
        actions = {}
        for i, a in enumerate(env.agents):
            env.action_space(a).seed(k * 10 + i)
            actions[a] = env.action_space(a).sample()
        obs, rewards, *_ = env.step(actions)
        assert all(np.isfinite(o).all() for o in obs.values()) and np.isfinite(list(rewards.values())).all(), kw
