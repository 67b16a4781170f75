"""Blue UUV: route following and threat evasion by the circular linking method (paper Algorithm 3).

On hearing a Red unit within its detection radius the UUV draws an evasion circle around the threat's last known
position and runs along it: the circumferential direction (counter-clockwise or clockwise) is the one whose tangent
is closer to its present heading, so it keeps as much of its way as it can; while inside the circle it also turns
outwards, in proportion to how deep inside it is. It sprints at the evasion speed while evading and for
``evasion_duration_min`` after the last contact, then resumes its route.
"""

from __future__ import annotations

import math
from typing import NamedTuple


class UUVState(NamedTuple):
    x: float  # km
    y: float  # km
    heading: float  # rad, counter-clockwise from east
    waypoint: int  # index of the next waypoint in the route
    evade_until_min: float  # evading while t < this
    threat_x: float  # centre of the evasion circle, km
    threat_y: float
    direction: int  # +1 counter-clockwise, -1 clockwise, 0 not chosen


def wrap_angle(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def choose_direction(x: float, y: float, heading: float, cx: float, cy: float) -> int:
    """+1 (counter-clockwise) or -1 (clockwise): the tangent of the circle at the UUV's bearing from the centre that is
    closer to its heading."""
    phi = math.atan2(y - cy, x - cx)
    ccw = abs(wrap_angle(phi + math.pi / 2 - heading))
    cw = abs(wrap_angle(phi - math.pi / 2 - heading))
    return 1 if ccw <= cw else -1


def evasion_heading(x: float, y: float, cx: float, cy: float, radius_km: float, direction: int) -> float:
    """Heading (rad) along the evasion circle in ``direction``, turned outwards while inside it: on the circle the
    tangent, at the centre straight out (radially)."""
    phi = math.atan2(y - cy, x - cx)
    depth = min(max(1.0 - math.hypot(x - cx, y - cy) / radius_km, 0.0), 1.0)  # 0 on or outside the circle, 1 at centre
    return wrap_angle(phi + direction * (math.pi / 2) * (1.0 - depth))


def route_heading(x: float, y: float, heading: float, route, waypoint: int, step_km: float) -> tuple[float, int]:
    """Heading towards the current waypoint, advancing to the next when this step would reach it; ``route`` (k, 2)
    km, an array or (faster: no numpy scalars) a list of [x, y]. Past the last waypoint the UUV holds its heading."""
    while waypoint < len(route):
        rx, ry = route[waypoint]
        dx, dy = rx - x, ry - y
        if math.hypot(dx, dy) > step_km:
            return math.atan2(dy, dx), waypoint
        waypoint += 1
    return heading, waypoint


def nearest_threat(x: float, y: float, red_pos: list, radius_km: float) -> int:
    """Index of the nearest Red unit (``red_pos`` a list of [x, y] km, or of longer rows that start with x, y, as the
    game's [x, y, fuel]) within ``radius_km``, or -1 if none."""
    best, best_d2 = -1, radius_km * radius_km
    if radius_km <= 0.0:
        return -1
    far = 2.0 * radius_km  # a unit this far away along an axis is out of range (cheap: skips the squares)
    for k, p in enumerate(red_pos):
        dx, dy = p[0] - x, p[1] - y
        if -far < dx < far and -far < dy < far:
            d2 = dx ** 2 + dy ** 2
            if d2 <= best_d2:
                best, best_d2 = k, d2
    return best


def uuv_step(s: UUVState, route, red_pos: list, t_min: float, dt_min: float, speed_kmh: float,
             evasion_speed_kmh: float, evasion: bool, detect_radius_km: float, evasion_radius_km: float,
             evasion_duration_min: float, width_km: float, height_km: float) -> UUVState:
    """One step of the UUV: listen, pick a heading (evade or follow the route), move, stay in the area."""
    until, cx, cy, direction = s.evade_until_min, s.threat_x, s.threat_y, s.direction
    if evasion:
        k = nearest_threat(s.x, s.y, red_pos, detect_radius_km)
        if k >= 0:
            if t_min >= until:  # a new evasion: pick the direction once, so it does not flip-flop
                direction = choose_direction(s.x, s.y, s.heading, red_pos[k][0], red_pos[k][1])
            cx, cy = float(red_pos[k][0]), float(red_pos[k][1])
            until = t_min + evasion_duration_min
    waypoint = s.waypoint
    if evasion and t_min < until:
        heading = evasion_heading(s.x, s.y, cx, cy, evasion_radius_km, direction)
        step_km = evasion_speed_kmh * dt_min / 60.0
    else:
        step_km = speed_kmh * dt_min / 60.0
        heading, waypoint = route_heading(s.x, s.y, s.heading, route, waypoint, step_km)
        direction = 0
    x, y = s.x + step_km * math.cos(heading), s.y + step_km * math.sin(heading)
    # min(max(v, 0), w) without the builtins' call cost (the same value for every non-NaN v, -0.0 included)
    x = x if 0.0 <= x <= width_km else (0.0 if x < 0.0 else width_km)
    y = y if 0.0 <= y <= height_km else (0.0 if y < 0.0 else height_km)
    return UUVState(x, y, heading, waypoint, until, cx, cy, direction)
