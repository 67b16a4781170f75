"""The open-loop plan search (uavsearch/experiments/openloop.py): its score is the game's detection chance."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import exit_status

import uavsearch
from uavsearch.evaluation import run_episode
from uavsearch.experiments import openloop
from uavsearch.scenario import load_scenario
from uavsearch.teams import make_team
from uavsearch.teams.plan import PLANS, PlanTeam, load_plan

QUIET = dict(uav={"camera": {"pfa": 0.0}, "mad": {"pfa": 0.0}}, helicopter={"buoy": {"pfa": 0.0}})


def test_score_is_the_games_chance_of_detection_episode_by_episode():
    """With no false alarms the first report is the first true detection, made on the plan, and the particles evade
    the plan's units as the game's UUV does: each particle's exact chance of being found must be the game's. Where it
    is 0 the game never detects, where it is near 1 the game nearly always does, and over the episodes the two agree
    within binomial noise. Many of these UUVs hear a unit before they are found (so evasion is in the test)."""
    sc = load_scenario("surveillance", 1, **QUIET)
    env = uavsearch.parallel_env(sc, 1)
    team = PlanTeam.from_plan(env, openloop.start_plan(env, "greedy"))
    n, first = 240, 10000
    parts = openloop.particles(env.model, n, first)
    found = np.array([run_episode(env, team, first + q).detected for q in range(n)])
    chance = np.array([openloop.score(env.model, parts.take(slice(q, q + 1)), team.rehearsal)[1] for q in range(n)])
    assert (chance < 1e-12).sum() >= 20 and not found[chance < 1e-12].any()
    assert (chance > 0.99).sum() >= 20 and found[chance > 0.99].mean() >= 0.95
    assert abs(found.mean() - chance.mean()) <= 3.0 * np.sqrt((chance * (1 - chance)).sum()) / n
    heard = openloop.tracks(env.model, parts, team.rehearsal.red_xy)[2]
    assert heard.any(1).mean() > 0.2


def test_interceptions_score_ends_where_the_uuv_reaches_the_protected_point(monkeypatch):
    """In interception the game ends the episode as a loss at the step the UUV comes within the protected radius:
    each particle's chance counts its looks up to that step only, and is the game's chance of a detection by then,
    episode by episode as above. Particles get there, and for some of them the cut lowers the chance: without it the
    score would count looks the game never makes."""
    sc = load_scenario("interception", 1, **QUIET)
    env = uavsearch.parallel_env(sc, 1)
    team = PlanTeam.from_plan(env, openloop.start_plan(env, "greedy", search_buoys=0))
    n, first = 240, 10000
    parts = openloop.particles(env.model, n, first)
    found = np.array([run_episode(env, team, first + q).detected for q in range(n)])

    def chances():
        return np.array([openloop.score(env.model, parts.take(slice(q, q + 1)), team.rehearsal)[1] for q in range(n)])

    chance = chances()
    assert (chance < 1e-12).sum() >= 5 and not found[chance < 1e-12].any()
    assert abs(found.mean() - chance.mean()) <= 3.0 * np.sqrt((chance * (1 - chance)).sum()) / n
    xy = openloop.tracks(env.model, parts, team.rehearsal.red_xy)[1]
    until = openloop.arrival(sc, xy)
    arrived = np.flatnonzero(until < env.model.n_steps - 1)
    assert len(arrived) >= 20
    d = xy[arrived, until[arrived]] - np.asarray(sc.protected_point_km)
    assert (np.hypot(d[:, 0], d[:, 1]) <= sc.protect_radius_km).all()
    assert (openloop.arrival(load_scenario("surveillance", 1), xy) == env.model.n_steps - 1).all()
    monkeypatch.setattr(openloop, "arrival", lambda sc_, xy_: np.full(len(xy_), xy_.shape[1] - 1, np.int64))
    uncut = chances()
    assert (uncut >= chance - 1e-12).all() and (uncut[arrived] > chance[arrived] + 0.1).sum() >= 5
    assert not found[(uncut > 0.5) & (chance < 1e-12)].any()  # what only the uncut score counts, the game never saw


def test_the_shipped_deadline_plan_is_what_its_record_says():
    """interception-1-deadline, searched on the score cut at the protected point, scores what its file says on the
    held-out particles and above the plan it started from (a check on the file: the search takes 15 minutes)."""
    env = uavsearch.parallel_env("interception", 1)
    plan = load_plan(PLANS / "interception-1-deadline.yml", env.scenario)
    start = load_plan(PLANS / "interception-1.yml", env.scenario)
    held = openloop.particles(env.model, 2000, openloop.HELD_OUT_SEED)
    s, s0 = (openloop.score(env.model, held, PlanTeam.from_plan(env, p).rehearsal)[1] for p in (plan, start))
    assert s == pytest.approx(plan.made_by["held_out_p_detected"], abs=0.004)  # 2,000 of the record's 10,000
    assert s0 == pytest.approx(plan.made_by["start_held_out_p_detected"], abs=0.004) and s > s0


def test_tracks_are_the_games_uuv_step_by_step():
    """The particles' tracks against a Red path are the game's own UUV moved on that path (the one implementation),
    and copying the quiet track until a particle hears a unit changes nothing."""
    from uavsearch.game.evasion import UUVState, uuv_step

    env = uavsearch.parallel_env("surveillance", 1)
    m = env.model
    reh = PlanTeam.from_plan(env, openloop.start_plan(env, "greedy")).rehearsal
    parts = openloop.particles(m, 60, 10000)
    cells, xy, heard = openloop.tracks(m, parts, reh.red_xy)
    assert heard.any(1).sum() >= 10
    for q in range(parts.starts.shape[0]):
        u = UUVState(*parts.starts[q, :3], int(parts.starts[q, 3]), *parts.starts[q, 4:7], int(parts.starts[q, 7]))
        route = parts.routes[q, :parts.n_waypoints[q]]
        for t in range(m.n_steps):
            u = uuv_step(u, route, reh.red_xy[t], t * m.sc.step_min, *m.uuv_params)
            assert (u.x, u.y) == tuple(xy[q, t])
    full = openloop.tracks(m, parts._replace(quiet=np.zeros((0, m.n_steps, 8))), reh.red_xy)
    assert all(np.array_equal(a, b) for a, b in zip(full, (cells, xy, heard)))


def test_alpha_weighs_only_the_looks_after_a_unit_was_heard():
    env = uavsearch.parallel_env("surveillance", 1)
    reh = PlanTeam.from_plan(env, openloop.start_plan(env, "greedy")).rehearsal
    parts = openloop.particles(env.model, 400)
    s0, s5, s1 = (openloop.score(env.model, parts, reh, a)[0] for a in (0.0, 0.5, 1.0))
    assert s0 < s5 < s1
    assert s0 < openloop.score(env.model, parts, reh)[0] < s1  # exact: evasion costs something, not everything
    quiet = uavsearch.parallel_env(load_scenario("surveillance", 1, uuv={"evasion": False}), 1)
    reh_q = PlanTeam.from_plan(quiet, openloop.start_plan(quiet, "greedy")).rehearsal
    parts_q = openloop.particles(quiet.model, 200)
    assert openloop.score(quiet.model, parts_q, reh_q, 0.0) == openloop.score(quiet.model, parts_q, reh_q, 1.0)


def test_search_raises_the_score_on_its_particles():
    env = uavsearch.parallel_env("surveillance", 1)
    plan = openloop.start_plan(env, "greedy")
    parts = openloop.particles(env.model, 300)
    start = openloop.score(env.model, parts, PlanTeam.from_plan(env, plan).rehearsal)[0]
    saved = []
    best, best_score, _ = openloop.optimize(env, plan, parts, 60, progress=False,
                                            on_best=lambda p, s: saved.append(s))
    assert best_score > start and saved and saved[-1] == best_score and saved == sorted(saved)
    assert best_score == pytest.approx(openloop.score(env.model, parts, PlanTeam.from_plan(env, best).rehearsal)[0])
    assert not np.array_equal(best.headings, plan.headings) or best.buoys != plan.buoys


def test_annealing_walks_through_worse_plans_and_returns_the_best_it_saw(monkeypatch):
    """With a temperature far above any change's effect every change is kept, worse ones too, so each change starts
    from the last one; a plain search starts every change from the best plan. Both return the best plan seen."""
    env = uavsearch.parallel_env("surveillance", 1)
    plan = openloop.start_plan(env, "greedy")
    parts = openloop.particles(env.model, 200)
    move = openloop._move

    def run(temperature):
        starts = []

        def recorded(p, rng, sc, *joint):
            starts.append(p)
            return move(p, rng, sc, *joint)

        monkeypatch.setattr(openloop, "_move", recorded)
        best, best_score, _ = openloop.optimize(env, plan, parts, 30, progress=False, temperature=temperature)
        scores = [openloop.score(env.model, parts, PlanTeam.from_plan(env, p).rehearsal)[0] for p in starts]
        return starts, scores, best, best_score

    starts, scores, best, best_score = run(1.0)
    assert all(a is not b for a, b in zip(starts, starts[1:]))  # every change kept
    assert any(b < a - 1e-9 for a, b in zip(scores, scores[1:]))  # worse ones among them
    assert best_score == pytest.approx(openloop.score(env.model, parts, PlanTeam.from_plan(env, best).rehearsal)[0])
    assert best_score >= max(scores) - 1e-12
    plain = run(0.0)[1]
    assert plain == sorted(plain)  # a plain search starts only from better plans


def test_joint_moves_change_several_units_at_once_and_single_moves_stay_single():
    """Without joint moves every change touches one unit (one UAV's headings, or one buoy); with them some change
    both UAVs' headings in one move: the shared detour (each UAV two steps apart from its own path, its turn
    undone), the exchange (the two rows' headings swapped over a stretch), the detour with a buoy moved."""
    env = uavsearch.parallel_env("surveillance", 1)
    sc = env.scenario
    plan = openloop.start_plan(env, "greedy")
    h0 = plan.headings

    def touched(p):
        rows = [u for u in range(h0.shape[0]) if not np.array_equal(p.headings[u], h0[u])]
        return rows, [q for q, (a, b) in enumerate(zip(p.buoys, plan.buoys)) if a != b]

    rng = np.random.default_rng(0)
    for _ in range(300):
        rows, buoys = touched(openloop._move(plan, rng, sc))
        assert len(rows) + len(buoys) <= 1
    rng, kinds = np.random.default_rng(0), set()
    for _ in range(600):
        p = openloop._move(plan, rng, sc, joint=True)
        assert p.headings.min() >= 0 and p.headings.max() < sc.n_headings and len(p.buoys) == len(plan.buoys)
        rows, buoys = touched(p)
        if len(rows) == 2:
            swapped = np.flatnonzero((p.headings != h0).any(axis=0))
            if np.array_equal(p.headings[:, swapped], h0[::-1][:, swapped]):
                kinds.add("exchange")
            else:
                assert all(((p.headings[u] != h0[u]).sum() == 2) for u in rows)
                kinds.add("detour of both")
        if len(rows) == 1 and len(buoys) == 1:
            kinds.add("detour and buoy")
    assert kinds == {"exchange", "detour of both", "detour and buoy"}
    parts = openloop.particles(env.model, 200)
    start = openloop.score(env.model, parts, PlanTeam.from_plan(env, plan).rehearsal)[0]
    best_score = openloop.optimize(env, plan, parts, 40, progress=False, joint=True)[1]
    assert best_score > start


def test_cli_writes_a_plan_the_team_plays(tmp_path):
    """The plan file holds the plan the search scored: reloaded, it scores what the file says (a buoy's drop step
    can turn on a point's last digits, so a rounded file would play another plan)."""
    out = tmp_path / "plans" / "p.yml"
    argv = ["--particles", "50", "--iterations", "40", "--search-buoys", "6", "--out", str(out), "--no-progress"]
    assert openloop.main(argv) == 0
    env = uavsearch.parallel_env("surveillance", 1)
    plan = load_plan(out, env.scenario)
    again = openloop.score(env.model, openloop.particles(env.model, 50), PlanTeam.from_plan(env, plan).rehearsal)[0]
    assert len(plan.buoys) == 6 and again == pytest.approx(plan.made_by["score"], abs=1e-5)
    assert plan.made_by["particles"] == 50 and plan.made_by["evasion"] == "exact" and plan.made_by["search_buoys"] == 6
    assert run_episode(env, PlanTeam(env, path=str(out)), 10000).steps > 0


def test_late_buoys_count_in_the_score_and_are_recorded(tmp_path):
    """With the plan team's late search buoys the rehearsal lays them, and their looks raise the score; the file
    records what the plan was rehearsed with."""
    env = uavsearch.parallel_env("surveillance", 1)
    plan, parts = load_plan(PLANS / "surveillance-1-4buoys.yml", env.scenario), openloop.particles(env.model, 2000)
    kw = {"helicopter_waits": "uav", "buoy_drop": "cover"}
    plain = openloop.score(env.model, parts, PlanTeam.from_plan(env, plan, **kw).rehearsal)
    late = openloop.score(env.model, parts, PlanTeam.from_plan(env, plan, **kw, late_buoys=(26.0, 28.0)).rehearsal)
    assert late[1] > plain[1] and late[0] > plain[0]
    out = tmp_path / "p.yml"
    argv = ["--start", str(PLANS / "surveillance-1-4buoys.yml"), "--helicopter-waits", "uav", "--buoy-drop", "cover",
            "--late-buoys", "26,28", "--particles", "2000", "--iterations", "1", "--out", str(out), "--no-progress"]
    assert openloop.main(argv) == 0
    made = load_plan(out, env.scenario).made_by
    assert made["played_with"] == {"helicopter_waits": "uav", "buoy_drop": "cover", "late_buoys": [26.0, 28.0]}
    played = make_team("plan", env, path=str(out))  # played as it was searched, with no parameter given
    assert (played.greedy.helicopter_waits, played.greedy.buoy_drop, played.greedy.late_buoys) == (
        "uav", "cover", (26.0, 28.0))
    assert made["score"] >= round(late[0], 5) - 1e-5


@pytest.mark.parametrize("argv, message", [(["--alpha", "2"], "--alpha"), (["--start", "rule"], "--start"),
                                           (["--out", "x.txt"], "plan file"), (["--level", "9"], "level 9"),
                                           (["--search-buoys", "7"], "--search-buoys"),
                                           (["--late-buoys", "20,22,24,26,28"], "--late-buoys"),
                                           (["--late-buoys", "soon"], "--late-buoys")])
def test_cli_bad_input_names_the_argument_and_writes_nothing(tmp_path, capsys, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    assert exit_status(openloop.main, ["--particles", "5", "--iterations", "1", "--no-progress", *argv]) == 2
    assert message in capsys.readouterr().err and not (tmp_path / "out").exists()
