"""Expert iteration (issue 34; Anthony et al. 2017, ExIt): a search improves on the current student, the student
learns the improved policy, and the loop repeats.

Iteration k, from student_k (a trained IPPO / MAPPO run folder; student_0 is the recipe's ``start``):

1. **label** (DAgger, Ross et al. 2011): the operator is the rollout team on student_k (``operator``:
   :class:`~uavsearch.teams.rollout.RolloutTeam`'s parameters, its ``base`` set to student_k). The learner plays
   ``label_episodes`` episodes (its deterministic actions) and the operator labels every state it reaches; round 0's
   learner is student_k itself, each of the ``dagger_rounds`` - 1 later rounds' the student being fitted. Labelling
   runs in blocks of episodes on ``--workers`` processes (or a Ray cluster), the learner and the operator rebuilt in
   each worker from their run folders: :func:`label_block`, the distillation's own player
   (:func:`uavsearch.training.distill._play`).
2. **fit**: student_{k+1} starts from student_k's weights and fits its actor to all of the iteration's labels (the
   distillation's loss, :func:`uavsearch.training.distill._row_loss`: per action dimension the cross-entropy of the
   categorical, or the squared error of the mean, over the dimensions the agent's type uses);
   ``fine_tune_timesteps`` > 0 then runs PPO on the run's own hparams with ``keep`` x that loss on the labels beside
   PPO's (:class:`~uavsearch.training.distill.KeepTeacher`).
3. **evaluate**, paired on the same tuning episodes (``eval_seed`` ..): the operator on student_k, student_k and
   student_{k+1}; per iteration the operator's gain over its base and the student's gain over student_k, each with
   the paired 95% interval (:func:`uavsearch.evaluation.table.paired_difference`).
4. **stop** when the student's gain is ``min_gain`` points or less (the round gained nothing), or after
   ``--iterations``. The last student that gained is the loop's student.

Everything lands in ``--out``: ``recipe.yml`` (the recipe and the seed: a rerun with another is refused),
``iter_<k>/`` (``labels_<r>.npz``, ``student/`` a run folder ``evaluate.py --runs`` and ``rollout.base=`` read,
``table.md|csv`` and ``episodes.csv`` of the iteration's evaluation, ``iteration.json``), and ``rounds.md|csv``, one
line per iteration with its seconds. The same command resumes: what is on disk is kept, the rest is played.
Labelling episodes are seeded from :data:`EXIT_SEED_BASE` (apart from training's, tuning's, evaluation's and the
confirmation block); the evaluations play tuning episodes (10,000..89,999) only: the final student's figures on
0..199 and on the confirmation block are ``evaluate.py``'s, printed at the end.

    python -m uavsearch.experiments.expert_iteration --recipe hparams/exit/surveillance.yml --iterations 3 \\
        --seed 0 --workers 2 --out out/exit/surveillance-1_s0
"""

from __future__ import annotations

import argparse
import copy
import csv
import dataclasses
import io
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from uavsearch.config import ConfigError

EXIT_SEED_BASE = 400_000_000  # + seed x 1,000,000 + iteration x 10,000 + DAgger round x 1,000 + episode
TUNE_FIRST, TUNE_LAST = 10_000, 89_999  # the tuning block: the loop chooses (stops) on these episodes only


@dataclass(frozen=True)
class ExItConfig:
    """A recipe of the loop (``hparams/exit/*.yml``)."""

    start: str = "models/mappo-plan4-advised"  # student_0: a run folder of train.py --algo ippo|mappo
    # the operator: RolloutTeam's parameters (uavsearch.teams.rollout); its base is set to the iteration's student
    operator: dict = field(default_factory=lambda: {"horizon": 40})
    label_episodes: int = field(default=40, metadata={"range": (1, None)})  # learner episodes per DAgger round
    dagger_rounds: int = field(default=2, metadata={"range": (1, None)})  # round 0: student_k plays; then the fit
    epochs: int = field(default=20, metadata={"range": (1, None)})  # passes over the labels after each round
    batch_size: int = field(default=512, metadata={"range": (1, None)})
    learning_rate: float = field(default=1e-4, metadata={"range": (0.0, 1.0), "open": (True, False)})
    # the loss on a row whose label departs from student_k's own action (the operator's improvements, a few percent of
    # the rows on a strong base) weighs this much more than on a row where they agree
    departure_weight: float = field(default=1.0, metadata={"range": (1.0, None)})
    # continuous students, a row where the operator keeps student_k's order is fitted to: ``operator``, the order's
    # canonical action (cos, sin, +-0.5: as first built); ``own``, student_k's own mean action; ``own_headings``, its
    # own mean's heading part and the canonical switches (MAPPO from scratch refitted to one loop's labels, 1,000
    # tuning episodes: +0.0 / -2.5 / +4.7 points over student_k; the loop run with own_headings: -0.5; docs/rollout.md)
    kept_labels: Literal["operator", "own", "own_headings"] = "operator"
    fine_tune_timesteps: int = field(default=0, metadata={"range": (0, None)})  # PPO agent-steps after the fit
    keep: float = field(default=1.0, metadata={"range": (0.0, None), "open": (True, False)})  # the labels' weight
    eval_episodes: int = field(default=200, metadata={"range": (1, None)})
    eval_seed: int = field(default=TUNE_FIRST, metadata={"range": (TUNE_FIRST, TUNE_LAST)})
    min_gain: float = 0.0  # points of success: an iteration whose student gains no more stops the loop


def load_recipe(path: str | Path | None) -> ExItConfig:
    """The recipe at ``path`` (YAML, every key an :class:`ExItConfig` field), or the defaults; ConfigError naming
    the key and what it allows."""
    from uavsearch.config import from_dict, read_yaml

    cfg = ExItConfig() if path is None else from_dict(ExItConfig, read_yaml(path, "--recipe") or {}, "--recipe")
    if cfg.eval_seed + cfg.eval_episodes - 1 > TUNE_LAST:
        raise ConfigError(f"--recipe: eval_seed + eval_episodes - 1 = {cfg.eval_seed + cfg.eval_episodes - 1}; "
                          f"allowed: tuning episodes {TUNE_FIRST}..{TUNE_LAST}")
    if "base" in cfg.operator:
        raise ConfigError("--recipe: operator.base is the loop's own (each iteration's student); allowed: "
                          "RolloutTeam's other parameters")
    return cfg


# ------------------------------------------------------------------------------------------------- the steps


def _torch_threads(n: int = 1) -> None:
    import torch

    torch.set_num_threads(n)


def operator_params(cfg: ExItConfig, base: str | Path) -> tuple[tuple[str, object], ...]:
    """The operator's team parameters on ``base`` (sorted pairs: an evaluation Row's ``params``)."""
    return tuple(sorted({**cfg.operator, "base": str(base)}.items()))


def label_block(learner: str, base: str, params: tuple, seed: int, start: int, count: int) -> tuple:
    """(observation rows, the operator's labels, learner successes) of episodes ``seed + start ..`` of ``count``,
    the learner (run folder ``learner``) playing and the rollout team on ``base`` labelling every state: in a
    worker, everything rebuilt from the folders."""
    from uavsearch import evaluation
    from uavsearch.teams import make_team
    from uavsearch.training.distill import _play

    _torch_threads(1)
    _, _, model = evaluation.load_run(Path(learner))
    sc = evaluation.trained_scenario(Path(learner))
    env = evaluation.model_env(model, sc, sc.level)
    team = make_team("rollout", env, seed=seed + start, **dict(params))
    try:
        obs, labels, successes = _play(env, team, model.policy, count, seed + start, learner_plays=True)
    finally:
        env.close()
    return obs.astype(np.float32), labels.astype(np.float32), successes


def label(learner: Path, base: Path, cfg: ExItConfig, seed: int, executor, bar=None) -> dict:
    """The operator's labels on ``cfg.label_episodes`` episodes the learner plays (from ``seed``), in blocks on
    ``executor``; ``{"obs", "labels", "success"}``."""
    from uavsearch.evaluation.spread import blocks

    cuts = blocks(cfg.label_episodes, executor.slots)
    params = operator_params(cfg, base)
    got = {}
    for k, result in executor.run(label_block, [(str(learner), str(base), params, seed, s, n) for s, n in cuts]):
        got[k] = result
        if bar is not None:
            bar.update(cuts[k][1])
    parts = [got[k] for k in range(len(cuts))]  # in episode order, whoever finished first
    return {"obs": np.concatenate([p[0] for p in parts]), "labels": np.concatenate([p[1] for p in parts]),
            "success": np.array(sum(p[2] for p in parts) / cfg.label_episodes)}


def agrees(policy, X, Y, mask) -> np.ndarray:
    """(rows,) bool: the policy's deterministic action is the label on every action dimension the row's agent type
    uses (discrete actions)."""
    import torch as th

    with th.no_grad():
        dist = policy.get_distribution(X).distribution
        same = th.stack([c.probs.argmax(1) for c in dist], dim=1) == Y.long()
    return (same | (mask == 0)).all(dim=1).cpu().numpy()


def own_where_kept(policy, obs: np.ndarray, labels: np.ndarray, n_headings: int,
                   how: str = "own") -> tuple[np.ndarray, np.ndarray]:
    """(labels, kept) for a continuous student: ``kept`` (rows,) marks the rows whose label decodes to the order the
    policy plays there (deterministic: its mean clipped to the box; the heading's sector and the switches its agent
    type uses, as the env decodes them). Those rows' labels become (``how``, :attr:`ExItConfig.kept_labels`) the
    policy's own mean (``own``: the fit's squared error is 0 on them before its first step), its own mean's heading
    part with the labels' switches (``own_headings``), or stay as they are (``operator``)."""
    import torch as th

    from uavsearch.training.distill import _tensors

    X, _, mask = _tensors(policy, obs, labels)
    with th.no_grad():
        mean = policy.get_distribution(X).distribution.mean.cpu().numpy()
    own, lab, used = np.clip(mean, -1.0, 1.0).astype(np.float64), labels.astype(np.float64), mask.cpu().numpy() > 0

    def heading(a: np.ndarray) -> np.ndarray:  # actions.decode_orders' sector, half-way ties to even as round()
        h = np.rint(np.arctan2(a[:, 1], a[:, 0]) / (2.0 * np.pi / n_headings)).astype(np.int64) % n_headings
        return np.where((a[:, 0] == 0.0) & (a[:, 1] == 0.0), 0, h)

    switches = ((own[:, 2:] > 0.0) == (lab[:, 2:] > 0.0)) | ~used[:, 2:]
    kept = (heading(own) == heading(lab)) & switches.all(axis=1)
    out = labels.copy()
    if how == "own":
        out[kept] = mean[kept]
    elif how == "own_headings":
        out[kept, :2] = mean[kept, :2]
    return out, kept


def fit(model, obs: np.ndarray, labels: np.ndarray, cfg: ExItConfig, seed: int, n_headings: int,
        base_agrees: np.ndarray | None = None) -> dict:
    """``model``'s actor fitted to ``labels`` on ``obs`` (``cfg.epochs`` passes of Adam at ``cfg.learning_rate``),
    from its present weights, the rows where ``base_agrees`` is False (the operator departs from student_k) weighted
    ``cfg.departure_weight``; the loss, heading agreement, the departures' share and how many the fit now plays."""
    import torch as th

    from uavsearch.game.actions import mode_of
    from uavsearch.training.distill import _heading_agreement, _row_loss, _tensors, actor_parameters, fit_actor

    policy = model.policy
    discrete = mode_of(model.action_space) == "discrete"
    opt = th.optim.Adam(actor_parameters(policy), lr=cfg.learning_rate)
    X, Y, mask = _tensors(policy, obs, labels)
    weights = None
    if base_agrees is not None and cfg.departure_weight != 1.0:
        weights = th.as_tensor(np.where(base_agrees, 1.0, cfg.departure_weight), dtype=th.float32, device=X.device)
    fit_actor(policy, opt, (X, Y, mask), discrete, cfg.epochs, cfg.batch_size, np.random.default_rng(seed), weights)
    with th.no_grad():
        loss = float(_row_loss(policy, X, Y, mask, discrete, clamp=True).mean())
        agreement = _heading_agreement(policy, X, Y, discrete, n_headings)
    out = {"samples": len(X), "loss": loss, "heading_agreement": agreement, "departures": "",
           "departures_learned": ""}
    if base_agrees is not None:
        departed = ~base_agrees
        out["departures"] = float(departed.mean())
        if departed.any():
            now = agrees(policy, X, Y, mask) if discrete else own_where_kept(policy, obs, labels, n_headings)[1]
            out["departures_learned"] = float(now[departed].mean())
    return out


def save_student(model, like: Path, dst: Path, exit_info: dict) -> Path:
    """``model`` as a run folder at ``dst`` (model.zip, and ``like``'s config.yml with an ``exit`` entry), written
    all at once: ``evaluate.py --runs dst`` and ``rollout.base=dst`` read it."""
    import yaml

    from uavsearch.algos.run_folder import read_run_config
    from uavsearch.training.checkpoints import atomic_write_files

    config = read_run_config(like / "config.yml")
    config["exit"] = exit_info
    buf = io.BytesIO()
    model.save(buf)
    atomic_write_files({dst / "model.zip": buf.getvalue(),
                        dst / "config.yml": yaml.safe_dump(config, sort_keys=False)})
    return dst


def fit_round(model, frozen, got: dict, data: list, cfg: ExItConfig, seed: int, n_headings: int) -> dict:
    """One DAgger round's step 2: ``got`` (a round's ``obs`` and ``labels``) marked where the operator departs from
    student_k (``frozen``: its own weights, before any fit), its labels made as ``cfg.kept_labels`` says for a
    continuous student, appended to ``data``; then ``model`` fitted to all of ``data`` (:func:`fit`'s dict)."""
    from uavsearch import evaluation
    from uavsearch.training.distill import _tensors

    if evaluation.action_mode_of(frozen) == "discrete":
        got["base_agrees"] = agrees(frozen.policy, *_tensors(frozen.policy, got["obs"], got["labels"]))
    else:
        got["labels"], got["base_agrees"] = own_where_kept(frozen.policy, got["obs"], got["labels"], n_headings,
                                                           cfg.kept_labels)
    data.append(got)
    return fit(model, np.concatenate([d["obs"] for d in data]), np.concatenate([d["labels"] for d in data]), cfg,
               seed, n_headings, np.concatenate([d["base_agrees"] for d in data]))


def refit(cfg: ExItConfig, iteration: Path, seed: int, dst: Path) -> dict:
    """A student fitted again from ``cfg.start`` to the labels an iteration of a loop left in ``iteration``
    (``labels_<r>.npz`` of ``cfg.dagger_rounds`` rounds, the loop's step 2 round by round with ``cfg``'s fit and its
    ``kept_labels``, the fit seeded ``seed`` x 1,000 + round: the loop's own for iteration 0), saved at ``dst`` (a
    run folder; its config.yml's ``exit`` names the labels). Nothing is labelled or evaluated; ConfigError where a
    file is missing or ``dst`` holds a run."""
    from uavsearch import evaluation

    paths = [iteration / f"labels_{r}.npz" for r in range(cfg.dagger_rounds)]
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        raise ConfigError(f"--refit {iteration}: no {', '.join(missing)}; allowed: an iter_<k> folder of a loop "
                          f"whose {cfg.dagger_rounds} DAgger rounds were labelled")
    if (dst / "model.zip").exists() or (dst / "config.yml").exists():
        raise ConfigError(f"--out {dst}: holds a run; give a new folder (nothing is written over)")
    _torch_threads(1)
    base = Path(cfg.start)
    n_headings = evaluation.trained_scenario(base).n_headings
    _, _, model = evaluation.load_run(base)
    _, _, frozen = evaluation.load_run(base)
    data, fitted = [], {}
    for r, path in enumerate(paths):
        with np.load(path) as f:
            got = {key: f[key] for key in f.files}
        fitted = fit_round(model, frozen, got, data, cfg, seed * 1_000 + r, n_headings)
    save_student(model, base, dst, {"refit_of": str(iteration), "base": str(base), "kept_labels": cfg.kept_labels,
                                    "labels": int(sum(len(d["obs"]) for d in data)), "seed": seed,
                                    "fit": dataclasses.asdict(cfg)})
    return fitted


def evaluate_iteration(base: Path, student: Path, cfg: ExItConfig, executor, bar=None) -> tuple[list[dict], dict]:
    """The operator on ``base``, ``base`` and ``student`` on the same ``cfg.eval_episodes`` tuning episodes: table
    rows (paired with ``base``) and each row's episodes."""
    from uavsearch import evaluation
    from uavsearch.evaluation.spread import Row, play_rows

    sc = evaluation.trained_scenario(base)
    _, _, model = evaluation.load_run(base)
    mode = evaluation.action_mode_of(model)
    rows = {"operator": Row(sc, sc.level, team="rollout", params=operator_params(cfg, base), action_mode=mode),
            "base": Row(sc, sc.level, run=str(base)), "student": Row(sc, sc.level, run=str(student))}
    played = play_rows(list(rows.values()), cfg.eval_seed, cfg.eval_episodes, executor, progress=bar)
    episodes = {name: ({0: eps} if rows[name].run is None else {(0, rows[name].run): eps})
                for name, eps in zip(rows, played)}
    table = [evaluation.summarize(name, sc.name, sc.level, per_seed) for name, per_seed in episodes.items()]
    evaluation.compare_to_reference(table, episodes, "base")
    return table, episodes


# ------------------------------------------------------------------------------------------------------ the loop

ROUND_COLUMNS = ["iteration", "base", "student", "labels", "label_success", "heading_agreement", "departures",
                 "departures_learned", "operator_success",
                 "base_success", "operator_gain", "operator_gain_ci95_low", "operator_gain_ci95_high",
                 "student_success", "student_gain", "student_gain_ci95_low", "student_gain_ci95_high",
                 "label_s", "fit_s", "eval_s"]


def _recipe_record(cfg, seed: int) -> dict:
    return {"recipe": dataclasses.asdict(cfg), "seed": seed}


def check_out(out: Path, cfg, seed: int) -> None:
    """``out`` is new, or holds this recipe (a loop's config dataclass) and seed's loop (resumed); ConfigError
    naming what differs otherwise."""
    import yaml

    from uavsearch.training.checkpoints import atomic_write_files

    path = out / "recipe.yml"
    mine = _recipe_record(cfg, seed)
    if path.is_file():
        theirs = yaml.safe_load(path.read_text()) or {}
        if isinstance(theirs.get("recipe"), dict):  # a field added since that loop began: its default then
            defaults = json.loads(json.dumps(dataclasses.asdict(type(cfg)())))
            theirs["recipe"] = {**{k: v for k, v in defaults.items() if k not in theirs["recipe"]}, **theirs["recipe"]}
        if theirs != json.loads(json.dumps(mine)):
            keys = [k for k in mine["recipe"] if mine["recipe"][k] != (theirs.get("recipe") or {}).get(k)]
            what = ", ".join(keys) or ("seed" if theirs.get("seed") != seed else "the recipe")
            raise ConfigError(f"--out {out}: holds a loop of another recipe or seed (it differs in {what}); "
                              "give another --out, or the same --recipe and --seed to resume it")
        return
    if out.exists() and any(out.iterdir()):
        raise ConfigError(f"--out {out}: not empty and holds no loop (no recipe.yml); give a new folder")
    atomic_write_files({path: yaml.safe_dump(mine, sort_keys=False)})


def run_iteration(k: int, base: Path, cfg: ExItConfig, seed: int, out: Path, executor, progress: bool) -> dict:
    """Iteration ``k`` on ``base`` (student_k): label, fit, evaluate; its line of ``rounds.csv`` (also written to
    ``iter_<k>/iteration.json``). Steps already on disk are reused."""
    from tqdm.auto import tqdm

    from uavsearch import evaluation
    from uavsearch.training.checkpoints import atomic_write_files

    it = out / f"iter_{k}"
    done = it / "iteration.json"
    if done.is_file():
        return json.loads(done.read_text())
    student_dir = it / "student"
    times = {"label_s": 0.0, "fit_s": 0.0}
    data, fitted = [], {}
    _torch_threads(1)
    n_headings = evaluation.trained_scenario(base).n_headings
    if (student_dir / "model.zip").is_file():  # fitted before a stop: its labels are on disk
        for r in range(cfg.dagger_rounds):
            with np.load(it / f"labels_{r}.npz") as f:
                data.append({key: f[key] for key in f.files})
    else:
        _, _, model = evaluation.load_run(base)
        learner = base
        for r in range(cfg.dagger_rounds):
            path = it / f"labels_{r}.npz"
            if path.is_file():
                with np.load(path) as f:
                    got = {key: f[key] for key in f.files}
            else:
                start = time.monotonic()
                with tqdm(total=cfg.label_episodes, desc=f"iteration {k}: labelling, round {r}", unit="ep",
                          disable=not progress) as bar:
                    got = label(learner, base, cfg, EXIT_SEED_BASE + seed * 1_000_000 + k * 10_000 + r * 1_000,
                                executor, bar)
                buf = io.BytesIO()
                np.savez_compressed(buf, **got)
                atomic_write_files({path: buf.getvalue()})
                times["label_s"] += time.monotonic() - start
            if r == 0:  # student_k's own weights, for where the operator departs from it
                _, _, frozen = evaluation.load_run(base)
            start = time.monotonic()
            fitted = fit_round(model, frozen, got, data, cfg, seed * 1_000 + k * 10 + r, n_headings)
            times["fit_s"] += time.monotonic() - start
            if r + 1 < cfg.dagger_rounds:  # the next round's learner: the student being fitted
                learner = save_student(model, base, it / f"dagger_{r + 1}", {"iteration": k, "dagger_round": r + 1})
        if cfg.fine_tune_timesteps > 0:
            start = time.monotonic()
            model = _fine_tune(model, base, it, data, cfg, seed + k)
            times["fit_s"] += time.monotonic() - start
        save_student(model, base, student_dir, {"iteration": k, "base": str(base), "operator": dict(cfg.operator),
                                                "labels": int(sum(len(d["obs"]) for d in data)), "seed": seed})
    start = time.monotonic()
    with tqdm(total=3 * cfg.eval_episodes, desc=f"iteration {k}: evaluation", unit="ep",
              disable=not progress) as bar:
        table, episodes = evaluate_iteration(base, student_dir, cfg, executor, bar)
    times["eval_s"] = time.monotonic() - start
    by = {r["algorithm"]: r for r in table}
    line = {"iteration": k, "base": str(base), "student": str(student_dir),
            "labels": int(sum(len(d["obs"]) for d in data)) if data else "",
            "label_success": float(np.mean([float(d["success"]) for d in data])) if data else "",
            "heading_agreement": fitted.get("heading_agreement", ""), "departures": fitted.get("departures", ""),
            "departures_learned": fitted.get("departures_learned", ""),
            "operator_success": by["operator"]["detection_rate"], "base_success": by["base"]["detection_rate"],
            "operator_gain": by["operator"]["diff_vs_reference"],
            "operator_gain_ci95_low": by["operator"]["diff_ci95_low"],
            "operator_gain_ci95_high": by["operator"]["diff_ci95_high"],
            "student_success": by["student"]["detection_rate"], "student_gain": by["student"]["diff_vs_reference"],
            "student_gain_ci95_low": by["student"]["diff_ci95_low"],
            "student_gain_ci95_high": by["student"]["diff_ci95_high"], **times}
    files = {**evaluation.table_files(table, it), **evaluation.episodes_file(episodes, it),
             done: json.dumps(line, indent=2) + "\n"}
    atomic_write_files(files)  # all at once: an iteration.json on disk means its tables and episodes are there too
    return line


def _fine_tune(model, base: Path, it: Path, data: list[dict], cfg: ExItConfig, seed: int):
    """PPO from the fitted weights for ``cfg.fine_tune_timesteps``, held to the iteration's labels (KeepTeacher)."""
    from uavsearch.training.distill import KeepTeacher

    path = it / "keep.npz"
    np.savez_compressed(path, obs=np.concatenate([d["obs"] for d in data]),
                        labels=np.concatenate([d["labels"] for d in data]))
    from uavsearch.evaluation import trained_scenario
    from uavsearch.training.rebuild import rebuild_model

    # the run's own hparams and game copies, on training episodes of the loop's own
    tuned = rebuild_model(base, trained_scenario(base), learn=True,
                          seed_base=EXIT_SEED_BASE + 500_000 + 1_000 * seed)
    tuned.policy.load_state_dict(model.policy.state_dict())
    tuned.learn(cfg.fine_tune_timesteps, callback=KeepTeacher(path, cfg.keep, seed=seed), progress_bar=False)
    tuned.env.close()
    tuned.policy.set_training_mode(False)
    return tuned


def rounds_files(lines: list[dict], out: Path) -> dict[Path, str]:
    """``rounds.csv`` and ``rounds.md``: one line per iteration."""
    text = io.StringIO(newline="")
    w = csv.DictWriter(text, fieldnames=ROUND_COLUMNS)
    w.writeheader()
    w.writerows(lines)

    def pts(x):
        return f"{100 * x:+.1f}"

    def share(x):
        return f"{100 * x:.1f}%" if x != "" else ""

    md = ["| iteration | labels | departures (learned) | operator on base | base | operator - base [95%] | student | "
          "student - base [95%] | label / fit / eval (s) |", "|---|---|---|---|---|---|---|---|---|"]
    for r in lines:
        md.append(f"| {r['iteration']} | {r['labels']} | {share(r.get('departures', ''))} "
                  f"({share(r.get('departures_learned', ''))}) | {100 * r['operator_success']:.1f}% | "
                  f"{100 * r['base_success']:.1f}% | {pts(r['operator_gain'])} [{pts(r['operator_gain_ci95_low'])}, "
                  f"{pts(r['operator_gain_ci95_high'])}] | {100 * r['student_success']:.1f}% | "
                  f"{pts(r['student_gain'])} [{pts(r['student_gain_ci95_low'])}, {pts(r['student_gain_ci95_high'])}]"
                  f" | {r['label_s']:.0f} / {r['fit_s']:.0f} / {r['eval_s']:.0f} |")
    return {out / "rounds.csv": text.getvalue(), out / "rounds.md": "\n".join(md) + "\n"}


def expert_iteration(cfg: ExItConfig, iterations: int, seed: int, out: Path, executor,
                     progress: bool = True) -> tuple[list[dict], Path]:
    """The loop (the module's docstring): its lines of ``rounds.csv`` and the loop's student (the last that
    gained more than ``cfg.min_gain`` points, or the start)."""
    from uavsearch.training.checkpoints import atomic_write_files

    check_out(out, cfg, seed)
    base, best, lines = Path(cfg.start), Path(cfg.start), []
    for k in range(iterations):
        line = run_iteration(k, base, cfg, seed, out, executor, progress)
        lines.append(line)
        atomic_write_files(rounds_files(lines, out))
        if not line["student_gain"] * 100 > cfg.min_gain:
            break
        base = best = Path(line["student"])
    return lines, best


def main(argv: list[str] | None = None) -> int:
    from uavsearch.cli import fail, no_space
    from uavsearch.evaluation import executors

    p = argparse.ArgumentParser(prog="python -m uavsearch.experiments.expert_iteration",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--recipe", default=None, help="the loop's recipe (YAML, ExItConfig's fields; default: its "
                                                  "defaults)")
    p.add_argument("--scenario", default=None, help="checked against the start student's scenario (its own)")
    p.add_argument("--level", type=int, default=None, help="checked against the start student's level")
    p.add_argument("--iterations", type=int, default=3, help="iterations at most (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=1, help="processes for labelling and evaluation")
    executors.add_arguments(p)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--refit", type=Path, default=None, metavar="ITER_DIR",
                   help="fit a student again from the recipe's start to the labels of a loop's iter_<k> folder (the "
                        "recipe's fit and kept_labels), saved at --out; nothing labelled or evaluated")
    p.add_argument("--no-progress", action="store_true")
    a = p.parse_args(argv)
    for name in ("iterations", "workers"):
        if getattr(a, name) < 1:
            return fail("expert_iteration", f"argument --{name}: {getattr(a, name)} is out of range; allowed: an "
                                            "integer >= 1")
    if a.seed < 0:
        return fail("expert_iteration", f"argument --seed: {a.seed} is out of range; allowed: an integer >= 0")
    try:
        cfg = load_recipe(a.recipe)
        start = Path(cfg.start)
        if not (start / "model.zip").is_file() or not (start / "config.yml").is_file():
            raise ConfigError(f"--recipe: start = {cfg.start!r} holds no run (config.yml and model.zip); allowed: "
                              "a run folder of train.py --algo ippo|mappo or a models/<name> folder")
        from uavsearch import evaluation

        sc = evaluation.trained_scenario(start)
        if (a.scenario is not None and a.scenario != sc.name) or (a.level is not None and a.level != sc.level):
            raise ConfigError(f"--scenario {a.scenario} --level {a.level}: the start student {cfg.start} trained on "
                              f"{sc.name} level {sc.level}; allowed: those (or leave them out)")
        if a.refit is not None:
            fitted = refit(cfg, a.refit, a.seed, a.out)
            print(f"wrote {a.out}: {fitted['samples']} labelled rows, heading agreement {fitted['heading_agreement']:.3f}"
                  f", departures {fitted['departures']:.3f} (learned {fitted.get('departures_learned') or 0:.3f})")
            return 0
        executor = executors.make_executor(a.executor, a.workers, a.ray_address, processes=True)
        lines, best = expert_iteration(cfg, a.iterations, a.seed, a.out, executor, progress=not a.no_progress)
    except ConfigError as err:
        return fail("expert_iteration", str(err))
    except OSError as err:
        return fail("expert_iteration", no_space(err, a.out) or f"{a.out}: {err}")
    print((a.out / "rounds.md").read_text(), end="")
    print(final_words(start, best, a.out, cfg.min_gain))
    return 0


def final_words(start: Path, best: Path, out: Path, min_gain: float) -> str:
    """What a loop prints at its end: its student, and the commands for its final figures."""
    if best == start:
        return f"no iteration's student gained more than {min_gain:g} points: the loop's student is the start, {start}"
    return (f"the loop's student: {best}\nits figures, paired with the start (on 0..199, then the confirmation "
            f"block, for final claims only):\n  python evaluate.py --runs start={start} student={best} --reference "
            f"start --episodes-block table8 --out {out / 'final-table8'}\n  python evaluate.py --runs start={start} "
            f"student={best} --reference start --episodes-block confirmation --out {out / 'final-confirmation'}")


if __name__ == "__main__":
    raise SystemExit(main())
