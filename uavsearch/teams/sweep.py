"""The sweep team: a parallel sweep of the datum's box, then greedy (not in the paper; a search-pattern baseline).

The UAVs fly fixed lanes (the parallel-track pattern of :func:`~uavsearch.teams.rule.lawnmower`) with the MAD on
until the first report; from then on, and for a UAV that has flown all its lanes, the greedy team plays. The
helicopter plays greedy's orders throughout (its search buoys included). Unlike the rule team of Algorithm 2
(one strip of the box per UAV, swept from its corner), the lanes are ordered by their distance from the datum, the
most belief first, and dealt to the UAVs in turn, so both UAVs start at the datum and work outwards.

Measured on tuning episodes (``python -m uavsearch.experiments.headroom sweep``): with 3 km lanes over +-10 km it
plays level with greedy with 2 search buoys (72.1% against 71.2% on surveillance level 1), and well below it with
a box too small or too large.
"""

from __future__ import annotations

import copy
import math

from uavsearch.game import world
from uavsearch.game.motion import heading_towards
from uavsearch.teams.base import Team
from uavsearch.teams.greedy import GreedyTeam


class SweepTeam(Team):
    """Lanes along x over ``[datum_x - half_width_km, datum_x + half_width_km]``, ``spacing_km`` apart in y (km),
    ``round(half_width_km / spacing_km)`` on each side of the datum; each UAV turns at the end of a lane into its
    next. The UAVs' lanes keep the formation's south-to-north order (``world.formation``, as the game lines
    them up), so that none crosses another's path.

    :param search_buoys, claim_radius_km, mad_mass: the greedy team's (see :class:`GreedyTeam`)
    """

    name = "sweep"

    def __init__(self, env, seed=None, spacing_km: float = 3.0, half_width_km: float = 10.0, search_buoys: int = 2,
                 claim_radius_km: float | None = None, mad_mass: float = 1e-3):
        if not (isinstance(spacing_km, (int, float)) and math.isfinite(spacing_km) and spacing_km > 0.0):
            raise ValueError(f"sweep spacing_km must be a number > 0 (km between lanes), got {spacing_km!r}")
        if not (isinstance(half_width_km, (int, float)) and math.isfinite(half_width_km) and half_width_km > 0.0):
            raise ValueError(f"sweep half_width_km must be a number > 0 (km), got {half_width_km!r}")
        self.greedy = GreedyTeam(env, claim_radius_km=claim_radius_km, mad_mass=mad_mass, search_buoys=search_buoys)
        sc = self.greedy.env.scenario
        self.spacing_km, self.half_width_km = float(spacing_km), float(half_width_km)
        self.lanes = self._lanes(sc)
        self.step_km = sc.uav.speed_kmh * sc.step_min / 60.0
        super().__init__(env, seed)

    def _lanes(self, sc) -> list:
        cx, cy = sc.datum_km
        x0, x1 = max(0.0, cx - self.half_width_km), min(sc.width_km, cx + self.half_width_km)
        n_side = max(1, round(self.half_width_km / self.spacing_km))
        offsets = sorted((s * (self.spacing_km / 2.0 + j * self.spacing_km) for j in range(n_side) for s in (1.0, -1.0)),
                         key=lambda o: (abs(o), -o))
        lanes: list = [[] for _ in range(sc.n_uavs)]
        for q, off in enumerate(offsets):
            y = min(max(cy + off, 0.0), sc.height_km)
            ends = [(x0, y), (x1, y)]
            k = q % sc.n_uavs
            lanes[k] += ends if (len(lanes[k]) // 2) % 2 == 0 else ends[::-1]
        start_y = [y for _, y in world.formation(sc)[:sc.n_uavs]]
        out = [None] * sc.n_uavs
        for uav, k in zip(sorted(range(sc.n_uavs), key=lambda u: start_y[u]),
                          sorted(range(sc.n_uavs), key=lambda k: lanes[k][0][1])):
            out[uav] = lanes[k]
        return out

    def reset(self) -> None:
        self.greedy.reset()
        self.next_wp = [0] * len(self.lanes)
        self.handed_over = False

    def fork(self) -> SweepTeam:
        """An independent copy for a planner's simulation (its lanes' progress and greedy's memory copied)."""
        twin = copy.copy(self)
        twin.greedy = self.greedy.fork()
        twin.next_wp = list(self.next_wp)
        return twin

    def plan(self, pic) -> list:
        n_h = self.env.scenario.n_headings
        orders = self.greedy.plan(pic)  # every step, so that the helicopter's memory is greedy's
        self.handed_over = self.handed_over or bool(pic.reports)
        if self.handed_over:
            return orders
        pos = pic.red_pos.tolist()
        for k, lane in enumerate(self.lanes):
            x, y = pos[k]
            wp = self.next_wp[k]
            while wp < len(lane) and math.hypot(lane[wp][0] - x, lane[wp][1] - y) <= 0.5 * self.step_km:
                wp += 1
            self.next_wp[k] = wp
            if wp < len(lane):
                tx, ty = lane[wp]
                orders[k] = (heading_towards(tx - x, ty - y, n_h), [True])
        return orders
