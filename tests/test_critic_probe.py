"""The critic probe: ranks, candidate actions, the critic's values, and that probing leaves the episode alone."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch as th
from conftest import exit_status

from uavsearch.analysis import critic_probe as cp
from uavsearch.cli import train_main
from uavsearch.evaluation import TrainedTeam, action_mode_of, load_run, model_env, run_episode, trained_scenario
from uavsearch.game.actions import decode
from uavsearch.envs.parallel import SearchParallelEnv
from uavsearch.teams import TEAMS

TINY = ["--set", "learning_starts=60", "--set", "batch_size=16", "--set", "policy.net_arch=[16,16]",
        "--set", "env_kwargs.width_km=20.0", "--set", "env_kwargs.height_km=10.0",
        "--set", "env_kwargs.datum_km=[10.0,5.0]", "--set", "env_kwargs.red_start_km=[5.0,5.0]",
        "--set", "env_kwargs.t_max_min=5.0", "--n-envs", "2", "--no-progress"]

pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module", params=["madsac", "sac", "maddpg", "madsac-state", "madsac-privileged",
                                        "madsac-discrete", "sac-discrete"])
def run(request, tmp_path_factory):
    tmp = tmp_path_factory.mktemp(request.param)
    algo, *variant = request.param.split("-")
    extra = []
    if variant and variant[0] != "discrete":
        extra += ["--set", f"critic_observes={variant[0]}"]
    # madsac's default is discrete; the others' continuous: every run names its mode
    extra += ["--set", f"action_mode={'discrete' if 'discrete' in variant else 'continuous'}"]
    assert train_main(["--algo", algo, "--timesteps", "240", "--seed", "0", "--log-dir", str(tmp), *TINY, *extra]) == 0
    return tmp / algo / "surveillance-1_s0"


def test_spearman_matches_hand_ranks():
    assert cp.spearman(np.array([1.0, 2.0, 3.0]), np.array([10.0, 20.0, 30.0])) == pytest.approx(1.0)
    assert cp.spearman(np.array([1.0, 2.0, 3.0]), np.array([3.0, 2.0, 1.0])) == pytest.approx(-1.0)
    # ties share their mean rank: ranks (0, 1.5, 1.5) against (0, 1, 2) -> corr sqrt(3)/2
    assert cp.spearman(np.array([0.0, 1.0, 1.0]), np.array([0.0, 1.0, 2.0])) == pytest.approx(math.sqrt(3) / 2)
    assert math.isnan(cp.spearman(np.ones(3), np.arange(3.0)))


def test_candidates_decode_to_every_heading_then_the_own_action():
    own = np.array([0.1, -0.2, 0.7, -0.4], dtype=np.float32)
    cands = cp.candidate_actions(own, 8)
    assert cands.shape == (9, 4)
    assert [decode("h", c, "continuous", 8, 4)[0] for c in cands[:8]] == list(range(8))
    assert np.array_equal(cands[-1], own)
    assert np.all(cands[:, 2:] == own[2:])  # the switches stay the policy's
    assert np.all(np.abs(cands) <= 1.0)
    digits = np.array([3, 1, 0])
    cands = cp.candidate_actions(digits, 8, "discrete")
    assert cands.dtype == np.int64 and cands.shape == (9, 3)
    assert [decode("h", c, "discrete", 8, 3)[0] for c in cands[:8]] == list(range(8))
    assert np.array_equal(cands[-1], digits) and np.all(cands[:, 1:] == digits[1:])


def _env_for(run_dir, model):
    sc = trained_scenario(run_dir)
    assert (sc.width_km, sc.t_max_min) == (20.0, 5.0)  # the run's own --set values, not the shipped scenario's
    return model_env(model, sc, sc.level)


def test_critic_values_are_the_critics_min_for_that_agent(run):
    algo, _, model = load_run(run)
    env = _env_for(run, model)
    obs, _ = env.reset(seed=4)
    rows = np.stack([obs[a] for a in env.possible_agents])
    mode = action_mode_of(model)
    actions = np.stack([model.predict(rows, deterministic=True)[0]]).reshape(len(rows), -1)
    actions = actions.astype(np.int64 if mode == "discrete" else np.float32)
    cands = cp.candidate_actions(actions[1], env.scenario.n_headings, mode)
    state = cp.critic_state(model, env)
    q = cp.critic_values(model, rows, actions, 1, cands, state)
    assert q.shape == (len(cands),) and np.all(np.isfinite(q))
    with th.no_grad():
        if mode == "discrete":  # one Q per own joint action: the own action's is at its joint index
            own = int(np.ravel_multi_index(tuple(actions[1]), model.action_space.nvec))
            seen = (rows[None], actions[None]) if algo in ("madsac", "maddpg") else (rows[None, 1:2], actions[None, 1:2])
            row = 1 if algo in ("madsac", "maddpg") else 0
            direct = th.stack(model.critic(*map(th.as_tensor, seen))).min(0).values[0, row, own]
        elif algo in ("madsac", "maddpg"):  # the own action as candidate: the centralized critic as it is
            states = th.as_tensor(state[None]) if state is not None else None
            direct = th.stack(model.critic(th.as_tensor(rows[None]), th.as_tensor(actions[None]),
                                           states=states)).min(0).values[0, 1]
        else:
            direct = th.cat(model.critic(th.as_tensor(rows[1:2]), th.as_tensor(actions[1:2])), dim=1).min()
    assert q[-1] == pytest.approx(float(direct), rel=1e-5, abs=1e-6)
    assert len(set(np.round(q, 6))) > 1  # the candidates' values differ: the critic takes the action in


def _same_heading_as_own(state: cp.ProbedState, own_heading: int) -> None:
    """Common random numbers: the candidate that turns the agent to the heading it flies anyway is the same game
    action as the policy's own, so it has the own action's return in every rollout, exactly."""
    assert np.array_equal(state.rollouts[:, own_heading], state.rollouts[:, -1])


def test_probing_leaves_the_episode_unchanged_and_candidates_share_their_draws(run):
    _, _, model = load_run(run)
    env = _env_for(run, model)
    plain = run_episode(env, TrainedTeam(model, env), seed=7)
    states = cp.probe_episode(env, model, seed=7, every=3, rollouts=2, gamma=0.95)
    g = env.game
    assert g.t == plain.steps and g.localized == plain.localized  # the probed episode went as the plain one
    assert [s.step for s in states] == list(range(0, plain.steps, 3))
    assert [s.agent for s in states] == [k % 3 for k in range(len(states))]
    n = env.scenario.n_headings + 1
    obs, _ = env.reset(seed=7)
    team = TrainedTeam(model, env)
    for step in range(plain.steps):
        acts, _ = team.predict(obs)
        probed = [s for s in states if s.step == step]
        if probed:
            s = probed[0]
            assert s.q.shape == (n,) and s.returns.shape == (n,) and np.all(np.isfinite(s.returns))
            own = decode("a", acts[env.possible_agents[s.agent]], env.action_mode, n - 1, 4 if
                         env.action_mode == "continuous" else 3)[0]
            _same_heading_as_own(s, own)
        obs, *_ = env.step(acts)


def test_gains_and_summary_from_hand_made_states():
    rollouts = np.array([[1.0, 3.0, 0.0], [2.0, 1.0, 0.0], [0.0, 3.0, 1.0], [1.0, 1.0, 1.0]])  # (R = 4, C = 3)
    s = cp.ProbedState(0, 0, 0, np.array([0.9, 0.1, 0.5]), rollouts)
    assert np.allclose(s.returns, [1.0, 2.0, 0.5])
    assert s.gain_critic == pytest.approx(1.0 - 0.5)  # the critic likes candidate 0
    assert s.gain_best == pytest.approx(2.0 - 0.5)
    # even rollouts pick candidate 1 (mean 3), valued on the odd ones: 1 - 0.5; odd ones pick 0 (1.5), on the even
    # ones: 0.5 - 0.5
    assert s.gain_best_holdout == pytest.approx(((1.0 - 0.5) + (0.5 - 0.5)) / 2)
    diff = rollouts[:, :2] - rollouts[:, 2:]
    assert s.se_diff == pytest.approx(np.mean(diff.std(axis=0, ddof=1)) / 2)
    other = cp.ProbedState(0, 6, 1, np.array([0.0, 0.1, 0.5]), rollouts)  # the critic likes the own action
    summary = cp.summarize([s, other])
    assert summary["gain_critic"][0] == pytest.approx((0.5 + 0.0) / 2)
    assert summary["critic_prefers_own"] == pytest.approx(0.5)
    tie = cp.ProbedState(0, 12, 2, np.array([0.5, 0.1, 0.5]), rollouts)  # a candidate is the own action again
    assert cp.summarize([s, tie])["critic_prefers_own"] == pytest.approx(0.5)
    no_critic = cp.ProbedState(0, 0, 0, np.full(3, np.nan), rollouts)
    assert math.isnan(no_critic.gain_critic) and math.isnan(no_critic.rank_corr)
    assert no_critic.gain_best == s.gain_best
    assert math.isnan(cp.summarize([no_critic, no_critic])["critic_prefers_own"])


GREEDY_SMALL = dict(width_km=30.0, height_km=20.0, datum_km=[15.0, 10.0], red_start_km=[10.0, 10.0],
                    prior_sigma_km=3.0, intel_error_km=3.0, t_max_min=8.0)


def _greedy_midway(steps: int = 5):
    """A small game with the greedy team ``steps`` steps in, its track, observations and next joint action."""
    from uavsearch.teams import make_team

    env = SearchParallelEnv("surveillance", 1, "continuous", shared_spaces=True, **GREEDY_SMALL)
    team = make_team("greedy", env, 0)
    for seed in range(20001, 20011):  # the first probe episode still in play after those steps
        obs, _ = env.reset(seed=seed)
        team.reset()
        track = []
        for _ in range(steps):
            obs, *_ = env.step(team.predict(obs)[0])
            track.append(((env.game.t - 1) * env.scenario.step_min, [list(p) for p in env.game.red_xy]))
            if not env.agents:
                break
        if env.agents:
            return env, team, obs, team.predict(obs)[0], track
    raise AssertionError("every probe episode ended early")


def _move_truth_under(env, unit: int) -> None:
    """Put the true UUV right under a Red unit, on another route, evading."""
    g = env.game
    x, y = g.red_xy[unit]
    g.uuv = g.uuv._replace(x=x, y=y, heading=2.0, waypoint=1, evade_until_min=50.0, threat_x=x, threat_y=y,
                           direction=1)
    g.route = np.array([[x + 1.0, y], [x + 2.0, y + 1.0], [x + 3.0, y]])


@pytest.mark.parametrize("keep_truth", [False, True])
def test_moving_the_true_uuv_mid_episode_changes_no_probe_outcome(keep_truth):
    env, team, obs, acts, track = _greedy_midway()
    before = cp.probe_state(env, team, None, obs, acts, 0, (1, 2), 3, 0.95, track, keep_truth=keep_truth)
    _move_truth_under(env, 0)
    after = cp.probe_state(env, team, None, obs, acts, 0, (1, 2), 3, 0.95, track, keep_truth=keep_truth)
    assert np.isnan(before[0]).all()  # the team has no critic
    if keep_truth:  # the old, clairvoyant rollouts: the UUV under the UAV is found, and the returns show it
        assert not np.array_equal(before[1], after[1])
    else:
        assert np.array_equal(before[1], after[1])


def test_a_trained_runs_probe_reads_no_truth(run):
    _, _, model = load_run(run)
    env = _env_for(run, model)
    team = TrainedTeam(model, env)
    obs, _ = env.reset(seed=20002)
    for _ in range(3):
        obs, *_ = env.step(team.predict(obs)[0])
    acts = team.predict(obs)[0]
    before = cp.probe_state(env, team, model, obs, acts, 1, (2, 3), 2, 0.95)
    _move_truth_under(env, 1)
    after = cp.probe_state(env, team, model, obs, acts, 1, (2, 3), 2, 0.95)
    assert np.array_equal(before[1], after[1])  # the rollouts
    privileged = cp.critic_state(model, env) is not None and len(cp.critic_state(model, env)) > len(env.state())
    # the critic's values too, but for a privileged critic: it reads the truth by design
    assert np.array_equal(before[0], after[0]) != privileged


def test_main_probes_a_team_without_a_critic(tmp_path):
    out = tmp_path / "greedy"
    small = tmp_path / "small.yml"
    import yaml

    small.write_text(yaml.safe_dump({"mode": "surveillance", **GREEDY_SMALL}))
    assert cp.main(["greedy", "--scenario", str(small), "--episodes", "1", "--every", "5", "--rollouts", "2",
                    "--out", str(out), "--no-progress"]) == 0
    text = (out / "summary.md").read_text()
    assert text.startswith("# critic probe: the greedy team (no critic)") and "from determinizations" in text
    rows = (out / "probe.csv").read_text().splitlines()[1:]
    assert rows and all(r.split(",")[3] == "nan" for r in rows)  # no rank correlation without a critic


def test_a_critic_that_knows_the_rollouts_ranks_them_perfectly(run, monkeypatch):
    """A discrete critic whose Q at each candidate's joint action is that candidate's mean return (its other
    actions random) has rank correlation 1 and regret 0: the probe reads Q where the candidates are."""
    _, _, model = load_run(run)
    if action_mode_of(model) != "discrete":
        pytest.skip("the joint-index reading is discrete critics' only")
    env = _env_for(run, model)
    team = TrainedTeam(model, env)
    obs, _ = env.reset(seed=20003)
    rng, step = np.random.default_rng(0), 0
    while env.agents:  # the first state whose candidates' returns differ
        acts = team.predict(obs)[0]
        agent = step % 3
        q, returns = cp.probe_state(env, team, model, obs, acts, agent, (3, step), 2, 0.95)
        mean = returns.mean(axis=0)
        if mean.std() > 0:
            break
        obs, *_ = env.step(acts)
        step += 1
    else:
        raise AssertionError("no probed state whose candidates' returns differ")
    assert np.all(np.isfinite(q)) and math.isfinite(cp.spearman(q, mean))
    critic, digits = model.critic, cp.candidate_actions(acts[env.possible_agents[agent]], env.scenario.n_headings,
                                                        "discrete")
    table = rng.normal(size=critic.joint.n).astype(np.float32)
    table[[int(np.ravel_multi_index(tuple(d), model.action_space.nvec)) for d in digits]] = mean

    def knows(obs_, actions_, states=None):  # every agent row, every twin: the table
        return tuple(th.as_tensor(table).expand(*obs_.shape[:2], -1) for _ in critic.q_networks)

    monkeypatch.setattr(critic, "forward", knows)
    s = cp.ProbedState(3, step, agent, *cp.probe_state(env, team, model, obs, acts, agent, (3, step), 2, 0.95))
    assert np.array_equal(s.returns, mean)  # common random numbers: the same rollouts again
    assert s.rank_corr == pytest.approx(1.0) and s.gain_critic == pytest.approx(s.gain_best)


def test_main_writes_the_summary(run, tmp_path):
    out = tmp_path / "probe"
    assert cp.main([str(run), "--episodes", "1", "--every", "4", "--rollouts", "2", "--out", str(out),
                    "--no-progress"]) == 0
    assert (out / "summary.md").read_text().startswith("# critic probe:")
    lines = (out / "probe.csv").read_text().splitlines()
    assert lines[0].startswith("seed,step,agent,rank_corr") and len(lines) > 1
    corr = [float(r.split(",")[3]) for r in lines[1:]]
    assert any(math.isfinite(c) for c in corr)  # some state's candidates differ, in Q and in return


@pytest.mark.parametrize("argv, message", [
    (["/nonexistent/run"], "is not a run folder"),
    (["grendel"], f"nor a team ({', '.join(TEAMS)})"),
    (["RUN", "--episodes", "0"], "argument --episodes: 0 is out of range; allowed: an integer >= 1"),
    (["RUN", "--rollouts", "0"], "argument --rollouts: 0 is out of range"),
    (["RUN", "--gamma", "nan"], "argument --gamma: 'nan' is out of range; allowed: a number in [0.0, 1.0]"),
    (["RUN", "--scenario", "harbour"], "unknown scenario 'harbour'"),
])
def test_bad_input_is_a_clear_error(run, capsys, argv, message):
    argv = [str(run) if v == "RUN" else v for v in argv]
    assert exit_status(cp.main, [*argv, "--no-progress"]) == 2
    assert message in capsys.readouterr().err


def test_main_refuses_a_run_without_a_q_critic(tmp_path, capsys):
    import yaml

    from uavsearch.algos import PPO

    ppo = tmp_path / "ppo"
    ppo.mkdir()
    (ppo / "config.yml").write_text(yaml.safe_dump({"algo": "ippo", "seed": 0}))
    PPO("MlpPolicy", "Pendulum-v1", n_steps=16, batch_size=16).save(ppo / "model.zip")
    assert cp.main([str(ppo), "--episodes", "1", "--no-progress"]) == 2
    assert "ippo has no Q critic to probe" in capsys.readouterr().err


def test_main_refuses_an_unknown_algorithm(run, tmp_path, capsys):
    import shutil

    import yaml

    bad = tmp_path / "bad"
    shutil.copytree(run, bad)
    cfg = yaml.safe_load((bad / "config.yml").read_text())
    (bad / "config.yml").write_text(yaml.safe_dump({**cfg, "algo": "ppo"}))
    assert cp.main([str(bad), "--episodes", "1", "--no-progress"]) == 2
    assert "unknown algorithm 'ppo'" in capsys.readouterr().err
