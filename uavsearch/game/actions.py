"""Action spaces (paper Tables 4 and 5) and their decoding, for both action modes.

``discrete`` (the paper's form): UAV MultiDiscrete([N_h, 2]) = (heading, MAD on); helicopter
MultiDiscrete([N_h, 2, 2]) = (heading, weapon release, buoy deployment).

``continuous`` (for the SAC family; SB3's SAC takes only Box): UAV Box([-1, 1], (3,)), helicopter Box([-1, 1], (4,)).
The first two components are a direction vector (a0 east, a1 north): the heading is the one of the N_h headings
nearest to atan2(a1, a0) (east when both are 0); each further component is a switch, on when > 0. A direction vector,
unlike one scalar binned into N_h headings, has no jump between the last heading and the first.

With shared spaces (parameter sharing) every agent has the helicopter's space and a UAV ignores the last component.
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

ACTION_MODES = ("continuous", "discrete")
_TOL = 1e-6
_LO, _HI = -1.0 - _TOL, 1.0 + _TOL  # the allowed range of a continuous component
_POSITIVE = (0.0).__lt__  # x > 0.0 as a C-level callable (a map over it beats a comprehension's frame)
_TWO_PI = 2.0 * math.pi


def n_switches(is_uav: bool) -> int:
    return 1 if is_uav else 2


def make_action_space(mode: str, n_headings: int, n_sw: int) -> spaces.Space:
    if mode == "discrete":
        return spaces.MultiDiscrete([n_headings] + [2] * n_sw)
    return spaces.Box(-1.0, 1.0, shape=(2 + n_sw,), dtype=np.float32)


def mode_of(space: spaces.Space) -> str:
    """The action mode whose :func:`make_action_space` gives spaces of ``space``'s kind (the inverse of that choice)."""
    return "discrete" if isinstance(space, spaces.MultiDiscrete) else "continuous"


def decode(agent: str, action, mode: str, n_headings: int, size: int) -> tuple[int, list[bool]]:
    """Validate one agent's action and return (heading index, switches). ``size`` is the action's length.
    Raises ValueError naming the agent, what was wrong and what is allowed."""
    flat = decode_orders({agent: action}, [(agent, size, True)], mode, n_headings, all_switches=True)
    return flat[0], flat[1:]


def decode_orders(actions: dict, plan: list, mode: str, n_headings: int, all_switches: bool = False) -> list:
    """Validate every agent's action and decode it into one flat list, agent after agent: heading index, then the
    switches (a UAV's MAD and False, a helicopter's release and deploy: ``world.advance``'s orders row by row).
    ``plan``: (agent, action length, is a UAV) per agent, in order; ``all_switches``: every switch of each action
    instead. Raises ValueError naming the agent, what was wrong and what is allowed."""
    out = []
    discrete = mode == "discrete"
    sector = _TWO_PI / n_headings
    for agent, size, is_uav in plan:
        action = actions[agent]
        arr = action if type(action) is np.ndarray else np.asarray(action)
        if arr.shape != (size,):
            raise ValueError(f"action for {agent!r} has shape {arr.shape}; expected ({size},) in {mode} mode")
        v = arr.tolist()
        if discrete:
            for x in v:
                if type(x) is not int:
                    raise ValueError(f"action for {agent!r} must be integers in discrete mode, got {v}")
            if not 0 <= v[0] < n_headings or not all(x in (0, 1) for x in v[1:]):
                raise ValueError(f"action for {agent!r} = {v} out of range; allowed: heading in [0, "
                                 f"{n_headings - 1}], switches in {{0, 1}}")
            out.append(v[0])
            switches = [x == 1 for x in v[1:]]
        else:
            for x in v:
                if not _LO <= x <= _HI:  # also true for NaN
                    bad = "NaN" if x != x else "out of range"
                    raise ValueError(f"action for {agent!r} = {v} is {bad}; allowed: finite values in [-1, 1]")
            a0, a1 = v[0], v[1]
            # round() of a float is an int already
            out.append(0 if a0 == 0.0 and a1 == 0.0 else round(math.atan2(a1, a0) / sector) % n_headings)
            switches = list(map(_POSITIVE, v[2:]))
        if all_switches:
            out += switches
        else:
            out += (switches[0], False) if is_uav else (switches[0], switches[1])
    return out


def encode(heading: int, switches: list[bool], mode: str, n_headings: int, size: int) -> np.ndarray:
    """The inverse of :func:`decode`: an action in ``mode`` that decodes to (heading, switches); pads to ``size``."""
    sw = list(switches) + [False] * (size - 2 - len(switches)) if mode == "continuous" else list(switches)
    if mode == "discrete":
        sw = sw + [False] * (size - 1 - len(sw))
        return np.array([heading] + [int(s) for s in sw], dtype=np.int64)
    th = 2.0 * math.pi * heading / n_headings
    return np.array([math.cos(th), math.sin(th)] + [0.5 if s else -0.5 for s in sw], dtype=np.float32)
