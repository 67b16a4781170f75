"""The plan team (uavsearch/teams/plan.py): a fixed search plan until the first report, then greedy."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import yaml
from conftest import with_truth_moved

import uavsearch
from uavsearch.experiments.openloop import start_plan
from uavsearch.teams import make_team
from uavsearch.teams.greedy import GreedyTeam
from uavsearch.teams.plan import PLANS, PlanTeam, SearchPlan, load_plan
from uavsearch.teams.rollout import RolloutTeam


def _zigzag(env) -> SearchPlan:
    """Greedy's path with every UAV's headings turned one sector at every 7th step: a plan that is not greedy's."""
    plan = start_plan(env, "greedy")
    plan.headings[:, ::7] = (plan.headings[:, ::7] + 1) % env.scenario.n_headings
    return plan


@pytest.mark.parametrize("after", ["greedy", "rollout"])
def test_plays_its_plan_until_the_first_report_then_greedys_orders(after):
    env = uavsearch.parallel_env("surveillance", 1)
    plan = _zigzag(env)
    team = PlanTeam.from_plan(env, plan, after=after, horizon=4)
    # the team after the report, fed the same pictures, step by step
    shadow = (GreedyTeam(env, search_buoys=len(plan.buoys)) if after == "greedy"
              else RolloutTeam(env, horizon=4, search_buoys=len(plan.buoys)))
    checked_plan = checked_greedy = 0
    for seed in (10000, 10001, 10002, 10003):
        obs, _ = env.reset(seed=seed)
        team.reset()
        shadow.reset()
        reported = False
        while env.agents:
            pic = env.picture()
            t = int(round(pic.t_min / env.scenario.step_min))
            reported = reported or bool(pic.reports)
            orders, greedy_orders = team.plan(pic), shadow.plan(pic)
            if not reported:  # on the plan: its headings, the MAD on, where the rehearsal flew
                assert [o[0] for o in orders[:2]] == plan.headings[:, t].tolist()
                assert all(o[1] == [True] for o in orders[:2])
                if t:
                    assert np.allclose(pic.red_pos[:2], team.track[t - 1])
                checked_plan += 1
            else:
                assert orders == greedy_orders
                checked_greedy += 1
            obs, *_ = env.step(env.encode_orders(orders))
    assert checked_plan > 20 and checked_greedy > 5


def test_rejoins_its_path_from_off_it():
    env = uavsearch.parallel_env("surveillance", 1)
    team = PlanTeam.from_plan(env, _zigzag(env))
    env.reset(seed=10000)
    team.reset()
    for _ in range(6):  # on the plan for a few steps (a report this early would hand over to greedy)
        env.step(env.encode_orders(team.plan(env.picture())))
    assert not team.handed_over
    env.game.units[0, 1] += 4.0  # UAV 0 pushed 4 km off its path
    env.game.cells[0] = [int(env.game.units[0, 0]), int(env.game.units[0, 1])]

    def off_path():
        x, y = env.game.units[0, :2]
        return float(np.min(np.hypot(team.track[:, 0, 0] - x, team.track[:, 0, 1] - y)))

    before = off_path()
    for _ in range(6):
        if team.handed_over or not env.agents:
            break
        env.step(env.encode_orders(team.plan(env.picture())))
    assert team.handed_over or off_path() < min(before, 1.5)


def test_does_not_read_the_truth():
    env = uavsearch.parallel_env("surveillance", 1)
    team = PlanTeam.from_plan(env, _zigzag(env))
    env.reset(seed=10004)
    team.reset()
    for _ in range(5):
        env.step(env.encode_orders(team.plan(env.picture())))
    moved = with_truth_moved(env)
    a, b = PlanTeam.from_plan(env, _zigzag(env)), PlanTeam.from_plan(moved, _zigzag(moved))
    for x in (a, b):
        x.reset()
    assert a.plan(env.picture()) == b.plan(moved.picture())


def _write(tmp_path, **changes) -> str:
    env = uavsearch.parallel_env("surveillance", 1)
    raw = start_plan(env, "greedy").to_yaml() | changes
    path = tmp_path / "plan.yml"
    path.write_text(yaml.safe_dump(raw))
    return str(path)


def test_a_plan_file_round_trips(tmp_path):
    env = uavsearch.parallel_env("surveillance", 1)
    plan = load_plan(_write(tmp_path), env.scenario)
    assert plan.headings.shape == (2, env.scenario.n_steps) and len(plan.buoys) == 2
    assert make_team("plan", env, path=_write(tmp_path)).plan_.headings.tolist() == plan.headings.tolist()


@pytest.mark.parametrize("changes, message", [
    ({"scenario": "interception"}, "made for interception level 1, not surveillance level 1"),
    ({"headings": [[0, 1, 2]]}, "headings must be 2 lists"),
    ({"headings": [[0, 9], [0, 1]]}, "whole numbers in [0, 7]"),
    ({"buoys": [[500.0, 3.0]]}, "inside the 100 x 50 km sea area"),
    ({"speed": 3}, "unknown key(s) ['speed']"),
])
def test_bad_plan_files_name_the_field(tmp_path, changes, message):
    env = uavsearch.parallel_env("surveillance", 1)
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]").replace("(", r"\(")
                       .replace(")", r"\)")):
        make_team("plan", env, path=_write(tmp_path, **changes))


@pytest.mark.parametrize("mode, resume_mass", [("interception", 1.0), ("surveillance", 0.2)])
def test_resume_after_goes_back_to_the_plan_once_the_reports_stop_and_the_belief_leaves_them(mode, resume_mass):
    """With ``resume_after`` K, greedy plays from a report until K steps pass without another one and the belief
    within ``resume_radius_km`` of that report holds less than ``resume_mass`` (worked out here from the pictures);
    then the plan plays again (the MAD on, its heading or a heading back to its path), and a new report hands over
    again. Episodes of level 1 where the UAVs' false alarms come early."""
    env = uavsearch.parallel_env(mode, 1)
    sc = env.scenario
    # the plans greedy plays as it is (the shadow below): not the default ones, which are played with uav + cover
    team = make_team("plan", env, path=f"{mode}-1", resume_after=2, resume_mass=resume_mass, resume_radius_km=3.0)
    shadow = GreedyTeam(env, search_buoys=len(team.plan_.buoys))
    cx = (np.arange(env.model.nx) + 0.5)[:, None] * sc.cell_km
    cy = (np.arange(env.model.ny) + 0.5)[None, :] * sc.cell_km
    handed = resumed = held_by_mass = 0
    for seed in range(60000, 60030):
        env.reset(seed=seed)
        team.reset()
        shadow.reset()
        last, on_plan = None, True  # the latest UAV report (step, x, y); whether the plan plays
        while env.agents:
            pic = env.picture()
            t = int(round(pic.t_min / sc.step_min))
            reports = [r for r in pic.reports if r[0] != "buoy"]
            if reports:
                last, on_plan = (t, *reports[-1][2:4]), False
            elif not on_plan and t - last[0] >= 2:
                near = pic.belief[(cx - last[1]) ** 2 + (cy - last[2]) ** 2 <= 9.0].sum()
                on_plan = near < resume_mass
                held_by_mass += not on_plan
            orders, greedy_orders = team.plan(pic), shadow.plan(pic)
            if not on_plan:
                assert team.handed_over and orders == greedy_orders
                handed += 1
            elif t < team.plan_.headings.shape[1]:
                assert not team.handed_over and all(o[1] == [True] for o in orders[:sc.n_uavs])
                resumed += last is not None
            env.step(env.encode_orders(orders))
    assert handed > 0 and resumed > 0 and (held_by_mass > 0) == (resume_mass < 1.0)
    with pytest.raises(ValueError, match="plan resume_after must be a whole number of steps >= 0"):
        make_team("plan", env, resume_after=-1)
    with pytest.raises(ValueError, match=r"plan resume_mass must be a number in \(0, 1\], got 1.5"):
        make_team("plan", env, resume_mass=1.5)


def test_a_bad_after_names_the_choices():
    env = uavsearch.parallel_env("surveillance", 1)
    with pytest.raises(ValueError, match="plan after must be one of: greedy, rollout; got 'planner'"):
        make_team("plan", env, after="planner")


def test_no_shipped_plan_for_a_scenario_is_a_clear_error():
    env = uavsearch.parallel_env("countermeasures", 3)
    with pytest.raises(ValueError, match="no plan ships for countermeasures level 3"):
        make_team("plan", env)


def test_a_shipped_plan_by_name_is_its_file_and_an_unknown_name_lists_the_shipped_ones():
    from uavsearch.teams.plan import PLANS

    env = uavsearch.parallel_env("surveillance", 1)
    by_name = make_team("plan", env, path="surveillance-1-4buoys").plan_
    by_file = load_plan(PLANS / "surveillance-1-4buoys.yml", env.scenario)
    assert np.array_equal(by_name.headings, by_file.headings) and by_name.buoys == by_file.buoys
    assert len(by_name.buoys) == 4
    with pytest.raises(ValueError, match="shipped: interception-1, interception-1-deadline, surveillance-1, surveillance-1-4buoys"):
        make_team("plan", env, path="surveillance-9")


@pytest.mark.parametrize("name", sorted(p.stem for p in PLANS.glob("*.yml")))
def test_every_shipped_plan_fits_its_scenario_and_is_its_default_there(name):
    """A shipped plan names the scenario and level it was searched for and loads there (its headings cover T_max,
    its buoys are in the sea); DEFAULT_PLANS's (else ``<scenario>-<level>.yml``) is what ``plan`` plays there with no
    path, as it was searched to be played."""
    from uavsearch.teams.plan import DEFAULT_PLANS

    meta = yaml.safe_load((PLANS / f"{name}.yml").read_text())
    env = uavsearch.parallel_env(meta["scenario"], meta["level"])
    team = make_team("plan", env, path=name)
    assert team.plan_.headings.shape == (env.scenario.n_uavs, env.model.n_steps)
    played = meta["made_by"].get("played_with", {})
    assert team.greedy.helicopter_waits == played.get("helicopter_waits", "centre")
    assert team.greedy.buoy_drop == played.get("buoy_drop", "peak")
    assert team.greedy.late_buoys == tuple(played.get("late_buoys", ()))
    assert team.resume_after == played.get("resume_after", 0)
    key = (meta["scenario"], meta["level"])
    if name == DEFAULT_PLANS.get(key, f"{meta['scenario']}-{meta['level']}"):
        default = make_team("plan", env)
        assert np.array_equal(default.plan_.headings, team.plan_.headings) and default.plan_.buoys == team.plan_.buoys
        assert (default.greedy.helicopter_waits, default.greedy.late_buoys, default.resume_after) == (
            team.greedy.helicopter_waits, team.greedy.late_buoys, team.resume_after)


def test_the_default_plan_is_the_best_shipped_and_what_is_given_wins_over_its_played_with():
    """With no path the plan team plays the beam plan on surveillance level 1 (uav, cover, late buoys at 26 and 28
    min: the README's plan row) and the deadline plan resuming after 1 step on interception level 1; a parameter
    given wins over the file's played_with, and a plan file without one plays the team's defaults."""
    surv, icpt = uavsearch.parallel_env("surveillance", 1), uavsearch.parallel_env("interception", 1)
    beam = make_team("plan", surv)
    assert len(beam.plan_.buoys) == 4 and beam.plan_.made_by["held_out_p_detected"] == 0.8218
    assert (beam.greedy.helicopter_waits, beam.greedy.buoy_drop, beam.greedy.late_buoys) == ("uav", "cover",
                                                                                             (26.0, 28.0))
    given = make_team("plan", surv, helicopter_waits="centre", late_buoys=[])
    assert (given.greedy.helicopter_waits, given.greedy.buoy_drop, given.greedy.late_buoys) == ("centre", "cover", ())
    old = make_team("plan", surv, path="surveillance-1")
    assert (old.greedy.helicopter_waits, old.greedy.buoy_drop, old.greedy.late_buoys, old.resume_after) == (
        "centre", "peak", (), 0)
    deadline = make_team("plan", icpt)
    assert deadline.resume_after == 1 and "protected point" in deadline.plan_.made_by["why"]
    assert make_team("plan", icpt, resume_after=0).resume_after == 0


def test_a_plan_files_played_with_names_the_allowed_parameters(tmp_path):
    env = uavsearch.parallel_env("surveillance", 1)
    raw = yaml.safe_load((PLANS / "surveillance-1.yml").read_text())
    raw["made_by"] = {"played_with": {"helicopter_wait": "uav"}}
    (tmp_path / "p.yml").write_text(yaml.safe_dump(raw))
    with pytest.raises(ValueError, match=r"made_by.played_with must be a mapping of the plan team's parameters "
                                         r"helicopter_waits, buoy_drop, late_buoys, resume_after"):
        make_team("plan", env, path=str(tmp_path / "p.yml"))


def test_rehearsal_heads_where_the_helicopter_lays_the_plans_buoys():
    env = uavsearch.parallel_env("surveillance", 1)
    plan = start_plan(env, "greedy")
    plan.buoys = [(52.0, 20.0)]
    reh = PlanTeam.from_plan(env, plan).rehearsal
    assert len(reh.buoys) == 1 and math.hypot(reh.buoys[0][0] - 52.0, reh.buoys[0][1] - 20.0) <= 2.0


def test_late_buoys_add_search_buoys_after_the_plans_own():
    """The plan's four buoys first, then greedy's late search buoys at minutes 26 and 28, in every team that plays
    the plan with them (the rehearsal is the path of an episode with no report); a sweep base has no such rule."""
    env = uavsearch.parallel_env("surveillance", 1)
    plain = make_team("plan", env, path="surveillance-1-4buoys").rehearsal
    late = make_team("plan", env, path="surveillance-1-4buoys", late_buoys=[26, 28]).rehearsal
    assert len(plain.buoys) == 4 and late.buoys[:4] == plain.buoys and len(late.buoys) == 6
    laid = [(next(t for t, b in enumerate(late.buoy_cells) if len(b) > k) + 1) * env.scenario.step_min
            for k in range(6)]
    assert max(laid[:4]) < 26.0 <= laid[4] and 28.0 <= laid[5] and laid[4] < laid[5]  # laid once flown there
    assert np.array_equal(late.uav_cells, plain.uav_cells)  # the UAVs fly the same plan
    assert make_team("plan", env, path="surveillance-1-4buoys", after="rollout", late_buoys=[26, 28]).after.base \
        .late_buoys == (26.0, 28.0)
    with pytest.raises(ValueError, match="late_buoys must be a list of at most 2 minutes"):
        make_team("plan", env, path="surveillance-1-4buoys", late_buoys=[20, 24, 28])
    with pytest.raises(ValueError, match="need base greedy"):
        make_team("rollout", env, base="sweep", late_buoys=[26])


@pytest.mark.parametrize("mode, holds", [("surveillance", True), ("interception", True), ("countermeasures", False)])
def test_a_buoys_report_ends_the_plan_only_where_it_can_be_true(mode, holds):
    """Where success is a localization a buoy's true detection ends the episode, so a buoy's report in one that goes
    on is false and the plan holds; in countermeasures (success: a kill) it may be true, and greedy takes over. A
    camera's report ends the plan in every mode."""
    from uavsearch.teams.plan import SearchPlan

    env = uavsearch.parallel_env(mode, 1)
    sc = env.scenario
    plan = SearchPlan(sc.name, sc.level, np.zeros((sc.n_uavs, 10), np.int64), [], {})
    team = PlanTeam.from_plan(env, plan)
    env.reset(seed=10000)
    team.reset()
    pic = env.picture()
    team.plan(dataclasses.replace(pic, reports=(("buoy", -1, 50.0, 25.0),)))
    assert team.handed_over is not holds
    team.reset()
    team.plan(dataclasses.replace(pic, reports=(("camera", 0, 50.0, 25.0),)))
    assert team.handed_over
