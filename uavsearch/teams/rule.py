"""The rule-based team of paper Algorithm 2.

UAVs fly fixed, predetermined heading rules: a parallel-track (lawnmower) sweep of a box around the datum, the box
split into one lane per UAV, track spacing twice the camera radius, the MAD switched on inside the box. Detections
are broadcast into the shared belief (the env's Bayes filter); the helicopter loiters at the datum and follows
:class:`HelicopterRules`. Collision avoidance is the env's built-in Algorithm 2 maneuver.
"""

from __future__ import annotations

import math

import numpy as np

from uavsearch.game.motion import heading_towards
from uavsearch.teams.base import HelicopterRules, Team


def lawnmower(x0: float, x1: float, y0: float, y1: float, spacing: float) -> np.ndarray:
    """Waypoints (k, 2) km of a parallel-track sweep over [x0, x1] x [y0, y1]: legs along x, stepping ``spacing``
    in y, starting at the south-west corner."""
    ys = np.arange(y0 + spacing / 2.0, y1, spacing) if y1 - y0 > spacing else np.array([(y0 + y1) / 2.0])
    pts = []
    for k, y in enumerate(ys):
        pts += [(x0, y), (x1, y)] if k % 2 == 0 else [(x1, y), (x0, y)]
    return np.array(pts)


class RuleTeam(Team):
    """:param box_sigmas: half-size of the swept box around the datum, in prior sigmas"""

    name = "rule"

    def __init__(self, env, seed=None, box_sigmas: float = 2.0):
        self.box_sigmas = box_sigmas
        super().__init__(env, seed)

    def reset(self) -> None:
        env = self.env
        sc = env.scenario
        self.heli = HelicopterRules(env)
        half = self.box_sigmas * sc.prior_sigma_km
        if sc.mode == "interception":
            half += sc.uuv.speed_kmh * sc.cue_age_min / 60.0
        cx, cy = sc.datum_km
        x0, x1 = max(0.0, cx - half), min(sc.width_km, cx + half)
        y0, y1 = max(0.0, cy - half), min(sc.height_km, cy + half)
        self.box = (x0, x1, y0, y1)
        lanes = max(sc.n_uavs, 1)
        spacing = 2.0 * sc.uav.camera.radius_km
        self.routes, self.next_wp = [], []
        for k in range(sc.n_uavs):
            ly0 = y0 + (y1 - y0) * k / lanes
            ly1 = y0 + (y1 - y0) * (k + 1) / lanes
            self.routes.append(lawnmower(x0, x1, ly0, ly1, spacing))
            self.next_wp.append(0)

    def plan(self, pic):
        sc = self.env.scenario
        step_km = sc.uav.speed_kmh * sc.step_min / 60.0
        x0, x1, y0, y1 = self.box
        orders = []
        for k in range(sc.n_uavs):
            x, y = pic.red_pos[k]
            route = self.routes[k]
            wp = self.next_wp[k]
            while math.hypot(*(route[wp % len(route)] - (x, y))) <= step_km:
                wp += 1
            self.next_wp[k] = wp
            tx, ty = route[wp % len(route)]  # the sweep repeats once finished
            inside = x0 <= x <= x1 and y0 <= y <= y1
            orders.append((heading_towards(tx - x, ty - y, sc.n_headings), [inside]))
        for k in range(sc.n_uavs, sc.n_uavs + sc.n_helicopters):
            orders.append(self.heli.order(pic, k, sc.datum_km))
        return orders
