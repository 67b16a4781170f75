"""Expert iteration over a plan (issue 34): a search improves the plan a student copies, a new student learns the
improved plan, and the loop repeats while a round gains. The one-command form of what made
``models/mappo-beam-advised`` (docs/rollout.md, "The student of the beam's plan").

Iteration k, from plan_k (a plan file; plan_0 the recipe's ``start_plan``) and student_k (a run folder; student_0
the recipe's ``start_student``, a student of plan_0):

1. **search** (the operator): beam passes over each UAV's whole path from plan_k
   (:func:`uavsearch.experiments.beam.improve`; ``fresh`` plans iteration 0 from nothing but plan_0's buoys), then
   openloop's local polish (:func:`uavsearch.experiments.openloop.optimize`, evasion exact), each scored on the
   search's particles and on held-out ones -> ``iter_<k>/plan.yml``.
2. **play** plan_{k+1} against plan_k, paired on the same tuning episodes: the operator's gain. Where it is
   ``min_gain`` points or less (by default its paired 95% interval's lower end: ``gain``) the loop stops here (a
   student of this plan would copy a plan no better).
3. **train** student_{k+1}: ``train.py`` on ``student_recipe`` with its teacher's plan set to plan_{k+1}
   (``distill.teacher_kwargs.path``) and ``student_set`` -> ``iter_<k>/student`` (a run folder; a killed run goes on
   from its newest checkpoint).
4. **evaluate** student_{k+1} against student_k and plan_{k+1}, on the same tuning episodes as step 2. The loop
   stops when the student gains ``min_gain`` points or less over student_k (by the same rule); the last student
   that gained is the loop's.

Everything lands in ``--out``: ``recipe.yml`` (the recipe and the seed: a rerun with another is refused),
``iter_<k>/`` (``plan.yml``, ``search.log``, ``play/`` and ``eval/``, each ``table.md|csv`` and ``episodes.csv``,
``student/``, ``iteration.json``) and ``rounds.md|csv``, one line per iteration with its minutes. The same
command resumes: what is on disk is kept, the rest is done. The evaluations play tuning episodes (10,000..89,999)
only; the final student's figures on 0..199 and on the confirmation block are ``evaluate.py``'s, printed at the end.

    python -m uavsearch.experiments.plan_iteration --recipe hparams/exit/surveillance-plan.yml --iterations 3 \\
        --seed 0 --workers 2 --out out/plan-exit/surveillance-1_s0
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from uavsearch.config import ConfigError

TUNE_FIRST, TUNE_LAST = 10_000, 89_999  # the loop chooses (stops) on tuning episodes only


@dataclass(frozen=True)
class PlanLoopConfig:
    """A recipe of the loop (``hparams/exit/*-plan.yml``)."""

    start_plan: str = "surveillance-1-4buoys-late"  # plan_0: a shipped plan's name or a plan file
    start_student: str = "models/mappo-plan4-advised"  # student_0: a run folder, a student of plan_0
    # the plan team's parameters the plans are rehearsed and played with (helicopter_waits, buoy_drop, late_buoys)
    team: dict = field(default_factory=lambda: {"helicopter_waits": "uav", "buoy_drop": "cover",
                                                "late_buoys": [26, 28]})
    particles: int = field(default=10_000, metadata={"range": (1, None)})  # UUVs the searches' scores average over
    beam: int = field(default=2000, metadata={"range": (1, None)})  # paths the beam keeps after each step
    bin_km: float = field(default=0.5, metadata={"range": (0.05, 10.0)})
    alpha: float = field(default=0.5, metadata={"range": (0.0, 1.0)})
    beam_rounds: int = field(default=3, metadata={"range": (1, None)})  # beam passes over the UAVs
    score: Literal["detection", "success"] = "detection"  # what a beam pass maximizes and keeps
    fresh: bool = True  # iteration 0's first beam round plans each UAV from nothing (plan_0's buoys kept)
    rerank: int = field(default=1, metadata={"range": (1, None)})  # the beam's best paths scored exactly
    evasion: Literal["alpha", "exact"] = "alpha"  # the beam's model of the UUV's evasion (experiments.beam)
    polish_iterations: int = field(default=3000, metadata={"range": (0, None)})  # openloop's changes tried
    student_recipe: str = "hparams/recipes/mappo-beam-advised.yml"  # train.py --hparams; its teacher is a plan
    student_set: tuple[str, ...] = ()  # more train.py --set KEY=VALUE (e.g. n_timesteps=...)
    eval_episodes: int = field(default=1000, metadata={"range": (1, None)})
    eval_seed: int = field(default=30_000, metadata={"range": (TUNE_FIRST, TUNE_LAST)})
    min_gain: float = 0.0  # points of success: a round whose operator or student gains no more stops the loop
    # what must exceed min_gain: the paired 95% interval's lower end (a gain that noise does not explain), or the
    # point estimate
    gain: Literal["interval", "point"] = "interval"


def load_recipe(path: str | Path | None) -> PlanLoopConfig:
    """The recipe at ``path`` (YAML, every key a :class:`PlanLoopConfig` field), or the defaults; ConfigError
    naming the key and what it allows."""
    from uavsearch.config import from_dict, read_yaml

    cfg = PlanLoopConfig() if path is None else from_dict(PlanLoopConfig, read_yaml(path, "--recipe") or {},
                                                          "--recipe")
    if cfg.eval_seed + cfg.eval_episodes - 1 > TUNE_LAST:
        raise ConfigError(f"--recipe: eval_seed + eval_episodes - 1 = {cfg.eval_seed + cfg.eval_episodes - 1}; "
                          f"allowed: tuning episodes {TUNE_FIRST}..{TUNE_LAST}")
    if unknown := sorted(set(cfg.team) - {"helicopter_waits", "buoy_drop", "late_buoys"}):
        raise ConfigError(f"--recipe: team.{unknown[0]} is not a plan team parameter the search rehearses with; "
                          "allowed: helicopter_waits, buoy_drop, late_buoys")
    if not all(isinstance(s, str) and "=" in s for s in cfg.student_set):
        raise ConfigError(f"--recipe: student_set = {cfg.student_set!r}; allowed: a list of KEY=VALUE strings")
    return cfg


def team_kw(cfg: PlanLoopConfig) -> dict:
    """The plan team's rehearsal parameters as the searches take them (``late_buoys`` a tuple of minutes)."""
    kw = dict(cfg.team)
    if "late_buoys" in kw:
        kw["late_buoys"] = tuple(float(v) for v in kw["late_buoys"])
    return kw


def plan_path(name: str) -> str:
    """A plan file: ``name`` itself, or the shipped plan of that name."""
    from uavsearch.teams.plan import PLANS

    return name if name.endswith((".yml", ".yaml")) else str(PLANS / f"{name}.yml")


# ------------------------------------------------------------------------------------------------- the steps


def search(env, start: str, cfg: PlanLoopConfig, fresh: bool, seed: int, dst: Path, log) -> dict:
    """Step 1: the beam's passes from plan file ``start``, then openloop's polish (seeded ``seed``), written to
    ``dst``; the scores (openloop's and P(detected)) of start and result on the search's and held-out particles."""
    import yaml

    from uavsearch.experiments import beam
    from uavsearch.experiments import openloop as ol
    from uavsearch.teams.plan import load_plan
    from uavsearch.training.checkpoints import atomic_write_text

    kw = team_kw(cfg)
    plan = load_plan(start, env.scenario)
    parts = ol.particles(env.model, cfg.particles)
    held = ol.particles(env.model, cfg.particles, ol.HELD_OUT_SEED)
    first, first_held = beam.exact(env, plan, parts, kw), beam.exact(env, plan, held, kw)
    log(f"start {start}: score {first[0]:.4f} (P detected {first[1]:.4f}); held out {first_held[0]:.4f}")
    found, s = beam.improve(env, plan, parts, cfg.beam_rounds, cfg.beam, cfg.bin_km, cfg.alpha, cfg.score, fresh,
                            kw, log=log, rerank=cfg.rerank, evasion=cfg.evasion)
    if cfg.polish_iterations:
        found, _, _ = ol.optimize(env, found, parts, cfg.polish_iterations, None, seed, progress=False, team_kw=kw)
    final, final_held = beam.exact(env, found, parts, kw), beam.exact(env, found, held, kw)
    log(f"searched: score {final[0]:.4f} (P detected {final[1]:.4f}); held out {final_held[0]:.4f} "
        f"({final_held[1]:.4f})")
    record = {"start": start, "score": first[0], "p_detected": first[1], "held_out_score": first_held[0],
              "searched_score": final[0], "searched_p_detected": final[1], "searched_held_out_score": final_held[0],
              "searched_held_out_p_detected": final_held[1]}
    found.made_by = {"tool": "python -m uavsearch.experiments.plan_iteration", "start": start, "fresh": fresh,
                     "beam": cfg.beam, "bin_km": cfg.bin_km, "alpha": cfg.alpha, "rounds": cfg.beam_rounds,
                     "score_kept": cfg.score, "rerank": cfg.rerank, "evasion": cfg.evasion,
                     "polish_iterations": cfg.polish_iterations, "polish_seed": seed, "particles": cfg.particles,
                     "played_with": dict(cfg.team),
                     "particle_seeds": f"{ol.PARTICLE_SEED}..", "held_out_seeds": f"{ol.HELD_OUT_SEED}..",
                     "score": round(final[0], 5), "held_out_score": round(final_held[0], 5),
                     "held_out_p_detected": round(final_held[1], 5)}
    atomic_write_text(dst, yaml.safe_dump(found.to_yaml(), default_flow_style=None, sort_keys=False, width=200))
    return record


def plan_row(sc, cfg: PlanLoopConfig, path: str):
    from uavsearch.evaluation.spread import Row

    return Row(sc, sc.level, team="plan", params=tuple(sorted({**cfg.team, "path": path}.items())))


def play(rows: dict, reference: str, sc, cfg: PlanLoopConfig, executor, dst: Path, progress: bool) -> tuple[dict, dict]:
    """``rows`` (name -> Row) on the same ``cfg.eval_episodes`` tuning episodes, paired with ``reference``; the
    tables and episodes written to ``dst``; (the table's rows by name, the episodes by name)."""
    from tqdm.auto import tqdm

    from uavsearch import evaluation
    from uavsearch.evaluation.spread import play_rows
    from uavsearch.training.checkpoints import atomic_write_files

    with tqdm(total=len(rows) * cfg.eval_episodes, desc=f"playing {', '.join(rows)}", unit="ep",
              disable=not progress) as bar:
        played = play_rows(list(rows.values()), cfg.eval_seed, cfg.eval_episodes, executor, progress=bar)
    episodes = {name: ({0: eps} if rows[name].run is None else {(0, rows[name].run): eps})
                for name, eps in zip(rows, played)}
    table = [evaluation.summarize(name, sc.name, sc.level, per_seed) for name, per_seed in episodes.items()]
    evaluation.compare_to_reference(table, episodes, reference)
    atomic_write_files({**evaluation.table_files(table, dst), **evaluation.episodes_file(episodes, dst)})
    return {r["algorithm"]: r for r in table}, episodes


def train_student(cfg: PlanLoopConfig, plan: Path, seed: int, run_dir: Path, progress: bool) -> None:
    """Step 3: ``train.py --hparams student_recipe --set distill.teacher_kwargs.path=PLAN ... --run-dir RUN_DIR``,
    going on from the run's newest checkpoint where a killed one left it; ConfigError where training fails."""
    from uavsearch.cli import train_main
    from uavsearch.training.checkpoints import newest_complete

    argv = ["--hparams", cfg.student_recipe, "--set", f"distill.teacher_kwargs.path={plan}",
            *[a for s in cfg.student_set for a in ("--set", s)], "--seed", str(seed), "--run-dir", str(run_dir)]
    algo = (_read(cfg.student_recipe).get("algo") or "mappo")
    argv = ["--algo", algo, *argv, *([] if progress else ["--no-progress"])]
    if run_dir.exists() and newest_complete(run_dir) is not None:
        argv += ["--resume", str(run_dir)]
    elif run_dir.exists():
        argv += ["--overwrite"]  # the loop's own folder, killed before its first checkpoint
    if train_main(argv) != 0:
        raise ConfigError(f"training student {run_dir} failed: train.py {' '.join(argv)}")


def _read(path: str) -> dict:
    from uavsearch.config import read_yaml

    return read_yaml(path, "--recipe: student_recipe (train.py hparams)") or {}


# ------------------------------------------------------------------------------------------------------ the loop

ROUND_COLUMNS = ["iteration", "plan", "student", "searched_score", "searched_held_out_score", "operator_success",
                 "plan_success", "operator_gain", "operator_gain_ci95_low", "operator_gain_ci95_high",
                 "base_success", "student_success", "student_gain", "student_gain_ci95_low",
                 "student_gain_ci95_high", "student_minus_plan", "student_minus_plan_ci95_low",
                 "student_minus_plan_ci95_high", "search_min", "train_min", "eval_min"]


def run_iteration(k: int, plan: str, base: Path, cfg: PlanLoopConfig, seed: int, out: Path, executor,
                  progress: bool) -> dict:
    """Iteration ``k`` from plan file ``plan`` and student run ``base``: its line of ``rounds.csv`` (also in
    ``iter_<k>/iteration.json``); steps already on disk are reused."""
    from uavsearch import evaluation, parallel_env
    from uavsearch.evaluation.spread import Row
    from uavsearch.evaluation.table import paired_difference
    from uavsearch.training.checkpoints import atomic_write_files, atomic_write_text

    it = out / f"iter_{k}"
    done = it / "iteration.json"
    if done.is_file():
        return json.loads(done.read_text())
    it.mkdir(parents=True, exist_ok=True)
    sc = evaluation.trained_scenario(base)
    new_plan, record_path = it / "plan.yml", it / "search.json"
    times = {"search_min": 0.0, "train_min": 0.0, "eval_min": 0.0}
    if not record_path.is_file():
        start = time.monotonic()
        with open(it / "search.log", "a") as f:
            def log(line):
                print(line, file=f, flush=True)
                if progress:
                    print(f"iteration {k}: {line}", flush=True)

            record = search(parallel_env(sc, sc.level), plan, cfg, cfg.fresh and k == 0, seed * 1_000 + k, new_plan, log)
        record["search_min"] = (time.monotonic() - start) / 60.0
        atomic_write_text(record_path, json.dumps(record, indent=2) + "\n")
    record = json.loads(record_path.read_text())
    times["search_min"] = record["search_min"]
    start = time.monotonic()
    rows = {"operator": plan_row(sc, cfg, str(new_plan)), "plan": plan_row(sc, cfg, plan)}
    by, _ = play(rows, "plan", sc, cfg, executor, it / "play", progress)
    times["eval_min"] = (time.monotonic() - start) / 60.0
    line = {c: "" for c in ROUND_COLUMNS}
    line.update({"iteration": k, "plan": str(new_plan), "searched_score": record["searched_score"],
                 "searched_held_out_score": record["searched_held_out_score"],
                 "operator_success": by["operator"]["detection_rate"], "plan_success": by["plan"]["detection_rate"],
                 "operator_gain": by["operator"]["diff_vs_reference"],
                 "operator_gain_ci95_low": by["operator"]["diff_ci95_low"],
                 "operator_gain_ci95_high": by["operator"]["diff_ci95_high"], **times})
    if gained(line, "operator_gain", cfg):
        student = it / "student"
        if not ((student / "model.zip").is_file() and (student / "config.yml").is_file()):
            start = time.monotonic()
            train_student(cfg, new_plan, seed, student, progress)
            times["train_min"] = (time.monotonic() - start) / 60.0
        start = time.monotonic()
        rows = {"base": Row(sc, sc.level, run=str(base)), "student": Row(sc, sc.level, run=str(student)),
                "operator": plan_row(sc, cfg, str(new_plan))}
        by, episodes = play(rows, "base", sc, cfg, executor, it / "eval", progress)
        times["eval_min"] += (time.monotonic() - start) / 60.0
        d = paired_difference(episodes["student"], episodes["operator"])
        line.update({"student": str(student), "base_success": by["base"]["detection_rate"],
                     "student_success": by["student"]["detection_rate"],
                     "student_gain": by["student"]["diff_vs_reference"],
                     "student_gain_ci95_low": by["student"]["diff_ci95_low"],
                     "student_gain_ci95_high": by["student"]["diff_ci95_high"],
                     "student_minus_plan": d["diff_vs_reference"], "student_minus_plan_ci95_low": d["diff_ci95_low"],
                     "student_minus_plan_ci95_high": d["diff_ci95_high"], **times})
    atomic_write_files({done: json.dumps(line, indent=2) + "\n"})
    return line


def gained(line: dict, key: str, cfg: PlanLoopConfig) -> bool:
    """Whether a round's ``key`` (operator_gain or student_gain) is above ``cfg.min_gain`` points: its paired
    interval's lower end, or its point estimate (``cfg.gain``)."""
    value = line[key + "_ci95_low"] if cfg.gain == "interval" else line[key]
    return value * 100 > cfg.min_gain


def rounds_files(lines: list[dict], out: Path) -> dict[Path, str]:
    """``rounds.csv`` and ``rounds.md``: one line per iteration."""
    text = io.StringIO(newline="")
    w = csv.DictWriter(text, fieldnames=ROUND_COLUMNS)
    w.writeheader()
    w.writerows(lines)

    def pct(x):
        return "" if x == "" else f"{100 * x:.1f}%"

    def pts(r, key):
        return "" if r[key] == "" else (f"{100 * r[key]:+.1f} [{100 * r[key + '_ci95_low']:+.1f}, "
                                        f"{100 * r[key + '_ci95_high']:+.1f}]")

    md = ["| iteration | plan score (held out) | operator | plan_k | operator - plan_k [95%] | student_k | student | "
          "student - student_k [95%] | student - its plan [95%] | search / train / eval (min) |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for r in lines:
        md.append(f"| {r['iteration']} | {r['searched_score']:.4f} ({r['searched_held_out_score']:.4f}) | "
                  f"{pct(r['operator_success'])} | {pct(r['plan_success'])} | {pts(r, 'operator_gain')} | "
                  f"{pct(r['base_success'])} | {pct(r['student_success'])} | {pts(r, 'student_gain')} | "
                  f"{pts(r, 'student_minus_plan')} | {r['search_min']:.0f} / {r['train_min']:.0f} / "
                  f"{r['eval_min']:.0f} |")
    return {out / "rounds.csv": text.getvalue(), out / "rounds.md": "\n".join(md) + "\n"}


def plan_iteration(cfg: PlanLoopConfig, iterations: int, seed: int, out: Path, executor,
                   progress: bool = True) -> tuple[list[dict], Path]:
    """The loop (the module's docstring): its lines of ``rounds.csv`` and the loop's student (the last that gained
    more than ``cfg.min_gain`` points, or the start)."""
    from uavsearch.experiments.expert_iteration import check_out
    from uavsearch.training.checkpoints import atomic_write_files

    check_out(out, cfg, seed)
    plan, base = plan_path(cfg.start_plan), Path(cfg.start_student)
    best, lines = base, []
    for k in range(iterations):
        line = run_iteration(k, plan, base, cfg, seed, out, executor, progress)
        lines.append(line)
        atomic_write_files(rounds_files(lines, out))
        if line["student_gain"] == "" or not gained(line, "student_gain", cfg):
            break
        plan, base = line["plan"], Path(line["student"])
        best = base
    return lines, best


def main(argv: list[str] | None = None) -> int:
    from uavsearch.cli import ArgumentParser, fail, no_space, positive_int, seed_int
    from uavsearch.evaluation import executors
    from uavsearch.experiments.expert_iteration import final_words

    p = ArgumentParser(prog="python -m uavsearch.experiments.plan_iteration", description=__doc__.split("\n\n")[0])
    p.add_argument("--recipe", default=None, help="the loop's recipe (YAML, PlanLoopConfig's fields; default: its "
                                                  "defaults)")
    p.add_argument("--iterations", type=positive_int, default=3, help="iterations at most (default: %(default)s)")
    p.add_argument("--seed", type=seed_int, default=0, help="the students' training seed and the polish's")
    p.add_argument("--workers", type=positive_int, default=1, help="processes for the evaluations")
    executors.add_arguments(p)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--no-progress", action="store_true")
    a = p.parse_args(argv)
    try:
        cfg = load_recipe(a.recipe)
        start = Path(cfg.start_student)
        if not (start / "model.zip").is_file() or not (start / "config.yml").is_file():
            raise ConfigError(f"--recipe: start_student = {cfg.start_student!r} holds no run (config.yml and "
                              "model.zip); allowed: a run folder of train.py or a models/<name> folder")
        if not Path(plan_path(cfg.start_plan)).is_file():
            raise ConfigError(f"--recipe: start_plan = {cfg.start_plan!r} is neither a plan file nor a shipped "
                              "plan's name")
        if not Path(cfg.student_recipe).is_file():
            raise ConfigError(f"--recipe: student_recipe = {cfg.student_recipe!r} is not a file; allowed: a "
                              "train.py hparams YAML whose distill teacher is a plan")
        executor = executors.make_executor(a.executor, a.workers, a.ray_address, processes=True)
        lines, best = plan_iteration(cfg, a.iterations, a.seed, a.out, executor, progress=not a.no_progress)
    except (ConfigError, ValueError) as err:
        return fail("plan_iteration", str(err))
    except OSError as err:
        return fail("plan_iteration", no_space(err, a.out) or f"{a.out}: {err}")
    print((a.out / "rounds.md").read_text(), end="")
    print(final_words(start, best, a.out, cfg.min_gain))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
