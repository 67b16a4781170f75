"""Run teams on a scenario and make the paper's table (Table 8): detection success rate and completion time.

Columns: algorithm, scenario, level, seeds, episodes, detection_rate, detection_rate_ci95, completion_min_mean,
completion_min_ci95, neutralization_rate, neutralization_rate_ci95. Rates are fractions in [0, 1]; detection_rate
is the fraction of episodes whose mode goal is met within T_max (localized; neutralized in countermeasures);
completion_min is over successful episodes; ci95 is the half-width of a 95% interval (Wilson for rates, Student t
for times).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uavsearch.parallel import SearchParallelEnv
from uavsearch.stats import t_halfwidth, wilson_halfwidth

COLUMNS = ["algorithm", "scenario", "level", "seeds", "episodes", "detection_rate", "detection_rate_ci95",
           "completion_min_mean", "completion_min_ci95", "neutralization_rate", "neutralization_rate_ci95"]


@dataclass
class Episode:
    seed: int
    success: bool
    detected: bool
    localized: bool
    neutralized: bool
    completion_min: float
    first_detection_min: float
    team_return: float
    steps: int


class TrainedTeam:
    """A trained SB3 model acting for the whole team, each agent from its own local observation only (the actor is
    applied row by row: decentralized execution). The env must have ``shared_spaces=True`` and continuous actions,
    as in training.

    :param model: a loaded SB3 algorithm (SAC, MADSAC, MADDPG ...)
    :param env: the parallel env it acts in
    """

    def __init__(self, model, env: SearchParallelEnv):
        self.model, self.env = model, env
        # MAPPO's rows carry the state for its value function; its actor reads only the own observation in front
        self._pad = getattr(model.policy, "pad", None)
        want, got = model.observation_space.shape, env.observation_space(env.possible_agents[0]).shape
        if self._pad is not None:
            want = (model.policy.actor_obs_dim,)
        if want != got:
            raise ValueError(f"the model was trained on observations of shape {want}, but this scenario gives {got}: "
                             f"evaluate it on the scenario it was trained on (same force and patch size)")

    def predict(self, observation: dict, state=None, episode_start=None, deterministic: bool = True):
        agents = self.env.possible_agents
        rows = np.stack([observation[a] for a in agents])
        if self._pad is not None:
            rows = self._pad(rows)
        actions, _ = self.model.predict(rows, deterministic=deterministic)
        return {a: actions[k] for k, a in enumerate(agents)}, None


def find_runs(paths) -> list[Path]:
    """Run folders (holding ``model.zip`` and ``config.yml``) at or below each path, sorted."""
    out = []
    for p in map(Path, paths):
        if (p / "model.zip").exists():
            out.append(p)
        elif p.is_dir():
            out += sorted(q.parent for q in p.rglob("model.zip") if (q.parent / "config.yml").exists())
        else:
            raise FileNotFoundError(f"--runs {str(p)!r}: not a run folder (no model.zip there or below)")
    if not out:
        raise FileNotFoundError(f"--runs {[str(p) for p in paths]}: no run folder (model.zip + config.yml) found")
    return out


def load_run(run_dir: Path, device: str = "cpu"):
    """(algorithm name, seed, model) of a run folder written by ``train.py``."""
    import yaml

    from uavsearch.algos import ALGOS

    with open(run_dir / "config.yml") as fh:
        cfg = yaml.safe_load(fh)
    algo = cfg["algo"]
    if algo not in ALGOS:
        raise ValueError(f"{run_dir}: unknown algorithm {algo!r} in config.yml; allowed: {', '.join(ALGOS)}")
    return algo, int(cfg["seed"]), ALGOS[algo].load(run_dir / "model.zip", device=device)


def observation_overrides(run_dir: Path) -> dict:
    """The scenario fields of a run's training that shape the observation (``scenario.OBSERVATION_FIELDS``, as
    resolved in its ``config.yml``): the run is evaluated with these on the evaluation scenario, whose other fields
    (force, UUV, levels ...) stay as asked."""
    import yaml

    from uavsearch.scenario import OBSERVATION_FIELDS

    with open(run_dir / "config.yml") as fh:
        trained = (yaml.safe_load(fh) or {}).get("scenario") or {}
    return {k: trained[k] for k in OBSERVATION_FIELDS if k in trained}


def scenario_for_run(run_dir: Path, scenario, level: int):
    """``scenario`` (a name, YAML path or Scenario) at ``level``, with the observation fields the run trained on
    (:func:`observation_overrides`): the game a trained policy is evaluated on."""
    from uavsearch.scenario import load_scenario

    return load_scenario(scenario, level, **observation_overrides(run_dir))


def trained_scenario(run_dir: Path):
    """The run's own scenario as it trained on it (every field of its ``config.yml``, reward weights included)."""
    import yaml

    from uavsearch.scenario import load_scenario

    with open(run_dir / "config.yml") as fh:
        trained = dict((yaml.safe_load(fh) or {})["scenario"])
    name, level = trained.pop("name"), int(trained.pop("level"))
    trained.pop("mode", None)  # the shipped scenario's name fixes it
    return load_scenario(name, level, **trained)


def run_episode(env: SearchParallelEnv, policy, seed: int) -> Episode:
    """One episode with ``policy.predict(obs, episode_start=...) -> (actions, state)``; the env is reset with
    ``seed``."""
    obs, infos = env.reset(seed=seed)
    start = True
    total, steps = 0.0, 0
    info = next(iter(infos.values()))
    while env.agents:
        actions, _ = policy.predict(obs, episode_start=np.array([start]), deterministic=True)
        start = False
        obs, rewards, _, _, infos = env.step(actions)
        total += sum(rewards.values())
        steps += 1
        info = next(iter(infos.values()))
    def minutes(v) -> float:
        return math.nan if v is None else float(v)

    return Episode(seed, bool(info["success"]), bool(info["detected"]), bool(info["localized"]),
                   bool(info["neutralized"]), minutes(info["completion_min"]), minutes(info["first_detection_min"]),
                   total, steps)


def evaluate(make_env: Callable[[], SearchParallelEnv], make_policy: Callable, episodes: int, seed: int,
             progress=None) -> list[Episode]:
    """``episodes`` episodes with seeds ``seed, seed + 1, ...``; ``make_policy(env, seed)`` builds the policy."""
    env = make_env()
    policy = make_policy(env, seed)
    out = []
    for k in range(episodes):
        out.append(run_episode(env, policy, seed + k))
        if progress is not None:
            progress.update(1)
    env.close()
    return out


def summarize(algorithm: str, scenario: str, level: int, runs: dict[int, list[Episode]]) -> dict:
    """One table row from the episodes of each seed (``runs``: seed -> episodes); seeds are pooled."""
    eps = [e for v in runs.values() for e in v]
    n = len(eps)
    succ = sum(e.success for e in eps)
    neut = sum(e.neutralized for e in eps)
    times = [e.completion_min for e in eps if e.success and not math.isnan(e.completion_min)]
    return {
        "algorithm": algorithm, "scenario": scenario, "level": level, "seeds": len(runs), "episodes": n,
        "detection_rate": succ / n if n else math.nan, "detection_rate_ci95": wilson_halfwidth(succ, n),
        "completion_min_mean": float(np.mean(times)) if times else math.nan,
        "completion_min_ci95": t_halfwidth(times),
        "neutralization_rate": neut / n if n else math.nan, "neutralization_rate_ci95": wilson_halfwidth(neut, n),
    }


SEED_COLUMNS = ["algorithm", "seed", "run", "episodes", "detection_rate", "detection_rate_ci95", "completion_min_mean"]


def seed_rows(algorithm: str, runs: dict) -> list[dict]:
    """One row per trained run (``runs``: (seed, run folder) -> episodes) with its Wilson half-width, then, for two
    runs or more, a row ``seed = "mean"`` whose rate is the mean of the runs' rates and whose half-width is Student t over the runs: the
    spread between seeds that the pooled Wilson interval of :func:`summarize` leaves out."""
    rows = []
    for (seed, run), eps in runs.items():
        times = [e.completion_min for e in eps if e.success and not math.isnan(e.completion_min)]
        succ = sum(e.success for e in eps)
        rows.append({"algorithm": algorithm, "seed": seed, "run": run, "episodes": len(eps),
                     "detection_rate": succ / len(eps), "detection_rate_ci95": wilson_halfwidth(succ, len(eps)),
                     "completion_min_mean": float(np.mean(times)) if times else math.nan})
    if len(rows) < 2:  # one seed: no spread to report
        return rows
    rates = [r["detection_rate"] for r in rows]
    times = [r["completion_min_mean"] for r in rows if not math.isnan(r["completion_min_mean"])]
    rows.append({"algorithm": algorithm, "seed": "mean", "run": "t interval over the seeds' rates",
                 "episodes": sum(r["episodes"] for r in rows), "detection_rate": float(np.mean(rates)),
                 "detection_rate_ci95": t_halfwidth(rates),
                 "completion_min_mean": float(np.mean(times)) if times else math.nan})
    return rows


def _fmt(v) -> str:
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.4f}"
    return str(v)


def write_table(rows: list[dict], out_dir: str | Path, columns: list[str] = COLUMNS,
                stem: str = "table") -> tuple[Path, Path]:
    """Write ``<stem>.csv`` and ``<stem>.md`` (``columns`` of ``rows``) into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    csv_path, md_path = out / f"{stem}.csv", out / f"{stem}.md"
    with open(csv_path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=columns)
        w.writeheader()
        for r in rows:
            w.writerow({k: _fmt(r[k]) for k in columns})
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(_fmt(r[k]) for k in columns) + " |" for r in rows]
    md_path.write_text("\n".join(lines) + "\n")
    return csv_path, md_path


def format_summary(rows: list[dict]) -> str:
    """A short human-readable form of the table (percent and minutes with their 95% half-widths)."""
    out = []
    for r in rows:
        out.append(f"{r['algorithm']:>8}: success {100 * r['detection_rate']:5.1f}% +- {100 * r['detection_rate_ci95']:4.1f}"
                   f" | completion {r['completion_min_mean']:5.2f} +- {r['completion_min_ci95']:4.2f} min"
                   f" | neutralized {100 * r['neutralization_rate']:5.1f}% ({r['episodes']} episodes, {r['seeds']} seeds)")
    return "\n".join(out)
