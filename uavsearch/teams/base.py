"""What every non-learned team shares: the SB3-style ``predict`` interface and the helicopter's rules.

A team is bound to one env and reads the Red team's common picture (``env.picture()``: the shared belief, unit
positions, buoys, reports), never the UUV's true state. ``predict(observations)`` takes the env's observation dict
(as a trained policy would) and returns ``(actions, None)``.
"""

from __future__ import annotations

import math

import numpy as np

from uavsearch.game.belief import box_sum
from uavsearch.game.motion import heading_towards
from uavsearch.parallel import SearchParallelEnv, TeamPicture


class Team:
    """Base class. Subclasses implement :meth:`plan` returning, per unit, (heading index, switches)."""

    name = "team"

    def __init__(self, env: SearchParallelEnv, seed: int | None = None):
        self.env = env.unwrapped if hasattr(env, "unwrapped") else env
        self.seed = seed
        self.reset()

    def reset(self) -> None:
        """Forget the last episode (called on ``episode_start``)."""

    def plan(self, pic: TeamPicture) -> list[tuple[int, list[bool]]]:
        raise NotImplementedError

    def predict(self, observation: dict, state=None, episode_start=None, deterministic: bool = True):
        if episode_start is not None and np.any(episode_start):
            self.reset()
        return self.env.encode_orders(self.plan(self.env.picture())), None


class HelicopterRules:
    """The helicopter's rules, shared by the rule-based and the greedy team (paper Algorithm 2, lines 16-18).

    When the belief is concentrated (mass within ``confirm_radius_km`` of the belief's peak above ``theta_deploy``)
    the helicopter flies to the peak and drops a sonar buoy there, unless one of its buoys already covers it. When a
    buoy holds contact (reported within the last ``contact_memory_min``, and since the last release) and the mass
    within the weapon's sigma of the peak passes ``theta_release``, it releases a weapon from right over the peak. Otherwise it loiters at the
    point the team gives it.
    """

    def __init__(self, env: SearchParallelEnv, theta_deploy: float = 0.25, theta_release: float = 0.4,
                 confirm_radius_km: float = 2.0, contact_memory_min: float = 2.0, release_within_km: float = 1.0):
        self.env = env
        self.theta_deploy, self.theta_release = theta_deploy, theta_release
        self.confirm_radius_km, self.contact_memory_min = confirm_radius_km, contact_memory_min
        self.release_within_km = release_within_km
        self.reset()

    def reset(self) -> None:
        self.last_contact_min = -math.inf
        self.last_release_min = -math.inf

    def peak(self, belief: np.ndarray, radius_km: float) -> tuple[float, float, float]:
        """(x km, y km, mass within radius) of the belief's highest cell."""
        sc = self.env.scenario
        i, j = divmod(int(belief.argmax()), belief.shape[1])
        return (i + 0.5) * sc.cell_km, (j + 0.5) * sc.cell_km, self._mass(belief, i, j, radius_km)

    def _mass(self, belief: np.ndarray, i: int, j: int, radius_km: float) -> float:
        """The belief's mass in the box of half-width ``radius_km`` around cell (i, j), clipped to the map (summed
        as numpy sums the box)."""
        # max() and min() written out: their call costs are most of this small function's
        r = int(radius_km / self.env.scenario.cell_km)
        r = r if r > 0 else 0
        nx, ny = belief.shape
        i0, j0 = (i - r if i > r else 0), (j - r if j > r else 0)
        i1, j1 = (i + r + 1 if i + r + 1 < nx else nx), (j + r + 1 if j + r + 1 < ny else ny)
        return float(box_sum(belief, i0, j0, i1 - i0, j1 - j0))

    def order(self, pic: TeamPicture, unit: int, loiter_xy: tuple[float, float],
              drop_at_loiter: bool = False) -> tuple[int, list[bool]]:
        """The helicopter's (heading, [release, deploy]); ``drop_at_loiter``: when it has no contact to serve, it
        drops a buoy on reaching the loiter point (a search buoy)."""
        sc = self.env.scenario
        h = unit - sc.n_uavs
        x, y = pic.red_pos[unit].tolist()  # Python floats: cheaper arithmetic below, the same values
        for report in pic.reports:
            if report[0] == "buoy":
                self.last_contact_min = pic.t_min
                break
        belief = pic.belief
        pi, pj = divmod(int(belief.argmax()), belief.shape[1])  # the peak, found once for both of its masses
        px, py, mass = (pi + 0.5) * sc.cell_km, (pj + 0.5) * sc.cell_km, self._mass(belief, pi, pj, self.confirm_radius_km)
        release = deploy = False
        if mass >= self.theta_deploy:
            target = (px, py)
            d = math.hypot(px - x, py - y)
            covered = len(pic.buoys) and np.min(np.hypot(pic.buoys[:, 0] - px, pic.buoys[:, 1] - py)) <= (
                0.5 * sc.helicopter.buoy.radius_km)
            step_km = sc.helicopter.speed_kmh * sc.step_min / 60.0
            if not covered and pic.buoys_left[h] > 0 and d <= max(step_km, sc.cell_km):
                deploy = True
            fire_mass = self._mass(belief, pi, pj, max(sc.helicopter.weapon_sigma_km, sc.cell_km))
            # fire on a fresh contact only: after a miss, wait for a buoy to report again before the next release
            contact = (pic.t_min - self.last_contact_min <= self.contact_memory_min
                       and self.last_contact_min > self.last_release_min)
            if (sc.mode == "countermeasures" and contact and fire_mass >= self.theta_release
                    and d <= self.release_within_km and pic.torpedoes_left[h] > 0):
                release = True
                self.last_release_min = pic.t_min
        else:
            target = loiter_xy
            if drop_at_loiter and pic.buoys_left[h] > 0:
                step_km = sc.helicopter.speed_kmh * sc.step_min / 60.0
                deploy = math.hypot(target[0] - x, target[1] - y) <= max(step_km, sc.cell_km)
        heading = heading_towards(target[0] - x, target[1] - y, sc.n_headings)
        return heading, [release, deploy]
