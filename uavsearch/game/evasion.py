"""Blue UUV: route following and threat evasion by the circular linking method (paper Algorithm 3).

On hearing a Red unit within its detection radius the UUV draws an evasion circle around the threat's last known
position and runs along it: the circumferential direction (counter-clockwise or clockwise) is the one whose tangent
is closer to its present heading, so it keeps as much of its way as it can; while inside the circle it also turns
outwards, in proportion to how deep inside it is. It sprints at the evasion speed while evading and for
``evasion_duration_min`` after the last contact, then resumes its route.

The functions are compiled (numba) and are the one implementation of the UUV's motion: the game steps its UUV with
:func:`uuv_step`, and a tool that needs many UUVs against one Red path (the open-loop plan's score,
:mod:`uavsearch.experiments.openloop`) moves them with :func:`uuv_tracks`, which calls the same :func:`move`.
A route is a float64 array (k, 2) of waypoints in km; Red positions a float64 array (n, 2 or more) whose rows start
with x, y km (the game's [x, y, fuel]).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from uavsearch.game.sensors import cell_of


class UUVState(NamedTuple):
    x: float  # km
    y: float  # km
    heading: float  # rad, counter-clockwise from east
    waypoint: int  # index of the next waypoint in the route
    evade_until_min: float  # evading while t < this
    threat_x: float  # centre of the evasion circle, km
    threat_y: float
    direction: int  # +1 counter-clockwise, -1 clockwise, 0 not chosen


@njit(cache=True)
def distance(dx: float, dy: float) -> float:
    """sqrt(dx^2 + dy^2) km. Not ``math.hypot``: CPython's and numba's (the C library's) differ in the last bit on
    0.5% of arguments, and this one is the same value compiled or not (``NUMBA_DISABLE_JIT``), bit for bit."""
    return math.sqrt(dx * dx + dy * dy)


@njit(cache=True)
def wrap_angle(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True)
def choose_direction(x: float, y: float, heading: float, cx: float, cy: float) -> int:
    """+1 (counter-clockwise) or -1 (clockwise): the tangent of the circle at the UUV's bearing from the centre that is
    closer to its heading."""
    phi = math.atan2(y - cy, x - cx)
    ccw = abs(wrap_angle(phi + math.pi / 2 - heading))
    cw = abs(wrap_angle(phi - math.pi / 2 - heading))
    return 1 if ccw <= cw else -1


@njit(cache=True)
def evasion_heading(x: float, y: float, cx: float, cy: float, radius_km: float, direction: int) -> float:
    """Heading (rad) along the evasion circle in ``direction``, turned outwards while inside it: on the circle the
    tangent, at the centre straight out (radially)."""
    phi = math.atan2(y - cy, x - cx)
    depth = min(max(1.0 - distance(x - cx, y - cy) / radius_km, 0.0), 1.0)  # 0 on or outside the circle, 1 at centre
    return wrap_angle(phi + direction * (math.pi / 2) * (1.0 - depth))


@njit(cache=True)
def route_heading(x: float, y: float, heading: float, route, waypoint: int, step_km: float) -> tuple[float, int]:
    """Heading towards the current waypoint, advancing to the next when this step would reach it; ``route`` (k, 2)
    km. Past the last waypoint the UUV holds its heading."""
    while waypoint < route.shape[0]:
        dx, dy = route[waypoint, 0] - x, route[waypoint, 1] - y
        if distance(dx, dy) > step_km:
            return math.atan2(dy, dx), waypoint
        waypoint += 1
    return heading, waypoint


@njit(cache=True)
def nearest_threat(x: float, y: float, red_pos, radius_km: float) -> int:
    """Index of the nearest Red unit (``red_pos`` (n, 2 or more), rows x, y km first) within ``radius_km``, or -1."""
    best, best_d2 = -1, radius_km * radius_km
    if radius_km <= 0.0:
        return -1
    for k in range(red_pos.shape[0]):
        dx, dy = red_pos[k, 0] - x, red_pos[k, 1] - y
        d2 = dx ** 2 + dy ** 2
        if d2 <= best_d2:
            best, best_d2 = k, d2
    return best


@njit(cache=True)
def move(x: float, y: float, heading: float, waypoint: int, until: float, cx: float, cy: float, direction: int,
         route, red_pos, t_min: float, dt_min: float, speed_kmh: float, evasion_speed_kmh: float, evasion: bool,
         detect_radius_km: float, evasion_radius_km: float, evasion_duration_min: float, width_km: float,
         height_km: float):
    """One step of the UUV (the fields of :class:`UUVState` in, the same fields out): listen, pick a heading (evade
    or follow the route), move, stay in the area."""
    if evasion:
        k = nearest_threat(x, y, red_pos, detect_radius_km)
        if k >= 0:
            if t_min >= until:  # a new evasion: pick the direction once, so it does not flip-flop
                direction = choose_direction(x, y, heading, red_pos[k, 0], red_pos[k, 1])
            cx, cy = red_pos[k, 0], red_pos[k, 1]
            until = t_min + evasion_duration_min
    if evasion and t_min < until:
        heading = evasion_heading(x, y, cx, cy, evasion_radius_km, direction)
        step_km = evasion_speed_kmh * dt_min / 60.0
    else:
        step_km = speed_kmh * dt_min / 60.0
        heading, waypoint = route_heading(x, y, heading, route, waypoint, step_km)
        direction = 0
    x, y = x + step_km * math.cos(heading), y + step_km * math.sin(heading)
    x = x if 0.0 <= x <= width_km else (0.0 if x < 0.0 else width_km)  # min(max(v, 0), w), -0.0 kept as it was
    y = y if 0.0 <= y <= height_km else (0.0 if y < 0.0 else height_km)
    return x, y, heading, waypoint, until, cx, cy, direction


_NO_RED = np.zeros((0, 2))


def uuv_step(s: UUVState, route, red_pos, t_min: float, dt_min: float, speed_kmh: float,
             evasion_speed_kmh: float, evasion: bool, detect_radius_km: float, evasion_radius_km: float,
             evasion_duration_min: float, width_km: float, height_km: float) -> UUVState:
    """One step of the UUV (:func:`move`): ``route`` a float64 array (k, 2) km, ``red_pos`` a float64 array (n, 2 or
    more), or lists of them (an empty list: no Red unit)."""
    if not isinstance(route, np.ndarray):
        route = np.asarray(route, dtype=np.float64).reshape(-1, 2)
    if not isinstance(red_pos, np.ndarray):
        red_pos = np.asarray(red_pos, dtype=np.float64).reshape(len(red_pos), -1) if len(red_pos) else _NO_RED
    return UUVState(*move(s.x, s.y, s.heading, s.waypoint, s.evade_until_min, s.threat_x, s.threat_y, s.direction,
                          route, red_pos, t_min, dt_min, speed_kmh, evasion_speed_kmh, evasion, detect_radius_km,
                          evasion_radius_km, evasion_duration_min, width_km, height_km))


@njit(cache=True)
def uuv_tracks(starts, routes, n_waypoints, red_xy, t0_min: float, dt_min: float, speed_kmh: float,
               evasion_speed_kmh: float, evasion: bool, detect_radius_km: float, evasion_radius_km: float,
               evasion_duration_min: float, width_km: float, height_km: float, cell_km: float, nx: int, ny: int,
               quiet, keep_states: bool = False):
    """Many UUVs against one Red path, each step by :func:`move`: ``starts`` (n, 8) their :class:`UUVState` fields,
    ``routes`` (n, k, 2) km with ``n_waypoints`` (n,) rows used, ``red_xy`` (steps, units, 2) km the Red units after
    each step's move (an empty second axis: no Red unit). Step t is at minute t0 + t dt. ``quiet``: the states
    (n, steps, 8) after each step of these UUVs' tracks with no unit heard (this function's ``states`` on an empty
    ``red_xy``), copied up to the first step a UUV hears a unit (the same values :func:`move` would give, at a
    fraction of the cost); an empty array: every step moved. Returns the cells (n, steps, 2) int64 and positions (n,
    steps, 2) km after each step, (n, steps) bool: the UUV heard a unit at that step, and with ``keep_states`` the
    states (n, steps, 8) after each step (else an empty array)."""
    n, steps = starts.shape[0], red_xy.shape[0]
    cells, xy = np.empty((n, steps, 2), np.int64), np.empty((n, steps, 2))
    states = np.empty((n if keep_states else 0, steps, 8))
    heard = np.zeros((n, steps), np.bool_)
    copy = quiet.shape[0] == n
    for q in range(n):
        x, y, heading, until, cx, cy = starts[q, 0], starts[q, 1], starts[q, 2], starts[q, 4], starts[q, 5], starts[q, 6]
        waypoint, direction = int(starts[q, 3]), int(starts[q, 7])
        route = routes[q, :n_waypoints[q]]
        on_quiet = copy
        for t in range(steps):
            red = red_xy[t]
            heard[q, t] = nearest_threat(x, y, red, detect_radius_km) >= 0
            if on_quiet and not (heard[q, t] and evasion):
                row = quiet[q, t]
                x, y, heading, waypoint, until, cx, cy, direction = (row[0], row[1], row[2], int(row[3]), row[4],
                                                                     row[5], row[6], int(row[7]))
            else:
                on_quiet = False
                x, y, heading, waypoint, until, cx, cy, direction = move(
                    x, y, heading, waypoint, until, cx, cy, direction, route, red, t0_min + t * dt_min, dt_min,
                    speed_kmh, evasion_speed_kmh, evasion, detect_radius_km, evasion_radius_km, evasion_duration_min,
                    width_km, height_km)
            cells[q, t, 0], cells[q, t, 1] = cell_of(x, y, cell_km, nx, ny)
            xy[q, t, 0], xy[q, t, 1] = x, y
            if keep_states:
                states[q, t, 0], states[q, t, 1], states[q, t, 2], states[q, t, 3] = x, y, heading, waypoint
                states[q, t, 4], states[q, t, 5], states[q, t, 6], states[q, t, 7] = until, cx, cy, direction
    return cells, xy, heard, states
