"""The search-theory greedy team (not in the paper; the hard baseline).

Each UAV heads for the cell of highest expected detection per minute of flight, D(c) / (t(c) + dt), where D(c) is
the belief mass its sensors would cover from c times their detection probability, t(c) the flight time there and dt
one step (so a UAV already over good ground stays on it). UAVs choose in turn; ground within
``claim_radius_km`` of a teammate's chosen cell is left to that teammate. The MAD is on while the ground under the
UAV holds more than ``mad_mass`` of the belief. The helicopter follows :class:`HelicopterRules` and otherwise waits at
the belief's centre of mass.
"""

from __future__ import annotations

import numpy as np

from uavsearch.game.motion import heading_towards
from uavsearch.game.sensors import disk_mask
from uavsearch.teams.base import HelicopterRules, Team


def footprint_sum(belief: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Belief mass under the footprint ``mask`` centred on every cell, shape like ``belief`` (zero padding)."""
    half = mask.shape[0] // 2
    nx, ny = belief.shape
    padded = np.zeros((nx + 2 * half, ny + 2 * half))
    padded[half:half + nx, half:half + ny] = belief
    out = np.zeros((nx, ny))
    for di, dj in zip(*np.nonzero(mask)):
        out += padded[di:di + nx, dj:dj + ny]
    return out


class GreedyTeam(Team):
    name = "greedy"

    def __init__(self, env, seed=None, claim_radius_km: float | None = None, mad_mass: float = 1e-3):
        sc = env.unwrapped.scenario if hasattr(env, "unwrapped") else env.scenario
        self.claim_radius_km = claim_radius_km if claim_radius_km is not None else 4.0 * sc.uav.camera.radius_km
        self.mad_mass = mad_mass
        self.mask = disk_mask(sc.uav.camera.radius_km, sc.cell_km)
        # expected detection uses the camera and the MAD together (the MAD is switched on over good ground)
        self.pd = 1.0 - (1.0 - sc.uav.camera.pd) * (1.0 - sc.uav.mad.pd)
        x = (np.arange(sc.nx) + 0.5) * sc.cell_km
        y = (np.arange(sc.ny) + 0.5) * sc.cell_km
        self.cx, self.cy = x[:, None], y[None, :]
        super().__init__(env, seed)

    def reset(self) -> None:
        self.heli = HelicopterRules(self.env)

    def plan(self, pic):
        sc = self.env.scenario
        value = self.pd * footprint_sum(pic.belief, self.mask)
        speed = sc.uav.speed_kmh / 60.0  # km per minute
        orders = []
        for k in range(sc.n_uavs):
            x, y = pic.red_pos[k]
            dist = np.hypot(self.cx - x, self.cy - y)
            rate = value / (dist / speed + sc.step_min)
            i, j = np.unravel_index(int(np.argmax(rate)), rate.shape)
            tx, ty = float(self.cx[i, 0]), float(self.cy[0, j])
            value = np.where(np.hypot(self.cx - tx, self.cy - ty) <= self.claim_radius_km, 0.0, value)
            ci, cj = min(int(x / sc.cell_km), sc.nx - 1), min(int(y / sc.cell_km), sc.ny - 1)
            here = float(pic.belief[max(0, ci - 1):ci + 2, max(0, cj - 1):cj + 2].sum())
            orders.append((heading_towards(tx - x, ty - y, sc.n_headings), [here > self.mad_mass]))
        total = pic.belief.sum()
        centre = (float((pic.belief * self.cx).sum() / total), float((pic.belief * self.cy).sum() / total))
        for k in range(sc.n_uavs, sc.n_uavs + sc.n_helicopters):
            orders.append(self.heli.order(pic, k, centre))
        return orders
