"""Does a trained critic know which actions are better? Its Q-values against Monte Carlo returns of the game as the
team knows it.

    python -m uavsearch.analysis.critic_probe RUN|TEAM [--episodes 20] [--every 6] [--rollouts 6] [--seed 20000] [--out DIR]

A policy-gradient learner improves on its policy only where its critic ranks actions the way the game does. This
probe measures that ranking directly. It plays the run's deterministic policy on probe episodes; every ``every``
steps it picks one agent (in turn) and tries each of the N_h headings for that agent (the agent's switches and the
other agents' actions as the policy chose them) and the policy's own action. Each candidate's return for that
agent, sum_k gamma^k r_{t+k} to the episode's end with the policy acting after the first step, is estimated over
``rollouts`` rollouts. Rollout r starts from a determinization of the game (``uavsearch.game.determinize``: the
UUV, its route and its evasion state redrawn from the team's belief and its own track, fresh sensor randomness), so
the rollouts know only what the team knows; every candidate's rollout r starts from the same determinization with
the same sensor seed (common random numbers), so the candidates' differences are not swamped by that noise.
``--keep-truth`` starts every rollout from the true game instead, sensors reseeded (the probe before issue 13:
clairvoyant, for comparison only).

``TEAM`` (``rule``, ``greedy``, ``random``) probes a non-learned team on ``--scenario``/``--level``: it has no
critic, so only the return columns (``gain_best``, ``gain_best_holdout``, ``se_diff``) are defined.

Per probed state it compares the critic's min_j Q_j(s, a) (MADSAC and MADDPG: the centralized critic with the other
agents' actions fixed, MADDPG's single Q as it is; SAC: the agent's own critic) with those returns. A run of
discrete actions (``action_mode: discrete``: DiscreteMADSAC, DiscreteSAC, DiscreteMADDPG) plays in the discrete
game, and its candidates are the same: each heading with the policy's own switches (digits), then the policy's own
action; its critic gives Q for every own joint action at once (one pass), read at each candidate's joint index.

- ``rank_corr``: Spearman correlation of Q and the return over the candidates;
- ``gain_critic``: return of the critic's favourite candidate minus the policy's own (what following the critic's
  gradient to its end is worth; negative: the critic points to worse play);
- ``gain_best``: return of the best candidate minus the policy's own (room for improvement; biased up by the max
  over noisy estimates); ``gain_best_holdout`` picks the best on half the rollouts and values it on the other half
  (no such bias; a lower estimate of the room);
- ``se_diff``: standard error of a candidate's return difference to the policy's own (the noise that the critic's
  ranking must see through).

Across states, ``q_own`` against ``return_own`` shows how well Q tracks the value at all (SAC's Q is a soft value:
it also counts the entropy bonus, a near-constant offset across the candidates of one state). Writes
``probe.csv`` (one row per state) and ``summary.md``.
"""

from __future__ import annotations

import copy
import math
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import uavsearch
from uavsearch.evaluation import TrainedTeam, load_run, model_env, run_algorithm, scenario_for_run, trained_scenario
from uavsearch.game.determinize import determinized_env
from uavsearch.envs.parallel import SearchParallelEnv
from uavsearch.evaluation.stats import t_halfwidth


@dataclass
class ProbedState:
    """One probed (episode, step, agent): the candidates' critic values ``q`` (C,; NaN for a team without a critic)
    and Monte Carlo returns ``rollouts`` (R, C), C = N_h + 1 candidates, the policy's own action last."""

    seed: int
    step: int
    agent: int
    q: np.ndarray
    rollouts: np.ndarray

    @property
    def returns(self) -> np.ndarray:
        """(C,) mean return per candidate."""
        return self.rollouts.mean(axis=0)

    @property
    def se_diff(self) -> float:
        """Mean standard error of a candidate's return minus the own action's (NaN with one rollout)."""
        r = len(self.rollouts)
        if r < 2:
            return math.nan
        diff = self.rollouts[:, :-1] - self.rollouts[:, -1:]
        return float(np.mean(diff.std(axis=0, ddof=1)) / math.sqrt(r))

    @property
    def rank_corr(self) -> float:
        return spearman(self.q, self.returns)

    @property
    def gain_critic(self) -> float:
        if np.isnan(self.q).any():
            return math.nan
        return float(self.returns[int(np.argmax(self.q))] - self.returns[-1])

    @property
    def gain_best(self) -> float:
        return float(self.returns.max() - self.returns[-1])

    @property
    def gain_best_holdout(self) -> float:
        """As ``gain_best``, with the best candidate picked on the even rollouts and valued on the odd ones, and the
        other way round (mean of both): no upward bias from the max over noise. NaN with one rollout."""
        even, odd = self.rollouts[0::2], self.rollouts[1::2]
        if not len(odd):
            return math.nan
        gains = []
        for pick, value in ((even, odd), (odd, even)):
            best = int(np.argmax(pick.mean(axis=0)))
            gains.append(value[:, best].mean() - value[:, -1].mean())
        return float(np.mean(gains))


def spearman(a: np.ndarray, b: np.ndarray) -> float:
    """Spearman rank correlation (average ranks for ties); NaN when either side is constant."""
    if np.isnan(a).any() or np.isnan(b).any():
        return math.nan
    ra, rb = _ranks(a), _ranks(b)
    if ra.std() == 0.0 or rb.std() == 0.0:
        return math.nan
    return float(np.corrcoef(ra, rb)[0, 1])


def _ranks(x: np.ndarray) -> np.ndarray:
    order = np.argsort(x, kind="stable")
    ranks = np.empty(len(x))
    ranks[order] = np.arange(len(x), dtype=float)
    for v in np.unique(x):  # ties share their mean rank
        tie = x == v
        ranks[tie] = ranks[tie].mean()
    return ranks


def candidate_actions(own: np.ndarray, n_headings: int, mode: str = "continuous") -> np.ndarray:
    """(N_h + 1, A): the agent's own continuous action with its direction turned to each heading (the direction's
    length kept, at least 0.5 so that the heading decodes), then the own action itself. ``mode`` ``discrete``: own
    digits (heading, switches...) with the heading digit set to each heading, then own (ints)."""
    if mode == "discrete":
        out = np.repeat(np.asarray(own, dtype=np.int64)[None, :], n_headings + 1, axis=0)
        out[:n_headings, 0] = np.arange(n_headings)
        return out
    radius = max(float(np.hypot(own[0], own[1])), 0.5)
    out = np.repeat(own[None, :], n_headings + 1, axis=0).astype(np.float32)
    angles = 2.0 * math.pi * np.arange(n_headings) / n_headings
    out[:n_headings, 0] = np.clip(radius * np.cos(angles), -1.0, 1.0)
    out[:n_headings, 1] = np.clip(radius * np.sin(angles), -1.0, 1.0)
    return out


def critic_values(model, rows: np.ndarray, actions: np.ndarray, agent: int, candidates: np.ndarray,
                  state: np.ndarray | None = None) -> np.ndarray:
    """min_j Q_j for agent ``agent`` taking each candidate, the others' actions fixed: rows (n, obs_dim), actions
    (n, A), candidates (C, A) -> (C,). ``state`` (state_dim,), the env's ``state()``, for a critic on it."""
    import torch as th

    from uavsearch.algos.madsac.discrete_policies import DiscreteCentralizedCritic
    from uavsearch.algos.madsac.policies import CentralizedCritic

    critic = model.critic
    with th.no_grad():
        if isinstance(critic, DiscreteCentralizedCritic):
            return discrete_critic_values(model, rows, actions, agent, candidates, state)
        if isinstance(critic, CentralizedCritic):
            joint = np.repeat(actions[None], len(candidates), axis=0)
            joint[:, agent] = candidates
            obs = th.as_tensor(np.repeat(rows[None], len(candidates), axis=0), device=model.device)
            states = None
            if critic.observe == "state":
                if state is None:
                    raise ValueError("this critic observes state(): pass the env's state")
                states = th.as_tensor(np.repeat(np.asarray(state, np.float32)[None], len(candidates), axis=0),
                                      device=model.device)
            qs = critic(obs, th.as_tensor(joint, device=model.device), states=states)
            return th.stack(qs).min(dim=0).values[:, agent].cpu().numpy()
        obs = th.as_tensor(np.repeat(rows[agent][None], len(candidates), axis=0), device=model.device)
        qs = critic(obs, th.as_tensor(candidates, device=model.device))
        return th.cat(qs, dim=1).min(dim=1).values.cpu().numpy()


def discrete_critic_values(model, rows: np.ndarray, actions: np.ndarray, agent: int, candidates: np.ndarray,
                           state: np.ndarray | None = None) -> np.ndarray:
    """:func:`critic_values` of a critic of discrete actions: one pass gives min_j Q_j^i(s, a_-i, .) over agent i's
    K own joint actions (the others' actions, digits, fixed), read at each candidate's joint index (a UAV's dead
    switch set to 0, as training stores it). rows (n, obs_dim), actions (n, D), candidates (C, D) digits -> (C,).
    With one agent per copy (DiscreteSAC) the critic reads agent i's row alone."""
    import torch as th

    critic = model.critic
    if critic.n_agents == 1:
        rows, actions = rows[agent:agent + 1], actions[agent:agent + 1]
        agent = 0
    obs = th.as_tensor(rows[None], device=model.device)
    states = None
    if critic.observe == "state":
        if state is None:
            raise ValueError("this critic observes state(): pass the env's state")
        states = th.as_tensor(np.asarray(state, np.float32)[None], device=model.device)
    with th.no_grad():
        qs = critic(obs, th.as_tensor(actions[None], device=model.device), states=states)
        q = th.stack(qs).min(dim=0).values[0, agent]  # (K,)
        own_obs = obs[0, agent].expand(len(candidates), *obs.shape[2:])
        index = critic.joint.index(critic.joint.canonical(th.as_tensor(candidates, device=model.device), own_obs))
        return q[index].cpu().numpy()


def critic_state(model, env: SearchParallelEnv) -> np.ndarray | None:
    """What the critic reads besides the observations: None, the env's ``state()``, or for a privileged critic
    (``critic_observes: privileged``, told apart by the state's length) its ``privileged_state()``, which holds the
    true UUV: such a critic's values read the truth by design, the rollouts still do not."""
    critic = getattr(model, "critic", None)
    if getattr(critic, "observe", None) != "state":
        return None
    if critic.state_dim == env.state_space.shape[0]:
        return env.state()
    return env.privileged_state()


def rollout_return(env: SearchParallelEnv, team, first: dict, agent: str, gamma: float) -> float:
    """Step ``first`` (a joint action dict), then let ``team`` act to the episode's end; ``agent``'s discounted
    return from this step on."""
    total, discount = 0.0, 1.0
    actions = first
    while True:
        obs, rewards, _, _, _ = env.step(actions)
        total += discount * float(rewards[agent])
        discount *= gamma
        if not env.agents:
            return total
        actions, _ = team.predict(obs)


def _copy(env: SearchParallelEnv, team, memo: dict | None = None):
    """(env, team) deep-copied together, the team bound to the copy; the model's constant tables and a trained
    policy's network are shared, not copied. ``memo`` maps more objects to their stand-ins."""
    keep = {id(env.model): env.model, **(memo or {})}
    if isinstance(team, TrainedTeam):
        keep[id(team.model)] = team.model
    return copy.deepcopy((env, team), memo=keep)


def rollout_start(env: SearchParallelEnv, team, rng: np.random.Generator, red_track=None, keep_truth: bool = False):
    """A rollout's starting (env, team): a determinization of ``env``'s game drawn from ``rng`` (the team's memory
    copied with it), or with ``keep_truth`` the true game with its sensors reseeded from ``rng``."""
    if keep_truth:
        start, start_team = _copy(env, team)
        start.np_random = np.random.default_rng(int(rng.integers(2**63)))
        return start, start_team
    start = determinized_env(env, rng, red_track)
    _, start_team = _copy(env, team, memo={id(env): start})
    return start, start_team


def probe_state(env: SearchParallelEnv, team, model, obs: dict, act_dict: dict, agent: int, key: tuple,
                rollouts: int, gamma: float, red_track=None, keep_truth: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The critic's values (C,) and the rollouts' returns (R, C) for agent index ``agent`` at the present state of
    ``env`` (observations ``obs``, the policy's joint action ``act_dict``). Rollout r starts from
    :func:`rollout_start` with the generator seeded ``[*key, r]``, the same for every candidate; ``env`` is not
    changed. ``model``: the SB3 model whose critic is probed, or None (a team without one: NaN values)."""
    agents = env.possible_agents
    discrete = env.action_mode == "discrete"
    actions = np.stack([act_dict[a] for a in agents]).astype(np.int64 if discrete else np.float32)
    cands = candidate_actions(actions[agent], env.scenario.n_headings, env.action_mode)
    if model is None:
        q = np.full(len(cands), math.nan)
    else:
        rows = np.stack([obs[a] for a in agents])
        q = critic_values(model, rows, actions, agent, cands, critic_state(model, env))
    returns = np.zeros((rollouts, len(cands)))
    for r in range(rollouts):
        start = rollout_start(env, team, np.random.default_rng([*key, r]), red_track, keep_truth)
        for c, cand in enumerate(cands):
            clone, clone_team = _copy(*start)  # common to the candidates: the same draws, the same sensor seed
            returns[r, c] = rollout_return(clone, clone_team, {**act_dict, agents[agent]: cand}, agents[agent], gamma)
    return q, returns


def probe_episode(env: SearchParallelEnv, model, seed: int, every: int, rollouts: int, gamma: float,
                  first_agent: int = 0, team=None, keep_truth: bool = False) -> list[ProbedState]:
    """Play ``model`` deterministically (or ``team``, a non-learned team bound to ``env``, with ``model`` None) on
    the episode ``seed`` and probe every ``every``-th step (agents in turn from ``first_agent``). The episode itself
    is not changed by the probes (they act on copies)."""
    team = team if team is not None else TrainedTeam(model, env)
    agents = env.possible_agents
    sc = env.scenario
    obs, _ = env.reset(seed=seed)
    if hasattr(team, "reset"):
        team.reset()  # a non-learned team forgets the last episode
    # the Red positions the UUV could still be evading: the team's own track, as determinize takes it
    track = deque(maxlen=int(math.ceil(sc.uuv.evasion_duration_min / sc.step_min)) + 1)
    out, step, k = [], 0, first_agent
    while env.agents:
        act_dict, _ = team.predict(obs)
        if step % every == 0:
            i = k % len(agents)
            k += 1
            q, returns = probe_state(env, team, model, obs, act_dict, i, (seed, step), rollouts, gamma, list(track),
                                     keep_truth)
            out.append(ProbedState(seed, step, i, q, returns))
        obs, _, _, _, _ = env.step(act_dict)
        track.append(((env.game.t - 1) * sc.step_min, [list(p) for p in env.game.red_xy]))
        step += 1
    return out


def summarize(states: list[ProbedState]) -> dict:
    """Means over the probed states with Student t 95% half-widths, and the state-level fit of Q(own) to the
    return."""
    def mean_ci(values):
        v = [x for x in values if not math.isnan(x)]
        return (float(np.mean(v)) if v else math.nan), t_halfwidth(v)

    q_own = np.array([s.q[-1] for s in states])
    ret_own = np.array([s.returns[-1] for s in states])
    fit = float(np.corrcoef(q_own, ret_own)[0, 1]) if len(states) > 2 and q_own.std() > 0 else math.nan
    return {
        "states": len(states),
        "rank_corr": mean_ci([s.rank_corr for s in states]),
        "gain_critic": mean_ci([s.gain_critic for s in states]),
        "gain_best": mean_ci([s.gain_best for s in states]),
        "gain_best_holdout": mean_ci([s.gain_best_holdout for s in states]),
        "se_diff": mean_ci([s.se_diff for s in states]),
        # the own action's Q is the highest, ties included (a discrete own action is also its heading's candidate)
        "critic_prefers_own": (math.nan if np.isnan(q_own).any() else
                               float(np.mean([s.q[-1] >= s.q.max() for s in states]))),
        "q_own_mean": float(q_own.mean()), "return_own_mean": float(ret_own.mean()), "q_return_corr": fit,
    }


def write(states: list[ProbedState], summary: dict, out: Path, header: str) -> None:
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "probe.csv", "w") as fh:
        n = len(states[0].q) if states else 0
        fh.write("seed,step,agent,rank_corr,gain_critic,gain_best,gain_best_holdout,se_diff,"
                 + ",".join([f"q_{c}" for c in range(n)] + [f"return_{c}" for c in range(n)]) + "\n")
        for s in states:
            vals = [s.seed, s.step, s.agent, s.rank_corr, s.gain_critic, s.gain_best, s.gain_best_holdout, s.se_diff,
                    *s.q, *s.returns]
            fh.write(",".join(f"{v:.6g}" if isinstance(v, float) else str(v) for v in vals) + "\n")
    lines = [header, "", "| measure | mean | 95% half-width |", "|---|---|---|"]
    for key in ("rank_corr", "gain_critic", "gain_best", "gain_best_holdout", "se_diff"):
        m, h = summary[key]
        lines.append(f"| {key} | {m:.4f} | {h:.4f} |")
    lines += ["", f"states: {summary['states']}; critic prefers the policy's own action in "
                  f"{100 * summary['critic_prefers_own']:.1f}% of them",
              f"Q(own) mean {summary['q_own_mean']:.4f}, return mean {summary['return_own_mean']:.4f}, "
              f"correlation across states {summary['q_return_corr']:.3f}"]
    (out / "summary.md").write_text("\n".join(lines) + "\n")


def main(argv: list[str] | None = None) -> int:
    job = prepare(argv)
    return job if isinstance(job, int) else job()


def parser():
    from uavsearch.cli import ArgumentParser, bounded_float, output_dir, positive_int, seed_int
    from uavsearch.teams import TEAMS

    p = ArgumentParser(prog="python -m uavsearch.analysis.critic_probe", description=__doc__.splitlines()[0])
    p.add_argument("run", help=f"a run folder written by train.py (madsac, sac or maddpg, continuous or discrete "
                               f"actions), or a team: "
                               f"{', '.join(TEAMS)}")
    p.add_argument("--scenario", default=None,
                   help="a scenario name or YAML (default: a run's own, as trained; surveillance for a team)")
    p.add_argument("--level", type=positive_int, default=None, help="with --scenario (default 1)")
    p.add_argument("--episodes", type=positive_int, default=20)
    p.add_argument("--seed", type=seed_int, default=20000, help="first episode seed (away from evaluation's 0..)")
    p.add_argument("--every", type=positive_int, default=6, help="probe every this many steps")
    p.add_argument("--rollouts", type=positive_int, default=6, help="Monte Carlo rollouts per candidate")
    p.add_argument("--gamma", type=bounded_float(0.0, 1.0), default=None,
                   help="default: the run's discount; 0.95 for a team (Table 7)")
    p.add_argument("--keep-truth", action="store_true",
                   help="start the rollouts from the true game, not a determinization (clairvoyant: for comparison)")
    p.add_argument("--out", type=output_dir, default=None,
                   help="default: RUN/critic_probe, or out/critic_probe/TEAM")
    p.add_argument("--no-progress", action="store_true")
    return p


def prepare(argv: list[str] | None = None):
    """Check the probe's command line (the run or team, its scenario and observation) and write nothing: exit status
    2 after a one-line error, or the job that probes and writes ``probe.csv`` and ``summary.md``."""
    from uavsearch.cli import fail
    from uavsearch.config import ConfigError
    from uavsearch.evaluation.blocks import check_inside

    p = parser()
    a = p.parse_args(argv)
    try:  # a probe informs choices: tuning episodes only
        check_inside("tuning", a.seed, a.episodes, "--seed/--episodes")
    except ValueError as err:
        return fail(p.prog, err)
    try:
        return _prepare(a)
    except (ConfigError, OSError) as err:  # OSError: a path the system refuses (a name too long, say)
        return fail(p.prog, err)


def _prepare(a):
    import torch

    from uavsearch.config import ConfigError
    from uavsearch.scenario import load_scenario
    from uavsearch.teams import TEAMS, make_team

    torch.set_num_threads(1)
    run = Path(a.run)
    model = team = None
    if a.run in TEAMS and not run.exists():
        level = a.level if a.level is not None else 1
        sc = load_scenario(a.scenario or "surveillance", level)
        gamma = a.gamma if a.gamma is not None else 0.95
        env = uavsearch.parallel_env(sc, level, "continuous", shared_spaces=True)
        team = make_team(a.run, env, 0)
        out = Path(a.out) if a.out else Path("out") / "critic_probe" / a.run
        what = f"the {a.run} team (no critic)"
    else:
        if not (run / "model.zip").is_file() or not (run / "config.yml").is_file():
            raise ConfigError(f"{str(run)!r} is not a run folder (model.zip and config.yml, as train.py writes) nor "
                              f"a team ({', '.join(TEAMS)})")
        from uavsearch.algos import ON_POLICY

        algo, run_seed = run_algorithm(run)  # from config.yml: refused before a model is built
        if algo in ON_POLICY:  # PPO's value function takes no action
            raise ConfigError(f"{run}: {algo} has no Q critic to probe; allowed: madsac, sac, maddpg (continuous or "
                              "discrete actions), or a team, for the returns alone")
        _, _, model = load_run(run)
        if a.scenario is None:  # the run's own game, reward weights included (the units its critic learned)
            sc = trained_scenario(run)
            level = sc.level
        else:
            level = a.level if a.level is not None else 1
            sc = scenario_for_run(run, a.scenario, level)
        gamma = a.gamma if a.gamma is not None else float(model.gamma)
        env = model_env(model, sc, level)  # the model's own action mode
        try:
            TrainedTeam(model, env)  # the observation must be the one the run trained on
        except ValueError as err:
            raise ConfigError(f"{run}: {err}") from None
        out = Path(a.out) if a.out else run / "critic_probe"
        what = f"{run} ({algo}, seed {run_seed})"
    return lambda: _probe(a, env, model, team, gamma, sc, level, out, what)


def _probe(a, env: SearchParallelEnv, model, team, gamma: float, sc, level: int, out: Path, what: str) -> int:
    from tqdm import tqdm

    states = []
    for e in tqdm(range(a.episodes), desc="critic probe", unit="ep", disable=a.no_progress):
        states += probe_episode(env, model, a.seed + e, a.every, a.rollouts, gamma, first_agent=e, team=team,
                                keep_truth=a.keep_truth)
    summary = summarize(states)
    start = "the true game (--keep-truth)" if a.keep_truth else "determinizations"
    header = (f"# critic probe: {what}, {sc.name} level {level}, episodes {a.seed}..{a.seed + a.episodes - 1}, "
              f"every {a.every} steps, {a.rollouts} rollouts from {start}, gamma {gamma}")
    write(states, summary, out, header)
    print((out / "summary.md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
