"""One game: a static :class:`Model` built once from the scenario, a mutable :class:`Game` state, and
:func:`new_game` / :func:`advance` / :func:`observe` that compose the pure functions of this package.

Units are indexed UAVs first, then helicopters (the order of ``Scenario.agents``).
The belief and pheromone maps live in zero-padded buffers of shape (nx + 2 pad, ny + 2 pad) so that sensor boxes and
observation patches near the edge are plain slices; ``pad`` is the largest half-width needed, plus one cell.

The array layout the compiled kernels (numba, ``@njit(cache=True)``) share, C-contiguous, indexed [i, j] = x cell,
y cell (padded by ``pad``) unless said otherwise:

- ``belief_buf``, ``spare_buf``: float32 (nx + 2 pad, ny + 2 pad), the unnormalized belief (it is ``belief_buf`` x
  ``belief_scale``) and the prediction's output; they swap.
- ``pheromone_stored``: float64, same shape, the pheromone divided by its global decay ``pheromone_g``.
- ``buoy_miss_field``: float32, same shape, the product of the deployed buoys' miss kernels; 1.0 outside rows
  ``buoy_rows``.
- ``pooled_buf``: float32 (blocks x + 2 (m_c // 2), blocks y + 2 (m_c // 2)), the block-pooled belief, zero border.
- ``cells``: int64 (n, 2) the units' cells (unpadded); ``units``: float64 (n, 3) x km, y km, fuel (fraction of a
  tank); ``headings``: int64 (n,) the headings flown; ``stores``: float64 (2 n_helicopters,) B / B0 then T / T0;
  ``buoy_cells``: int64 (max buoys, 2), the first ``len(buoys)`` rows used.
- ``orders``: int64 (n, 3), one step's orders per unit: heading index, first switch (UAV: MAD on; helicopter:
  release a weapon), second switch (helicopter: drop a buoy; 0 for a UAV); see :func:`order_array`.
- A footprint as ``Footprint.stack``: float32 (3, k, k), its miss kernel, P(detect) kernel and mask (0/1).
The arrays are the units' state (``red_xy``, ``fuel``, ``red_cells`` are list views of them for Python readers);
the buoys and the helicopters' store counts are Python objects, changed only on the steps a store is spent.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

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
    burn: np.ndarray | None = None  # (n,) fuel fraction per step at cruise, per unit
    burn_mad: float = 0.0  # a UAV's fuel fraction per step with the MAD on
    # knowledge context (Scenario.obs_context_cells > 0): the belief pooled into blocks, in a zero-padded buffer
    ctx_cells: int = 0
    ctx_block: int = 1
    ctx_shape: tuple = (0, 0)  # (blocks along x, blocks along y)
    peak_half: int = 0  # half-width in cells of the box counted as the peak's mass
    n_steps: int = 0  # Scenario.n_steps, cached (a property computed on every access)
    row: int = 0  # length of a row of the padded buffers (ny + 2 pad): +1 in x is +row in the flat index
    uuv_params: tuple = ()  # uuv_step's scenario arguments after t_min, in order
    prior_buf: np.ndarray | None = None  # the prior in a zero-padded float32 buffer, copied by new_game
    first_rows: dict = field(default_factory=dict)  # shared -> observe() of a fresh game (see observe_new)
    start_arrays: dict = field(default_factory=dict)  # the Red team's start (units, cells, headings, stores), copied
    stencil_table: np.ndarray | None = None  # (n_steps + 1, 5) float64: ``stencils``' weights, for the kernels
    stencil_repeats: list = field(default_factory=list)  # ``stencils``' repeats
    max_buoys: int = 0  # buoys the helicopters carry in all
    n_stencils: int = 0  # len(stencils)
    sense_args: tuple = ()  # _update_belief's arguments from the scenario, in order (the footprints, their figures)
    fly_args: tuple = ()  # _fly_units' arguments from the scenario, in order
    pay_args: tuple = ()  # reward.pay's arguments from the scenario, in order
    is_interception: bool = False
    is_countermeasures: bool = False

    def __post_init__(self):
        self.burn = motion.fuel_burn(self.sc.step_min, self.endurance_min, np.zeros(self.n_units))
        self.burn_mad = float(self.sc.step_min / self.sc.uav.endurance_min * (1.0 + self.sc.uav.mad_extra_burn))
        self.ctx_cells, self.ctx_block = self.sc.obs_context_cells, self.sc.obs_context_block_cells
        self.ctx_shape = (-(-self.nx // self.ctx_block), -(-self.ny // self.ctx_block))
        self.peak_half = int(self.sc.peak_radius_km / self.sc.cell_km)
        self.n_steps = self.sc.n_steps
        self.row = self.ny + 2 * self.pad
        self.stencil_table = np.array([st for st, _ in self.stencils], dtype=np.float64).reshape(-1, 5)
        self.stencil_repeats = [int(rep) for _, rep in self.stencils]
        self.max_buoys = self.sc.n_helicopters * int(self.sc.helicopter.sonar_buoys)
        self.n_stencils = len(self.stencils)
        cam, mad, both, buoy = self.camera, self.mad, self.camera_mad, self.buoy
        self.sense_args = (self.pad, self.n_uavs, cam.stack, cam.r2_cells, cam.pd, cam.pfa, mad.stack, mad.r2_cells,
                           mad.pd, mad.pfa, both.stack, both.n_cells, cam.n_cells, self.sc.reward.pheromone_deposit,
                           buoy.stack, buoy.r2_cells, buoy.pd, buoy.pfa, self.sc.n_helicopters > 0,
                           self.sc.belief_update, self.sc.buoy_reports_known_false)
        sc, uv, rw = self.sc, self.sc.uuv, self.sc.reward
        # the kernels' scalar arguments as floats (a YAML integer would compile another version of the kernel)
        self.fly_args = (self.step_km, self.vectors, self.burn, self.burn_mad, self.n_uavs, float(sc.width_km),
                         float(sc.height_km), float(sc.d_col_km), bool(sc.collision_avoidance), float(sc.cell_km),
                         self.nx, self.ny)
        self.pay_args = (self.n_uavs, rw.gain == "event", sc.step_min / sc.t_max_min,
                         *(float(v) for v in (rw.detect_bonus, rw.localize_bonus, rw.neutralize_bonus, rw.stores,
                                              rw.target, rw.explore, rw.execution, rw.collision, rw.team_share)))
        self.is_interception, self.is_countermeasures = sc.mode == "interception", sc.mode == "countermeasures"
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
    ``obs_context_cells`` is 0), plus the 4 advice columns when ``obs_advice`` and the 4 report columns when
    ``obs_reports``."""
    return _pooled_context_dim(sc) + (ADVICE_DIM if sc.obs_advice else 0) + (REPORTS_DIM if sc.obs_reports else 0)


def advice_columns(sc: Scenario, shared: bool) -> tuple[int, int]:
    """[start, stop) of the advice in an observation row (``obs_advice``), after the knowledge context."""
    start = (2 if shared else 0) + 3 + sc.obs_patch_cells**2 + _pooled_context_dim(sc)
    return start, start + ADVICE_DIM


REPORTS_DIM = 4  # a UAV has reported (1 / 0), minutes since its first report; a buoy has, since its latest (/ T_max)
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
    buoy_rows: tuple = (0, 0)  # [first, last + 1) rows of the padded buffers that buoy_miss_field is not 1.0 on
    detected: bool = False
    localized: bool = False
    neutralized: bool = False
    failed: bool = False  # interception: the UUV reached the protected point
    first_detection_min: float = math.nan
    completion_min: float = math.nan
    reports: list = field(default_factory=list)  # this step's sensor reports: (kind, unit index, x km, y km)
    first_uav_report_t: int = -1  # steps elapsed at the first step a UAV (camera or MAD) reported; -1: none yet
    last_buoy_report_t: int = -1  # the same for the latest step a buoy reported
    pooled_buf: np.ndarray | None = None  # working space of the knowledge context: the pooled belief, zero border
    # the units' state (the compiled kernels' arrays), and the kernels' outputs
    cells: np.ndarray | None = None  # (n, 2) int64, the units' cells
    units: np.ndarray | None = None  # (n, 3) float64, x km, y km, fuel (fraction of a tank)
    headings: np.ndarray | None = None  # (n,) int64, the headings flown on the last step
    stores: np.ndarray | None = None  # (2 n_helicopters,) float64, B / B0 per helicopter, then T / T0
    buoy_cells: np.ndarray | None = None  # (max_buoys, 2) int64, the first len(buoys) rows the buoys' cells
    work_cover: np.ndarray | None = None  # (n,) float64, P_i of the last step
    work_explore: np.ndarray | None = None  # (n,) float64, novelty of the last step
    work_looks: np.ndarray | None = None  # (n_uavs + max_buoys, 2) bool, the last step's reports
    work_steps: np.ndarray | None = None  # (n,) float64, km flown on the last step
    work_burn: np.ndarray | None = None  # (n,) float64, fuel burnt on the last step
    work_hits: np.ndarray | None = None  # (n,) int64, other units within d_col after the last move
    work_spent: np.ndarray | None = None  # (n_helicopters,) float64, stores spent on the last step (B / B0 + T / T0)
    work_rewards: np.ndarray | None = None  # (n,) float64, the last step's rewards

    def copy(self) -> "Game":
        """An independent copy, as ``copy.deepcopy`` gives and about 5x faster (a rollout copies a game per
        simulation): arrays and lists are copied, what they hold is immutable (numbers, tuples, a UUVState, a
        :class:`Buoy`, which no step changes once laid)."""
        new = copy.copy(self)
        for key, value in vars(self).items():
            if isinstance(value, np.ndarray):
                setattr(new, key, value.copy())
            elif isinstance(value, list):
                setattr(new, key, list(value))
        return new

    @property
    def red_pos(self) -> np.ndarray:
        """(n, 2) float64 km, a new array."""
        return self.units[:, :2].copy()

    @property
    def red_xy(self) -> list:
        """n [x, y] km, a new list."""
        return self.units[:, :2].tolist()

    @property
    def fuel(self) -> list:
        """n fractions of a full tank, a new list."""
        return self.units[:, 2].tolist()

    @property
    def red_cells(self) -> list:
        """n grid cells (i, j), a new list."""
        return [(i, j) for i, j in self.cells.tolist()]

    @property
    def red_heading(self) -> np.ndarray:
        """(n,) int64 heading indices, a new array."""
        return self.headings.copy()

    @property
    def energy(self) -> np.ndarray:
        """(n,) float64 fractions of a full tank, a new array."""
        return self.units[:, 2].copy()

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
        return bf.scaled_window(self.belief_buf, p, p, m.nx, m.ny, self.belief_scale)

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


def formation(sc: Scenario) -> list:
    """Every Red unit's start [x, y] km, UAVs first: a line along y through ``red_start_km``,
    ``formation_spacing_km`` apart, clipped to the sea area."""
    sx, sy = float(sc.red_start_km[0]), float(sc.red_start_km[1])
    n = sc.n_uavs + sc.n_helicopters
    return [[sx, _clip(sy + (k - (n - 1) / 2.0) * sc.formation_spacing_km, 0.0, sc.height_km)] for k in range(n)]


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
        uuv = uuv_step(uuv, route, [], k * sc.step_min, sc.step_min, sc.uuv.speed_kmh, sc.uuv.evasion_speed_kmh,
                       False, 0.0, sc.uuv.evasion_radius_km, 0.0, w, h)
    nh = sc.n_helicopters
    if not m.start_arrays:  # every game's Red team starts the same: built once per model, copied
        red = formation(sc)
        heading = motion.heading_towards(sc.datum_km[0] - sc.red_start_km[0], sc.datum_km[1] - sc.red_start_km[1],
                                         sc.n_headings)
        b0, t0 = int(sc.helicopter.sonar_buoys), int(sc.helicopter.torpedoes)
        m.start_arrays.update(
            cells=np.array([sensors.cell_of(x, y, sc.cell_km, m.nx, m.ny) for x, y in red], dtype=np.int64).reshape(n, 2),
            units=np.array([[x, y, 1.0] for x, y in red], dtype=np.float64).reshape(n, 3),
            headings=np.full(n, int(heading), dtype=np.int64),
            stores=np.array([b0 / max(b0, 1)] * nh + [t0 / max(t0, 1)] * nh, dtype=np.float64))
    start = m.start_arrays
    return Game(
        t=0, buoys_count=[int(sc.helicopter.sonar_buoys)] * nh, torpedoes_count=[int(sc.helicopter.torpedoes)] * nh, buoys=[], uuv=uuv, route=route,
        belief_buf=buf, spare_buf=np.zeros(shape, dtype=np.float32),
        buoy_miss_field=np.ones(shape, dtype=np.float32),
        pheromone_stored=np.zeros(shape, dtype=np.float64),
        pooled_buf=np.zeros((m.ctx_shape[0] + 2 * (m.ctx_cells // 2), m.ctx_shape[1] + 2 * (m.ctx_cells // 2)),
                            dtype=np.float32),
        cells=start["cells"].copy(), units=start["units"].copy(), headings=start["headings"].copy(),
        stores=start["stores"].copy(),
        buoy_cells=np.zeros((m.max_buoys, 2), dtype=np.int64), work_cover=np.zeros(n), work_explore=np.zeros(n),
        work_looks=np.zeros((m.n_uavs + m.max_buoys, 2), dtype=bool), work_steps=np.zeros(n), work_burn=np.zeros(n),
        work_hits=np.zeros(n, dtype=np.int64), work_spent=np.zeros(nh), work_rewards=np.zeros(n),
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


def order_array(orders: list) -> np.ndarray:
    """Per-unit orders ``[(heading, switches), ...]`` (a team's plan) as :func:`advance`'s (n, 3) int64 array."""
    return np.array([[h, *(bool(v) for v in sw), *[0] * (2 - len(sw))] for h, sw in orders], dtype=np.int64).reshape(-1, 3)


@njit(cache=True)
def _fly_units(units, cells, orders, headings, stores, steps, burn, hits, spent, step_km, vectors, burn_cruise,
               burn_mad: float, n_uavs: int, width: float, height: float, d_col: float, avoidance: bool,
               cell_km: float, nx: int, ny: int):
    """Red moves (Algorithm 2's avoidance first) and burns fuel, in place on ``units``, ``cells`` and ``headings``
    (see the module's array layout); ``orders`` the step's orders. Fills ``steps`` (km flown), ``burn`` (fuel
    burnt), ``hits`` (other units within ``d_col`` after the move) and zeroes ``spent``. A unit out of fuel stays
    where it is. Returns (avoidance overrides, bit k set for each unit alive, bit k for each UAV whose MAD is really
    on, bit h for each helicopter alive that asks for a store it still has, whether any fuel is left)."""
    n = units.shape[0]
    alive_bits = mad_bits = store_bits = 0
    for k in range(n):
        headings[k] = orders[k, 0]
        if units[k, 2] > 0.0:
            alive_bits |= 1 << k
            steps[k] = step_km[k]
        else:
            steps[k] = 0.0
    new = np.empty((n, 2))
    motion.move(units, headings, steps, vectors, width, height, new)
    overrides = 0
    if avoidance and motion.collisions(new, d_col, hits):
        overrides = motion.avoid_collisions(units, headings, steps, vectors, width, height, d_col)
        motion.move(units, headings, steps, vectors, width, height, new)
    motion.collisions(new, d_col, hits)
    fuel_left = False
    for k in range(n):
        alive = (alive_bits >> k) & 1 == 1
        b = 0.0
        if alive:
            mad = k < n_uavs and orders[k, 1] != 0
            if mad:
                mad_bits |= 1 << k
            rate, e = (burn_mad if mad else burn_cruise[k]), units[k, 2]
            b = e if e < rate else rate
        burn[k] = b
        units[k, 0], units[k, 1], units[k, 2] = new[k, 0], new[k, 1], units[k, 2] - b
        fuel_left = fuel_left or units[k, 2] > 0.0
        i, j = int(new[k, 0] / cell_km), int(new[k, 1] / cell_km)
        cells[k, 0], cells[k, 1] = (i if i < nx else nx - 1), (j if j < ny else ny - 1)
    nh = n - n_uavs
    spent[:] = 0.0
    for h in range(nh):
        k = n_uavs + h
        if (alive_bits >> k) & 1 and ((orders[k, 2] != 0 and stores[h] > 0.0) or (orders[k, 1] != 0 and stores[nh + h] > 0.0)):
            store_bits |= 1 << h
    return overrides, alive_bits, mad_bits, store_bits, fuel_left


def _helicopter_stores(m: Model, g: Game, pos: list, store_bits: int, orders: np.ndarray, t_min: float,
                       rng: np.random.Generator) -> None:
    """Helicopters drop a sonar buoy and release a weapon where they are now (those of ``store_bits``: alive and
    asking for a store they have). Adds, per helicopter, the fraction of its stores spent (buoys / B0 + weapons /
    T0) to ``g.work_spent``."""
    sc, nu = m.sc, m.n_uavs
    u = g.uuv
    for h in range(sc.n_helicopters):
        if not (store_bits >> h) & 1:
            continue
        k = nu + h
        x, y = pos[k][0], pos[k][1]
        release, deploy = orders[k, 1] != 0, orders[k, 2] != 0
        if deploy and g.buoys_count[h] > 0:
            g.buoys_count[h] -= 1
            g.stores[h] = g.buoys_count[h] / max(sc.helicopter.sonar_buoys, 1)
            cell = int(g.cells[k, 0]), int(g.cells[k, 1])
            g.buoy_cells[len(g.buoys)] = cell
            g.buoys.append(Buoy(x, y, cell, t_min))
            rows, cols = _slices(cell, m.pad, m.buoy.half)
            g.buoy_miss_field[rows, cols] *= m.buoy.miss
            lo, hi = g.buoy_rows
            g.buoy_rows = (rows.start, rows.stop) if lo == hi else (min(lo, rows.start), max(hi, rows.stop))
            g.work_spent[h] += 1.0 / sc.helicopter.sonar_buoys
        if release and g.torpedoes_count[h] > 0:
            g.torpedoes_count[h] -= 1
            g.stores[sc.n_helicopters + h] = g.torpedoes_count[h] / max(sc.helicopter.torpedoes, 1)
            g.work_spent[h] += 1.0 / sc.helicopter.torpedoes
            pk = sensors.kill_probability(math.hypot(x - u.x, y - u.y), sc.helicopter.weapon_pk_max,
                                          sc.helicopter.weapon_sigma_km)
            if rng.random() < pk:
                g.neutralized = True


@njit(cache=True)
def _update_belief(buf, spare, stencil, repeats: int, scale: float, alive_bits: int, mad_bits: int, ui: int, uj: int,
                   draws, gph: float, n_buoys: int, lo: int, hi: int, cells, pher, buoy_cells, buoy_miss_field, cover,
                   explore, looks, pad: int, n_uavs: int, cam, cam_r2: float, cam_pd: float,
                   cam_pfa: float, mad, mad_r2: float, mad_pd: float, mad_pfa: float, both, both_cells: int,
                   cam_cells: int, amount: float, buoy, buoy_r2: float, buoy_pd: float, buoy_pfa: float,
                   credit_buoys: bool, update: bool, buoys_known_false: bool):
    """The belief's step after the units have moved: prediction (``repeats`` sub-steps from ``buf`` into
    ``spare`` and back; the first one's weights carry the last step's normalization ``scale``), every UAV's camera
    (and MAD) look and Bayes update and its pheromone, every buoy's look and update, and the evidence.

    Footprints come as float32 stacks (3, k, k): miss kernel, P(detect) kernel, mask (0/1); ``both`` is the camera
    and MAD together. Units and buoys are given by their cells ((n, 2) int64); ``alive_bits`` / ``mad_bits`` hold
    bit k for unit k alive / UAV k's MAD on; ``draws`` the step's uniforms, 4 per UAV then 2 per buoy. Fills
    ``cover`` (P_i, the helicopter's from its buoys), ``explore`` (novelty) and ``looks``: per UAV (camera report,
    MAD report), then per buoy (report, 0). ``update`` False skips every Bayes update (the looks, reports and
    P_i stay): the belief is then the predicted prior. ``buoys_known_false``: a buoy's report updates as its miss
    (``Scenario.buoy_reports_known_false``; the report stays in ``looks``). Returns (whether the belief ended in
    ``spare``, any true detection by a UAV, by a buoy, any report, the evidence)."""
    cover[:] = 0.0
    explore[:] = 0.0
    looks[:] = False
    for r in range(repeats):
        src, dst = (buf, spare) if r % 2 == 0 else (spare, buf)
        if r == 0:
            w = np.empty(5)
            for q in range(5):
                w[q] = stencil[q] * scale
            bf.predict(src, w, dst, pad)
        else:
            bf.predict(src, stencil, dst, pad)
    b = spare if repeats % 2 == 1 else buf
    uav_true = reported = False
    for k in range(n_uavs):
        if not (alive_bits >> k) & 1:
            continue
        mad_k = (mad_bits >> k) & 1 == 1
        fp = both if mad_k else cam
        hf = fp.shape[1] // 2
        ci, cj = cells[k, 0], cells[k, 1]
        r0, c0 = ci + pad - hf, cj + pad - hf
        cover[k] = bf.covered_mass(b, r0, c0, fp[1])
        di, dj = ui - ci, uj - cj
        d2 = di * di + dj * dj  # the UUV's squared distance in cells (sensors.in_footprint)
        rep_cam, det_cam = sensors.look(d2 <= cam_r2, cam_pd, cam_pfa, draws[4 * k], draws[4 * k + 1])
        rep_mad = det_mad = False
        if mad_k:
            rep_mad, det_mad = sensors.look(d2 <= mad_r2, mad_pd, mad_pfa, draws[4 * k + 2], draws[4 * k + 3])
        uav_true = uav_true or det_cam or det_mad
        looks[k, 0], looks[k, 1] = rep_cam, rep_mad
        reported = reported or rep_cam or rep_mad
        if not update:
            pass
        elif not (rep_cam or rep_mad):  # one update with the sensors' joint miss kernel
            bf.apply_miss(b, r0, c0, fp[0])
        else:  # each sensor's own update, camera first
            _look_update(b, cam, ci + pad, cj + pad, rep_cam, cam_pd, cam_pfa)
            if mad_k:
                _look_update(b, mad, ci + pad, cj + pad, rep_mad, mad_pd, mad_pfa)
        explore[k] = pheromone.novelty(pher, r0, c0, fp[2], both_cells if mad_k else cam_cells, gph)
        pheromone.deposit(pher, r0, c0, fp[2], gph, amount)
    buoy_true = False
    if n_buoys:
        if credit_buoys:  # P(some buoy detects), credited to helicopter 0; it is 0 outside rows [lo, hi)
            # 1 - miss in the field's float32, as numpy's ``1.0 - buoy_miss_field`` gives it
            one = buoy_miss_field.dtype.type(1.0)
            total = 0.0
            for i in range(lo, hi):
                for j in range(b.shape[1]):
                    total += np.float64(b[i, j]) * np.float64(one - buoy_miss_field[i, j])
            cover[n_uavs] += total
        any_report = False
        for q in range(n_buoys):
            di, dj = buoy_cells[q, 0] - ui, buoy_cells[q, 1] - uj
            u1, u2 = draws[4 * n_uavs + 2 * q], draws[4 * n_uavs + 2 * q + 1]
            det = di * di + dj * dj <= buoy_r2 and u1 < buoy_pd
            rep = det or u2 < buoy_pfa
            looks[n_uavs + q, 0] = rep
            buoy_true = buoy_true or det
            any_report = any_report or rep
        reported = reported or any_report
        hb = buoy.shape[1] // 2
        if not update:
            pass
        elif not any_report or buoys_known_false:  # every buoy's miss at once: the product of their kernels, 1.0
            # outside rows [lo, hi); a report known to be false is a miss
            for i in range(lo, hi):
                for j in range(b.shape[1]):
                    b[i, j] *= buoy_miss_field[i, j]
        else:
            for q in range(n_buoys):
                if looks[n_uavs + q, 0]:
                    bf.apply_hit(b, buoy_cells[q, 0] + pad - hb, buoy_cells[q, 1] + pad - hb, buoy[2], buoy_pd, buoy_pfa)
                else:
                    bf.apply_miss(b, buoy_cells[q, 0] + pad - hb, buoy_cells[q, 1] + pad - hb, buoy[0])
    return repeats % 2 == 1, uav_true, buoy_true, reported, bf.evidence(b)


@njit(cache=True)
def _look_update(b, fp, i: int, j: int, report: bool, pd: float, pfa: float) -> None:
    """One sensor's Bayes update of ``b`` for its footprint stack ``fp`` centred on padded cell (i, j)."""
    h = fp.shape[1] // 2
    if report:
        bf.apply_hit(b, i - h, j - h, fp[2], pd, pfa)
    else:
        bf.apply_miss(b, i - h, j - h, fp[0])


@njit(cache=True)
def _sense_and_pay(buf, spare, stencil, repeats: int, scale: float, alive_bits: int, mad_bits: int, ui: int, uj: int,
                   draws, gph: float, n_buoys: int, lo: int, hi: int, cells, pher, buoy_cells, buoy_miss_field,
                   cover, explore, looks, rewards, burn, spent, hits, new_neut: bool,
                   was_detected: bool, was_localized: bool, undetected: float, pad: int, n_uavs: int, cam,
                   cam_r2: float, cam_pd: float, cam_pfa: float, mad, mad_r2: float, mad_pd: float, mad_pfa: float, both,
                   both_cells: int, cam_cells: int, amount: float, buoy, buoy_r2: float, buoy_pd: float,
                   buoy_pfa: float, credit_buoys: bool, update: bool, buoys_known_false: bool, pay_n_uavs: int,
                   event: bool, exec_time: float,
                   detect_bonus: float, localize_bonus: float, neutralize_bonus: float, stores: float, l1: float,
                   l2: float, l3: float, l4: float, team_share: float):
    """:func:`_update_belief` (its arguments up to ``looks``, then from ``pad`` on), then the step's rewards into
    ``rewards`` (``reward.pay``, its arguments from ``pay_n_uavs`` on) from its P_i and novelty, the units' fuel
    ``burn``, the helicopters' ``spent`` stores, the collisions ``hits`` and the events (``new_neut``: a weapon
    neutralized the UUV this step; the detection and localization before the step). Returns _update_belief's
    tuple and the new P(undetected)."""
    swapped, uav_true, buoy_true, reported, total = _update_belief(
        buf, spare, stencil, repeats, scale, alive_bits, mad_bits, ui, uj, draws, gph, n_buoys, lo, hi,
        cells, pher, buoy_cells, buoy_miss_field, cover, explore, looks, pad, n_uavs, cam, cam_r2,
        cam_pd, cam_pfa, mad, mad_r2, mad_pd, mad_pfa, both, both_cells, cam_cells, amount, buoy, buoy_r2, buoy_pd,
        buoy_pfa, credit_buoys, update, buoys_known_false)
    undetected = reward.pay(rewards, cover, explore, burn, spent, hits, (uav_true or buoy_true) and not was_detected,
                            buoy_true and not was_localized, new_neut, was_detected, was_localized, undetected,
                            pay_n_uavs, event, exec_time, detect_bonus, localize_bonus, neutralize_bonus, stores, l1,
                            l2, l3, l4, team_share)
    return swapped, uav_true, buoy_true, reported, total, undetected


def advance(m: Model, g: Game, orders: np.ndarray, rng: np.random.Generator) -> StepResult:
    """One step of ``m.sc.step_min`` minutes. Order: Red moves, the UUV moves, helicopters drop buoys and release
    weapons, the belief is predicted, every sensor looks and the belief is updated, then events and rewards.

    :param orders: (n, 3) int64, per unit: heading index, then the switches: a UAV's MAD on (and 0), a helicopter's
        weapon release and buoy deployment at its position (1 on, 0 off); :func:`order_array` builds it from a
        team's plan
    """
    sc = m.sc
    t_min = g.t * sc.step_min
    overrides, alive_bits, mad_bits, store_bits, fuel_left = _fly_units(
        g.units, g.cells, orders, g.headings, g.stores, g.work_steps, g.work_burn, g.work_hits, g.work_spent,
        *m.fly_args)
    pos = g.units.tolist()  # [x km, y km, fuel] per unit: Python floats for the reports
    u = g.uuv = uuv_step(g.uuv, g.route, g.units, t_min, *m.uuv_params)
    was_neutralized, was_localized, was_detected = g.neutralized, g.localized, g.detected
    if store_bits:
        _helicopter_stores(m, g, pos, store_bits, orders, t_min, rng)
    draws = rng.random(4 * m.n_uavs + 2 * len(g.buoys))
    g.pheromone_g *= m.pheromone_decay
    if g.pheromone_g < 1e-6:  # fold the global decay back into the map before it underflows
        g.pheromone_stored *= g.pheromone_g
        g.pheromone_g = 1.0
    # The belief's prediction, every sensor's look and the Bayes updates, the pheromone and the rewards (one compiled
    # call)
    t = g.t if g.t < m.n_stencils - 1 else m.n_stencils - 1  # min() without the builtin's call cost
    looks = g.work_looks
    lo, hi = g.buoy_rows
    ui, uj = sensors.cell_of(u.x, u.y, sc.cell_km, m.nx, m.ny)
    swapped, uav_true, buoy_true, reported, total, g.undetected = _sense_and_pay(
        g.belief_buf, g.spare_buf, m.stencil_table[t], m.stencil_repeats[t], g.belief_scale, alive_bits, mad_bits,
        ui, uj, draws, g.pheromone_g, len(g.buoys), lo, hi, g.cells, g.pheromone_stored, g.buoy_cells,
        g.buoy_miss_field, g.work_cover, g.work_explore, looks, g.work_rewards, g.work_burn,
        g.work_spent, g.work_hits, g.neutralized and not was_neutralized, was_detected, was_localized, g.undetected,
        *m.sense_args, *m.pay_args)
    if swapped:
        g.belief_buf, g.spare_buf = g.spare_buf, g.belief_buf
    g.belief_scale = 1.0 / float(total)  # normalized lazily, by the next prediction step (a Python float, as numpy
    # keeps float32 maps float32 only under a Python scalar; NUMBA_DISABLE_JIT gives an np.float64 here)
    reports = g.reports = []
    if reported:
        nu = m.n_uavs
        for k in range(nu):
            if looks[k, 0]:
                reports.append(("camera", k, pos[k][0], pos[k][1]))
            if looks[k, 1]:
                reports.append(("mad", k, pos[k][0], pos[k][1]))
        for q, b in enumerate(g.buoys):
            if looks[nu + q, 0]:
                reports.append(("buoy", -1, b.x, b.y))
        if g.first_uav_report_t < 0 and reports[0][0] != "buoy":  # a report was listed; the UAVs' come first
            g.first_uav_report_t = g.t + 1
        if reports[-1][0] == "buoy":
            g.last_buoy_report_t = g.t + 1
    # Mission events
    now = t_min + sc.step_min
    if (uav_true or buoy_true) and not was_detected:
        g.detected = True
        g.first_detection_min = now
    if buoy_true:
        g.localized = True
    if m.is_interception and not g.localized:
        px, py = sc.protected_point_km
        if math.hypot(u.x - px, u.y - py) <= sc.protect_radius_km:
            g.failed = True
    success = g.neutralized if m.is_countermeasures else g.localized
    if success and g.completion_min != g.completion_min:  # NaN until the mission's completion
        g.completion_min = now
    g.t += 1
    cannot_act = not fuel_left or (  # no fuel left anywhere
        m.is_countermeasures and not g.neutralized and sum(g.torpedoes_count) == 0)
    terminated = bool(success or g.failed or cannot_act)
    truncated = (not terminated) and g.t >= m.n_steps
    return StepResult(g.work_rewards.tolist(), terminated, truncated, g.work_hits.tolist(), overrides,
                      g.detected and not was_detected, g.localized and not was_localized,
                      g.neutralized and not was_neutralized)


def observe(m: Model, g: Game, shared: bool, advice: list | None = None) -> np.ndarray:
    """Every unit's local observation (paper Table 3, plus the knowledge context) as rows of one float32 array.

    Row layout (``shared`` prepends the agent-type indicator [is_uav, is_helicopter]):
    own x / W, own y / H, energy, the m x m belief patch around the unit divided by the map's maximum (row-major,
    x outer); then, when ``obs_context_cells`` = m_c > 0, the knowledge context: the m_c x m_c patch of the belief
    pooled over blocks of ``obs_context_block_cells`` cells around the unit's block, divided by the pooled map's
    maximum, the belief peak's offset from the unit ((px - x) / W, (py - y) / H), the belief mass within
    ``peak_radius_km`` of the peak, and elapsed / T_max; then, when ``obs_advice``, the unit's ``advice`` (n lists
    of ``ADVICE_DIM`` floats, required then, else None); then, when ``obs_reports``, :func:`report_memory`; then
    for each other unit in index order
    (dx / d_comm, dy / d_comm, 1) if within d_comm else (0, 0, 0); helicopter rows add every UAV's (x / W, y / H)
    and B / B0, T / T0. UAV rows are ``m.obs_dim_uav`` long (padded with zeros to the helicopter's length when
    ``shared``).
    """
    sc = m.sc
    n, nu, nh = m.n_units, m.n_uavs, sc.n_helicopters
    obs = np.empty((n, (2 if shared else 0) + (m.obs_dim_heli if nh else m.obs_dim_uav)), dtype=np.float32)
    # the peak: numpy's argmax (SIMD, first of equals) beats a compiled loop, which cannot vectorize the search
    _observe_rows(obs, g.belief_buf, int(g.belief_buf.argmax()), g.belief_scale, m.pad, g.cells, g.units, g.stores,
                  _NO_ADVICE if advice is None else np.array(advice, dtype=np.float64).reshape(n, ADVICE_DIM),
                  report_memory(m, g) if sc.obs_reports else _NO_MEMORY,
                  shared, nu, sc.obs_patch_cells, m.ctx_cells, m.ctx_block, m.ctx_shape[0], m.ctx_shape[1],
                  g.pooled_buf, m.peak_half, sc.cell_km, g.t / m.n_steps, sc.width_km, sc.height_km, sc.d_comm_km)
    return obs


_NO_ADVICE = np.zeros((0, ADVICE_DIM))
_NO_MEMORY = np.zeros(0)


def report_memory(m: Model, g: Game) -> np.ndarray:
    """The report columns (``obs_reports``), the same for every unit: 1 if a UAV has reported in this episode (else
    0), the time since its first report over T_max (0 if none), then the same for a buoy's latest report."""
    out = np.zeros(REPORTS_DIM)
    for col, t in ((0, g.first_uav_report_t), (2, g.last_buoy_report_t)):
        if t >= 0:
            out[col], out[col + 1] = 1.0, min((g.t - t) / m.n_steps, 1.0)
    return out


@njit(cache=True)
def _observe_rows(obs, buf, peak: int, scale: float, pad: int, cells, units, stores, advice, memory, shared: bool,
                  n_uavs: int, mm: int, mc: int, bl: int, cx: int, cy: int, pooled, peak_half: int, cell_km: float,
                  elapsed: float, w: float, h: float, dc: float) -> None:
    """Fill ``obs`` (n, row length) as :func:`observe` describes, from the padded belief ``buf`` (the belief is
    ``buf`` x ``scale``; ``peak`` the flat index of its first highest cell), the units' cells (n, 2) and ``units``
    (n, 3: x km, y km, fuel), ``stores`` (B / B0 per helicopter, then T / T0), ``advice`` ((n, ADVICE_DIM), or no
    rows) and ``memory`` (:func:`report_memory`'s columns, or none). ``pooled`` is the zero-bordered working
    buffer of the knowledge context, (cx + 2 (mc // 2), cy + 2 (mc // 2)) blocks. The scalars are computed in
    float64 and rounded once to float32; patches are in the belief's float32."""
    n = units.shape[0]
    xy = units
    nh = n - n_uavs
    off = 2 if shared else 0
    a = off + 3  # the belief patch starts here
    b = a + mm * mm  # the pooled patch (knowledge context) starts here
    c = b + mc * mc  # the scalars after it: context scalars, advice, neighbours, helicopter extras
    rows, row = buf.shape
    flat = buf.reshape(-1)
    inv = buf.dtype.type(1.0 / np.float64(flat[peak]))
    hm = mm // 2
    for k in range(n):
        i0, j0 = cells[k, 0] + pad - hm, cells[k, 1] + pad - hm
        for di in range(mm):
            for dj in range(mm):
                obs[k, a + di * mm + dj] = buf[i0 + di, j0 + dj] * inv
    px = py = mass = 0.0
    if mc:
        # block sums of the belief; the buffer's zero border pads partial edge blocks, or a zero-padded copy if it
        # is too narrow for them
        src, top = buf, pad
        nx, ny = rows - 2 * pad, row - 2 * pad
        if pad + cx * bl > rows or pad + cy * bl > row:
            src, top = np.zeros((cx * bl, cy * bl), dtype=buf.dtype), 0
            src[:nx, :ny] = buf[pad:pad + nx, pad:pad + ny]
        hc = mc // 2
        bf.block_sums(src, top, top, cx, cy, bl, pooled[hc:hc + cx, hc:hc + cy])
        top_block = pooled[hc, hc]  # the sums are non-negative: the padded map's maximum is theirs
        for i in range(hc, hc + cx):
            for j in range(hc, hc + cy):
                if pooled[i, j] > top_block:
                    top_block = pooled[i, j]
        pscale = 1.0 / np.float64(top_block)
        for k in range(n):
            bi, bj = cells[k, 0] // bl, cells[k, 1] // bl
            for di in range(mc):
                for dj in range(mc):  # in float64 (the sums converted exactly), rounded once to float32
                    obs[k, b + di * mc + dj] = np.float64(pooled[bi + di, bj + dj]) * pscale
        pi, pj = peak // row, peak % row
        r = peak_half
        mass = np.float64(bf.box_sum(buf, pi - r, pj - r, 2 * r + 1, 2 * r + 1)) * scale
        mass = 1.0 if 1.0 < mass else mass
        px, py = (pi - pad + 0.5) * cell_km, (pj - pad + 0.5) * cell_km
    elapsed = 1.0 if 1.0 < elapsed else elapsed
    for k in range(n):
        x, y = xy[k, 0], xy[k, 1]
        if shared:
            obs[k, 0], obs[k, 1] = (1.0, 0.0) if k < n_uavs else (0.0, 1.0)
        obs[k, off], obs[k, off + 1], obs[k, off + 2] = x / w, y / h, units[k, 2]
        q = c
        if mc:
            obs[k, q], obs[k, q + 1], obs[k, q + 2], obs[k, q + 3] = (px - x) / w, (py - y) / h, mass, elapsed
            q += 4
        for v in range(advice.shape[1] if advice.shape[0] else 0):
            obs[k, q] = advice[k, v]
            q += 1
        for v in range(memory.shape[0]):
            obs[k, q] = memory[v]
            q += 1
        for j in range(n):
            if j != k:
                dx, dy = (xy[j, 0] - x) / dc, (xy[j, 1] - y) / dc
                if dx * dx + dy * dy <= 1.0:
                    obs[k, q], obs[k, q + 1], obs[k, q + 2] = dx, dy, 1.0
                else:
                    obs[k, q], obs[k, q + 1], obs[k, q + 2] = 0.0, 0.0, 0.0
                q += 3
        if nh:
            if k >= n_uavs:
                for u in range(n_uavs):
                    obs[k, q], obs[k, q + 1] = xy[u, 0] / w, xy[u, 1] / h
                    q += 2
                obs[k, q], obs[k, q + 1] = stores[k - n_uavs], stores[nh + k - n_uavs]
            else:
                for v in range(q, q + 2 * n_uavs + 2):
                    obs[k, v] = 0.0


def observe_new(m: Model, g: Game, shared: bool) -> np.ndarray:
    """:func:`observe` of a fresh game from :func:`new_game` (a new array). Every game starts from the same Red
    picture (the prior, the start formation, full tanks and stores; the UUV's random start is not in it), so it is
    computed once per model and copied."""
    rows = m.first_rows.get(bool(shared))
    if rows is None:
        rows = m.first_rows[bool(shared)] = observe(m, g, shared)
    return rows.copy()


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
