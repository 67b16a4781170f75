"""The beam search over whole paths (uavsearch/experiments/beam.py): its value is the exact score where its model
is exact, it finds better paths than a poor start, and its plans play."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import exit_status

import uavsearch
from uavsearch.evaluation import run_episode
from uavsearch.experiments import beam, openloop
from uavsearch.scenario import load_scenario
from uavsearch.teams.plan import PLANS, PlanTeam, SearchPlan, load_plan


@pytest.mark.parametrize("score, which", [("success", 0), ("detection", 1)])
def test_the_beams_value_of_a_path_is_the_exact_score_where_nothing_evades(score, which):
    """With evasion off the tracks do not depend on the plan and the held looks are the plan's own, so the beam's
    value of a UAV's own path (flown through the beam as its only candidate) must be openloop's exact score of
    the plan: success's score or P(detected)."""
    env = uavsearch.parallel_env(load_scenario("surveillance", 1, uuv={"evasion": False}), 1)
    plan = load_plan(PLANS / "surveillance-1-4buoys.yml", env.scenario)
    parts = openloop.particles(env.model, 150)
    exact = openloop.score(env.model, parts, PlanTeam.from_plan(env, plan).rehearsal)[which]
    for k in range(env.scenario.n_uavs):
        same, value = beam.beam_path(env, plan, parts, k, beam=5, alpha=1.0, score=score, forced=True)
        assert np.array_equal(same.headings, plan.headings)
        assert value == pytest.approx(exact, abs=1e-9)


@pytest.mark.parametrize("score, which", [("success", 0), ("detection", 1)])
def test_the_exact_beams_value_of_a_path_is_the_exact_score_with_evasion(score, which):
    """--evasion exact moves each kept path's particles by the game's evasion: the value of a UAV's own path
    (flown through the beam as its only candidate) is openloop's exact score of the plan, the UUV evading."""
    env = uavsearch.parallel_env("surveillance", 1)
    assert env.scenario.uuv.evasion
    plan = load_plan(PLANS / "surveillance-1-beam.yml", env.scenario)
    kw = dict(plan.made_by["played_with"], late_buoys=(26.0, 28.0))
    parts = openloop.particles(env.model, 120)
    exact = openloop.score(env.model, parts, PlanTeam.from_plan(env, plan, **kw).rehearsal)[which]
    alpha = beam.beam_path(env, plan, parts, 0, beam=5, alpha=0.5, score=score, forced=True, team_kw=kw)[1]
    assert alpha != pytest.approx(exact, abs=1e-6)  # the alpha model is not exact where the UUV evades
    for k in range(env.scenario.n_uavs):
        same, value = beam.beam_path(env, plan, parts, k, beam=5, score=score, forced=True, team_kw=kw,
                                     evasion="exact")
        assert np.array_equal(same.headings, plan.headings)
        assert value == pytest.approx(exact, abs=1e-9)


def test_the_exact_beam_keeps_its_incumbent_and_ends_no_lower():
    """The plan's own path stays in the exact beam at every step: however narrow the beam, its best path is
    valued at least as the plan's own, and a wide enough one finds a better path than a poor start."""
    env = uavsearch.parallel_env("surveillance", 1)
    sc = env.scenario
    start = load_plan(PLANS / "surveillance-1-4buoys.yml", sc)
    east = SearchPlan(sc.name, sc.level, np.zeros_like(start.headings), list(start.buoys))
    parts = openloop.particles(env.model, 80)
    for plan in (start, east):
        own = beam.beam_path(env, plan, parts, 0, beam=3, forced=True, evasion="exact")[1]
        found = beam.beam_paths(env, plan, parts, 0, 4, beam=3, bin_km=2.0, evasion="exact")
        assert found[0][1] >= own - 1e-12 and [v for _, v in found] == sorted((v for _, v in found), reverse=True)
    best, value = beam.beam_path(env, east, parts, 0, beam=40, bin_km=1.0, evasion="exact")
    assert value > beam.beam_path(env, east, parts, 0, beam=3, forced=True, evasion="exact")[1] + 0.05


def test_a_pass_finds_a_far_better_path_than_a_poor_start():
    """From UAVs that fly due east out of the UUV's ground, one pass of the beam puts each UAV's path where the
    particles are: the exact score (evasion included) rises by far more than particle noise, and a pass is kept
    only where the exact score rises."""
    env = uavsearch.parallel_env("surveillance", 1)
    sc = env.scenario
    start = load_plan(PLANS / "surveillance-1-4buoys.yml", sc)
    east = SearchPlan(sc.name, sc.level, np.zeros_like(start.headings), list(start.buoys))
    parts = openloop.particles(env.model, 200)
    first = beam.exact(env, east, parts)
    lines = []
    best, s = beam.improve(env, east, parts, rounds=1, beam=60, bin_km=1.0, score="detection", log=lines.append)
    assert s[1] > first[1] + 0.15 and s == beam.exact(env, best, parts)
    assert len(lines) == sc.n_uavs and all("kept" in line for line in lines)
    again, s2 = beam.improve(env, best, parts, rounds=1, beam=5, bin_km=1.0, score="detection", log=lines.append)
    assert s2[1] >= s[1]  # a narrow beam's worse path is not kept


def test_rerank_takes_the_exactly_best_of_the_beams_paths():
    """The beam's kept paths come best value first, its first is beam_path's, and a pass that reranks them exactly
    keeps a path no worse by the exact score than the beam's own pick, and says where the pick stood."""
    env = uavsearch.parallel_env("surveillance", 1)
    sc = env.scenario
    start = load_plan(PLANS / "surveillance-1-4buoys.yml", sc)
    east = SearchPlan(sc.name, sc.level, np.zeros_like(start.headings), list(start.buoys))
    parts = openloop.particles(env.model, 100)
    found = beam.beam_paths(env, east, parts, 0, 8, beam=40, bin_km=1.0)
    values = [v for _, v in found]
    assert len(found) == 8 and values == sorted(values, reverse=True)
    one, v1 = beam.beam_path(env, east, parts, 0, beam=40, bin_km=1.0)
    assert np.array_equal(one.headings, found[0][0].headings) and v1 == values[0]
    assert len({p.headings[0].tobytes() for p, _ in found}) == 8  # whole paths of their own
    lines, plain = [], []
    beam.improve(env, east, parts, rounds=1, beam=40, bin_km=1.0, log=plain.append)
    beam.improve(env, east, parts, rounds=1, beam=40, bin_km=1.0, log=lines.append, rerank=8)
    assert "rank correlation" in lines[0] and "rank correlation" not in plain[0]
    first = [beam.exact(env, p, parts)[1] for p, _ in found]  # UAV 0's pass: the exact best of the 8, not the #1
    assert f"P detected {max(first):.4f}" in lines[0] and f"P detected {first[0]:.4f}" in plain[0]
    assert f"its #{int(np.argmax(first)) + 1} " in lines[0]


def test_pairs_choose_the_first_rounds_paths_together():
    """--pairs N: the first round plans UAV 1 given each of UAV 0's N best paths alone and keeps the team's best by
    the exact score. The beam's own first path is one of the N, so the pick scores at least the plain first round's
    plan (with pairs=1 it is that plan), and each line names one of the N."""
    env = uavsearch.parallel_env("surveillance", 1)
    start = load_plan(PLANS / "surveillance-1-4buoys.yml", env.scenario)
    parts = openloop.particles(env.model, 80)
    kw = dict(beam=30, bin_km=1.0, score="detection")
    plain, s1 = beam.improve(env, start, parts, rounds=1, fresh=True, log=[].append, **kw)
    one, s_one = beam.fresh_pairs(env, start, parts, 1, log=[].append, **kw)
    assert np.array_equal(one.headings, plain.headings) and s_one == s1
    lines = []
    best, s = beam.improve(env, start, parts, rounds=1, fresh=True, pairs=6, log=lines.append, **kw)
    assert len(lines) == 6 and all("UAV 0's path #" in line for line in lines)
    assert s[1] >= s1[1] and s == beam.exact(env, best, parts)
    tried = [float(line.split("P detected ")[1].split(")")[0]) for line in lines]
    assert s[1] == pytest.approx(max(tried), abs=5e-5)
    assert any(t != tried[0] for t in tried)  # the N paths give different teams


def test_order_plans_the_uavs_in_its_order_the_first_alone(monkeypatch):
    """order=(1, 0): each round plans UAV 1 then UAV 0, and with fresh UAV 1 is the one planned alone; an order that
    is not each UAV once is refused."""
    env = uavsearch.parallel_env("surveillance", 1)
    plan = load_plan(PLANS / "surveillance-1-4buoys.yml", env.scenario)
    parts = openloop.particles(env.model, 50)
    calls = []

    def same_plan(env_, plan_, parts_, k, *args, alone=False, **kw):
        calls.append((k, alone))
        return [(plan_, 0.0)]

    monkeypatch.setattr(beam, "beam_paths", same_plan)
    beam.improve(env, plan, parts, rounds=2, fresh=True, order=(1, 0), log=[].append)
    assert calls[:2] == [(1, True), (0, False)]
    for bad in ((0,), (1, 1), (0, 2)):
        with pytest.raises(ValueError, match="allowed: each UAV 0..1 once"):
            beam.improve(env, plan, parts, order=bad, log=[].append)


def test_a_round_that_keeps_nothing_ends_the_search(monkeypatch):
    """The passes are deterministic: after a round that kept no path, another would search the same plan again."""
    env = uavsearch.parallel_env("surveillance", 1)
    plan = load_plan(PLANS / "surveillance-1-4buoys.yml", env.scenario)
    parts = openloop.particles(env.model, 50)
    calls = []

    def same_plan(env_, plan_, parts_, k, *args, **kw):  # a pass that finds nothing better than the plan held
        calls.append(k)
        return [(plan_, 0.0)]

    monkeypatch.setattr(beam, "beam_paths", same_plan)
    lines = []
    kept, s = beam.improve(env, plan, parts, rounds=3, log=lines.append)
    assert kept is plan and s == beam.exact(env, plan, parts)
    assert calls == list(range(env.scenario.n_uavs))  # one round, not three
    assert "not kept" in lines[0] and lines[-1].startswith("round 0 kept nothing: stop")


def test_cli_writes_a_plan_the_team_plays(tmp_path):
    out = tmp_path / "plans" / "b.yml"
    argv = ["--start", str(PLANS / "surveillance-1-4buoys.yml"), "--fresh", "--particles", "60", "--beam", "20",
            "--rounds", "1", "--bin-km", "1", "--out", str(out)]
    assert beam.main(argv) == 0
    env = uavsearch.parallel_env("surveillance", 1)
    plan = load_plan(out, env.scenario)
    assert plan.made_by["fresh"] is True and plan.made_by["beam"] == 20 and len(plan.buoys) == 4
    again = beam.exact(env, plan, openloop.particles(env.model, 60))
    assert again[1] == pytest.approx(plan.made_by["p_detected"], abs=1e-5)
    assert run_episode(env, PlanTeam(env, path=str(out)), 10000).steps > 0


def test_the_shipped_beam_plan_is_what_its_record_says():
    """The shipped plan made by this tool and openloop's polish fits its scenario and scores what its file says on
    the held-out particles (a check on the file, not on the search: the search takes 20 minutes)."""
    env = uavsearch.parallel_env("surveillance", 1)
    plan = load_plan(PLANS / "surveillance-1-beam.yml", env.scenario)
    kw = dict(plan.made_by["played_with"])
    kw["late_buoys"] = tuple(float(v) for v in kw["late_buoys"])
    assert any("experiments.beam" in step for step in plan.made_by["steps"])
    held = openloop.particles(env.model, 2000, openloop.HELD_OUT_SEED)
    s = openloop.score(env.model, held, PlanTeam.from_plan(env, plan, **kw).rehearsal)
    assert s[1] == pytest.approx(plan.made_by["held_out_p_detected"], abs=0.02)  # 2,000 of the record's 10,000


@pytest.mark.parametrize("argv, message", [(["--start", "greedy"], "--start"), (["--beam", "0"], "--beam"),
                                           (["--alpha", "2"], "--alpha"), (["--score", "kills"], "--score"),
                                           (["--out", "x.txt"], "plan file"), (["--level", "9"], "level 9"),
                                           (["--late-buoys", "20,22,24,26,28"], "--late-buoys"),
                                           (["--rerank", "0"], "--rerank"), (["--evasion", "none"], "--evasion"),
                                           (["--pairs", "3"], "--pairs")])
def test_cli_bad_input_names_the_argument_and_writes_nothing(tmp_path, capsys, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    base = ["--start", str(PLANS / "surveillance-1-4buoys.yml"), "--particles", "5", "--rounds", "1"]
    assert exit_status(beam.main, [*base, *argv]) == 2
    assert message in capsys.readouterr().err and not (tmp_path / "out").exists()
