"""The plan team: a search plan fixed before the episode, then greedy (not in the paper; a search-theory baseline).

Until the first report nothing the Red team sees changes with the episode: every look misses, so the common picture
(the belief after those misses, the units' positions) follows one path, the same in every episode. The best team
for that part of the episode is therefore an open-loop plan, one list of headings per UAV and the cells of the
helicopter's search buoys, that can be found offline (``python -m uavsearch.experiments.openloop``) and played at
no cost. False alarms are the exception: a report, true or false, ends the plan, and from then on the greedy team
plays (with as many search buoys as the plan lays, so that it lays no more than the plan's), or with
``after: rollout`` the rollout planner on that greedy team (:mod:`uavsearch.teams.rollout`, about 1 s an episode
where the plan costs what greedy costs). A buoy's report does not end the plan where success is a localization
(surveillance, interception): a buoy's true detection would have ended the episode, so a report seen while it goes
on is false.

A plan file (YAML, :func:`load_plan`) holds the scenario it was made for, ``headings`` (one list of heading indices
per UAV, one per step, up to T_max), ``buoys`` (search buoys' points, km, in the order the first helicopter lays
them) and, for the record, how it was made. :func:`rehearse` flies a plan on a copy of a fresh game in which every
look misses: the path the team follows in every episode until its first report.

Measured on 1,000 tuning episodes of surveillance level 1: see docs/results.md ("an open-loop plan").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from uavsearch.config import ConfigError, read_yaml
from uavsearch.game import belief, world
from uavsearch.game.motion import heading_towards
from uavsearch.envs.parallel import team_picture
from uavsearch.teams.base import Team
from uavsearch.teams.greedy import GreedyTeam

PLANS = Path(__file__).parent / "plans"  # shipped plans, <scenario>-<level>.yml
AFTER = ("greedy", "rollout")  # who plays after the first report
# The plan the team plays where no path is given: the best shipped for that scenario and level (README, Results;
# docs/results.md). Elsewhere <scenario>-<level>.yml. Until 2026-12-25 it was <scenario>-<level>.yml everywhere:
# an older command with no path meant path=surveillance-1 (or interception-1).
DEFAULT_PLANS = {("surveillance", 1): "surveillance-1-beam", ("interception", 1): "interception-1-deadline"}
# The parameters a plan file's made_by.played_with may set (how it was searched to be played), and what the team
# plays where neither the caller nor the file sets them.
PLAYED_WITH = {"helicopter_waits": "centre", "buoy_drop": "peak", "late_buoys": (), "resume_after": 0,
               "resume_mass": 1.0, "resume_radius_km": 3.0}


def shipped_plans() -> str:
    """The names of the shipped plans (``path=NAME``), comma separated; ``none`` if there are none."""
    return ", ".join(sorted(p.stem for p in PLANS.glob("*.yml"))) or "none"


@dataclass
class SearchPlan:
    """An open-loop search plan for one scenario and level (see the module's docstring).

    :param headings: (n_uavs, steps) int, each UAV's heading index at each step (the MAD is on throughout)
    :param buoys: [(x, y)] km, the search buoys the first helicopter lays, in order
    :param made_by: how the plan was made (free form, for the record)
    """

    scenario: str
    level: int
    headings: np.ndarray
    buoys: list
    made_by: dict = field(default_factory=dict)

    def to_yaml(self) -> dict:
        return {"scenario": self.scenario, "level": int(self.level), "headings": self.headings.tolist(),
                # in full: where the helicopter drops a buoy (within a step of its point) can turn on the last digits
                "buoys": [[float(x), float(y)] for x, y in self.buoys], "made_by": self.made_by}


def check_plan(plan: SearchPlan, sc, where: str = "plan") -> SearchPlan:
    """``plan`` for scenario ``sc``, or a ValueError naming the field and what is allowed."""
    if plan.scenario != sc.name or int(plan.level) != int(sc.level):
        raise ValueError(f"{where}: made for {plan.scenario} level {plan.level}, not {sc.name} level {sc.level}; "
                         f"make one for this scenario with python -m uavsearch.experiments.openloop")
    h = np.asarray(plan.headings)
    if h.ndim != 2 or h.shape[0] != sc.n_uavs or not 1 <= h.shape[1] <= sc.n_steps:
        raise ValueError(f"{where}: headings must be {sc.n_uavs} lists (one per UAV) of 1 to {sc.n_steps} heading "
                         f"indices (one per step), got shape {h.shape}")
    if not np.issubdtype(h.dtype, np.integer) or h.min() < 0 or h.max() >= sc.n_headings:
        raise ValueError(f"{where}: headings must be whole numbers in [0, {sc.n_headings - 1}]")
    b = sc.helicopter.sonar_buoys if sc.n_helicopters else 0
    pts = list(plan.buoys)
    if len(pts) > b or any(len(p) != 2 or not all(isinstance(v, (int, float)) and 0.0 <= v <= lim
                                                  for v, lim in zip(p, (sc.width_km, sc.height_km))) for p in pts):
        raise ValueError(f"{where}: buoys must be at most {b} points [x, y] km inside the {sc.width_km:g} x "
                         f"{sc.height_km:g} km sea area")
    plan.headings = h.astype(np.int64)
    plan.buoys = [(float(x), float(y)) for x, y in pts]
    return plan


def load_plan(path: str | Path, sc) -> SearchPlan:
    """A plan file (YAML) checked against scenario ``sc``: ValueError naming the file and the field otherwise."""
    try:
        raw = read_yaml(path, "a search plan (scenario, level, headings, buoys)")
    except (ConfigError, OSError) as err:
        raise ValueError(f"plan path: {err}") from None
    if not {"scenario", "level", "headings"} <= set(raw):
        raise ValueError(f"{path}: a plan file needs the keys scenario, level, headings (and buoys)")
    if unknown := sorted(set(raw) - {"scenario", "level", "headings", "buoys", "made_by"}):
        raise ValueError(f"{path}: unknown key(s) {unknown}; allowed: scenario, level, headings, buoys, made_by")
    try:
        headings = np.asarray(raw["headings"])
    except ValueError:
        raise ValueError(f"{path}: headings must be one list of heading indices per UAV, all of one length") from None
    plan = SearchPlan(str(raw["scenario"]), raw["level"], headings, list(raw.get("buoys") or []),
                      dict(raw.get("made_by") or {}))
    played = plan.made_by.get("played_with") or {}
    if not isinstance(played, dict) or (unknown := sorted(set(played) - set(PLAYED_WITH))):
        raise ValueError(f"{path}: made_by.played_with must be a mapping of the plan team's parameters "
                         f"{', '.join(PLAYED_WITH)}; got {played!r}")
    return check_plan(plan, sc, str(path))


def played_with(plan: SearchPlan, **given) -> dict:
    """The plan team's :data:`PLAYED_WITH` parameters: each one ``given`` (not None), else the plan file's
    ``made_by.played_with``, else the team's default."""
    from_file = plan.made_by.get("played_with") or {}
    return {k: given[k] if given.get(k) is not None else from_file.get(k, default) for k, default in PLAYED_WITH.items()}


def helicopter_order(sc, x: float, y: float, point: tuple[float, float]) -> tuple[int, list[bool]]:
    """The helicopter's order towards a search buoy's point: its heading, and deploy once within a step of it."""
    step_km = sc.helicopter.speed_kmh * sc.step_min / 60.0
    drop = math.hypot(point[0] - x, point[1] - y) <= max(step_km, sc.cell_km)
    return heading_towards(point[0] - x, point[1] - y, sc.n_headings), [False, drop]


@dataclass
class Rehearsal:
    """A plan flown on a fresh game in which every look misses (the team's path until its first report).

    :param uav_cells: (steps, n_uavs, 2) int, each UAV's cell after each step's move (where it looks)
    :param red_xy: (steps, n_units, 2) km, every Red unit after each step's move
    :param buoy_cells: per step, (k, 2) int, the cells of the buoys deployed by then (they look that step)
    :param headings, buoys: the headings flown and the buoys laid (a plan of the rehearsed team's path)
    """

    uav_cells: np.ndarray
    red_xy: np.ndarray
    buoy_cells: list
    headings: np.ndarray | None = None  # (n_uavs, steps): the headings flown
    buoys: list = field(default_factory=list)  # [(x, y)] km: the buoys laid, in order


def rehearse(m: world.Model, team: Team, steps: int | None = None, game: world.Game | None = None) -> Rehearsal:
    """Play ``team`` on a fresh game of ``m`` in which every look misses, for ``steps`` steps (default T_max): the
    path it follows in every episode until its first report. The team is reset before and after. The headings it
    flew are kept as ``.headings`` (n_uavs, steps) and the points of the buoys laid as ``.buoys``. ``game``: the
    game to play, a known copy (``rollout.known_copy``) that the team's env holds, for a team that reads its env's
    game (the rollout planner); default a fresh one."""
    from uavsearch.teams.rollout import _NO_REPORTS, known_copy

    nu, steps = m.n_uavs, m.n_steps if steps is None else steps
    # the truth drawn here is replaced, not read
    g = known_copy(m, world.new_game(m, np.random.default_rng(0))) if game is None else game
    uav, red, buoys, heads = np.empty((steps, nu, 2), np.int64), np.empty((steps, m.n_units, 2)), [], []
    team.reset()
    for t in range(steps):
        orders = team.plan(team_picture(m, g))
        heads.append([o[0] for o in orders[:nu]])
        orders = [(o[0], [True]) for o in orders[:nu]] + list(orders[nu:])  # a plan flies with the MAD on
        world.advance(m, g, world.order_array(orders), _NO_REPORTS)
        uav[t] = g.cells[:nu]
        red[t] = g.units[:, :2]
        buoys.append(np.array([b.cell for b in g.buoys], np.int64).reshape(-1, 2))
    team.reset()
    return Rehearsal(uav, red, buoys, np.array(heads, np.int64).reshape(steps, nu).T.copy(),
                     [(b.x, b.y) for b in g.buoys])


class PlanTeam(Team):
    """Play a search plan until the first report, then the greedy team (see the module's docstring).

    :param path: the plan file (YAML) made for this scenario and level, or the name of a shipped plan
        (``uavsearch/teams/plans/<name>.yml``: ``surveillance-1-4buoys``, ``surveillance-1-4buoys-late`` and
        ``surveillance-1-beam``, the last two searched with ``uav`` + ``cover`` + ``late_buoys`` [26, 28];
        ``interception-1-deadline``, searched to the protected point and played with ``resume_after`` 1); empty:
        the best plan shipped for it (:data:`DEFAULT_PLANS`: ``surveillance-1-beam`` on surveillance level 1,
        ``interception-1-deadline`` on interception level 1; elsewhere ``<scenario>-<level>.yml``). The
        parameters below that are not given (None) are the plan file's ``made_by.played_with`` (how it was
        searched to be played: ``uav``, ``cover`` and late buoys at 26 and 28 min for the beam plan), else
        :data:`PLAYED_WITH`'s defaults (``centre``, ``peak``, none, 0, 1.0, 3.0)
    :param claim_radius_km, mad_mass: the greedy team's (see :class:`GreedyTeam`); its ``search_buoys`` is the
        number of the plan's buoys
    :param after: who plays after the first report: ``greedy``, or ``rollout`` (the rollout planner on that
        greedy team, with ``horizon`` steps; its other parameters its defaults)
    :param horizon: the rollout planner's horizon (steps), with ``after: rollout``
    :param helicopter_waits: where the helicopter waits once its search buoys are laid, the greedy team's
        (``centre`` of the belief's mass, or by the ``uav`` nearest it); ``buoy_drop`` where it drops a
        localization buoy (``peak``, or where it lands over the most belief: ``cover``); ``late_buoys`` the
        minutes at which one more of the buoys it keeps for a contact becomes a search buoy (greedy's, after the
        plan's buoys)
    :param resume_after: steps (0: never). After a report the team behind the plan plays; once ``resume_after``
        steps have passed without another report (a contact that was not confirmed: most are false alarms, whose
        handover to greedy for the rest of the episode is where the interception plan loses most), the team goes
        back to its plan, rejoining its path as below, provided the belief holds less than ``resume_mass`` within
        ``resume_radius_km`` of that report (1.0: whatever it holds). The belief tells the two apart: after a true
        contact it stays on the report (surveillance level 1: median 0.85 within 3 km six steps on), after a false
        one the misses drain it (median 0.07); resuming on a true contact abandons it. A new report hands over again

    Off the plan's path (a learner's state that a teacher labels), each UAV heads for the first point of its planned
    path it can still reach in time, so that it rejoins the plan.
    """

    name = "plan"

    def __init__(self, env, seed=None, path: str = "", claim_radius_km: float | None = None, mad_mass: float = 1e-3,
                 after: str = "greedy", horizon: int = 40, helicopter_waits: str | None = None,
                 buoy_drop: str | None = None, late_buoys: tuple[float, ...] | None = None,
                 resume_after: int | None = None, resume_mass: float | None = None,
                 resume_radius_km: float | None = None):
        sc = (env.unwrapped if hasattr(env, "unwrapped") else env).scenario
        if not isinstance(path, str):
            raise ValueError(f"plan path must be a plan file (YAML), got {path!r}")
        if after not in AFTER:
            raise ValueError(f"plan after must be one of: {', '.join(AFTER)}; got {after!r}")
        if path and not path.endswith((".yml", ".yaml")):  # a shipped plan by name
            if not (PLANS / f"{path}.yml").is_file():
                raise ValueError(f"plan path: {path!r} is neither a plan file (.yml) nor a shipped plan; shipped: "
                                 f"{shipped_plans()}")
            path = str(PLANS / f"{path}.yml")
        if not path:  # the best plan shipped for this scenario, if there is one
            shipped = PLANS / f"{DEFAULT_PLANS.get((sc.name, int(sc.level)), f'{sc.name}-{sc.level}')}.yml"
            if not shipped.is_file():
                raise ValueError(f"plan path: no plan ships for {sc.name} level {sc.level} (shipped: "
                                 f"{shipped_plans()}); make one with python -m uavsearch.experiments.openloop and pass path=FILE")
            path = str(shipped)
        plan = load_plan(path, sc)
        p = played_with(plan, helicopter_waits=helicopter_waits, buoy_drop=buoy_drop, late_buoys=late_buoys,
                        resume_after=resume_after, resume_mass=resume_mass, resume_radius_km=resume_radius_km)
        if isinstance(p["resume_after"], bool) or not isinstance(p["resume_after"], int) or p["resume_after"] < 0:
            raise ValueError(f"plan resume_after must be a whole number of steps >= 0 (0: never), got "
                             f"{p['resume_after']!r}")
        for name, hi in (("resume_mass", 1.0), ("resume_radius_km", math.inf)):
            if isinstance(v := p[name], bool) or not isinstance(v, (int, float)) or not 0.0 < v <= hi:
                raise ValueError(f"plan {name} must be a number in (0, {hi:g}], got {v!r}")
        self._setup(env, seed, plan, after, horizon, (p["resume_after"], p["resume_mass"], p["resume_radius_km"]),
                    claim_radius_km=claim_radius_km, mad_mass=mad_mass, helicopter_waits=p["helicopter_waits"],
                    buoy_drop=p["buoy_drop"], late_buoys=tuple(p["late_buoys"]))

    @classmethod
    def from_plan(cls, env, plan: SearchPlan, seed=None, after: str = "greedy", horizon: int = 40,
                  resume: tuple = (0, 1.0, 3.0), **greedy_kw) -> PlanTeam:
        """The team of a plan held in memory (checked against ``env``'s scenario); ``greedy_kw``: the greedy
        team's ``claim_radius_km``, ``mad_mass``, ``helicopter_waits``, ``buoy_drop``, ``late_buoys``, as for the
        constructor; ``resume``: its (``resume_after``, ``resume_mass``, ``resume_radius_km``)."""
        team = cls.__new__(cls)
        team._setup(env, seed, check_plan(plan, (env.unwrapped if hasattr(env, "unwrapped") else env).scenario),
                    after, horizon, resume, **greedy_kw)
        return team

    def _setup(self, env, seed, plan: SearchPlan, after: str = "greedy", horizon: int = 40,
               resume: tuple = (0, 1.0, 3.0), **greedy_kw) -> None:
        self.plan_ = plan
        self.resume_after, self.resume_mass, radius_km = int(resume[0]), float(resume[1]), float(resume[2])
        greedy_kw["search_buoys"] = len(plan.buoys)
        if after == "rollout":  # the planner's base is the greedy team that keeps the helicopter's memory
            from uavsearch.teams.rollout import RolloutTeam

            self.after = RolloutTeam(env, seed, horizon=horizon, **greedy_kw)
            self.greedy = self.after.base
        else:
            self.greedy = GreedyTeam(env, **greedy_kw)
            self.after = self.greedy
        sc = self.greedy.env.scenario
        self.start = np.array(world.formation(sc)[:sc.n_uavs])
        self.step_km = sc.uav.speed_kmh * sc.step_min / 60.0
        self.track = None  # (steps, n_uavs, 2) km: the planned path, after each step's move
        Team.__init__(self, env, seed)
        self.rehearsal = rehearse(self.env.model, self, plan.headings.shape[1])
        self.track = self.rehearsal.red_xy[:, :sc.n_uavs]
        self._cx, self._cy = belief.cell_centres(self.env.model.nx, self.env.model.ny, sc.cell_km)
        self._r2 = radius_km ** 2

    def reset(self) -> None:
        self.after.reset()  # and its base, greedy
        self.handed_over = False
        self.last_report_t, self.last_report_xy = -1, (0.0, 0.0)  # the latest report that handed over
        self.next_buoy = 0

    def _near_report(self, belief_map: np.ndarray) -> float:
        """The belief's mass on the cells whose centres lie within ``resume_radius_km`` of the latest report."""
        if self.resume_mass >= 1.0:
            return 0.0  # any mass will do: not worth the sum
        x, y = self.last_report_xy
        return float(belief_map[(self._cx - x) ** 2 + (self._cy - y) ** 2 <= self._r2].sum())

    def plan(self, pic) -> list:
        sc = self.env.scenario
        # Where a buoy's true detection ends the mission (success is a localization), a buoy's report in an episode
        # that goes on is a false alarm, whatever the belief makes of it: the plan holds.
        known_false = ("buoy",) if sc.mode != "countermeasures" else ()
        t = int(round(pic.t_min / sc.step_min))
        reported = [r for r in pic.reports if r[0] not in known_false]
        if reported:
            self.handed_over, self.last_report_t, self.last_report_xy = True, t, reported[-1][2:4]
        elif self.handed_over and self.resume_after and t - self.last_report_t >= self.resume_after \
                and self._near_report(pic.belief) < self.resume_mass:
            self.handed_over = False  # no report since, and the belief has left the report: back to the plan's path
        h = self.plan_.headings
        if self.handed_over or t >= h.shape[1]:
            return self.after.plan(pic)
        orders = self.greedy.plan(pic)  # every step, so that the helicopter's memory is greedy's
        for k in range(sc.n_uavs):
            x, y = pic.red_pos[k].tolist()
            px, py = (x, y) if self.track is None else self.track[t - 1, k] if t else self.start[k]
            if math.hypot(px - x, py - y) <= 1e-6:  # on the path (or rehearsing it): the planned heading
                orders[k] = (int(h[k, t]), [True])
                continue
            for j in range(t, h.shape[1]):  # the first planned point reachable by then
                tx, ty = self.track[j, k]
                if math.hypot(tx - x, ty - y) <= (j - t + 1) * self.step_km + 1e-9:
                    break
            orders[k] = (heading_towards(tx - x, ty - y, sc.n_headings), [True])
        nu = sc.n_uavs
        if sc.n_helicopters and self.next_buoy < len(self.plan_.buoys):
            laid = sc.helicopter.sonar_buoys - int(pic.buoys_left[0])
            self.next_buoy = max(self.next_buoy, laid)
            if self.next_buoy < len(self.plan_.buoys):
                x, y = pic.red_pos[nu].tolist()
                orders[nu] = helicopter_order(sc, x, y, self.plan_.buoys[self.next_buoy])
        return orders
