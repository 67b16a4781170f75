"""One game: a static :class:`Model` built once from the scenario, a mutable :class:`Game` state, and
:func:`new_game` / :func:`advance` / :func:`observe` that compose the pure functions of this package.

Units are indexed UAVs first, then helicopters (the order of ``Scenario.agents``).
The belief and pheromone maps live in zero-padded buffers of shape (nx + 2 pad, ny + 2 pad) so that sensor boxes and
observation patches near the edge are plain slices; ``pad`` is the largest half-width needed, plus one cell.
"""

from __future__ import annotations

import functools
import math
import struct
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
    stencils: list  # (stencil, repeats) of the prediction for each step (it widens with the time since the datum)
    prior: np.ndarray  # (nx, ny) float64, sums to 1
    obs_dim_uav: int
    obs_dim_heli: int
    others: np.ndarray  # (n, n - 1) the other units of each unit, in index order
    pheromone_decay: float  # evaporation factor per step
    # plain-list copies for the per-step Python code (numpy's per-call cost dominates for a few units)
    vectors_list: list = field(default_factory=list)
    step_km_list: list = field(default_factory=list)
    burn_list: list = field(default_factory=list)  # fuel fraction per step at cruise, per unit
    burn_mad: float = 0.0  # a UAV's fuel fraction per step with the MAD on
    patch_index: np.ndarray | None = None  # flat offsets of an m x m patch in the padded buffer, from its corner
    # knowledge context (Scenario.obs_context_cells > 0): the belief pooled into blocks, in a zero-padded buffer
    ctx_cells: int = 0
    ctx_block: int = 1
    ctx_shape: tuple = (0, 0)  # (blocks along x, blocks along y)
    ctx_index: np.ndarray | None = None  # flat offsets of an m_c x m_c patch in the padded pooled buffer
    ctx_table: np.ndarray | None = None  # (blocks, m_c^2) those offsets from each block's patch corner (if small)
    peak_half: int = 0  # half-width in cells of the box counted as the peak's mass
    n_steps: int = 0  # Scenario.n_steps, cached (a property computed on every access)
    row: int = 0  # length of a row of the padded buffers (ny + 2 pad): +1 in x is +row in the flat index
    patch_offset: int = 0  # flat offset of the m x m patch's corner from its unit's cell (i, j) at i row + j
    # (nx ny, m^2) the patch's flat offsets for cell i ny + j (if small); intp, take's index type (int32 indices are
    # converted on every call)
    patch_table: np.ndarray | None = None
    uuv_params: tuple = ()  # uuv_step's scenario arguments after t_min, in order
    prior_buf: np.ndarray | None = None  # the prior in a zero-padded float32 buffer, copied by new_game
    first_rows: dict = field(default_factory=dict)  # shared -> observe() of a fresh game (see observe_new)
    # bf.miss_band of the camera's and the camera + MAD's miss kernels for rows of the padded buffers
    camera_band: np.ndarray | None = None
    camera_mad_band: np.ndarray | None = None

    def __post_init__(self):
        self.vectors_list = self.vectors.tolist()
        self.step_km_list = self.step_km.tolist()
        self.burn_list = motion.fuel_burn(self.sc.step_min, self.endurance_min, np.zeros(self.n_units)).tolist()
        self.burn_mad = float(self.sc.step_min / self.sc.uav.endurance_min * (1.0 + self.sc.uav.mad_extra_burn))
        mm = self.sc.obs_patch_cells
        row = self.ny + 2 * self.pad
        self.patch_index = (np.arange(mm)[:, None] * row + np.arange(mm)[None, :]).reshape(-1)
        self.ctx_cells, self.ctx_block = self.sc.obs_context_cells, self.sc.obs_context_block_cells
        self.ctx_shape = (-(-self.nx // self.ctx_block), -(-self.ny // self.ctx_block))
        mc = self.ctx_cells
        crow = self.ctx_shape[1] + 2 * (mc // 2)
        self.ctx_index = (np.arange(mc)[:, None] * crow + np.arange(mc)[None, :]).reshape(-1)
        cx, cy = self.ctx_shape
        if mc and cx * cy * mc * mc <= 1 << 20:  # one row per block: a lookup is cheaper than the index arithmetic
            corner = (np.arange(cx)[:, None] * crow + np.arange(cy)[None, :]).reshape(-1, 1)
            self.ctx_table = corner + self.ctx_index
        self.peak_half = int(self.sc.peak_radius_km / self.sc.cell_km)
        self.n_steps = self.sc.n_steps
        shift = self.pad - mm // 2
        self.row, self.patch_offset = row, shift * row + shift
        if self.nx * self.ny * mm * mm <= 1 << 20:  # one row per cell: a lookup is cheaper than the index arithmetic
            corner = (np.arange(self.nx)[:, None] * row + np.arange(self.ny)[None, :]).reshape(-1, 1)
            self.patch_table = (corner + self.patch_offset + self.patch_index).astype(np.intp)
        self.camera_band = bf.miss_band(self.camera.miss, row)
        self.camera_mad_band = bf.miss_band(self.camera_mad.miss, row)
        sc, uv = self.sc, self.sc.uuv
        self.uuv_params = (sc.step_min, uv.speed_kmh, uv.evasion_speed_kmh, uv.evasion, uv.detect_radius_km,
                           uv.evasion_radius_km, uv.evasion_duration_min, sc.width_km, sc.height_km)

    @property
    def ctx_dim(self) -> int:
        """Length of the knowledge context: the m_c x m_c pooled patch, peak (dx, dy, mass) and elapsed time."""
        return context_dim(self.sc)


def _pooled_context_dim(sc: Scenario) -> int:
    """The pooled patch and its 4 scalars (none when ``obs_context_cells`` is 0)."""
    return sc.obs_context_cells**2 + 4 if sc.obs_context_cells else 0


def context_dim(sc: Scenario) -> int:
    """Length of the knowledge context in an observation row: the pooled patch and its 4 scalars (none when
    ``obs_context_cells`` is 0), plus the 4 advice columns when ``obs_advice``."""
    return _pooled_context_dim(sc) + (ADVICE_DIM if sc.obs_advice else 0)


def advice_columns(sc: Scenario, shared: bool) -> tuple[int, int]:
    """[start, stop) of the advice in an observation row (``obs_advice``), after the knowledge context."""
    start = (2 if shared else 0) + 3 + sc.obs_patch_cells**2 + _pooled_context_dim(sc)
    return start, start + ADVICE_DIM


ADVICE_DIM = 4  # the advised order as a continuous action: cos, sin of the heading, two switches (+-0.5; a UAV's second reads off)


def build_model(sc: Scenario) -> Model:
    nx, ny = sc.nx, sc.ny
    n_uavs, n = sc.n_uavs, sc.n_uavs + sc.n_helicopters
    camera = sensors.make_footprint(sc.uav.camera.radius_km, sc.cell_km, sc.uav.camera.pd, sc.uav.camera.pfa)
    mad = sensors.make_footprint(sc.uav.mad.radius_km, sc.cell_km, sc.uav.mad.pd, sc.uav.mad.pfa)
    buoy = sensors.make_footprint(sc.helicopter.buoy.radius_km, sc.cell_km, sc.helicopter.buoy.pd, sc.helicopter.buoy.pfa)
    pad = max(sc.obs_patch_cells // 2, camera.half, mad.half, buoy.half, int(sc.peak_radius_km / sc.cell_km)) + 1
    speeds = np.array([sc.uav.speed_kmh] * n_uavs + [sc.helicopter.speed_kmh] * sc.n_helicopters, dtype=np.float64)
    if sc.mode == "interception":
        radius = sc.uuv.speed_kmh * sc.cue_age_min / 60.0
    else:
        radius = 0.0
    prior = bf.furthest_on_circle_prior(nx, ny, sc.cell_km, sc.datum_km, radius, sc.prior_sigma_km, sc.prior_uniform_weight)
    k0 = int(round(sc.cue_age_min / sc.step_min))  # the prior already holds the cue's age
    m2 = sc.obs_patch_cells**2
    ctx = context_dim(sc)
    obs_dim_uav = 3 + m2 + ctx + 3 * (n - 1)
    obs_dim_heli = obs_dim_uav + 2 * n_uavs + 2 if sc.n_helicopters else obs_dim_uav
    others = np.array([[j for j in range(n) if j != i] for i in range(n)], dtype=np.int64).reshape(n, n - 1)
    return Model(
        sc=sc, nx=nx, ny=ny, pad=pad, n_uavs=n_uavs, n_units=n, vectors=motion.heading_vectors(sc.n_headings),
        step_km=speeds * sc.step_min / 60.0,
        endurance_min=np.array([sc.uav.endurance_min] * n_uavs + [sc.helicopter.endurance_min] * sc.n_helicopters),
        camera=camera, mad=mad, camera_mad=sensors.combine(camera, mad), buoy=buoy,
        stencils=[bf.prediction_substeps(sc.uuv.speed_kmh, sc.step_min, sc.cell_km, sc.reported_course_deg, k0 + k)
                  for k in range(sc.n_steps + 1)],
        prior=prior, obs_dim_uav=obs_dim_uav, obs_dim_heli=obs_dim_heli, others=others,
        pheromone_decay=pheromone.decay_factor(sc.reward.pheromone_evaporation_per_min, sc.step_min),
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
    # the units' state as plain lists (numpy's per-call cost dominates for a few units); see the array properties
    red_xy: list  # n [x, y] km
    red_headings: list  # n heading indices
    fuel: list  # n fractions of a full tank
    buoys_count: list  # n_helicopters ints, B (see buoys_left)
    torpedoes_count: list  # n_helicopters ints, T (see torpedoes_left)
    buoys: list[Buoy]
    uuv: UUVState
    route: np.ndarray  # (k, 2) km
    belief_buf: np.ndarray  # padded, float32; the belief is belief_buf * belief_scale (normalized lazily)
    spare_buf: np.ndarray  # the prediction step writes here, then the two swap
    buoy_miss_field: np.ndarray  # padded, product of the deployed buoys' miss kernels
    pheromone_stored: np.ndarray  # padded, float64, true level = stored * pheromone_g
    pheromone_g: float = 1.0
    belief_scale: float = 1.0
    undetected: float = 1.0  # P(no detection yet) under the team's own model: the product of (1 - P_team) so far
    buoy_detect_field: np.ndarray | None = None  # 1 - buoy_miss_field, cached
    buoy_rows: tuple = (0, 0)  # [first, last + 1) rows of the padded buffers that buoy_miss_field is not 1.0 on
    scratch_buf: np.ndarray | None = None  # working space of the prediction step
    detected: bool = False
    localized: bool = False
    neutralized: bool = False
    failed: bool = False  # interception: the UUV reached the protected point
    first_detection_min: float = math.nan
    completion_min: float = math.nan
    reports: list = field(default_factory=list)  # this step's sensor reports: (kind, unit index, x km, y km)
    red_cells: list = field(default_factory=list)  # grid cell (i, j) of each unit
    pooled_buf: np.ndarray | None = None  # working space of the knowledge context: the pooled belief, zero border
    route_list: list = field(default_factory=list)  # ``route`` as [x, y] km lists (Python floats index cheaply)
    # bf.predict's views for belief_buf -> spare_buf, then for the way back (swapped with the buffers; built by the
    # first prediction step)
    predict_views: tuple = ()

    @property
    def red_pos(self) -> np.ndarray:
        """(n, 2) float64 km, a new array."""
        return np.array(self.red_xy, dtype=np.float64).reshape(-1, 2)

    @property
    def red_heading(self) -> np.ndarray:
        """(n,) int64 heading indices, a new array."""
        return np.array(self.red_headings, dtype=np.int64)

    @property
    def energy(self) -> np.ndarray:
        """(n,) float64 fractions of a full tank, a new array."""
        return np.array(self.fuel, dtype=np.float64)

    @property
    def buoys_left(self) -> np.ndarray:
        """(n_helicopters,) int64 buoys left, a new array."""
        return np.array(self.buoys_count, dtype=np.int64)

    @property
    def torpedoes_left(self) -> np.ndarray:
        """(n_helicopters,) int64 weapons left, a new array."""
        return np.array(self.torpedoes_count, dtype=np.int64)

    def belief(self, m: Model) -> np.ndarray:
        """The belief map, shape (nx, ny), summing to 1 (a new array)."""
        p = m.pad
        return self.belief_buf[p:p + m.nx, p:p + m.ny] * self.belief_scale

    def pheromone(self, m: Model) -> np.ndarray:
        p = m.pad
        return pheromone.level(self.pheromone_stored[p:p + m.nx, p:p + m.ny], self.pheromone_g)


def _clip(v: float, lo: float, hi: float) -> float:
    """``float(np.clip(v, lo, hi))`` for a Python float, without numpy's per-call cost (the same value, -0.0 and NaN
    included)."""
    if v != v:
        return v
    v = v if v > lo else lo
    return v if v < hi else hi


def new_game(m: Model, rng: np.random.Generator) -> Game:
    sc = m.sc
    n, pad = m.n_units, m.pad
    shape = (m.nx + 2 * pad, m.ny + 2 * pad)
    if m.prior_buf is None:  # the padded float32 prior, built once
        m.prior_buf = np.zeros(shape, dtype=np.float32)
        m.prior_buf[pad:pad + m.nx, pad:pad + m.ny] = m.prior
    buf = m.prior_buf.copy()
    w, h = sc.width_km, sc.height_km
    # The true start is the datum plus the intelligence error; the route is one of the mission routes.
    x0 = _clip(sc.datum_km[0] + sc.intel_error_km * rng.standard_normal(), 0.0, w)
    y0 = _clip(sc.datum_km[1] + sc.intel_error_km * rng.standard_normal(), 0.0, h)
    legs = [[dx + x0, dy + y0] for dx, dy in sc.uuv.routes[int(rng.integers(len(sc.uuv.routes)))]]
    if sc.protected_point_km is not None:
        legs.append([float(v) for v in sc.protected_point_km])
    route_list = [[_clip(x, 0.0, w), _clip(y, 0.0, h)] for x, y in legs]
    route = np.array(route_list, dtype=np.float64).reshape(-1, 2)
    uuv = UUVState(x0, y0, math.atan2(route_list[0][1] - y0, route_list[0][0] - x0), 0, -math.inf, 0.0, 0.0, 0)
    # The cue is cue_age old: the UUV has been on its way that long before the team arrives.
    for k in range(int(round(sc.cue_age_min / sc.step_min))):
        uuv = uuv_step(uuv, route_list, [], k * sc.step_min, sc.step_min, sc.uuv.speed_kmh, sc.uuv.evasion_speed_kmh,
                       False, 0.0, sc.uuv.evasion_radius_km, 0.0, w, h)
    sx, sy = float(sc.red_start_km[0]), float(sc.red_start_km[1])
    red = [[sx, _clip(sy + (k - (n - 1) / 2.0) * sc.formation_spacing_km, 0.0, h)] for k in range(n)]
    heading = motion.heading_towards(sc.datum_km[0] - sc.red_start_km[0], sc.datum_km[1] - sc.red_start_km[1],
                                     sc.n_headings)
    nh = sc.n_helicopters
    return Game(
        t=0, red_xy=red, red_headings=[int(heading)] * n, fuel=[1.0] * n,
        buoys_count=[int(sc.helicopter.sonar_buoys)] * nh, torpedoes_count=[int(sc.helicopter.torpedoes)] * nh, buoys=[], uuv=uuv, route=route,
        belief_buf=buf, spare_buf=np.zeros(shape, dtype=np.float32), scratch_buf=np.zeros(shape, dtype=np.float32),
        buoy_miss_field=np.ones(shape, dtype=np.float32),
        pheromone_stored=np.zeros(shape, dtype=np.float64),
        red_cells=[sensors.cell_of(x, y, sc.cell_km, m.nx, m.ny) for x, y in red],
        pooled_buf=np.zeros((m.ctx_shape[0] + 2 * (m.ctx_cells // 2), m.ctx_shape[1] + 2 * (m.ctx_cells // 2)),
                            dtype=np.float32),
        route_list=route_list,
    )


@dataclass
class StepResult:
    rewards: list  # n floats
    terminated: bool
    truncated: bool
    collisions: list  # n ints
    avoidance_overrides: int
    first_detection: bool
    newly_localized: bool
    newly_neutralized: bool


def _slices(cell: tuple[int, int], pad: int, half: int) -> tuple[slice, slice]:
    i, j = cell[0] + pad, cell[1] + pad
    return slice(i - half, i + half + 1), slice(j - half, j + half + 1)


def _fly(m: Model, g: Game, headings: list, mad_on: list, alive: list) -> tuple[list, bool, int, list, list, list]:
    """Red moves (Algorithm 2's avoidance first) and burns fuel. Returns (positions, any pair still within d_col,
    avoidance overrides, MAD really on per UAV, fuel burnt per unit, fuel left per unit)."""
    sc, n, nu = m.sc, m.n_units, m.n_uavs
    pos = g.red_xy
    step_km = m.step_km_list if all(alive) else [d if a else 0.0 for d, a in zip(m.step_km_list, alive)]
    overrides = 0
    new_pos = motion.move(pos, headings, step_km, m.vectors_list, sc.width_km, sc.height_km)
    close = n > 1 and motion.any_too_close(new_pos, sc.d_col_km)
    if close and sc.collision_avoidance:
        headings, overrides = motion.avoid_collisions(pos, headings, step_km, m.vectors_list, sc.width_km,
                                                      sc.height_km, sc.d_col_km)
        new_pos = motion.move(pos, headings, step_km, m.vectors_list, sc.width_km, sc.height_km)
        close = motion.any_too_close(new_pos, sc.d_col_km)
    g.red_xy = new_pos
    c, nx, ny = sc.cell_km, m.nx, m.ny
    g.red_cells = sensors.cells_of(new_pos, c, nx, ny)
    g.red_headings = list(map(int, headings))
    mad_active = [bool(mad_on[k]) and alive[k] for k in range(nu)]
    energy = list(g.fuel)
    burn = []
    for k in range(n):
        if alive[k]:
            rate, e = (m.burn_mad if k < nu and mad_active[k] else m.burn_list[k]), energy[k]
            b = e if e < rate else rate  # min(rate, e) without the builtin's call cost
        else:
            b = 0.0
        energy[k] -= b
        burn.append(b)
    g.fuel = energy
    return new_pos, close, overrides, mad_active, burn, energy


def _helicopter_stores(m: Model, g: Game, pos: list, alive: list, release: list, deploy: list, t_min: float,
                       rng: np.random.Generator) -> list:
    """Helicopters drop a sonar buoy and release a weapon where they are now. Returns, per helicopter, the fraction
    of its stores spent (buoys / B0 + weapons / T0)."""
    sc, nu = m.sc, m.n_uavs
    u = g.uuv
    spent = [0.0] * sc.n_helicopters
    for h in range(sc.n_helicopters):
        k = nu + h
        if not alive[k]:
            continue
        x, y = pos[k]
        if deploy[h] and g.buoys_count[h] > 0:
            g.buoys_count[h] -= 1
            cell = g.red_cells[k]
            g.buoys.append(Buoy(x, y, cell, t_min))
            rows, cols = _slices(cell, m.pad, m.buoy.half)
            g.buoy_miss_field[rows, cols] *= m.buoy.miss
            lo, hi = g.buoy_rows
            g.buoy_rows = (rows.start, rows.stop) if lo == hi else (min(lo, rows.start), max(hi, rows.stop))
            g.buoy_detect_field = None  # recomputed on demand
            spent[h] += 1.0 / sc.helicopter.sonar_buoys
        if release[h] and g.torpedoes_count[h] > 0:
            g.torpedoes_count[h] -= 1
            spent[h] += 1.0 / sc.helicopter.torpedoes
            pk = sensors.kill_probability(math.hypot(x - u.x, y - u.y), sc.helicopter.weapon_pk_max,
                                          sc.helicopter.weapon_sigma_km)
            if rng.random() < pk:
                g.neutralized = True
    return spent


def _predict(m: Model, g: Game) -> None:
    """The belief's prediction step (in sub-steps); the last step's normalization rides on the first sub-step's
    weights, which saves a pass over the map."""
    last = len(m.stencils) - 1
    stencil, repeats = m.stencils[g.t if g.t < last else last]  # min() without the builtin's call cost
    scale = g.belief_scale
    for r in range(repeats):
        weights = [w * scale for w in stencil] if r == 0 else stencil
        views = g.predict_views
        # views of these very buffers? (a pickled or deep-copied game holds copies instead: build them again)
        if not views or not (views[0].src.base is g.belief_buf and views[0].res.base is g.spare_buf
                             and views[0].tmp_wide.base is g.scratch_buf):
            views = g.predict_views = (bf.predict_views(g.belief_buf, g.spare_buf, m.pad, g.scratch_buf),
                                       bf.predict_views(g.spare_buf, g.belief_buf, m.pad, g.scratch_buf))
        bf.predict(g.belief_buf, weights, g.spare_buf, m.pad, g.scratch_buf, views[0])
        g.belief_buf, g.spare_buf = g.spare_buf, g.belief_buf
        g.predict_views = views[::-1]


def _sense_uavs(m: Model, g: Game, pos: list, alive: list, mad_active: list, uuv_cell: tuple, draws: list,
                cover: list, explore: list, reports: list) -> bool:
    """Every UAV's camera (and MAD) looks; Bayes update for misses and reports; pheromone. Fills ``cover`` (P_i),
    ``explore`` (novelty) and ``reports``; returns whether any look was a true detection."""
    buf, pher, pad = g.belief_buf, g.pheromone_stored, m.pad
    flat, row = buf.reshape(-1), m.row
    cam, mad = m.camera, m.mad
    gph, amount = g.pheromone_g, m.sc.reward.pheromone_deposit
    ui, uj = uuv_cell
    true_detection = False
    for k in range(m.n_uavs):
        if not alive[k]:
            continue
        cell = g.red_cells[k]
        mad_k = mad_active[k]
        fp = m.camera_mad if mad_k else cam
        i, j, hf = cell[0] + pad, cell[1] + pad, fp.half
        r0, r1, c0, c1 = i - hf, i + hf + 1, j - hf, j + hf + 1  # the footprint's box (slice syntax: no calls)
        box = buf[r0:r1, c0:c1]
        cover[k] = bf.covered_mass(box, fp.detect)
        di, dj = ui - cell[0], uj - cell[1]
        d2 = di * di + dj * dj  # the UUV's squared distance in cells (sensors.in_footprint)
        d = 4 * k
        rep_cam, det_cam = sensors.look(d2 <= cam.r2_cells, cam.pd, cam.pfa, draws[d], draws[d + 1])
        rep_mad = det_mad = False
        if mad_k:
            rep_mad, det_mad = sensors.look(d2 <= mad.r2_cells, mad.pd, mad.pfa, draws[d + 2], draws[d + 3])
        true_detection = true_detection or det_cam or det_mad
        if not (rep_cam or rep_mad):  # the box's whole rows with the kernel laid out along them (bf.miss_band)
            top, left, size = r0 * row, row - c0, (r1 - r0) * row
            bf.apply_miss(flat[top:top + size], (m.camera_mad_band if mad_k else m.camera_band)[left:left + size])
        else:
            x, y = pos[k]
            for used, rep, sfp, kind in ((True, rep_cam, cam, "camera"), (mad_k, rep_mad, mad, "mad")):
                if used and rep:
                    bf.apply_hit(buf, _slices(cell, pad, sfp.half), sfp.mask, sfp.pd, sfp.pfa)
                    reports.append((kind, k, x, y))
                elif used:
                    bf.apply_miss(buf[_slices(cell, pad, sfp.half)], sfp.miss)
        pbox = pher[r0:r1, c0:c1]
        explore[k] = pheromone.novelty(pbox, fp.mask_f, fp.n_cells, gph)
        pheromone.deposit(pbox, fp.mask_f, gph, amount, fp.mask, fp.full)
    return true_detection


def _sense_buoys(m: Model, g: Game, uuv_cell: tuple, draws: list, cover: list, reports: list) -> bool:
    """Every deployed buoy looks; Bayes update; the helicopter's P_i. Returns whether a buoy truly detected."""
    if not g.buoys:
        return False
    buf, pad, nu = g.belief_buf, m.pad, m.n_uavs
    if m.sc.n_helicopters:
        if g.buoy_detect_field is None:
            g.buoy_detect_field = 1.0 - g.buoy_miss_field
        cover[nu] += float(bf.vdot(buf, g.buoy_detect_field))  # P(some buoy detects), credited to helicopter 0
    bfp = m.buoy
    ui, uj = uuv_cell
    r2, pd, pfa = bfp.r2_cells, bfp.pd, bfp.pfa
    looks = []
    buoy_true = any_report = False
    for b, u1, u2 in zip(g.buoys, draws[4 * nu::2], draws[4 * nu + 1::2]):
        bi, bj = b.cell
        di, dj = bi - ui, bj - uj
        det = di * di + dj * dj <= r2 and u1 < pd
        rep = det or u2 < pfa
        looks.append(rep)
        buoy_true = buoy_true or det
        any_report = any_report or rep
    if not any_report:
        lo, hi = g.buoy_rows  # the field is 1.0 outside these rows, so the rest of the map is unchanged
        buf[lo:hi] *= g.buoy_miss_field[lo:hi]
    else:
        for b, rep in zip(g.buoys, looks):
            if rep:
                bf.apply_hit(buf, _slices(b.cell, pad, bfp.half), bfp.mask, bfp.pd, bfp.pfa)
                reports.append(("buoy", -1, b.x, b.y))
            else:
                bf.apply_miss(buf[_slices(b.cell, pad, bfp.half)], bfp.miss)
    return buoy_true


def advance(m: Model, g: Game, headings: list, mad_on: list, release: list, deploy: list,
            rng: np.random.Generator) -> StepResult:
    """One step of ``m.sc.step_min`` minutes. Order: Red moves, the UUV moves, helicopters drop buoys and release
    weapons, the belief is predicted, every sensor looks and the belief is updated, then events and rewards.

    :param headings: n heading indices, one per unit
    :param mad_on: n_uavs bools, magnetic anomaly detector switched on
    :param release: n_helicopters bools, release a weapon at the helicopter's position
    :param deploy: n_helicopters bools, drop a sonar buoy at the helicopter's position
    """
    sc, n = m.sc, m.n_units
    t_min = g.t * sc.step_min
    alive = [e > 0.0 for e in g.fuel]
    pos, close, overrides, mad_active, burn, energy = _fly(m, g, headings, mad_on, alive)
    u = g.uuv = uuv_step(g.uuv, g.route_list, pos, t_min, *m.uuv_params)
    uuv_cell = sensors.cell_of(u.x, u.y, sc.cell_km, m.nx, m.ny)
    was_neutralized, was_localized, was_detected = g.neutralized, g.localized, g.detected
    spent = _helicopter_stores(m, g, pos, alive, release, deploy, t_min, rng)
    _predict(m, g)
    draws = rng.random(4 * m.n_uavs + 2 * len(g.buoys)).tolist()
    g.pheromone_g *= m.pheromone_decay
    if g.pheromone_g < 1e-6:  # fold the global decay back into the map before it underflows
        g.pheromone_stored *= g.pheromone_g
        g.pheromone_g = 1.0
    cover, explore, reports = [0.0] * n, [0.0] * n, []
    true_detection = _sense_uavs(m, g, pos, alive, mad_active, uuv_cell, draws, cover, explore, reports)
    buoy_true = _sense_buoys(m, g, uuv_cell, draws, cover, reports)
    g.belief_scale = 1.0 / bf.evidence(g.belief_buf)  # normalized lazily, by the next prediction step
    g.reports = reports
    # Mission events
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
    cannot_act = max(energy) <= 0.0 or (  # no fuel left anywhere (energies are never NaN)
        sc.mode == "countermeasures" and not g.neutralized and sum(g.torpedoes_count) == 0)
    terminated = bool(success or g.failed or cannot_act)
    truncated = (not terminated) and g.t >= m.n_steps
    # Rewards
    first_det = g.detected and not was_detected
    new_loc = g.localized and not was_localized
    new_neut = g.neutralized and not was_neutralized
    rw = sc.reward
    hits = motion.collisions(pos, sc.d_col_km) if close else [0] * n
    events = reward.event_bonus(first_det, new_loc, new_neut, rw.detect_bonus, rw.localize_bonus,
                                rw.neutralize_bonus)
    exec_time = sc.step_min / sc.t_max_min
    if rw.gain == "event":
        gain = reward.event_gain(cover, m.n_uavs, was_detected, was_localized)
    else:
        gain, g.undetected = reward.detection_gain(cover, g.undetected)
    nu = m.n_uavs
    r = [reward.agent_reward(gain[k] + events, explore[k],
                             exec_time + burn[k] + (rw.stores * spent[k - nu] if k >= nu else 0.0), hits[k],
                             rw.target, rw.explore, rw.execution, rw.collision) for k in range(n)]
    if rw.team_share:
        r = reward.share(r, rw.team_share)
    return StepResult(r, terminated, truncated, hits, overrides, first_det, new_loc, new_neut)


def observe(m: Model, g: Game, shared: bool, advice: list | None = None) -> np.ndarray:
    """Every unit's local observation (paper Table 3, plus the knowledge context) as rows of one float32 array.

    Row layout (``shared`` prepends the agent-type indicator [is_uav, is_helicopter]):
    own x / W, own y / H, energy, the m x m belief patch around the unit divided by the map's maximum (row-major,
    x outer); then, when ``obs_context_cells`` = m_c > 0, the knowledge context: the m_c x m_c patch of the belief
    pooled over blocks of ``obs_context_block_cells`` cells around the unit's block, divided by the pooled map's
    maximum, the belief peak's offset from the unit ((px - x) / W, (py - y) / H), the belief mass within
    ``peak_radius_km`` of the peak, and elapsed / T_max; then, when ``obs_advice``, the unit's ``advice`` (n lists
    of ``ADVICE_DIM`` floats, required then, else None); then for each other unit in index order
    (dx / d_comm, dy / d_comm, 1) if within d_comm else (0, 0, 0); helicopter rows add every UAV's (x / W, y / H)
    and B / B0, T / T0. UAV rows are ``m.obs_dim_uav`` long (padded with zeros to the helicopter's length when
    ``shared``).
    """
    sc = m.sc
    n, nu = m.n_units, m.n_uavs
    off = 2 if shared else 0
    mm, mc = sc.obs_patch_cells, m.ctx_cells
    a = off + 3  # the belief patch starts here
    b = a + mm * mm  # the pooled patch (knowledge context) starts here
    c = b + mc * mc  # the scalars after it: context scalars, neighbours, helicopter extras
    # every column is written below (UAV rows' helicopter extras as zeros), so no zero fill
    obs = np.empty((n, off + (m.obs_dim_heli if sc.n_helicopters else m.obs_dim_uav)), dtype=np.float32)
    pos = g.red_xy
    flat = g.belief_buf.reshape(-1)
    peak = int(flat.argmax())
    if m.patch_table is not None:
        ny = m.ny
        index = m.patch_table.take([i * ny + j for i, j in g.red_cells], axis=0)
    else:
        row, shift = m.row, m.patch_offset
        index = np.array([i * row + j + shift for i, j in g.red_cells]).reshape(-1, 1) + m.patch_index
    patches = flat.take(index)
    patches *= 1.0 / float(flat[peak])  # contiguous, then one copy: cheaper than a ufunc writing strided rows
    obs[:, a:b] = patches
    if mc:
        _pooled_patches(m, g, obs[:, b:c])
        px, py, mass, elapsed = _peak_scalars(m, g, peak)
    # The scalar parts, built as one Python list and converted at once (numpy's per-call and per-element costs
    # dominate); list extends run in C
    energy = g.fuel
    w, h, dc = sc.width_km, sc.height_km, sc.d_comm_km
    nh = sc.n_helicopters
    if nh:
        b0, t0 = sc.helicopter.sonar_buoys, sc.helicopter.torpedoes
        b0, t0 = (b0 if b0 > 1 else 1), (t0 if t0 > 1 else 1)  # max(., 1) without the builtin's call cost
        uav_xy = [v for x, y in pos[:nu] for v in (x / w, y / h)]
        no_extras = (0.0,) * (2 * nu + 2)
    vals = []
    for k, (x, y) in enumerate(pos):
        if shared:
            vals += (1.0, 0.0) if k < nu else (0.0, 1.0)
        vals += (x / w, y / h, energy[k])
        if mc:
            vals += ((px - x) / w, (py - y) / h, mass, elapsed)
        if advice is not None:
            vals += advice[k]
        for j, (xj, yj) in enumerate(pos):
            if j != k:
                dx, dy = (xj - x) / dc, (yj - y) / dc
                vals += (dx, dy, 1.0) if dx * dx + dy * dy <= 1.0 else (0.0, 0.0, 0.0)
        if nh:
            if k >= nu:
                vals += uav_xy
                vals += (g.buoys_count[k - nu] / b0, g.torpedoes_count[k - nu] / t0)
            else:
                vals += no_extras
    rows = np.frombuffer(_packer(len(vals)).pack(*vals)).reshape(n, -1)  # float64, so the same float32 rounding
    obs[:, :a] = rows[:, :a]
    obs[:, c:] = rows[:, a:]
    return obs


@functools.lru_cache(maxsize=None)
def _packer(count: int) -> struct.Struct:
    """Packs ``count`` Python floats as native float64 bytes: with ``np.frombuffer`` about a third of the
    instructions of ``np.fromiter``, which converts element by element through numpy's scalar machinery."""
    return struct.Struct(f"{count}d")


def observe_new(m: Model, g: Game, shared: bool) -> np.ndarray:
    """:func:`observe` of a fresh game from :func:`new_game` (a new array). Every game starts from the same Red
    picture (the prior, the start formation, full tanks and stores; the UUV's random start is not in it), so it is
    computed once per model and copied."""
    rows = m.first_rows.get(bool(shared))
    if rows is None:
        rows = m.first_rows[bool(shared)] = observe(m, g, shared)
    return rows.copy()


def _pooled_patches(m: Model, g: Game, out: np.ndarray) -> None:
    """Fill ``out`` (n, m_c^2) with the m_c x m_c patch of the block-pooled belief around each unit's block, divided
    by the pooled map's maximum (the first part of the knowledge context)."""
    pad, bl, hc = m.pad, m.ctx_block, m.ctx_cells // 2
    cx, cy = m.ctx_shape
    # Block sums of the belief; the buffer's zero border pads partial edge blocks, or a zero-padded copy if it is
    # too narrow for them
    buf, top = g.belief_buf, pad
    if pad + cx * bl > buf.shape[0] or pad + cy * bl > buf.shape[1]:
        buf, top = np.zeros((cx * bl, cy * bl), dtype=buf.dtype), 0
        buf[:m.nx, :m.ny] = g.belief_buf[pad:pad + m.nx, pad:pad + m.ny]
    pooled = g.pooled_buf  # float32 like the sums, zero border of hc blocks
    # the prediction step's scratch buffer (free between steps, and warm) holds the in-row sums
    work = g.scratch_buf.reshape(-1) if g.scratch_buf.size >= buf.size else None
    bf.block_sums(buf, top, top, (cx, cy), bl, out=pooled[hc:hc + cx, hc:hc + cy], work=work)
    # the sums are non-negative: the padded map's maximum is theirs (pooled.max() without its Python-level wrapper)
    scale = 1.0 / float(np.maximum.reduce(pooled, axis=None))
    if m.ctx_table is not None:
        index = m.ctx_table.take([(i // bl) * cy + j // bl for i, j in g.red_cells], axis=0)
    else:
        crow = cy + 2 * hc
        index = np.array([(i // bl) * crow + j // bl for i, j in g.red_cells]).reshape(-1, 1) + m.ctx_index
    # in float64 (the sums converted exactly), rounded once to float32
    np.multiply(pooled.reshape(-1).take(index), scale, out=out, dtype=np.float64)


def _peak_scalars(m: Model, g: Game, peak: int) -> tuple[float, float, float, float]:
    """The knowledge context's shared scalars: the belief peak's cell centre (px, py) km, the belief mass within
    ``peak_radius_km`` of it and elapsed / T_max; ``peak`` is the flat index of the belief's highest cell in the
    padded buffer."""
    sc, pad, r = m.sc, m.pad, m.peak_half
    pi, pj = divmod(peak, m.row)
    # .sum() without its Python-level wrapper
    mass = float(np.add.reduce(g.belief_buf[pi - r:pi + r + 1, pj - r:pj + r + 1], axis=None)) * g.belief_scale
    elapsed = g.t / m.n_steps
    px, py = (pi - pad + 0.5) * sc.cell_km, (pj - pad + 0.5) * sc.cell_km
    # min(v, 1.0) without the builtin's call cost (the same value, NaN included)
    return px, py, (1.0 if 1.0 < mass else mass), (1.0 if 1.0 < elapsed else elapsed)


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


def privileged_state(m: Model, g: Game) -> np.ndarray:
    """``global_state`` plus the hidden truth, for a critic that only training sees (asymmetric actor-critic): the
    UUV's (x / W, y / H), (cos, sin) of its heading, evading (1 / 0), the minutes of evasion left / 10, the
    fraction of its route's waypoints passed, and its offset from every Red unit ((x_u - x_i) / W, (y_u - y_i) / H).
    No actor may see this: it is ground truth."""
    sc, u = m.sc, g.uuv
    w, h = sc.width_km, sc.height_km
    t_min = g.t * sc.step_min
    left = u.evade_until_min - t_min
    evading = 1.0 if left > 0 else 0.0
    offsets = ((u.x, u.y) - g.red_pos) / (w, h)
    truth = [u.x / w, u.y / h, math.cos(u.heading), math.sin(u.heading), evading,
             (min(left, 10.0) / 10.0) if evading else 0.0, u.waypoint / max(len(g.route), 1)]
    return np.concatenate([global_state(m, g), np.asarray(truth, dtype=np.float64),
                           offsets.reshape(-1)]).astype(np.float32)
