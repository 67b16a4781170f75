"""The UUV: route following and evasion by the circular linking method."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavsearch.game import evasion as ev
from uavsearch.game.evasion import UUVState

W, H = 40.0, 30.0
NO_RED = np.zeros((0, 2))


def _ang_diff(a, b):
    return abs(ev.wrap_angle(a - b))


def test_wrap_angle():
    assert ev.wrap_angle(0.0) == 0.0
    assert ev.wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert ev.wrap_angle(-3 * math.pi / 2) == pytest.approx(math.pi / 2)
    for a in np.linspace(-10, 10, 41):
        w = ev.wrap_angle(float(a))
        assert -math.pi <= w < math.pi
        assert math.cos(w) == pytest.approx(math.cos(a)) and math.sin(w) == pytest.approx(math.sin(a))


# -- geometry ---------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("bearing", [0.0, 0.7, math.pi / 2, 2.5, -2.0])
def test_choose_direction_picks_the_tangent_closer_to_the_heading(bearing):
    cx, cy, r = 10.0, 10.0, 2.0
    x, y = cx + r * math.cos(bearing), cy + r * math.sin(bearing)
    ccw_tangent, cw_tangent = bearing + math.pi / 2, bearing - math.pi / 2
    for off in (0.0, 0.3, -0.3, 1.2, -1.2):
        assert ev.choose_direction(x, y, ccw_tangent + off, cx, cy) == 1
        assert ev.choose_direction(x, y, cw_tangent + off, cx, cy) == -1
    # heading straight away from the threat, turned a little either way
    assert ev.choose_direction(x, y, bearing + 0.1, cx, cy) == 1
    assert ev.choose_direction(x, y, bearing - 0.1, cx, cy) == -1
    # heading straight at the threat, turned a little either way
    assert ev.choose_direction(x, y, bearing + math.pi - 0.1, cx, cy) == 1
    assert ev.choose_direction(x, y, bearing + math.pi + 0.1, cx, cy) == -1


@pytest.mark.parametrize("bearing", [0.0, 1.0, math.pi / 2, math.pi, -2.3])
@pytest.mark.parametrize("direction", [1, -1])
def test_evasion_heading_is_tangent_on_the_circle(bearing, direction):
    cx, cy, r = 10.0, 10.0, 3.0
    x, y = cx + r * math.cos(bearing), cy + r * math.sin(bearing)
    h = ev.evasion_heading(x, y, cx, cy, r, direction)
    assert _ang_diff(h, bearing + direction * math.pi / 2) < 1e-9
    # outside the circle it is the tangent too
    h_out = ev.evasion_heading(cx + 2 * r * math.cos(bearing), cy + 2 * r * math.sin(bearing), cx, cy, r, direction)
    assert _ang_diff(h_out, bearing + direction * math.pi / 2) < 1e-9


@pytest.mark.parametrize("bearing", [0.0, 1.0, -2.3])
@pytest.mark.parametrize("direction", [1, -1])
def test_evasion_heading_is_radial_at_the_centre_and_in_between_inside(bearing, direction):
    cx, cy, r = 10.0, 10.0, 3.0
    eps = 1e-6
    h0 = ev.evasion_heading(cx + eps * math.cos(bearing), cy + eps * math.sin(bearing), cx, cy, r, direction)
    assert _ang_diff(h0, bearing) < 1e-5  # straight out
    prev = 0.0
    for frac in (0.25, 0.5, 0.75):
        h = ev.evasion_heading(cx + frac * r * math.cos(bearing), cy + frac * r * math.sin(bearing), cx, cy, r,
                               direction)
        turn = ev.wrap_angle(h - bearing) * direction  # how far from radial towards the tangent
        assert 0.0 < turn < math.pi / 2
        assert turn == pytest.approx(frac * math.pi / 2)
        assert turn > prev
        prev = turn


def test_nearest_threat():
    red = np.array([[0.0, 0.0], [5.0, 5.0], [6.0, 5.0]])
    assert ev.nearest_threat(5.5, 5.2, red, 1.0) in (1, 2)
    assert ev.nearest_threat(5.9, 5.0, red, 1.0) == 2
    assert ev.nearest_threat(20.0, 20.0, red, 2.0) == -1
    assert ev.nearest_threat(5.0, 5.0, NO_RED, 2.0) == -1
    assert ev.nearest_threat(5.0, 5.0, red, 0.0) == -1


# -- one step at a time ---------------------------------------------------------------------------------------------
KW = dict(dt_min=1.0, speed_kmh=60.0, evasion_speed_kmh=120.0, detect_radius_km=2.0, evasion_radius_km=3.0,
          evasion_duration_min=5.0, width_km=W, height_km=H)  # 1 km a step on route, 2 km evading


def _state(x, y, heading=0.0, waypoint=0):
    return UUVState(x, y, heading, waypoint, -math.inf, 0.0, 0.0, 0)


def test_route_heading_advances_past_a_reached_waypoint():
    route = np.array([[12.0, 10.0], [12.0, 20.0]])
    h, wp = ev.route_heading(10.0, 10.0, 0.0, route, 0, 1.0)
    assert wp == 0 and h == pytest.approx(0.0)
    h, wp = ev.route_heading(11.5, 10.0, 0.0, route, 0, 1.0)  # within a step of waypoint 0: on to waypoint 1
    assert wp == 1 and h == pytest.approx(math.atan2(10.0, 0.5))
    h, wp = ev.route_heading(12.0, 19.5, 1.0, route, 1, 1.0)  # past the last: hold the heading
    assert wp == 2 and h == 1.0


def test_uuv_follows_its_route_and_advances_waypoints():
    route = np.array([[15.0, 10.0], [15.0, 16.0], [8.0, 16.0]])
    s = _state(10.0, 10.0)
    seen = [0]
    for k in range(20):  # it would reach the west edge after 24
        nxt = ev.uuv_step(s, route, NO_RED, float(k), evasion=True, **KW)
        assert math.hypot(nxt.x - s.x, nxt.y - s.y) == pytest.approx(1.0)  # route speed, 1 km per step
        assert nxt.waypoint >= s.waypoint
        if nxt.waypoint < len(route):
            wx, wy = route[nxt.waypoint]
            # it heads for its current waypoint
            assert _ang_diff(nxt.heading, math.atan2(wy - s.y, wx - s.x)) < 1e-9
        seen.append(nxt.waypoint)
        s = nxt
    assert sorted(set(seen)) == [0, 1, 2, 3]
    # it passed near every waypoint
    assert s.waypoint == 3


def test_uuv_stays_in_the_area():
    s = _state(W - 0.5, 5.0)
    route = np.array([[W + 10.0, 5.0]])
    for k in range(3):
        s = ev.uuv_step(s, route, NO_RED, float(k), evasion=True, **KW)
        assert 0.0 <= s.x <= W and 0.0 <= s.y <= H
    assert s.x == W


def test_uuv_evades_a_threat_and_resumes_its_route():
    route = np.array([[35.0, 10.0]])  # east
    s = _state(10.0, 10.0)
    threat = np.array([[11.0, 10.0]])  # 1 km ahead, inside the 2 km detection radius
    d0 = math.hypot(s.x - 11.0, s.y - 10.0)
    dists = [d0]
    t = 0.0
    for _ in range(3):
        nxt = ev.uuv_step(s, route, threat, t, evasion=True, **KW)
        assert math.hypot(nxt.x - s.x, nxt.y - s.y) == pytest.approx(2.0)  # evasion speed
        assert nxt.direction in (1, -1)
        assert (nxt.threat_x, nxt.threat_y) == (11.0, 10.0)
        dists.append(math.hypot(nxt.x - 11.0, nxt.y - 10.0))
        s, t = nxt, t + 1.0
    assert all(b > a for a, b in zip(dists, dists[1:]))  # it gets away from the threat
    assert dists[-1] > 2.5
    last_contact = max(k for k, d in enumerate(dists[:-1]) if d <= 2.0)  # step (= minute) of the last contact
    assert s.evade_until_min == pytest.approx(last_contact + 5.0)
    # the threat is gone: it keeps sprinting until evade_until, then goes back to its route at route speed
    while t < s.evade_until_min:
        nxt = ev.uuv_step(s, route, NO_RED, t, evasion=True, **KW)
        assert math.hypot(nxt.x - s.x, nxt.y - s.y) == pytest.approx(2.0)
        s, t = nxt, t + 1.0
    nxt = ev.uuv_step(s, route, NO_RED, t, evasion=True, **KW)
    assert math.hypot(nxt.x - s.x, nxt.y - s.y) == pytest.approx(1.0)
    assert _ang_diff(nxt.heading, math.atan2(10.0 - s.y, 35.0 - s.x)) < 1e-9
    assert nxt.direction == 0


def test_uuv_keeps_its_evasion_direction_while_in_contact():
    route = np.array([[35.0, 10.0]])
    s = _state(10.0, 10.0, heading=0.3)  # slightly north of east: counter-clockwise round a threat ahead
    threat = np.array([[11.5, 10.0]])
    s = ev.uuv_step(s, route, threat, 0.0, evasion=True, **KW)
    first = s.direction
    assert first == ev.choose_direction(10.0, 10.0, 0.3, 11.5, 10.0)
    for k in range(1, 4):
        s = ev.uuv_step(s, route, threat, float(k), evasion=True, **KW)
        assert s.direction == first


def test_no_evasion_when_evasion_is_off():
    route = np.array([[35.0, 10.0]])
    s = _state(10.0, 10.0)
    threat = np.array([[11.0, 10.0]])
    for k in range(3):
        nxt = ev.uuv_step(s, route, threat, float(k), evasion=False, **KW)
        assert math.hypot(nxt.x - s.x, nxt.y - s.y) == pytest.approx(1.0)
        assert nxt.y == pytest.approx(10.0) and nxt.x == pytest.approx(s.x + 1.0)  # straight on, through the threat
        assert nxt.evade_until_min == -math.inf
        s = nxt


def test_a_threat_outside_the_detection_radius_is_ignored():
    route = np.array([[35.0, 10.0]])
    s = ev.uuv_step(_state(10.0, 10.0), route, np.array([[12.5, 10.0]]), 0.0, evasion=True, **KW)
    assert s.x == pytest.approx(11.0) and s.y == pytest.approx(10.0)
    assert s.evade_until_min == -math.inf
