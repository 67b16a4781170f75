"""Reward terms (paper section 3.6): R_i = l1 R_target + l2 R_explore - l3 C_exec - l4 C_collision, per agent per step.

- R_target,i = P_i U + b_det 1[first detection] + b_loc 1[localized] + b_neut 1[neutralized], where P_i is the
  probability that agent i's sensors detect the UUV this step under the current belief (sum over its footprint of
  belief x pd; for a helicopter, over its sonar buoys) and U the probability, under the same model, that nothing
  has detected it before this step (U <- U (1 - sum_i P_i) each step). So the dense part is agent i's share of the
  increase in the team's cumulative probability of detection: summed over an episode and the team it is about 1 at
  most (more only on steps where the P_i add up past 1, overlapping sensors over a concentrated belief), and a team
  cannot farm it by lingering over good ground (or over a buoy field) instead of finishing the mission. With
  ``RewardSpec.gain = "event"`` the dense part is instead P_i until the agent's event (UAVs: the first true detection;
  helicopter: localization) has happened, see :func:`event_gain`.
  The event bonuses are team events, paid to every agent on the step they happen.
- R_explore,i = mean over agent i's sensor footprint of (1 - pheromone) before its own deposit: 1 on fresh ground,
  0 on ground just searched. A helicopter has no search sensor of its own and gets 0.
- C_exec,i = dt / T_max + fuel_i + w_s stores_i: the time, the fraction of a full tank and (helicopters) the
  fraction of the stores spent this step (buoys dropped / B0 + weapons released / T0; ``RewardSpec.stores`` = w_s).
  Expendables have a price, so a buoy or a weapon let go at random costs something.
- C_collision,i = the number of other Red units within d_col after the move.

With ``RewardSpec.team_share`` = beta > 0 each agent is paid (1 - beta) R_i + beta mean_k R_k (:func:`share`): at 1
every agent gets the team's mean, the fully cooperative reward.
"""

from __future__ import annotations


def event_bonus(first_detection: bool, localized: bool, neutralized: bool, detect_bonus: float, localize_bonus: float,
                neutralize_bonus: float) -> float:
    """The team-event part of R_target, paid to every agent on the step the event happens."""
    return detect_bonus * first_detection + localize_bonus * localized + neutralize_bonus * neutralized


def detection_gain(cover: list, undetected: float) -> tuple[list, float]:
    """Each agent's share of this step's gain in cumulative detection probability, and the new P(undetected).

    :param cover: P_i, the probability that agent i's sensors detect the UUV this step (belief-weighted)
    :param undetected: P(no detection before this step), in [0, 1]
    """
    p_team = min(1.0, sum(cover))
    return [c * undetected for c in cover], undetected * (1.0 - p_team)


def event_gain(cover: list, n_uavs: int, detected: bool, localized: bool) -> list:
    """Each agent's P_i paid while its event has not happened: the UAVs' (camera, MAD) until the first true
    detection, the helicopters' (sonar buoys) until localization.

    P_i is the probability, under the team's belief, that the sensors make the event happen this step, so the sum
    of P_i over the steps before the event is its compensator: its expectation equals the probability of the event
    (exactly, when the belief model is right). It pays the expected value of detecting and of localizing without the
    noise of a bonus paid on the random step it happens, and it stops with the event, so it cannot be farmed.

    :param cover: P_i per agent, UAVs first
    :param detected, localized: whether the events had happened before this step
    """
    return [c * (not detected) if k < n_uavs else c * (not localized) for k, c in enumerate(cover)]


def agent_reward(target: float, explore: float, execution: float, collision: float, l1: float, l2: float, l3: float,
                 l4: float) -> float:
    """R = l1 R_target + l2 R_explore - l3 C_exec - l4 C_collision for one agent."""
    return l1 * target + l2 * explore - l3 * execution - l4 * collision


def share(rewards: list, team_share: float) -> list:
    """(1 - team_share) r_i + team_share mean(r) for every agent: mixes each agent's reward with the team's."""
    mean = sum(rewards) / len(rewards)
    return [(1.0 - team_share) * r + team_share * mean for r in rewards]
