"""Does the rollout operator rank its candidates as the game does? Its simulated scores against realized outcomes.

    python -m uavsearch.analysis.operator_probe --base student|plan|greedy [--scenario surveillance --level 1]
        [--episodes 4] [--seed 10000] [--every 6] [--draws 8] [--horizon 40] [--sampled 0] [--out DIR] [--overwrite]

Issue 34, item 1. The rollout operator (:mod:`uavsearch.teams.rollout`, the defaults of the failed screen: one
pass, one agent at a time, each UAV's N_h headings for one step with its switches as the base sets them, horizon 40,
``samples: 0``) scores a candidate by the *expected* detection under the team's own model: on a copy of the game
that holds only what the team knows, every look misses, the base policy plays after the first step, and the score
is P(detected within the horizon) = 1 - prod_t (1 - P_t), P_t the step's summed compensator (``work_cover``).
It keeps the best score, the base's own heading winning ties. This probe recomputes those scores exactly so (the
same loop, on a copy of the env so that a base that reads its observation, advice columns included, plays as in
the game; a test checks them against :class:`~uavsearch.teams.rollout.RolloutTeam`'s own ``last_scores`` on
greedy), then plays every candidate out in the true game:

- *Realized outcome.* From the decision's state, draw ``draws`` UUV states from the team's belief
  (:func:`uavsearch.game.determinize.determinize`: the UUV's cell by the belief's mass and its position uniform in
  the cell; its route one of the scenario's, the start that puts it there now found by replaying the game's own
  motion, weighted by the team's prior at the team's first step; its evasion state from the team's own track of
  Red positions; fresh sensor randomness from the same generator). Draw j is seeded ``(seed, step, agent, j)`` and
  is the same world with the same sensor stream for every candidate (common random numbers). Each candidate's
  first step is played in that world, the base after it, to the episode's end (or ``--realized-horizon`` steps).
  Recorded per draw: success (the episode's), the minutes to success, the minute of first detection, the team's
  return.
- *Per decision* (one UAV at one step): the Spearman correlation (scipy.stats) of the operator's scores with the
  realized success rates (``rho``), with success within the operator's horizon (``rho_succ_h``) and with a
  detection within it (``rho_det_h``: the operator's own objective, played in the true game); ``rho_half``, the
  correlation between the realized rates of the even and the odd draws (what noise alone leaves: a ceiling for any
  score at this ``draws``); ``regret``, best realized rate minus the pick's (biased up by the max over noisy
  means); ``gain``, the pick's rate minus the base's own heading's (what the operator's departure is worth);
  ``room``, the best candidate picked on half the draws and valued on the other half, minus the base's (no max
  bias); ``se``, the mean standard error of a candidate's realized rate; ``se_diff``, that of a candidate's
  difference to the base's heading (paired over the common draws: the noise a ranking must see through).
- ``--candidates targets`` probes the macro-actions of ``rollout.candidates: targets`` instead (issue 34, item 2):
  the base's own order (the incumbent, column 0) against flying towards each of ``--n-targets`` cells of highest
  greedy rate for ``--macro-steps`` H steps (0: until it arrives), the base after; an earlier UAV's picked
  macro-action is held in the later UAV's candidates, as the team holds it. ``rms_diff`` (the root mean square of
  the candidates' realized differences to the incumbent) against ``rms_noise`` (that of their paired standard
  errors) says whether the candidates' realized spread rises above the probe's noise. ``--margin`` applies the
  departure rule ``rollout.departure: margin`` to the pick (0: the tie rule).
- ``--sampled N`` also scores the candidates as ``samples: N`` does (N determinizations of their own, seeded apart
  from the realized draws: the fraction with a true detection within the horizon), the switch that tests the
  expected mode against a sampled model.

The summary gives each measure's mean over decisions with a 95% interval bootstrapped over episodes (decisions of one
episode are correlated; scipy.stats.bootstrap on the episodes' sums, BCa where it can, else percentile). The
episode is played by the base (``--play base``: the states a student reaches, where DAgger would label) or by the
operator (``--play operator``); probing acts on copies and leaves the episode as it is.

Bases: ``student``, the held student (``models/mappo-plan4-advised`` by default, ``--run``), its numpy actor
(:class:`~uavsearch.teams.learned.PolicyBase`) on the env's own rows (its advice and report columns from the env);
``plan``, that student's teacher as its ``config.yml`` records it (``distill.teacher`` / ``teacher_kwargs``: the
plan team); ``greedy``, the rollout planner's own base (2 search buoys). All play the student's game (its
scenario's game fields: ``buoy_reports_known_false`` changes the belief), in discrete actions.
Writes ``decisions.csv``, ``summary.csv`` and ``summary.md`` into ``--out`` (refused where they exist, unless
``--overwrite``).
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats

import uavsearch
from uavsearch.analysis.critic_probe import _copy, rollout_start
from uavsearch.evaluation import scenario_for_run
from uavsearch.algos.run_folder import run_config
from uavsearch.envs.parallel import SearchParallelEnv
from uavsearch.game.motion import heading_towards
from uavsearch.teams.learned import PolicyBase
from uavsearch.teams.rollout import _NO_REPORTS, RolloutTeam, known_copy

STUDENT = Path("models/mappo-plan4-advised")
BASES = ("student", "plan", "greedy")
PLAYERS = ("base", "operator")
CANDIDATES = ("headings", "targets")
SAMPLED_SEED = 1_000_003  # the --sampled draws' generator key, apart from the realized draws' (seed, step, agent, j)


class ActorTeam:
    """A trained IPPO / MAPPO actor as a team: each agent's most likely action from its own row of the env's
    observation (as ``evaluate.py`` plays it), through :class:`PolicyBase`'s numpy copy of the weights. It keeps no
    memory; a copy shares the actor (constant) and takes the env it is copied with."""

    def __init__(self, actor: PolicyBase, env: SearchParallelEnv):
        self.actor, self.env = actor, env

    def __deepcopy__(self, memo):
        twin = copy.copy(self)
        twin.env = copy.deepcopy(self.env, memo)
        return twin

    def predict(self, observation: dict, state=None, episode_start=None, deterministic: bool = True):
        agents = self.env.possible_agents
        a = self.actor.actions(np.stack([observation[x] for x in agents]))
        return {x: a[k].astype(np.int64) for k, x in enumerate(agents)}, None


# -- the operator's scores --------------------------------------------------------------------------------------
def known_start(env: SearchParallelEnv, team):
    """(env, team) copies on the team's known game (:func:`~uavsearch.teams.rollout.known_copy`: a placeholder UUV
    no look sees) with a sensor stream on which every look misses: the operator's simulation."""
    game = known_copy(env.model, env.game)
    start = copy.deepcopy(env, memo={id(env.model): env.model, id(env.game): game, id(env.trails): []})
    start.np_random = _NO_REPORTS
    _, start_team = _copy(env, team, memo={id(env): start})
    return start, start_team


def expected_score(env: SearchParallelEnv, team, first: dict, horizon: int, holds=()) -> float:
    """RolloutTeam's ``samples: 0`` score of playing ``first`` now and ``team`` after, on ``env`` (a
    :func:`known_start` copy, changed): P(detected within ``horizon`` steps) under the filter's model. ``holds``:
    macro-actions flown on after the first step (see :func:`held`)."""
    steps = min(horizon, env.model.n_steps - env.game.t)
    acts, undetected, score = first, 1.0, 0.0
    holds = list(holds)
    for k in range(steps):
        obs, _, _, _, _ = env.step(acts)
        p = min(1.0, float(sum(env.game.work_cover)))  # P(some look detects | none before), under the belief
        score += undetected * p
        undetected *= 1.0 - p
        if not env.agents:
            break
        acts, _ = team.predict(obs)
        acts = held(env, acts, holds, k + 1)
    return score


def held(env: SearchParallelEnv, acts: dict, holds: list, step: int) -> dict:
    """``acts`` with each macro-action in ``holds`` ((unit, (x, y) km, steps), steps counted from the decision's,
    math.inf: until it arrives) flown on at ``step`` (>= 1) of the playout: the unit heads for its point while
    ``step`` < steps and it is more than a step away (then the base has it; the hold is dropped from ``holds``), as
    :class:`~uavsearch.teams.rollout.RolloutTeam` flies a committed unit."""
    sc = env.scenario
    step_km = sc.uav.speed_kmh * sc.step_min / 60.0
    for hold in list(holds):
        k, (tx, ty), n = hold
        x, y = env.game.red_xy[k]
        if step >= n or math.hypot(tx - x, ty - y) <= step_km:
            holds.remove(hold)
            continue
        acts = with_heading(acts, env.possible_agents[k], heading_towards(tx - x, ty - y, sc.n_headings))
    return acts


def with_heading(acts: dict, agent: str, heading: int) -> dict:
    """``acts`` (discrete digits per agent) with ``agent``'s heading digit set to ``heading`` (new arrays)."""
    out = {a: np.array(v, copy=True) for a, v in acts.items()}
    out[agent][0] = heading
    return out


def operator_pick(scores: np.ndarray, incumbent: int, margin: float = 0.0) -> int:
    """RolloutTeam's choice: the incumbent unless a candidate, tried in index order, beats the best so far by more
    than 1e-12; with ``margin`` > 0 (``departure: margin``) the incumbent also stays unless that best beats it by
    more than ``margin``."""
    best, best_score = incumbent, scores[incumbent]
    for h, s in enumerate(scores):
        if h != incumbent and s > best_score + 1e-12:
            best, best_score = h, s
    return best if best_score - scores[incumbent] > margin or best == incumbent else incumbent


# -- realized outcomes ------------------------------------------------------------------------------------------
def playout(env: SearchParallelEnv, team, first: dict, max_steps: int | None = None,
            holds=()) -> tuple[float, float, float, float]:
    """Play ``first``, then ``team`` (``holds``: macro-actions flown on, see :func:`held`), on ``env`` (changed)
    to the episode's end or ``max_steps`` steps: (success, completion_min, first_detection_min, team return);
    minutes NaN where the event did not happen."""
    acts, total, steps, holds = first, 0.0, 0, list(holds)
    while True:
        obs, rewards, _, _, infos = env.step(acts)
        total += float(sum(rewards.values()))
        steps += 1
        if not env.agents or (max_steps and steps >= max_steps):
            break
        acts, _ = team.predict(obs)
        acts = held(env, acts, holds, steps)
    info = next(iter(infos.values()))
    nan = math.nan
    done = nan if info["completion_min"] is None else float(info["completion_min"])
    first_det = nan if info["first_detection_min"] is None else float(info["first_detection_min"])
    return float(bool(info["success"])), done, first_det, total


@dataclass
class Decision:
    """One probed decision: UAV ``agent`` at step ``step`` of episode ``seed``, its C candidates (``headings``: each
    one's first heading; ``targets``: a macro-action's point, (NaN, NaN) for the base's own order).

    :param sim: (C,) the operator's scores; ``incumbent`` the base's candidate (a column), ``pick`` the operator's
    :param success, completion, detection, ret: (M, C) per draw and candidate: success (0/1), minutes to success
        and to the first detection (NaN: none), team return
    :param sampled: (N, C) ``--sampled`` scores per draw (detection within the horizon), or None
    :param t_min: the decision's minute; ``horizon_min`` the operator's horizon in minutes
    """

    seed: int
    step: int
    agent: int
    t_min: float
    horizon_min: float
    headings: np.ndarray
    incumbent: int
    pick: int
    sim: np.ndarray
    success: np.ndarray
    completion: np.ndarray
    detection: np.ndarray
    ret: np.ndarray
    sampled: np.ndarray | None = None
    targets: np.ndarray | None = None
    hold: tuple | None = None  # the pick's macro-action (unit, (x, y) km, steps), None for a one-step pick
    reported: bool = False  # a UAV had reported before this step (the plan team's hand-over to greedy)

    def rates(self, what: str = "success") -> np.ndarray:
        """(C,) realized mean per candidate: ``success`` (to the end), ``succ_h`` (success within the operator's
        horizon), ``det_h`` (a detection within it), ``ret`` (the team's return)."""
        end = self.t_min + self.horizon_min + 1e-9
        table = {"success": self.success, "ret": self.ret,
                 "succ_h": np.nan_to_num(self.completion, nan=math.inf) <= end,
                 "det_h": np.nan_to_num(self.detection, nan=math.inf) <= end}
        return np.asarray(table[what], dtype=float).mean(axis=0)

    def measures(self) -> dict:
        m = len(self.success)
        rate = self.rates()
        out = {"rho": spearman(self.sim, rate), "rho_succ_h": spearman(self.sim, self.rates("succ_h")),
               "rho_det_h": spearman(self.sim, self.rates("det_h")), "rho_ret": spearman(self.sim, self.rates("ret")),
               "rho_half": (spearman(self.success[0::2].mean(axis=0), self.success[1::2].mean(axis=0))
                            if m > 1 else math.nan),
               "rho_sampled": math.nan if self.sampled is None else spearman(self.sampled.mean(axis=0), rate),
               "regret": float(rate.max() - rate[self.pick]),
               "gain": float(rate[self.pick] - rate[self.incumbent]),
               "room": holdout_room(self.success, self.incumbent),
               "moved": float(self.pick != self.incumbent),
               "spread": float(rate.max() - rate.min()),
               "se": float(np.mean(self.success.std(axis=0, ddof=1)) / math.sqrt(m)) if m > 1 else math.nan}
        diff = self.success - self.success[:, [self.incumbent]]
        others = np.delete(diff, self.incumbent, axis=1)
        out["se_diff"] = float(np.mean(others.std(axis=0, ddof=1)) / math.sqrt(m)) if m > 1 else math.nan
        # the candidates' realized spread around the incumbent against the noise of its estimate (both in success)
        out["rms_diff"] = float(np.sqrt(np.mean(others.mean(axis=0) ** 2))) if others.size else math.nan
        out["rms_noise"] = (float(np.sqrt(np.mean(others.var(axis=0, ddof=1) / m))) if m > 1 and others.size
                            else math.nan)
        if self.sampled is not None:
            s = self.sampled.mean(axis=0)
            out["gain_sampled"] = float(rate[operator_pick(s, self.incumbent)] - rate[self.incumbent])
        return out


def spearman(a: np.ndarray, b: np.ndarray) -> float:
    """scipy.stats.spearmanr of two (C,) arrays; NaN where either is constant (no ranking to compare)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if np.ptp(a) == 0.0 or np.ptp(b) == 0.0 or np.isnan(a).any() or np.isnan(b).any():
        return math.nan
    return float(stats.spearmanr(a, b)[0])


def holdout_room(outcomes: np.ndarray, incumbent: int) -> float:
    """The candidate best on the even draws valued on the odd ones, minus the incumbent there, and the other way
    round (mean of both): the room above the base without the max's upward bias. NaN with one draw."""
    even, odd = outcomes[0::2], outcomes[1::2]
    if not len(odd):
        return math.nan
    gains = [value[:, int(np.argmax(pick.mean(axis=0)))].mean() - value[:, incumbent].mean()
             for pick, value in ((even, odd), (odd, even))]
    return float(np.mean(gains))


def probe_decision(env: SearchParallelEnv, team, acts: dict, k: int, key: tuple, horizon: int, draws: int,
                   red_track, sampled: int = 0, realized_steps: int | None = None, headings=None, targets=None,
                   macro_steps: int = 0, holds=(), margin: float = 0.0) -> Decision:
    """UAV ``k``'s decision at ``env``'s present state, ``acts`` the joint action so far (the base's, with the
    earlier UAVs' picks; ``holds`` the earlier UAVs' macro-actions, see :func:`held`): the operator's scores, its
    pick (``margin``: see :func:`operator_pick`) and every candidate's realized outcomes over ``draws`` draws seeded
    ``[*key, k, j]`` (common to the candidates). ``headings``: the candidates (default every heading; one equal to
    the base's heading is the incumbent); or ``targets``, points (x, y) km: the base's order (the incumbent,
    column 0) and a macro-action to each point for ``macro_steps`` steps (0: until it arrives). ``env`` and
    ``team`` are not changed."""
    agent = env.possible_agents[k]
    sc = env.scenario
    own = int(acts[agent][0])
    if targets is not None:
        x, y = env.game.red_xy[k]
        headings = [own, *[heading_towards(tx - x, ty - y, sc.n_headings) for tx, ty in targets]]
        steps = macro_steps or math.inf
        cand_holds = [list(holds), *[[*holds, (k, (float(tx), float(ty)), steps)] for tx, ty in targets]]
        incumbent = 0
    else:
        headings = list(range(sc.n_headings)) if headings is None else [int(h) for h in headings]
        if own not in headings:
            raise ValueError(f"headings {headings} leave out the base's own heading {own}: it is the incumbent")
        incumbent = headings.index(own)
        cand_holds = [list(holds)] * len(headings)
    cands = [with_heading(acts, agent, h) for h in headings]
    known = known_start(env, team)
    sim = np.array([expected_score(*_copy(*known), c, horizon, hs) for c, hs in zip(cands, cand_holds)])
    pick = operator_pick(sim, incumbent, margin)
    out = np.zeros((4, draws, len(cands)))
    for j in range(draws):
        start = rollout_start(env, team, np.random.default_rng([*key, k, j]), red_track)
        for c, cand in enumerate(cands):  # each from the same draw and sensor stream (common random numbers)
            out[:, j, c] = playout(*_copy(*start), cand, realized_steps, cand_holds[c])
    samp = None
    if sampled:
        samp = np.zeros((sampled, len(cands)))
        end = env.game.t * sc.step_min + horizon * sc.step_min + 1e-9
        for j in range(sampled):
            start = rollout_start(env, team, np.random.default_rng([SAMPLED_SEED, *key, k, j]), red_track)
            for c, cand in enumerate(cands):
                samp[j, c] = float(playout(*_copy(*start), cand, horizon, cand_holds[c])[2] <= end)
    points = None if targets is None else np.array([(math.nan, math.nan), *targets], dtype=float)
    hold = cand_holds[pick][-1] if targets is not None and pick != incumbent else None
    return Decision(key[0], key[1], k, env.game.t * sc.step_min, horizon * sc.step_min, np.array(headings),
                    incumbent, pick, sim, *out, sampled=samp, targets=points, hold=hold)


def probe_episode(env: SearchParallelEnv, team, seed: int, every: int, horizon: int, draws: int, sampled: int = 0,
                  play: str = "base", realized_steps: int | None = None, max_decisions: int | None = None,
                  offset: int = 0, n_targets: int = 0, macro_steps: int = 0, margin: float = 0.0) -> list:
    """Play episode ``seed`` (``play``: the base, or the operator) and probe every UAV's decision at the steps
    ``offset``, ``offset + every``, ... (one agent at a time, as the operator goes; a UAV with an empty tank is
    skipped). Until its first report the team's picture is the same in every episode, so episodes probed at the same
    steps would probe the same states there: the command line moves ``offset`` on by one an episode. ``n_targets``
    > 0 probes macro-actions to that many of greedy's targets (``rollout.candidates: targets``'s cells) for
    ``macro_steps`` steps instead of the headings (``play`` must then be the base)."""
    if n_targets and play != "base":
        raise ValueError(f"the probe's operator plays headings only: macro-action candidates need play base, "
                         f"got {play!r}")
    sc = env.scenario
    picker = RolloutTeam(env, candidates="targets", n_targets=n_targets) if n_targets else None
    obs, _ = env.reset(seed=seed)
    if hasattr(team, "reset"):
        team.reset()
    track = deque(maxlen=int(math.ceil(sc.uuv.evasion_duration_min / sc.step_min)) + 1)
    out, step, reported = [], 0, False
    while env.agents:
        acts, _ = team.predict(obs)
        # a buoy's report in a game that goes on is known false where a localization ends it (as the plan team reads it)
        reported = reported or any(r[0] != "buoy" or sc.mode == "countermeasures" for r in env.picture().reports)
        if step % every == offset % every and (max_decisions is None or len(out) < max_decisions):
            joint = {a: np.array(v, copy=True) for a, v in acts.items()}
            holds = []
            for k in range(sc.n_uavs):
                if env.game.fuel[k] <= 0.0 or (max_decisions is not None and len(out) >= max_decisions):
                    continue
                targets = None if picker is None else picker._targets(env.picture(), k)
                d = probe_decision(env, team, joint, k, (seed, step), horizon, draws, list(track), sampled,
                                   realized_steps, targets=targets, macro_steps=macro_steps, holds=holds,
                                   margin=margin)
                d.reported = reported
                out.append(d)
                joint = with_heading(joint, env.possible_agents[k], int(d.headings[d.pick]))
                holds = holds + [d.hold] if d.hold is not None else holds
            if play == "operator":
                acts = joint
        elif play == "operator":
            acts = operator_acts(env, team, acts, horizon)
        obs, _, _, _, _ = env.step(acts)
        track.append(((env.game.t - 1) * sc.step_min, [list(p) for p in env.game.red_xy]))
        step += 1
    return out


def operator_acts(env: SearchParallelEnv, team, acts: dict, horizon: int) -> dict:
    """The operator's joint action at ``env``'s state (no probe): each UAV in turn, the earlier ones' picks fixed."""
    joint = dict(acts)
    for k in range(env.scenario.n_uavs):
        if env.game.fuel[k] <= 0.0:
            continue
        agent = env.possible_agents[k]
        known = known_start(env, team)
        sim = [expected_score(*_copy(*known), with_heading(joint, agent, h), horizon)
               for h in range(env.scenario.n_headings)]
        joint = with_heading(joint, agent, operator_pick(np.array(sim), int(joint[agent][0])))
    return joint


# -- the summary ------------------------------------------------------------------------------------------------
MEASURES = ("rho", "rho_succ_h", "rho_det_h", "rho_ret", "rho_half", "rho_sampled", "regret", "gain",
            "gain_sampled", "room", "moved", "spread", "se", "se_diff", "rms_diff", "rms_noise")


def cluster_mean_ci(values: list, clusters: list, level: float = 0.95, seed: int = 0) -> tuple:
    """(mean, low, high, n) of ``values`` (NaN left out) with a bootstrap interval over ``clusters`` (episodes):
    scipy.stats.bootstrap of sum(values) / count resampling whole clusters; NaN bounds with fewer than 2 clusters."""
    pairs = [(c, v) for c, v in zip(clusters, values) if not math.isnan(v)]
    if not pairs:
        return math.nan, math.nan, math.nan, 0
    keys = sorted({c for c, _ in pairs})
    sums = np.array([sum(v for c, v in pairs if c == key) for key in keys])
    counts = np.array([sum(1 for c, _ in pairs if c == key) for key in keys], dtype=float)
    mean = float(sums.sum() / counts.sum())
    if len(keys) < 2 or np.ptp(sums / counts) == 0.0:
        return mean, (mean if len(keys) > 1 else math.nan), (mean if len(keys) > 1 else math.nan), len(pairs)

    def ratio(s, n, axis=-1):
        return s.sum(axis=axis) / n.sum(axis=axis)

    for method in ("BCa", "percentile"):
        res = stats.bootstrap((sums, counts), ratio, paired=True, vectorized=True, confidence_level=level,
                              n_resamples=4000, method=method, random_state=np.random.default_rng(seed))
        lo, hi = float(res.confidence_interval.low), float(res.confidence_interval.high)
        if not (math.isnan(lo) or math.isnan(hi)):
            break
    return mean, lo, hi, len(pairs)


GROUPS = {"all decisions": lambda d: True, "before the first report": lambda d: not d.reported,
          "after the first report": lambda d: d.reported}


def summarize(decisions: list) -> dict:
    """{group: {measure: (mean, low, high, decisions)}} over :data:`GROUPS` (see :func:`cluster_mean_ci`)."""
    out = {}
    for group, keep in GROUPS.items():
        chosen = [d for d in decisions if keep(d)]
        rows, seeds = [d.measures() for d in chosen], [d.seed for d in chosen]
        out[group] = {key: cluster_mean_ci([r.get(key, math.nan) for r in rows], seeds) for key in MEASURES}
    return out


def _fmt(v: float) -> str:
    return "n/a" if math.isnan(v) else f"{v:+.3f}"


def write(decisions: list, summary: dict, out: Path, header: list) -> None:
    out.mkdir(parents=True, exist_ok=True)
    n_h = len(decisions[0].sim) if decisions else 0
    cols = ["seed", "step", "t_min", "agent", "reported", "incumbent", "pick", *MEASURES,
            *[f"sim_{h}" for h in range(n_h)], *[f"success_{h}" for h in range(n_h)],
            *[f"det_h_{h}" for h in range(n_h)]]
    lines = [",".join(cols)]
    for d in decisions:
        m = d.measures()
        vals = [d.seed, d.step, d.t_min, d.agent, int(d.reported), int(d.headings[d.incumbent]),
                int(d.headings[d.pick]), *[m.get(k, math.nan) for k in MEASURES],
                *d.sim, *d.rates(), *d.rates("det_h")]
        lines.append(",".join(f"{v:.6g}" if isinstance(v, float) else str(v) for v in vals))
    (out / "decisions.csv").write_text("\n".join(lines) + "\n")
    (out / "summary.csv").write_text("group,measure,mean,low,high,decisions\n" + "".join(
        f"{g},{k},{m:.6g},{lo:.6g},{hi:.6g},{n}\n" for g, rows in summary.items() for k, (m, lo, hi, n) in rows.items()))
    groups = list(summary)
    md = [*header, "", "Mean over decisions [95% interval, bootstrap over episodes] (decisions):", "",
          "| measure | " + " | ".join(groups) + " |", "|---|" + "---|" * len(groups)]
    for k in MEASURES:
        cells = [f"{_fmt(m)} [{_fmt(lo)}, {_fmt(hi)}] ({n})" if n else "" for m, lo, hi, n in
                 (summary[g][k] for g in groups)]
        if any(cells):
            md.append(f"| {k} | " + " | ".join(cells) + " |")
    md += ["", "rho: Spearman of the operator's scores with realized success (to the end); rho_succ_h / rho_det_h: "
               "with success / a detection within the operator's horizon; rho_ret: with the team's return; rho_half: "
               "realized success of the even draws with the odd draws' (the noise ceiling); rho_sampled: the "
               "--sampled scores' rho. regret: best realized minus the pick's; gain: the pick's minus the base's; "
               "gain_sampled: the same for the sampled scores' pick; room: held-out best minus the base's; moved: "
               "the share of decisions where the pick leaves the base; spread: best minus worst realized; se / "
               "se_diff: standard error of a candidate's rate / of its paired difference to the base's; rms_diff / "
               "rms_noise: root mean square of the candidates' realized differences to the base's / of their "
               "standard errors (spread above noise where rms_diff is clearly the larger). "
               "Correlations are NaN (left out) where a side is constant."]
    (out / "summary.md").write_text("\n".join(md) + "\n")


# -- command line -----------------------------------------------------------------------------------------------
OUTPUTS = ("decisions.csv", "summary.csv", "summary.md")


def make_base(base: str, run: Path, scenario: str, level: int):
    """(env, team, what) for ``base`` on the held student's game (see the module's docstring)."""
    from uavsearch.config import ConfigError
    from uavsearch.teams import make_team

    if not (run / "model.zip").is_file() or not (run / "config.yml").is_file():
        raise ConfigError(f"--run {str(run)!r}: not a run folder (model.zip and config.yml, as train.py writes)")
    sc = scenario_for_run(run, scenario, level)
    if base == "student":
        env = uavsearch.parallel_env(sc, level, "discrete", shared_spaces=True)
        try:
            actor = PolicyBase(run, env)
        except ValueError as err:
            raise ConfigError(str(err)) from None
        if actor.mode != "discrete":
            raise ConfigError(f"--run {str(run)!r}: a {actor.mode} actor; the probe's candidates are discrete headings: "
                              f"allowed: an actor of action_mode discrete")
        return env, ActorTeam(actor, env), f"the student {run}"
    env = uavsearch.parallel_env(dataclasses.replace(sc, obs_advice=False, obs_reports=False), level, "discrete",
                                 shared_spaces=True)
    if base == "greedy":
        return env, make_team("greedy", env, 0, search_buoys=2), "greedy (2 search buoys, the planner's base)"
    distill = (run_config(run).get("hparams") or {}).get("distill") or {}
    name, kwargs = distill.get("teacher"), dict(distill.get("teacher_kwargs") or {})
    if name != "plan":
        raise ConfigError(f"--base plan: {run}'s config.yml records teacher {name!r}, not plan; allowed: a run "
                          f"distilled from the plan team")
    try:
        return env, make_team("plan", env, 0, **kwargs), f"the plan team {kwargs} ({run}'s teacher)"
    except ValueError as err:
        raise ConfigError(str(err)) from None


def parser():
    from uavsearch.cli import ArgumentParser, non_negative_int, output_dir, positive_int, seed_int

    p = ArgumentParser(prog="python -m uavsearch.analysis.operator_probe", description=__doc__.splitlines()[0])
    p.add_argument("--base", choices=BASES, default="student", help="the policy the operator improves on")
    p.add_argument("--run", default=str(STUDENT), help=f"the held student (default {STUDENT}); --base plan reads its "
                                                       "teacher from its config.yml")
    p.add_argument("--scenario", default="surveillance")
    p.add_argument("--level", type=positive_int, default=1)
    p.add_argument("--episodes", type=positive_int, default=4)
    p.add_argument("--seed", type=seed_int, default=10000, help="first episode (tuning block 10,000..89,999 only)")
    p.add_argument("--every", type=positive_int, default=6, help="probe the decisions of every this many steps")
    p.add_argument("--draws", type=positive_int, default=8, help="UUV states drawn from the belief per decision (M)")
    p.add_argument("--horizon", type=positive_int, default=40, help="the operator's horizon (steps)")
    p.add_argument("--sampled", type=non_negative_int, default=0,
                   help="also score the candidates as rollout samples=N does (N draws of their own; 0: not)")
    p.add_argument("--realized-horizon", type=non_negative_int, default=0,
                   help="stop the realized playouts after this many steps (0: play to the episode's end)")
    p.add_argument("--play", choices=PLAYERS, default="base", help="who plays the probed episodes")
    p.add_argument("--candidates", choices=CANDIDATES, default="headings",
                   help="headings: the 8 one-step headings; targets: macro-actions to greedy's targets (play base)")
    p.add_argument("--n-targets", type=positive_int, default=8, help="--candidates targets: cells to fly to")
    p.add_argument("--macro-steps", type=non_negative_int, default=0,
                   help="--candidates targets: steps a macro-action flies towards its cell (0: until it arrives)")
    p.add_argument("--margin", type=float, default=0.0,
                   help="the pick keeps the base unless the best score beats it by more than this (score units)")
    p.add_argument("--max-decisions", type=positive_int, default=None, help="per episode (default: all probed)")
    p.add_argument("--out", type=output_dir, default="out/operator_probe")
    p.add_argument("--overwrite", action="store_true", help="replace the outputs already in --out")
    p.add_argument("--no-progress", action="store_true")
    return p


def refusal(a) -> str | None:
    """Why the command line ``a`` is refused before anything runs (None: it is not): episodes off the tuning block
    (a probe informs choices), or outputs already in ``--out`` without ``--overwrite``."""
    from uavsearch.evaluation.blocks import check_inside

    try:
        check_inside("tuning", a.seed, a.episodes, "--seed/--episodes")
    except ValueError as err:
        return str(err)
    if a.candidates == "targets" and a.play != "base":
        return f"--play {a.play}: the probe's operator plays headings only; allowed with --candidates targets: base"
    if not (math.isfinite(a.margin) and a.margin >= 0.0):
        return f"--margin {a.margin}: allowed: a finite number >= 0"
    there = [f for f in OUTPUTS if (Path(a.out) / f).exists()]
    if there and not a.overwrite:
        return f"--out {a.out}: {', '.join(there)} already there; allowed: a new folder, or --overwrite"
    return None


def main(argv: list[str] | None = None) -> int:
    from uavsearch.cli import fail
    from uavsearch.config import ConfigError

    p = parser()
    a = p.parse_args(argv)
    if why := refusal(a):
        return fail(p.prog, why)
    out = Path(a.out)
    try:
        env, team, what = make_base(a.base, Path(a.run), a.scenario, a.level)
    except (ConfigError, OSError) as err:
        return fail(p.prog, err)
    from tqdm import tqdm

    decisions = []
    for e in tqdm(range(a.episodes), desc="operator probe", unit="ep", disable=a.no_progress):
        decisions += probe_episode(env, team, a.seed + e, a.every, a.horizon, a.draws, a.sampled, a.play,
                                   a.realized_horizon or None, a.max_decisions, offset=e,
                                   n_targets=a.n_targets if a.candidates == "targets" else 0,
                                   macro_steps=a.macro_steps, margin=a.margin)
    summary = summarize(decisions)
    cands = ("the 8 headings" if a.candidates == "headings" else
             f"the base's order and {a.n_targets} targets, each "
             f"{f'for {a.macro_steps} steps' if a.macro_steps else 'until it arrives'}")
    header = [f"# operator probe: the rollout operator on {what}",
              "", f"{env.scenario.name} level {a.level}, episodes {a.seed}..{a.seed + a.episodes - 1} played by the "
                  f"{a.play}; each UAV's decision every {a.every} steps (episode e from step e mod {a.every}); horizon {a.horizon}; {a.draws} belief draws "
                  f"per decision (common to the candidates); candidates: "
                  f"{cands}"
                  f"; margin {a.margin}; sampled scores: {a.sampled or 'off'}; realized to "
                  f"{'the end' if not a.realized_horizon else f'{a.realized_horizon} steps'}"]
    write(decisions, summary, out, header)
    print((out / "summary.md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
