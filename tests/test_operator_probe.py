"""The operator probe: its scores are the rollout operator's, its realized outcomes are reproducible and share their
random numbers across candidates, its measures find a perfect operator perfect, and it refuses seeds off the tuning
block."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from uavsearch.analysis import operator_probe as op
from uavsearch.evaluation import TrainedTeam, load_run
from uavsearch.teams.rollout import RolloutTeam

SEED = 10003  # a tuning episode


@pytest.fixture(scope="module")
def greedy():
    """(env, team, obs) of the greedy base two steps into a tuning episode."""
    env, team, _ = op.make_base("greedy", op.STUDENT, "surveillance", 1)
    obs, _ = env.reset(seed=SEED)
    for _ in range(2):
        acts, _ = team.predict(obs)
        obs, *_ = env.step(acts)
    return env, team, obs


def _decision(greedy, draws=3, headings=None, horizon=10, realized_steps=12):
    env, team, obs = greedy
    team = team.fork()  # this step's plan moves the helicopter's memory on: each probe from the same memory
    acts, _ = team.predict(obs)
    return op.probe_decision(env, team, acts, 0, (SEED, 2), horizon, draws, [], realized_steps=realized_steps,
                             headings=headings)


def test_scores_are_the_rollout_teams(greedy):
    env, team, obs = greedy
    rollout = RolloutTeam(env, horizon=10, search_buoys=2)
    rollout.base = team.fork()  # the same memory as the probe's base at this step (its plan moves it on)
    orders = rollout.plan(env.picture())
    base = team.fork()
    acts, _ = base.predict(obs)
    joint = dict(acts)
    for k in range(env.scenario.n_uavs):
        agent = env.possible_agents[k]
        known = op.known_start(env, base)
        sim = [op.expected_score(*op._copy(*known), op.with_heading(joint, agent, h), 10) for h in range(8)]
        assert np.allclose(sim, rollout.last_scores[k], rtol=0, atol=1e-12)
        joint = op.with_heading(joint, agent, op.operator_pick(np.array(sim), int(joint[agent][0])))
        assert int(joint[agent][0]) == orders[k][0]


def test_realized_outcomes_reproduce_and_share_random_numbers(greedy):
    env, team, obs = greedy
    before = (env.game.t, env.game.uuv, env.game.belief_buf.copy())
    acts, _ = team.fork().predict(obs)
    own = int(acts[env.possible_agents[0]][0])
    other = (own + 4) % 8
    a = _decision(greedy, headings=[own, own, other])
    b = _decision(greedy, headings=[own, own, other])
    for field in ("sim", "success", "completion", "detection", "ret"):
        assert np.array_equal(getattr(a, field), getattr(b, field), equal_nan=True), field  # same seed, same numbers
        col = getattr(a, field)
        assert np.array_equal(col[..., 0], col[..., 1], equal_nan=True), field  # one candidate twice: one outcome
    assert not np.array_equal(a.ret[:, 0], a.ret[:, 2])  # a different heading plays a different game
    # the draws differ from one another (the UUV redrawn), and the probe left the episode as it was
    assert len({tuple(r) for r in a.ret}) > 1
    assert (env.game.t, env.game.uuv) == before[:2] and np.array_equal(env.game.belief_buf, before[2])


def test_a_perfect_operator_scores_perfectly_and_a_reversed_one_does_not(greedy):
    d = _decision(greedy, draws=4)
    ret = d.rates("ret")
    assert np.ptp(ret) > 0.0  # the candidates' returns differ, so the ranking is tested
    d.sim = ret.copy()  # a fake operator whose scores are the realized means
    d.pick = op.operator_pick(d.sim, d.incumbent)
    m = d.measures()
    assert m["rho_ret"] == pytest.approx(1.0)
    assert d.pick == int(np.argmax(ret))
    d.sim = d.rates().copy()
    d.pick = op.operator_pick(d.sim, d.incumbent)
    assert d.measures()["regret"] == 0.0
    assert d.measures()["rho"] == pytest.approx(1.0) or np.ptp(d.rates()) == 0.0
    d.sim = -ret  # reversed: the worst pick
    d.pick = op.operator_pick(d.sim, d.incumbent)
    m = d.measures()
    assert m["rho_ret"] == pytest.approx(-1.0)
    assert d.pick == int(np.argmin(ret))


def test_macro_candidates_score_as_the_rollout_teams_and_show_their_spread(greedy):
    """``targets``: the base's order and a macro-action to each of greedy's targets for H steps; their scores are
    RolloutTeam's for the same commitment (``candidates: targets``, ``macro_steps``), their realized games differ
    from the base's, and the spread measures are there."""
    env, team, obs = greedy
    rollout = RolloutTeam(env, horizon=10, search_buoys=2, candidates="targets", n_targets=3, macro_steps=3)
    rollout.base = team.fork()
    pic = env.picture()
    targets = rollout._targets(pic, 0)
    d = op.probe_decision(env, team.fork(), team.fork().predict(obs)[0], 0, (SEED, 2), 10, 3, [],
                          realized_steps=12, targets=targets, macro_steps=3)
    orders = team.fork().plan(pic)
    assert d.incumbent == 0 and d.sim[0] == pytest.approx(rollout._score(orders, []), abs=1e-12)
    for c, (tx, ty) in enumerate(targets, start=1):
        trial = list(orders)
        trial[0] = (int(d.headings[c]), orders[0][1])
        assert d.sim[c] == pytest.approx(rollout._score(trial, [], {0: ((tx, ty), 3)}), abs=1e-12)
    assert any(not np.array_equal(d.ret[:, 0], d.ret[:, c]) for c in range(1, 4))
    m = d.measures()
    assert m["rms_diff"] >= 0.0 and m["rms_noise"] >= 0.0 and math.isfinite(m["rms_diff"])
    assert d.hold is None if d.pick == 0 else d.hold == (0, targets[d.pick - 1], 3)


def test_cluster_interval_covers_the_mean_and_needs_two_episodes():
    mean, lo, hi, n = op.cluster_mean_ci([0.0, 1.0, 1.0, 0.5, math.nan], [1, 1, 2, 3, 3])
    assert (mean, n) == (pytest.approx(0.625), 4)
    assert lo <= mean <= hi and lo < hi
    assert all(math.isnan(v) for v in op.cluster_mean_ci([0.2, 0.4], [5, 5])[1:3])


def test_the_student_plays_as_evaluate_plays_it():
    env, team, _ = op.make_base("student", op.STUDENT, "surveillance", 1)
    _, _, model = load_run(op.STUDENT)
    reference = TrainedTeam(model, env)
    obs, _ = env.reset(seed=SEED)
    for _ in range(4):
        acts, _ = team.predict(obs)
        want, _ = reference.predict(obs)
        assert all(np.array_equal(acts[a], want[a]) for a in env.possible_agents)
        obs, *_ = env.step(acts)


def test_macro_candidates_run_from_the_command_line_and_need_the_base_to_play(tmp_path, capsys):
    out = tmp_path / "o"
    args = ["--base", "greedy", "--episodes", "1", "--every", "50", "--draws", "2", "--max-decisions", "1",
            "--horizon", "4", "--realized-horizon", "4", "--candidates", "targets", "--n-targets", "2",
            "--macro-steps", "3", "--out", str(out), "--no-progress"]
    assert op.main([*args, "--play", "operator"]) == 2
    assert "--candidates targets: base" in capsys.readouterr().err and not out.exists()
    assert op.main(args) == 0
    rows = (out / "decisions.csv").read_text().splitlines()
    assert len(rows) == 2 and "sim_2" in rows[0] and "sim_3" not in rows[0]  # the base's order and 2 targets
    assert "rms_diff" in (out / "summary.md").read_text()


@pytest.mark.parametrize("seed, episodes", [(0, 1), (9999, 1), (89_999, 2), (90_000, 1)])
def test_seeds_off_the_tuning_block_are_refused(seed, episodes, tmp_path, capsys):
    assert op.main(["--seed", str(seed), "--episodes", str(episodes), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "tuning block" in err and "10,000..89,999" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_outputs_are_not_overwritten(tmp_path, capsys):
    out = tmp_path / "o"
    args = ["--base", "greedy", "--episodes", "1", "--every", "50", "--draws", "2", "--max-decisions", "1",
            "--horizon", "4", "--realized-horizon", "4", "--out", str(out), "--no-progress"]
    assert op.main(args) == 0
    rows = (out / "decisions.csv").read_text().splitlines()
    assert len(rows) == 2 and rows[0].startswith("seed,step,t_min,agent")
    (out / "summary.md").write_text("kept\n")
    assert op.main(args) == 2
    assert "--overwrite" in capsys.readouterr().err and (out / "summary.md").read_text() == "kept\n"
    assert op.main([*args, "--overwrite"]) == 0 and (out / "summary.md").read_text() != "kept\n"
    assert Path(out / "summary.csv").read_text().startswith("group,measure,mean,low,high,decisions")
