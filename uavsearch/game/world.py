"""One game: a static :class:`Model` built once from the scenario, a mutable :class:`Game` state, and
:func:`new_game` / :func:`advance` / :func:`observe` that compose the pure functions of this package.

Units are indexed UAVs first, then helicopters (the order of ``Scenario.agents``).
The belief and pheromone maps live in zero-padded buffers of shape (nx + 2 pad, ny + 2 pad) so that sensor boxes and
observation patches near the edge are plain slices; ``pad`` is the largest half-width needed, plus one cell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from uavsearch.game import belief as bf
from uavsearch.game import motion, pheromone, reward, sensors
from uavsearch.game.evasion import UUVState, uuv_step
from uavsearch.scenario import Scenario


@dataclass
class Model:
    """Everything derived from the scenario that does not change within a game."""

    sc: Scenario
    nx: int
    ny: int
    pad: int
    n_uavs: int
    n_units: int
    vectors: np.ndarray  # (N_h, 2) heading unit vectors
    step_km: np.ndarray  # (n,) distance flown per step
    endurance_min: np.ndarray  # (n,)
    camera: sensors.Footprint
    mad: sensors.Footprint
    camera_mad: sensors.Footprint
    buoy: sensors.Footprint
    stencil: tuple
    prior: np.ndarray  # (nx, ny) float64, sums to 1
    obs_dim_uav: int
    obs_dim_heli: int
    others: np.ndarray  # (n, n - 1) the other units of each unit, in index order

    @property
    def half_patch(self) -> int:
        return self.sc.obs_patch_cells // 2


def build_model(sc: Scenario) -> Model:
    nx, ny = sc.nx, sc.ny
    n_uavs, n = sc.n_uavs, sc.n_uavs + sc.n_helicopters
    camera = sensors.make_footprint(sc.uav.camera.radius_km, sc.cell_km, sc.uav.camera.pd, sc.uav.camera.pfa)
    mad = sensors.make_footprint(sc.uav.mad.radius_km, sc.cell_km, sc.uav.mad.pd, sc.uav.mad.pfa)
    buoy = sensors.make_footprint(sc.helicopter.buoy.radius_km, sc.cell_km, sc.helicopter.buoy.pd, sc.helicopter.buoy.pfa)
    pad = max(sc.obs_patch_cells // 2, camera.half, mad.half, buoy.half) + 1
    speeds = np.array([sc.uav.speed_kmh] * n_uavs + [sc.helicopter.speed_kmh] * sc.n_helicopters, dtype=np.float64)
    if sc.mode == "interception":
        radius = sc.uuv.speed_kmh * sc.cue_age_min / 60.0
    else:
        radius = 0.0
    prior = bf.furthest_on_circle_prior(nx, ny, sc.cell_km, sc.datum_km, radius, sc.prior_sigma_km, sc.prior_uniform_weight)
    m2 = sc.obs_patch_cells**2
    obs_dim_uav = 3 + m2 + 3 * (n - 1)
    obs_dim_heli = obs_dim_uav + 2 * n_uavs + 2 if sc.n_helicopters else obs_dim_uav
    others = np.array([[j for j in range(n) if j != i] for i in range(n)], dtype=np.int64).reshape(n, n - 1)
    return Model(
        sc=sc, nx=nx, ny=ny, pad=pad, n_uavs=n_uavs, n_units=n, vectors=motion.heading_vectors(sc.n_headings),
        step_km=speeds * sc.step_min / 60.0,
        endurance_min=np.array([sc.uav.endurance_min] * n_uavs + [sc.helicopter.endurance_min] * sc.n_helicopters),
        camera=camera, mad=mad, camera_mad=sensors.combine(camera, mad), buoy=buoy,
        stencil=bf.motion_stencil(sc.uuv.speed_kmh, sc.step_min, sc.cell_km, sc.reported_course_deg),
        prior=prior, obs_dim_uav=obs_dim_uav, obs_dim_heli=obs_dim_heli, others=others,
    )


@dataclass
class Buoy:
    x: float
    y: float
    cell: tuple[int, int]
    deployed_min: float


@dataclass
class Game:
    """The state of one game. Only ``uuv`` and ``route`` are ground truth the Red team does not know."""

    t: int  # steps elapsed
    red_pos: np.ndarray  # (n, 2) km
    red_heading: np.ndarray  # (n,) heading index
    energy: np.ndarray  # (n,) fraction of a full tank
    buoys_left: np.ndarray  # (n_helicopters,) B
    torpedoes_left: np.ndarray  # (n_helicopters,) T
    buoys: list[Buoy]
    uuv: UUVState
    route: np.ndarray  # (k, 2) km
    belief_buf: np.ndarray  # padded, float32, sums to 1
    spare_buf: np.ndarray  # the prediction step writes here, then the two swap
    buoy_miss_field: np.ndarray  # padded, product of the deployed buoys' miss kernels
    pheromone_stored: np.ndarray  # padded, float64, true level = stored * pheromone_g
    pheromone_g: float = 1.0
    detected: bool = False
    localized: bool = False
    neutralized: bool = False
    failed: bool = False  # interception: the UUV reached the protected point
    first_detection_min: float = math.nan
    completion_min: float = math.nan
    reports: list = field(default_factory=list)  # this step's sensor reports: (kind, unit index, x km, y km)

    def belief(self, m: Model) -> np.ndarray:
        """The belief map, shape (nx, ny) (a view into the padded buffer)."""
        p = m.pad
        return self.belief_buf[p:p + m.nx, p:p + m.ny]

    def pheromone(self, m: Model) -> np.ndarray:
        p = m.pad
        return pheromone.level(self.pheromone_stored[p:p + m.nx, p:p + m.ny], self.pheromone_g)


def new_game(m: Model, rng: np.random.Generator) -> Game:
    sc = m.sc
    n, pad = m.n_units, m.pad
    shape = (m.nx + 2 * pad, m.ny + 2 * pad)
    buf = np.zeros(shape, dtype=np.float32)
    buf[pad:pad + m.nx, pad:pad + m.ny] = m.prior
    # The true start is the datum plus the intelligence error; the route is one of the mission routes.
    x0 = float(np.clip(sc.datum_km[0] + sc.intel_error_km * rng.standard_normal(), 0.0, sc.width_km))
    y0 = float(np.clip(sc.datum_km[1] + sc.intel_error_km * rng.standard_normal(), 0.0, sc.height_km))
    offsets = np.asarray(sc.uuv.routes[int(rng.integers(len(sc.uuv.routes)))], dtype=np.float64)
    route = offsets + (x0, y0)
    if sc.protected_point_km is not None:
        route = np.vstack([route, sc.protected_point_km])
    route[:, 0] = np.clip(route[:, 0], 0.0, sc.width_km)
    route[:, 1] = np.clip(route[:, 1], 0.0, sc.height_km)
    uuv = UUVState(x0, y0, math.atan2(route[0, 1] - y0, route[0, 0] - x0), 0, -math.inf, 0.0, 0.0, 0)
    # The cue is cue_age old: the UUV has been on its way that long before the team arrives.
    no_red = np.zeros((0, 2))
    for k in range(int(round(sc.cue_age_min / sc.step_min))):
        uuv = uuv_step(uuv, route, no_red, k * sc.step_min, sc.step_min, sc.uuv.speed_kmh, sc.uuv.evasion_speed_kmh,
                       False, 0.0, sc.uuv.evasion_radius_km, 0.0, sc.width_km, sc.height_km)
    offs = (np.arange(n) - (n - 1) / 2.0) * sc.formation_spacing_km
    red = np.stack([np.full(n, sc.red_start_km[0]), sc.red_start_km[1] + offs], axis=1)
    red[:, 1] = np.clip(red[:, 1], 0.0, sc.height_km)
    heading = motion.heading_towards(sc.datum_km[0] - sc.red_start_km[0], sc.datum_km[1] - sc.red_start_km[1],
                                     sc.n_headings)
    nh = sc.n_helicopters
    return Game(
        t=0, red_pos=red, red_heading=np.full(n, heading, dtype=np.int64), energy=np.ones(n),
        buoys_left=np.full(nh, sc.helicopter.sonar_buoys, dtype=np.int64),
        torpedoes_left=np.full(nh, sc.helicopter.torpedoes, dtype=np.int64), buoys=[], uuv=uuv, route=route,
        belief_buf=buf, spare_buf=np.zeros_like(buf), buoy_miss_field=np.ones_like(buf),
        pheromone_stored=np.zeros(shape, dtype=np.float64),
    )


@dataclass
class StepResult:
    rewards: np.ndarray  # (n,)
    terminated: bool
    truncated: bool
    collisions: np.ndarray  # (n,)
    avoidance_overrides: int
    first_detection: bool
    newly_localized: bool
    newly_neutralized: bool


def _box(buf: np.ndarray, m: Model, cell: tuple[int, int], half: int) -> np.ndarray:
    i, j = cell[0] + m.pad, cell[1] + m.pad
    return buf[i - half:i + half + 1, j - half:j + half + 1]




def advance(m: Model, g: Game, headings: np.ndarray, mad_on: np.ndarray, release: np.ndarray, deploy: np.ndarray,
            rng: np.random.Generator) -> StepResult:
    """One step of ``m.sc.step_min`` minutes.

    :param headings: (n,) int heading index per unit
    :param mad_on: (n_uavs,) bool, magnetic anomaly detector switched on
    :param release: (n_helicopters,) bool, release a weapon at the helicopter's position
    :param deploy: (n_helicopters,) bool, drop a sonar buoy at the helicopter's position
    """
    sc, pad = m.sc, m.pad
    n, nu = m.n_units, m.n_uavs
    t_min = g.t * sc.step_min
    alive = g.energy > 0.0
    step_km = m.step_km * alive
    # 1. Red moves (Algorithm 2's avoidance first), burning fuel
    overrides = 0
    if sc.collision_avoidance and n > 1:
        headings, overrides = motion.avoid_collisions(g.red_pos, headings, step_km, m.vectors, sc.width_km,
                                                      sc.height_km, sc.d_col_km)
    g.red_pos = motion.move(g.red_pos, headings, step_km, m.vectors, sc.width_km, sc.height_km)
    g.red_heading = headings
    mad_active = mad_on & alive[:nu]
    extra = np.zeros(n)
    extra[:nu] = mad_active * sc.uav.mad_extra_burn
    burn = np.minimum(motion.fuel_burn(sc.step_min, m.endurance_min, extra) * alive, g.energy)
    g.energy = g.energy - burn
    # 2. The UUV listens, evades or follows its route
    u = g.uuv
    g.uuv = u = uuv_step(u, g.route, g.red_pos, t_min, sc.step_min, sc.uuv.speed_kmh, sc.uuv.evasion_speed_kmh,
                         sc.uuv.evasion, sc.uuv.detect_radius_km, sc.uuv.evasion_radius_km,
                         sc.uuv.evasion_duration_min, sc.width_km, sc.height_km)
    uuv_cell = sensors.cell_of(u.x, u.y, sc.cell_km, m.nx, m.ny)
    draws = rng.random(4 * nu + 2 * len(g.buoys) + 4 * max(sc.n_helicopters, 1)).tolist()
    k_draw = 0
    # 3. Helicopters drop buoys and release weapons where they are now
    was_neutralized, was_localized, was_detected = g.neutralized, g.localized, g.detected
    for h in range(sc.n_helicopters):
        k = nu + h
        if not alive[k]:
            continue
        x, y = g.red_pos[k]
        if deploy[h] and g.buoys_left[h] > 0:
            g.buoys_left[h] -= 1
            cell = sensors.cell_of(x, y, sc.cell_km, m.nx, m.ny)
            g.buoys.append(Buoy(float(x), float(y), cell, t_min))
            _box(g.buoy_miss_field, m, cell, m.buoy.half)[...] *= m.buoy.miss
            draws.extend(rng.random(2).tolist())
        if release[h] and g.torpedoes_left[h] > 0:
            g.torpedoes_left[h] -= 1
            pk = sensors.kill_probability(math.hypot(x - u.x, y - u.y), sc.helicopter.weapon_pk_max,
                                          sc.helicopter.weapon_sigma_km)
            if draws[k_draw] < pk:
                g.neutralized = True
        k_draw += 1
    # 4. Belief prediction for the UUV's motion
    bf.predict(g.belief_buf, m.stencil, g.spare_buf, pad)
    g.belief_buf, g.spare_buf = g.spare_buf, g.belief_buf
    buf = g.belief_buf
    # 5. Sensing and the Bayes update, misses and hits
    cover = np.zeros(n)
    explore = np.zeros(n)
    reports = []
    true_detection = False
    gph = g.pheromone_g * pheromone.decay_factor(sc.reward.pheromone_evaporation_per_min, sc.step_min)
    if gph < 1e-6:  # fold the global decay back into the map before it underflows
        g.pheromone_stored *= gph
        gph = 1.0
    g.pheromone_g = gph
    for k in range(nu):
        if not alive[k]:
            continue
        x, y = g.red_pos[k]
        cell = sensors.cell_of(x, y, sc.cell_km, m.nx, m.ny)
        fp = m.camera_mad if mad_active[k] else m.camera
        box = _box(buf, m, cell, fp.half)
        cover[k] = bf.covered_mass(box, fp.detect)
        rep_cam, det_cam = sensors.look(sensors.in_footprint(cell, uuv_cell, m.camera.r2_cells), m.camera.pd,
                                        m.camera.pfa, draws[k_draw], draws[k_draw + 1])
        rep_mad = det_mad = False
        if mad_active[k]:
            rep_mad, det_mad = sensors.look(sensors.in_footprint(cell, uuv_cell, m.mad.r2_cells), m.mad.pd, m.mad.pfa,
                                            draws[k_draw + 2], draws[k_draw + 3])
        k_draw += 4
        true_detection |= det_cam or det_mad
        if not (rep_cam or rep_mad):
            box *= fp.miss
        else:
            for used, rep, sfp, kind in ((True, rep_cam, m.camera, "camera"), (mad_active[k], rep_mad, m.mad, "mad")):
                if not used:
                    continue
                if rep:
                    bf.apply_hit(buf, (slice(cell[0] + pad - sfp.half, cell[0] + pad + sfp.half + 1),
                                       slice(cell[1] + pad - sfp.half, cell[1] + pad + sfp.half + 1)), sfp.mask, sfp.pd,
                                 sfp.pfa)
                    reports.append((kind, k, float(x), float(y)))
                else:
                    _box(buf, m, cell, sfp.half)[...] *= sfp.miss
        pbox = _box(g.pheromone_stored, m, cell, fp.half)
        explore[k] = pheromone.novelty(pbox, fp.mask, gph)
        pheromone.deposit(pbox, fp.mask, gph, sc.reward.pheromone_deposit)
    buoy_true = False
    if g.buoys:
        if sc.n_helicopters:
            cover[nu] += float(np.vdot(buf, 1.0 - g.buoy_miss_field))  # P(some buoy detects), credited to helicopter 0
        any_report = False
        looks = []
        for b in g.buoys:
            rep, det = sensors.look(sensors.in_footprint(b.cell, uuv_cell, m.buoy.r2_cells), m.buoy.pd, m.buoy.pfa,
                                    draws[k_draw], draws[k_draw + 1])
            k_draw += 2
            looks.append(rep)
            any_report |= rep
            buoy_true |= det
        if not any_report:
            buf *= g.buoy_miss_field
        else:
            for b, rep in zip(g.buoys, looks):
                if rep:
                    hb = m.buoy.half
                    bf.apply_hit(buf, (slice(b.cell[0] + pad - hb, b.cell[0] + pad + hb + 1),
                                       slice(b.cell[1] + pad - hb, b.cell[1] + pad + hb + 1)), m.buoy.mask, m.buoy.pd,
                                 m.buoy.pfa)
                    reports.append(("buoy", -1, b.x, b.y))
                else:
                    _box(buf, m, b.cell, m.buoy.half)[...] *= m.buoy.miss
    bf.normalize(buf)
    g.reports = reports
    # 6. Mission events
    now = t_min + sc.step_min
    if (true_detection or buoy_true) and not g.detected:
        g.detected = True
        g.first_detection_min = now
    if buoy_true:
        g.localized = True
    if sc.mode == "interception" and not g.localized:
        px, py = sc.protected_point_km
        if math.hypot(u.x - px, u.y - py) <= sc.protect_radius_km:
            g.failed = True
    success = g.neutralized if sc.mode == "countermeasures" else g.localized
    if success and math.isnan(g.completion_min):
        g.completion_min = now
    g.t += 1
    cannot_act = not (g.energy > 0.0).any() or (
        sc.mode == "countermeasures" and not g.neutralized and g.torpedoes_left.sum() == 0)
    terminated = bool(success or g.failed or cannot_act)
    truncated = (not terminated) and g.t >= sc.n_steps
    # 7. Rewards
    first_det = g.detected and not was_detected
    new_loc = g.localized and not was_localized
    new_neut = g.neutralized and not was_neutralized
    rw = sc.reward
    target = reward.target_term(cover, first_det, new_loc, new_neut, rw.detect_bonus, rw.localize_bonus,
                                rw.neutralize_bonus)
    hits = motion.collisions(g.red_pos, sc.d_col_km) if n > 1 else np.zeros(n, dtype=np.int64)
    r = reward.total_reward(target, explore, reward.execution_cost(sc.step_min, sc.t_max_min, burn), hits,
                            rw.target, rw.explore, rw.execution, rw.collision)
    return StepResult(r, terminated, truncated, hits, overrides, first_det, new_loc, new_neut)


def observe(m: Model, g: Game, shared: bool) -> np.ndarray:
    """Every unit's local observation (paper Table 3) as rows of one float32 array.

    Row layout (``shared`` prepends the agent-type indicator [is_uav, is_helicopter]):
    own x / W, own y / H, energy, the m x m belief patch around the unit divided by the map's maximum (row-major,
    x outer), then for each other unit in index order (dx / d_comm, dy / d_comm, 1) if within d_comm else (0, 0, 0);
    helicopter rows add every UAV's (x / W, y / H) and B / B0, T / T0. UAV rows are ``m.obs_dim_uav`` long
    (padded with zeros to the helicopter's length when ``shared``).
    """
    sc = m.sc
    n, nu = m.n_units, m.n_uavs
    off = 2 if shared else 0
    width = off + (m.obs_dim_heli if sc.n_helicopters else m.obs_dim_uav)
    obs = np.zeros((n, width), dtype=np.float32)
    if shared:
        obs[:nu, 0] = 1.0
        obs[nu:, 1] = 1.0
    pos = g.red_pos
    obs[:, off] = pos[:, 0] / sc.width_km
    obs[:, off + 1] = pos[:, 1] / sc.height_km
    obs[:, off + 2] = g.energy
    buf = g.belief_buf
    inv_max = 1.0 / float(buf.max())
    mm = sc.obs_patch_cells
    hp = mm // 2
    a = off + 3
    for k in range(n):
        i, j = sensors.cell_of(pos[k, 0], pos[k, 1], sc.cell_km, m.nx, m.ny)
        i += m.pad - hp
        j += m.pad - hp
        np.multiply(buf[i:i + mm, j:j + mm], inv_max, out=obs[k, a:a + mm * mm].reshape(mm, mm))
    a += mm * mm
    if n > 1:
        rel = (pos[m.others] - pos[:, None, :]) / sc.d_comm_km  # (n, n - 1, 2)
        near = ((rel**2).sum(-1) <= 1.0)
        nb = np.concatenate([rel * near[..., None], near[..., None]], axis=-1)
        obs[:, a:a + 3 * (n - 1)] = nb.reshape(n, -1)
        a += 3 * (n - 1)
    if sc.n_helicopters:
        if nu:
            obs[nu:, a:a + 2 * nu] = (pos[:nu] / (sc.width_km, sc.height_km)).reshape(-1)
        a += 2 * nu
        b0, t0 = max(sc.helicopter.sonar_buoys, 1), max(sc.helicopter.torpedoes, 1)
        obs[nu:, a] = g.buoys_left / b0
        obs[nu:, a + 1] = g.torpedoes_left / t0
    return obs


def global_state(m: Model, g: Game) -> np.ndarray:
    """The centralized critic's state: every unit's (x / W, y / H), energies, B / B0 and T / T0 per helicopter,
    elapsed / T_max, then the belief pooled over ``state_pool_cells`` blocks and divided by its maximum (row-major).
    Holds only what the Red team knows (no ground truth)."""
    sc = m.sc
    pos = (g.red_pos / (sc.width_km, sc.height_km)).reshape(-1)
    b0, t0 = max(sc.helicopter.sonar_buoys, 1), max(sc.helicopter.torpedoes, 1)
    coarse = bf.pooled(g.belief(m), sc.state_pool_cells).reshape(-1)
    coarse /= max(coarse.max(), 1e-30)
    return np.concatenate([pos, g.energy, g.buoys_left / b0, g.torpedoes_left / t0, [min(g.t / sc.n_steps, 1.0)],
                           coarse]).astype(np.float32)
