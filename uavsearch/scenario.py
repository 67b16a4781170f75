"""The scenario: every number of the game in one typed, validated config.

Units: distances in km, speeds in km/h, times in minutes, probabilities per look (one look per step).
Positions are (x, y) with x east and y north, measured from the south-west corner of the sea area.

Shipped scenarios live in ``uavsearch/scenarios/<mode>.yml``; a file holds the level-1 fields at top level and a
``levels`` mapping of per-level overrides. A user's YAML (same format, by path) is accepted anywhere a name is.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, get_args

from uavsearch.config import ConfigError, from_dict, merge, read_yaml, short

MODES = ("surveillance", "interception", "countermeasures")
# Scenario fields that shape the observation: a trained policy needs them as they were in training
OBSERVATION_FIELDS = ("obs_patch_cells", "obs_context_cells", "obs_context_block_cells", "peak_radius_km", "obs_advice",
                      "advisor", "obs_reports", "buoy_reports_known_false")
SCENARIO_DIR = Path(__file__).parent / "scenarios"

Prob = {"range": (0.0, 1.0)}
Positive = {"range": (0.0, None), "open": (True, False)}
NonNegative = {"range": (0.0, None)}
MAX_SPEED_KMH = 10_000.0  # Mach 8: a faster unit is a typo (1e200 overflowed the belief's prediction)
Speed = {"range": (0.0, MAX_SPEED_KMH), "open": (True, False)}

# What one game may cost, checked when a scenario loads (Scenario._check_sizes), so that a sea too large or a clock too
# fine is one error naming the field instead of gigabytes and minutes before a MemoryError, or a hang. The shipped
# levels use 5,000 cells, 60 to 80 steps, ~1 MB and ~10^6 cell updates an episode.
MAX_CELLS = 1_000_000  # sea cells, nx x ny
MAX_STEPS = 100_000  # steps an episode, the cue's age (simulated at reset) included
MAX_GAME_BYTES = 512 * 2**20  # one game's arrays, estimated (a training run holds n_envs games, and one to evaluate)
MAX_CELL_UPDATES = 2e10  # belief cell updates an episode, estimated (prediction sub-steps and looks): ~10 s
PRIOR_SIGMAS = 37.0  # exp(-37^2 / 2) ~ 1e-297: the prior is 0 in floating point on a cell centre further out


@dataclass(frozen=True)
class SensorSpec:
    """A footprint sensor: it looks at the cells whose centres lie within ``radius_km`` of its cell's centre."""

    radius_km: float = field(default=1.5, metadata=Positive)
    pd: float = field(default=0.5, metadata=Prob)  # P(report | UUV in footprint), per look
    pfa: float = field(default=0.001, metadata=Prob)  # P(report | UUV not in footprint), per look


@dataclass(frozen=True)
class UAVSpec:
    speed_kmh: float = field(default=180.0, metadata=Speed)
    endurance_min: float = field(default=120.0, metadata=Positive)  # on-station fuel at cruise, minutes
    mad_extra_burn: float = field(default=0.25, metadata=NonNegative)  # MAD on: extra fuel, fraction of cruise burn
    camera: SensorSpec = SensorSpec(radius_km=1.5, pd=0.3, pfa=0.002)
    mad: SensorSpec = SensorSpec(radius_km=1.0, pd=0.8, pfa=0.001)


@dataclass(frozen=True)
class HelicopterSpec:
    speed_kmh: float = field(default=220.0, metadata=Speed)
    endurance_min: float = field(default=120.0, metadata=Positive)
    sonar_buoys: int = field(default=6, metadata={"range": (0, 64)})  # B at the start
    torpedoes: int = field(default=2, metadata={"range": (0, 16)})  # T at the start
    buoy: SensorSpec = SensorSpec(radius_km=2.0, pd=0.8, pfa=0.0005)
    weapon_pk_max: float = field(default=0.9, metadata=Prob)  # kill probability for a release right over the UUV
    weapon_sigma_km: float = field(default=0.7, metadata=Positive)  # P_kill(d) = pk_max * exp(-d^2 / (2 sigma^2))


@dataclass(frozen=True)
class UUVSpec:
    speed_kmh: float = field(default=9.26, metadata=Speed)  # 5 kn transit
    evasion_speed_kmh: float = field(default=18.5, metadata=Speed)  # 10 kn sprint
    evasion: bool = True
    detect_radius_km: float = field(default=2.0, metadata=NonNegative)  # its sonar hears a Red unit within this
    evasion_radius_km: float = field(default=3.0, metadata=Positive)  # circle around the threat's last position
    evasion_duration_min: float = field(default=5.0, metadata=NonNegative)  # keeps evading after losing contact
    # Mission routes: waypoint offsets (dx, dy) km from the UUV's true start; one is drawn per episode. The default
    # six legs point every way, so that without a reported course the UUV's heading is unknown to the searcher.
    routes: tuple[tuple[tuple[float, float], ...], ...] = (
        ((12.0, 0.0), (24.0, 4.0)),
        ((-12.0, 0.0), (-24.0, -4.0)),
        ((6.0, 10.0), (12.0, 20.0)),
        ((-6.0, -10.0), (-12.0, -20.0)),
        ((6.0, -10.0), (12.0, -20.0)),
        ((-6.0, 10.0), (-12.0, 20.0)),
    )


@dataclass(frozen=True)
class RewardSpec:
    """R = l1 R_target + l2 R_explore - l3 C_exec - l4 C_collision (see uavsearch/game/reward.py)."""

    target: float = field(default=5.0, metadata=NonNegative)  # l1
    explore: float = field(default=0.02, metadata=NonNegative)  # l2
    execution: float = field(default=1.0, metadata=NonNegative)  # l3
    collision: float = field(default=1.0, metadata=NonNegative)  # l4
    # How the dense part of R_target is paid (see uavsearch/game/reward.py): "survival" weights P_i by the model's
    # P(no detection yet); "event" pays a UAV's P_i until the first true detection and the buoys' until localization
    gain: Literal["survival", "event"] = "event"
    # in C_exec: the fraction of the helicopter's stores spent this step (buoys / B0 + weapons / T0), times this
    stores: float = field(default=1.0, metadata=NonNegative)
    detect_bonus: float = field(default=0.0, metadata=NonNegative)  # in R_target, the step of the first true detection
    localize_bonus: float = field(default=1.0, metadata=NonNegative)  # in R_target, the step of localization
    neutralize_bonus: float = field(default=1.0, metadata=NonNegative)  # in R_target, the step of neutralization
    pheromone_deposit: float = field(default=1.0, metadata=Positive)  # added on a visited cell, capped at 1
    pheromone_evaporation_per_min: float = field(default=0.02, metadata={"range": (0.0, 1.0), "open": (False, True)})
    # each agent's reward is (1 - team_share) x its own + team_share x the team's mean (1: one shared team reward)
    team_share: float = field(default=0.0, metadata={"range": (0.0, 1.0)})


HelicopterWaits = Literal["centre", "uav"]  # where a greedy helicopter waits for a contact
BuoyDrop = Literal["peak", "cover"]  # where it drops a localization buoy
HELICOPTER_WAITS, BUOY_DROPS = get_args(HelicopterWaits), get_args(BuoyDrop)


def late_buoys_most(sc: Scenario, search_buoys: int) -> int:
    """How many ``late_buoys`` a greedy helicopter can have: the buoys its ``search_buoys`` leave (none without one)."""
    return max((sc.helicopter.sonar_buoys if sc.n_helicopters else 0) - search_buoys, 0)


def late_buoys_fit(minutes: tuple[float, ...], sc: Scenario, search_buoys: int) -> bool:
    """Whether ``late_buoys`` minutes are allowed: finite, ascending, each in (0, T_max], and at most
    ``late_buoys_most``. The greedy team and ``AdvisorSpec`` share this rule."""
    return (all(math.isfinite(v) and 0.0 < v <= sc.t_max_min for v in minutes) and list(minutes) == sorted(minutes)
            and len(minutes) <= late_buoys_most(sc, search_buoys))


@dataclass(frozen=True)
class AdvisorSpec:
    """The greedy team whose orders fill the advice columns (``obs_advice``): its helicopter's settings, as for
    ``uavsearch.teams.greedy.GreedyTeam`` (the defaults are greedy's own). A student distilled from a team whose
    helicopter plays otherwise (the plan team's ``uav`` + ``cover``, say) sees that team's orders after a report."""

    search_buoys: int = field(default=0, metadata={"range": (0, 64)})  # buoys laid to search before a contact
    helicopter_waits: HelicopterWaits = "centre"  # where it waits for a contact
    buoy_drop: BuoyDrop = "peak"  # where it drops a localization buoy
    late_buoys: tuple[float, ...] = ()  # minutes at which one more kept buoy becomes a search buoy (ascending)


@dataclass(frozen=True)
class Scenario:
    name: str = "custom"
    mode: Literal["surveillance", "interception", "countermeasures"] = "surveillance"
    level: int = field(default=1, metadata={"range": (1, None)})
    # Sea area and clock
    width_km: float = field(default=100.0, metadata=Positive)
    height_km: float = field(default=50.0, metadata=Positive)
    cell_km: float = field(default=1.0, metadata=Positive)
    step_min: float = field(default=0.5, metadata=Positive)
    t_max_min: float = field(default=30.0, metadata=Positive)
    # Intelligence: the prior is a Gaussian at the datum; the true start is drawn around the datum
    datum_km: tuple[float, float] = (50.0, 25.0)
    prior_sigma_km: float = field(default=4.0, metadata=Positive)
    # 1.0 is the uniform prior: no intelligence at all (the ablation of the knowledge prior)
    prior_uniform_weight: float = field(default=1e-3, metadata={"range": (0.0, 1.0)})
    intel_error_km: float = field(default=3.0, metadata=NonNegative)  # std of true start around the datum, per axis
    # false: the belief is only the predicted prior, never updated by the sensors' looks (reports still count as
    # events); the ablation of the Bayes update of section 3.4
    belief_update: bool = True
    # true: a buoy's report updates the belief as a miss (surveillance and interception only). There a buoy's true
    # detection localizes the UUV and ends the episode, so a buoy's report in an episode that goes on is known to be
    # false, and the Bayes update given that is the miss's; false (the paper's filter): a report is weighed as
    # possibly true (pd / pfa), and a false one leaves a peak of belief at the buoy
    buoy_reports_known_false: bool = False
    reported_course_deg: float | None = None  # the intelligence's course (0 = east, 90 = north) for the belief drift
    cue_age_min: float = field(default=0.0, metadata=NonNegative)  # interception: how old the cue is
    protected_point_km: tuple[float, float] | None = None  # interception: the UUV's objective
    protect_radius_km: float = field(default=2.0, metadata=Positive)
    # Red team
    n_uavs: int = field(default=2, metadata={"range": (0, 16)})
    n_helicopters: int = field(default=1, metadata={"range": (0, 4)})
    red_start_km: tuple[float, float] = (40.0, 25.0)
    formation_spacing_km: float = field(default=4.0, metadata=NonNegative)
    d_comm_km: float = field(default=20.0, metadata=Positive)
    d_col_km: float = field(default=0.5, metadata=NonNegative)
    collision_avoidance: bool = True
    n_headings: int = field(default=8, metadata={"range": (4, 64)})
    obs_patch_cells: int = field(default=11, metadata={"range": (1, 101)})  # m of the m x m belief patch (odd)
    state_pool_cells: int = field(default=5, metadata={"range": (1, 100)})  # belief pooling for state()
    # Knowledge context appended to Table 3's observation (0 = off, the strict Table 3 row): an m_c x m_c patch of
    # the belief pooled over obs_context_block_cells blocks around the unit, the belief peak's offset and mass, and
    # the elapsed time. It tells a unit where the team's belief mass and latest contact lie beyond its own patch.
    obs_context_cells: int = field(default=5, metadata={"range": (0, 41)})  # m_c (odd), 0 = no context
    obs_context_block_cells: int = field(default=5, metadata={"range": (1, 50)})
    peak_radius_km: float = field(default=2.0, metadata=NonNegative)  # mass counted around the belief peak
    # Search-theory advice appended to the observation (off by default): the greedy team's order for the unit this
    # step, written as a continuous action [cos, sin, switch, switch]. The plan is made from the team's common
    # picture (the fused belief and every unit's position, as the greedy team's), like the fused belief itself. It
    # reads every unit's position whatever d_comm_km says: it assumes the team's positions are shared beyond d_comm,
    # as the fused belief assumes the looks are, where the neighbour columns mask units beyond it.
    obs_advice: bool = False
    advisor: AdvisorSpec = AdvisorSpec()
    # The reports' memory appended to the observation (off by default): whether a UAV (camera or MAD) has reported
    # in this episode and the time since its first report, and the same for a buoy's latest report, each over T_max.
    # A report is broadcast to the team, so this is team knowledge; the belief keeps only a blurred trace of it, and a
    # team that changes its play at a report (the plan team hands over to greedy at a UAV's first) needs it in full.
    obs_reports: bool = False
    uav: UAVSpec = UAVSpec()
    helicopter: HelicopterSpec = HelicopterSpec()
    uuv: UUVSpec = UUVSpec()
    reward: RewardSpec = RewardSpec()

    def validate(self) -> None:
        if self.name in ("", ".", "..") or "/" in self.name or "\\" in self.name or "\x00" in self.name:
            # the name becomes a run folder's name (runs/ALGO/NAME-LEVEL_sSEED): it must not lead out of it
            raise ConfigError(f"Scenario.name = {self.name!r}; allowed: a non-empty name without '/' or '\\'")
        if self.n_uavs + self.n_helicopters < 1:
            raise ConfigError("Scenario: n_uavs + n_helicopters must be at least 1")
        if self.obs_context_cells and self.obs_context_cells % 2 == 0:
            raise ConfigError(f"Scenario.obs_context_cells = {self.obs_context_cells} must be odd or 0 (the unit is at "
                              "the centre; 0 switches the context off)")
        if self.obs_patch_cells % 2 == 0:
            raise ConfigError(f"Scenario.obs_patch_cells = {self.obs_patch_cells} must be odd (the agent is at the centre)")
        for name in ("datum_km", "red_start_km", "protected_point_km"):
            p = getattr(self, name)
            if p is not None and not (0 <= p[0] <= self.width_km and 0 <= p[1] <= self.height_km):
                raise ConfigError(
                    f"Scenario.{name} = {list(p)} lies outside the sea area; allowed: x in [0, {self.width_km}], "
                    f"y in [0, {self.height_km}]"
                )
        if self.buoy_reports_known_false and self.mode == "countermeasures":
            raise ConfigError("Scenario.buoy_reports_known_false = true is for the modes where a buoy's detection ends "
                              "the episode; allowed with mode countermeasures: false")
        if self.mode == "interception" and self.protected_point_km is None:
            raise ConfigError("Scenario.protected_point_km is required when mode is 'interception'")
        adv = self.advisor
        if adv.search_buoys > self.helicopter.sonar_buoys:
            raise ConfigError(f"Scenario.advisor.search_buoys = {adv.search_buoys}; allowed: a whole number in "
                              f"[0, {self.helicopter.sonar_buoys}] (helicopter.sonar_buoys)")
        if not late_buoys_fit(adv.late_buoys, self, adv.search_buoys):
            raise ConfigError(f"Scenario.advisor.late_buoys = {list(adv.late_buoys)}; allowed: ascending minutes in "
                              f"(0, {self.t_max_min}] (t_max_min), at most {late_buoys_most(self, adv.search_buoys)}"
                              " (the buoys not laid to search)")
        self._check_sizes()
        if not self.uuv.routes or any(len(r) == 0 for r in self.uuv.routes):
            raise ConfigError("Scenario.uuv.routes must hold at least one route of at least one waypoint")
        off = [(k, x, y) for k, (x, y) in enumerate(self._route_reach())
               if not (0.0 <= x <= self.width_km and 0.0 <= y <= self.height_km)]
        if off:
            where = ", ".join(f"route {k} to ({x:.1f}, {y:.1f}) km" for k, x, y in off)
            warnings.warn(f"Scenario.uuv.routes leave the sea: from the datum at {self.uuv.speed_kmh} km/h within "
                          f"t_max_min = {self.t_max_min} the UUV gets on {where}, outside the {self.width_km} x "
                          f"{self.height_km} km sea, where the game holds it at the edge; shorten the routes or move "
                          "the datum", UserWarning, stacklevel=2)

    def _check_sizes(self) -> None:
        """ConfigError naming the field to change when the game would be too large or too slow to play (the
        ``MAX_*`` limits above), or when a derived quantity would break it: a cell larger than the sea, a step longer
        than the episode, a prior with no mass on any cell centre (its Gaussian underflows to 0 everywhere, and the
        belief to NaN). Estimates in floating point: a value near the top of a field's range gives inf, never an
        OverflowError. Runs before anything reads ``nx``, ``ny`` or ``n_steps``."""
        w, h, c, step, t_max, cue = (self.width_km, self.height_km, self.cell_km, self.step_min, self.t_max_min,
                                     self.cue_age_min)
        if c > min(w, h):
            raise ConfigError(f"Scenario.cell_km = {c:g} is larger than the {w:g} x {h:g} km sea (width_km x "
                              f"height_km); allowed: (0, {min(w, h):g}]")
        if step > t_max:
            raise ConfigError(f"Scenario.step_min = {step:g} is longer than an episode; allowed: (0, {t_max:g}] "
                              "(t_max_min)")
        cells = (w / c) * (h / c)
        if not cells <= 1.01 * MAX_CELLS or self.nx * self.ny > MAX_CELLS:
            low = math.sqrt(w * h / MAX_CELLS)
            raise ConfigError(f"Scenario.cell_km = {c:g} makes {cells:,.0f} cells of the {w:g} x {h:g} km sea "
                              f"(width_km / cell_km x height_km / cell_km); allowed: at most {MAX_CELLS:,} cells: "
                              f"cell_km in [{low:.3g}, {min(w, h):g}] here, or a smaller sea")
        span = (f"(cue_age_min + t_max_min) / step_min = ({cue:g} + {t_max:g}) / {step:g}" if cue
                else f"t_max_min / step_min = {t_max:g} / {step:g}")
        if not (cue + t_max) / step <= MAX_STEPS:
            raise ConfigError(f"Scenario.step_min = {step:g} makes {(cue + t_max) / step:,.0f} steps an episode "
                              f"({span}); allowed: at most {MAX_STEPS:,} steps: step_min in "
                              f"[{(cue + t_max) / MAX_STEPS:.3g}, {t_max:g}]")
        nx, ny, n, k0 = self.nx, self.ny, self.n_steps, round(cue / step)
        sensors = {"uav.camera.radius_km": self.uav.camera.radius_km, "uav.mad.radius_km": self.uav.mad.radius_km,
                   "helicopter.buoy.radius_km": self.helicopter.buoy.radius_km, "peak_radius_km": self.peak_radius_km}
        halves = {k: r / c for k, r in sensors.items()}  # the footprints' half-widths in cells (world.build_model)
        widest = max(halves, key=halves.get)
        pad = max(self.obs_patch_cells // 2, halves[widest]) + 1
        padded = (nx + 2 * pad) * (ny + 2 * pad)
        boxes = sum((2 * v + 1) * (2 * v + 1) for k, v in halves.items() if k != "peak_radius_km")
        # belief, spare, buoy field (float32), pheromone (float64), prior copy (float32) over the padded grid; the
        # float64 prior and its construction's temporaries over the sea; the footprints' boxes (mask, miss, detect,
        # their stack); the prediction's per-step stencils
        game_bytes = 24 * padded + 40 * nx * ny + 40 * boxes + 300 * (n + 1)
        if not game_bytes <= MAX_GAME_BYTES:
            scale = math.sqrt(game_bytes / MAX_GAME_BYTES)
            raise ConfigError(f"Scenario.cell_km = {c:g} with {widest} = {sensors[widest]:g} makes one game take "
                              f"~{game_bytes / 2**20:,.0f} MiB (a belief map padded by {pad:,.0f} cells each side, "
                              f"sensor boxes of (2 radius / cell_km + 1)^2 cells); allowed: at most "
                              f"{MAX_GAME_BYTES // 2**20} MiB: cell_km >= ~{c * scale:.3g} here, or smaller radii")
        # the prediction's sub-steps (belief.prediction_substeps): step k's per-axis variance grows with 2 k + 1 and
        # each sub-step takes at most 0.4 cell^2 of second moment
        move = self.uuv.speed_kmh * step / 60.0 / c  # cells a step
        if self.reported_course_deg is None:
            var, drift = 0.5 * move * move, 0.0
        else:
            th = math.radians(self.reported_course_deg)
            var, drift = (0.25 * move) * (0.25 * move), move * max(abs(math.cos(th)), abs(math.sin(th)))
        growth = (k0 + n + 1) * (k0 + n + 1) - k0 * k0  # sum of 2 k + 1 over the episode's steps
        substeps = (n + 1) + (var * growth + (n + 1) * (drift * drift + drift)) / 0.4
        updates = (substeps + 3 * (n + 1)) * padded
        if not updates <= MAX_CELL_UPDATES:
            t_ok = t_max * math.sqrt(MAX_CELL_UPDATES / updates) if math.isfinite(updates) else 0.0
            raise ConfigError(f"Scenario.t_max_min = {t_max:g} with uuv.speed_kmh = {self.uuv.speed_kmh:g} and "
                              f"cell_km = {c:g} makes an episode update the belief's cells ~{updates:.2g} times (the "
                              f"UUV's spread predicted over {self.uuv.speed_kmh * (cue + t_max) / 60.0 / c:,.0f} "
                              f"cells, in {substeps:,.0f} sub-steps of {padded:,.0f} cells); allowed: at most "
                              f"{MAX_CELL_UPDATES:.0e} (seconds an episode): t_max_min <= ~{t_ok:.3g} here, or "
                              "a larger cell_km or a slower uuv.speed_kmh")
        self._check_prior_mass()

    def _check_prior_mass(self) -> None:
        """ConfigError when the prior's Gaussian is 0 in floating point on every cell centre (world.build_model:
        ``furthest_on_circle_prior``, normalized by its sum): the cell centre nearest the datum must lie within
        ``PRIOR_SIGMAS`` sigmas of it (of the furthest-on circle, in interception)."""
        c, (x, y) = self.cell_km, self.datum_km
        cx = (min(max(math.floor(x / c), 0), self.nx - 1) + 0.5) * c
        cy = (min(max(math.floor(y / c), 0), self.ny - 1) + 0.5) * c
        radius = self.uuv.speed_kmh * self.cue_age_min / 60.0 if self.mode == "interception" else 0.0
        gap = max(math.hypot(cx - x, cy - y) - radius, 0.0)
        if gap > PRIOR_SIGMAS * self.prior_sigma_km:
            raise ConfigError(f"Scenario.prior_sigma_km = {self.prior_sigma_km:g} puts no prior mass on the sea: the "
                              f"cell centre nearest the datum (datum_km = {list(self.datum_km)}, cell_km = {c:g}) is "
                              f"{gap:.3g} km from it, {gap / self.prior_sigma_km:.3g} sigmas, where the Gaussian is 0 "
                              f"in floating point; allowed: prior_sigma_km >= {gap / PRIOR_SIGMAS:.3g} here, or a "
                              "datum nearer a cell centre")

    def _route_reach(self) -> list[tuple[float, float]]:
        """Where the UUV gets to on each route, in km, starting at the datum and cruising for T_max (the routes'
        waypoints are offsets from the start; the intelligence error and evasion are left out)."""
        out = []
        for route in self.uuv.routes:
            x, y = self.datum_km
            budget = self.uuv.speed_kmh * self.t_max_min / 60.0
            for dx, dy in route:
                tx, ty = self.datum_km[0] + dx, self.datum_km[1] + dy
                leg = math.hypot(tx - x, ty - y)
                if leg >= budget:
                    x, y = (x + (tx - x) * budget / leg, y + (ty - y) * budget / leg) if leg > 0 else (x, y)
                    break
                x, y, budget = tx, ty, budget - leg
            out.append((x, y))
        return out

    # Derived quantities (cheap, so not stored)
    @property
    def nx(self) -> int:
        return max(1, round(self.width_km / self.cell_km))

    @property
    def ny(self) -> int:
        return max(1, round(self.height_km / self.cell_km))

    @property
    def n_steps(self) -> int:
        """Steps in T_max (the truncation horizon)."""
        return max(1, math.ceil(self.t_max_min / self.step_min - 1e-9))

    @property
    def agents(self) -> list[str]:
        return [f"uav_{i}" for i in range(self.n_uavs)] + [f"helicopter_{i}" for i in range(self.n_helicopters)]


def available_scenarios() -> list[str]:
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yml"))


def _levels(levels, path: Path) -> dict[int, dict]:
    """A scenario file's ``levels``: {level number: field overrides}, the numbers as integers (YAML may give "2")."""
    what = f"{path}: 'levels' must map level numbers (1, 2, ...) to mappings of Scenario fields"
    if not isinstance(levels, dict):
        raise ConfigError(f"{what}, got {levels!r}")
    out = {}
    for k, v in levels.items():
        number = int(k) if isinstance(k, str) and k.strip().isdigit() else k
        if isinstance(number, bool) or not isinstance(number, int) or number < 1:
            raise ConfigError(f"{what}; got the level {k!r}")
        if v is not None and not isinstance(v, dict):
            raise ConfigError(f"{what}; level {k} holds {v!r}")
        out[number] = v or {}
    return out


def _shipped_or_path(name: str, where: Path) -> Path:
    """A scenario file by shipped name, or by a path (relative to the file ``where`` that names it)."""
    if name.endswith((".yml", ".yaml")):
        path = (where.parent / name) if not Path(name).is_absolute() else Path(name)
        if not path.exists():
            raise ConfigError(f"{where}: base {name!r} does not exist")
        return path
    path = SCENARIO_DIR / f"{name}.yml"
    if not path.exists():
        raise ConfigError(f"{where}: base {name!r} is not a shipped scenario; allowed: "
                          f"{', '.join(available_scenarios())}, or a path to a YAML file")
    return path


def _scenario_file(path: Path, seen: tuple[Path, ...] = ()) -> tuple[dict, dict[int, dict]]:
    """A scenario file's fields and levels, with its ``base`` resolved: ``base: surveillance`` starts from that
    scenario (its fields and its levels; the file's own fields merge over them, its own ``levels`` over the base's),
    ``base: {scenario: surveillance, level: 2}`` from that scenario at that level (its levels dropped)."""
    data = read_yaml(path, "a scenario: a mapping of Scenario fields (and 'levels', 'base')")
    levels = _levels(data.pop("levels", None) or {}, path)
    base = data.pop("base", None)
    if base is not None:
        spec = {"scenario": base} if isinstance(base, str) else base
        if not isinstance(spec, dict) or set(spec) - {"scenario", "level"} or not isinstance(spec.get("scenario"), str):
            raise ConfigError(f"{path}: base = {_short(base)}; allowed: a shipped scenario name or a YAML path, or "
                              "{scenario: NAME, level: N}")
        base_path = _shipped_or_path(spec["scenario"], path)
        if base_path.resolve() in seen:
            raise ConfigError(f"{path}: base {spec['scenario']!r} leads back to itself")
        base_data, base_levels = _scenario_file(base_path, seen + (path.resolve(),))
        base_data.pop("name", None)  # the file's own name (or its stem) names it
        if "level" in spec:
            at = spec["level"]
            if isinstance(at, bool) or not isinstance(at, int) or (base_levels and at not in base_levels):
                raise ConfigError(f"{path}: base level = {_short(at)}; allowed: {sorted(base_levels) or [1]}")
            base_data, base_levels = merge(base_data, base_levels.get(at, {})), {}
        data = merge(base_data, data)
        levels = {k: merge(base_levels.get(k, {}), levels.get(k, {})) for k in sorted(set(base_levels) | set(levels))}
    data.setdefault("name", path.stem)
    return data, levels


def _short(value, limit: int = 80) -> str:
    return short(value, limit)


def load_scenario(scenario: str | Path | Scenario = "surveillance", level: int = 1, **overrides) -> Scenario:
    """Load a shipped scenario by name (``surveillance``, ``interception``, ``countermeasures``) or a YAML by path.

    :param scenario: a name from :func:`available_scenarios`, a path to a YAML file, or a ready :class:`Scenario`
    :param level: difficulty level; the file's ``levels`` mapping says what each changes
    :param overrides: Scenario fields to replace, validated like the YAML; nested specs take dicts
        (``uav={"speed_kmh": 200}``) that merge into the level's values
    """
    path = None  # the file read, if any: its own values' errors name it
    if isinstance(scenario, Scenario):
        base = dataclasses.asdict(scenario)
        base.pop("level")
        data, levels = base, {}
    else:
        text = str(scenario)
        path = Path(text)
        if text.endswith((".yml", ".yaml")) or path.exists():
            if not path.exists():
                raise ConfigError(f"scenario file {text!r} does not exist")
        else:
            path = SCENARIO_DIR / f"{text}.yml"
            if not path.exists():
                raise ConfigError(
                    f"unknown scenario {text!r}; allowed: {', '.join(available_scenarios())}, or a path to a YAML file"
                )
        data, levels = _scenario_file(path)
    if not isinstance(level, int) or isinstance(level, bool):
        raise ConfigError(f"level must be an integer, got {level!r}")
    if levels:
        if level not in levels:
            raise ConfigError(f"level {level} is not defined for scenario {data.get('name')!r}; allowed: "
                              f"{sorted(levels)}")
        data = merge(data, levels[level])
    elif level != 1 and not isinstance(scenario, Scenario):
        raise ConfigError(f"scenario {data.get('name')!r} defines no levels; allowed: [1]")
    data["level"] = level
    if path is not None:
        try:
            sc = from_dict(Scenario, data, "Scenario")
        except ConfigError as err:
            raise ConfigError(f"{path}: {err}") from None
        if not overrides:
            return sc
    return from_dict(Scenario, merge(data, overrides), "Scenario")
