"""What every non-learned team shares: the SB3-style ``predict`` interface and the helicopter's rules.

A team is bound to one env and reads the Red team's common picture (``env.picture()``: the shared belief, unit
positions, buoys, reports), never the UUV's true state. ``predict(observations)`` takes the env's observation dict
(as a trained policy would) and returns ``(actions, None)``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from uavsearch.game.belief import box_sum
from uavsearch.game.motion import clamp, heading_towards
from uavsearch.game.sensors import cell_of
from uavsearch.envs.parallel import SearchParallelEnv, TeamPicture
from uavsearch.scenario import BUOY_DROPS  # the helicopter's rule for a localization buoy (HelicopterRules' buoy_drop)


@njit(cache=True)
def _under_buoy(belief, x: float, y: float, mask, cell_km: float) -> float:
    """The belief mass a buoy dropped at (x, y) km would watch: ``mask`` (the buoy's footprint box) centred on its
    cell."""
    nx, ny = belief.shape
    ci, cj = cell_of(x, y, cell_km, nx, ny)
    half = mask.shape[0] // 2
    total = 0.0
    for i in range(max(0, ci - half), min(nx, ci + half + 1)):
        for j in range(max(0, cj - half), min(ny, cj + half + 1)):
            if mask[i - ci + half, j - cj + half]:
                total += belief[i, j]
    return total


@njit(cache=True)
def landing_masses(belief, x: float, y: float, vectors, step_km: float, width: float, height: float, mask,
                   cell_km: float):
    """For each heading, the belief mass under a buoy dropped where the helicopter lands after that move (a unit
    always flies its full step, clamped to the sea as :func:`motion.move` does: it drops where it ends the step, not
    where it starts), and the best such mass one move later. Returns two (N_h,) arrays."""
    n = vectors.shape[0]
    now, later = np.zeros(n), np.zeros(n)
    for a in range(n):
        x1, y1 = clamp(x + vectors[a, 0] * step_km, width), clamp(y + vectors[a, 1] * step_km, height)
        now[a] = _under_buoy(belief, x1, y1, mask, cell_km)
        for b in range(n):
            x2, y2 = clamp(x1 + vectors[b, 0] * step_km, width), clamp(y1 + vectors[b, 1] * step_km, height)
            later[a] = max(later[a], _under_buoy(belief, x2, y2, mask, cell_km))
    return now, later


class Team:
    """Base class. Subclasses implement :meth:`plan` returning, per unit, (heading index, switches)."""

    name = "team"
    # False: an episode plays the same whatever came before it (``reset`` on ``episode_start``), so an evaluation may
    # play its episodes in blocks on several workers (uavsearch.evaluation.spread)
    episodes_carry_over = False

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

    ``buoy_drop="cover"`` (not the paper's) changes where the localization buoy falls: the helicopter always flies a
    full step, so a buoy dropped "within a step of the peak" lands up to a step (1.8 km at level 1) beyond it, and
    the peak is one cell of a footprint the UUV may be anywhere in. Instead, once the peak is within three steps, of
    the points it can land on after this move it drops on the one whose buoy watches the most belief, if that holds
    at least ``theta_cover`` and no point one move later holds more than a tenth more; otherwise it flies towards
    that better point. The belief already carries the misses of the buoys laid, so a new buoy is not dropped on
    ground one watches.
    """

    def __init__(self, env: SearchParallelEnv, theta_deploy: float = 0.25, theta_release: float = 0.4,
                 confirm_radius_km: float = 2.0, contact_memory_min: float = 2.0, release_within_km: float = 1.0,
                 buoy_drop: str = "peak", theta_cover: float = 0.3):
        if buoy_drop not in BUOY_DROPS:
            raise ValueError(f"buoy_drop must be one of: {', '.join(BUOY_DROPS)}; got {buoy_drop!r}")
        self.buoy_drop, self.theta_cover = buoy_drop, float(theta_cover)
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
        cover_heading = None
        if mass >= self.theta_deploy:
            target = (px, py)
            d = math.hypot(px - x, py - y)
            covered = len(pic.buoys) and np.min(np.hypot(pic.buoys[:, 0] - px, pic.buoys[:, 1] - py)) <= (
                0.5 * sc.helicopter.buoy.radius_km)
            step_km = sc.helicopter.speed_kmh * sc.step_min / 60.0
            if self.buoy_drop == "cover" and pic.buoys_left[h] > 0 and d <= 3.0 * step_km:
                m = self.env.model
                now, later = landing_masses(np.ascontiguousarray(belief), x, y, m.vectors, step_km, sc.width_km,
                                            sc.height_km, m.buoy.mask, sc.cell_km)
                best_now, best_later = int(np.argmax(now)), int(np.argmax(later))
                deploy = bool(now[best_now] >= self.theta_cover and now[best_now] >= 0.9 * later[best_later])
                cover_heading = best_now if deploy else best_later
            elif not covered and pic.buoys_left[h] > 0 and d <= max(step_km, sc.cell_km):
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
        if cover_heading is not None and not release:
            heading = cover_heading
        return heading, [release, deploy]
