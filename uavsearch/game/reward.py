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

The terms are compiled functions (numba) over the step's per-agent arrays, UAVs first; :func:`pay` composes them
as the game pays them, in the order the earlier plain-Python code added them (the same rewards, bit for bit).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def event_bonus(first_detection: bool, localized: bool, neutralized: bool, detect_bonus: float, localize_bonus: float,
                neutralize_bonus: float) -> float:
    """The team-event part of R_target, paid to every agent on the step the event happens."""
    return (detect_bonus * (1.0 if first_detection else 0.0) + localize_bonus * (1.0 if localized else 0.0)
            + neutralize_bonus * (1.0 if neutralized else 0.0))


@njit(cache=True)
def detection_gain(cover, undetected: float):
    """Each agent's share of this step's gain in cumulative detection probability (a new array), and the new
    P(undetected).

    :param cover: (n,) P_i, the probability that agent i's sensors detect the UUV this step (belief-weighted)
    :param undetected: P(no detection before this step), in [0, 1]
    """
    total = 0.0
    for c in cover:
        total += c
    p_team = total if total < 1.0 else 1.0
    gain = np.empty(cover.shape[0])
    for k in range(cover.shape[0]):
        gain[k] = cover[k] * undetected
    return gain, undetected * (1.0 - p_team)


@njit(cache=True)
def event_gain(cover, n_uavs: int, detected: bool, localized: bool):
    """Each agent's P_i paid while its event has not happened (a new array): the UAVs' (camera, MAD) until the first
    true detection, the helicopters' (sonar buoys) until localization.

    P_i is the probability, under the team's belief, that the sensors make the event happen this step, so the sum
    of P_i over the steps before the event is its compensator: its expectation equals the probability of the event
    (exactly, when the belief model is right). It pays the expected value of detecting and of localizing without the
    noise of a bonus paid on the random step it happens, and it stops with the event, so it cannot be farmed.

    :param cover: (n,) P_i per agent, UAVs first
    :param detected, localized: whether the events had happened before this step
    """
    gain = np.empty(cover.shape[0])
    for k in range(cover.shape[0]):
        done = detected if k < n_uavs else localized
        gain[k] = cover[k] * (0.0 if done else 1.0)
    return gain


@njit(cache=True)
def agent_reward(target: float, explore: float, execution: float, collision: float, l1: float, l2: float, l3: float,
                 l4: float) -> float:
    """R = l1 R_target + l2 R_explore - l3 C_exec - l4 C_collision for one agent."""
    return l1 * target + l2 * explore - l3 * execution - l4 * collision


@njit(cache=True)
def share(rewards, team_share: float):
    """(1 - team_share) r_i + team_share mean(r) for every agent (a new array): mixes each agent's reward with the
    team's."""
    total = 0.0
    for r in rewards:
        total += r
    mean = total / rewards.shape[0]
    out = np.empty(rewards.shape[0])
    for k in range(rewards.shape[0]):
        out[k] = (1.0 - team_share) * rewards[k] + team_share * mean
    return out


@njit(cache=True)
def pay(out, cover, explore, burn, spent, hits, first_detection: bool, localized: bool, neutralized: bool,
        was_detected: bool, was_localized: bool, undetected: float, n_uavs: int, event: bool, exec_time: float,
        detect_bonus: float, localize_bonus: float, neutralize_bonus: float, stores: float, l1: float, l2: float,
        l3: float, l4: float, team_share: float) -> float:
    """One step's rewards into ``out`` (n,): P_i ``cover``, novelty ``explore``, fuel ``burn`` (fractions of a
    tank) and collisions ``hits`` per agent, ``spent`` stores per helicopter; the step's team events (new ones);
    ``event``: the dense part is :func:`event_gain`'s, else :func:`detection_gain`'s from P(undetected)
    ``undetected``, whose new value is returned (unchanged with ``event``)."""
    if event:
        gain = event_gain(cover, n_uavs, was_detected, was_localized)
    else:
        gain, undetected = detection_gain(cover, undetected)
    events = event_bonus(first_detection, localized, neutralized, detect_bonus, localize_bonus, neutralize_bonus)
    for k in range(out.shape[0]):
        execution = exec_time + burn[k] + (stores * spent[k - n_uavs] if k >= n_uavs else 0.0)
        out[k] = agent_reward(gain[k] + events, explore[k], execution, hits[k], l1, l2, l3, l4)
    if team_share:
        out[:] = share(out, team_share)
    return undetected
