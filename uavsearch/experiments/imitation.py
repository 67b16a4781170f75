"""How well can an actor imitate the planner? An offline measurement on the planner's own states.

The rollout team (``uavsearch.teams.rollout``) plays episodes; each state's row holds the UAV's own observation
(what the actor sees), the teacher's heading, every heading's simulated score (``RolloutTeam.last_scores``) and
greedy's heading. An MLP the size of the PPO actor is fitted on one set of episodes and scored on another:

- **agreement**: the fraction of held-out UAV states where its heading is the teacher's;
- **regret**: the mean over held-out states of (best heading's score - the chosen heading's score), the teacher's
  simulated P(detected within the horizon); greedy's heading and the teacher's own (0) are scored the same way.

Two losses, as the two action modes train the actor in :mod:`uavsearch.training.distill`: ``regression`` (squared
error of a 2-vector against the teacher's (cos, sin): the continuous actor's mean) and ``classification`` (the
cross-entropy of 8 logits against the teacher's heading: the discrete actor's categorical). ``advice`` adds greedy's
heading (one-hot) to the features, as ``obs_advice`` adds greedy's order to the observation.

It conditions on the teacher's state distribution (no DAgger) and on the scores of the rollout's own model; it says
how much of the teacher each loss can express from one unit's observation, not how a trained student plays.
``--students RUN ...`` also plays each trained run on its own states (tuning episodes from 10,000) and scores its
headings there against the teacher's and greedy's (:func:`on_student_states`).

    python -m uavsearch.experiments.imitation --episodes 120 --out out/imitation [--students RUN ...]
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

import numpy as np

IMITATION_TRAIN_SEED = 300_000_000  # the teacher's episodes to fit on: apart from training's, tuning's, evaluation's
IMITATION_TEST_SEED = 300_001_000
LOSSES = ("regression", "classification")


def collect(scenario, episodes: int, seed: int, teacher_kwargs: dict | None = None, progress=None) -> dict:
    """Arrays over the UAV rows of ``episodes`` teacher-played episodes (seeds ``seed``, ``seed + 1``, ...):
    ``obs`` (own observation), ``heading`` (the teacher's), ``scores`` (N_h simulated scores), ``greedy`` (greedy's
    heading), ``episode``; and ``success``, the teacher's success rate over them."""
    import uavsearch
    from uavsearch.teams.greedy import GreedyTeam
    from uavsearch.teams.rollout import RolloutTeam

    kwargs = {"horizon": 40, "search_buoys": 2, **(teacher_kwargs or {})}
    env = uavsearch.parallel_env(scenario, scenario.level, "discrete", shared_spaces=True)
    teacher = RolloutTeam(env, seed=seed, **kwargs)
    greedy = GreedyTeam(env, search_buoys=kwargs["search_buoys"])
    rows: dict[str, list] = {"obs": [], "heading": [], "scores": [], "greedy": [], "episode": []}
    successes = 0
    for k in range(episodes):
        obs, infos = env.reset(seed=seed + k)
        teacher.reset()
        greedy.reset()
        while env.agents:
            orders, _ = teacher.predict(obs)
            advice = greedy.plan(env.picture())
            for i, agent in enumerate(env.possible_agents[: scenario.n_uavs]):
                if teacher.last_scores[i] is None:
                    continue
                rows["obs"].append(np.array(obs[agent], dtype=np.float32))
                rows["heading"].append(int(orders[agent][0]))
                rows["scores"].append(teacher.last_scores[i])
                rows["greedy"].append(int(advice[i][0]))
                rows["episode"].append(k)
            obs, _, _, _, infos = env.step(orders)
        successes += bool(infos[env.possible_agents[0]]["success"])
        if progress is not None:
            progress.update(1)
    env.close()
    data = {key: np.array(v) for key, v in rows.items()}
    data["success"] = np.array(successes / episodes)
    return data


def on_student_states(run_dir, episodes: int, seed: int, teacher_kwargs: dict | None = None, progress=None) -> dict:
    """A trained run plays ``episodes`` episodes (its deterministic actions); at each of its UAV states the teacher
    and greedy plan from the same picture. Returns the student's success, its heading agreement with the teacher,
    greedy's, and the mean regret (teacher's scores) of the student's and greedy's headings on those states."""
    from pathlib import Path

    from uavsearch import evaluation
    from uavsearch.game.actions import decode
    from uavsearch.teams.greedy import GreedyTeam
    from uavsearch.teams.rollout import RolloutTeam

    _, _, model = evaluation.load_run(Path(run_dir))
    sc = evaluation.trained_scenario(Path(run_dir))
    env = evaluation.model_env(model, sc, sc.level)
    student = evaluation.TrainedTeam(model, env)
    kwargs = {"horizon": 40, "search_buoys": 2, **(teacher_kwargs or {})}
    teacher, greedy = RolloutTeam(env, seed=seed, **kwargs), GreedyTeam(env, search_buoys=kwargs["search_buoys"])
    mine, theirs, greedys, scores, successes = [], [], [], [], 0
    for k in range(episodes):
        obs, infos = env.reset(seed=seed + k)
        teacher.reset()
        greedy.reset()
        student_start = True
        while env.agents:
            pic = env.picture()
            advice = greedy.plan(pic)
            taught = teacher.plan(pic)
            actions, _ = student.predict(obs, episode_start=np.array([student_start]))
            student_start = False
            for i, agent in enumerate(env.possible_agents[: sc.n_uavs]):
                if teacher.last_scores[i] is None:
                    continue
                mine.append(decode(agent, actions[agent], env.action_mode, sc.n_headings, len(actions[agent]))[0])
                theirs.append(taught[i][0])
                greedys.append(advice[i][0])
                scores.append(teacher.last_scores[i])
            obs, _, _, _, infos = env.step(actions)
        successes += bool(infos[env.possible_agents[0]]["success"])
        if progress is not None:
            progress.update(1)
    env.close()
    mine, theirs, greedys, q = np.array(mine), np.array(theirs), np.array(greedys), np.array(scores)
    return {"run": str(run_dir), "success": successes / episodes, "states": len(mine),
            "student_agreement": float(np.mean(mine == theirs)), "greedy_agreement": float(np.mean(greedys == theirs)),
            "student_regret": regret(mine, q), "greedy_regret": regret(greedys, q)}


def regret(headings: np.ndarray, scores: np.ndarray) -> float:
    """Mean over rows of max score - the score of ``headings`` (an untried heading counts as the worst tried)."""
    q = np.where(np.isnan(scores), np.nanmin(scores, axis=1, keepdims=True), scores)
    return float(np.mean(q.max(1) - q[np.arange(len(headings)), headings]))


def _features(data: dict, advice: bool, n_headings: int) -> np.ndarray:
    x = data["obs"].astype(np.float32)
    if advice:
        x = np.concatenate([x, np.eye(n_headings, dtype=np.float32)[data["greedy"]]], axis=1)
    return x


def fit(train: dict, test: dict, loss: str, advice: bool = False, epochs: int = 30, seed: int = 0,
        net_arch=(256, 256), n_headings: int = 8) -> dict:
    """Fit an MLP (tanh, Adam 1e-3, batches of 512) on ``train``; its heading agreement and regret on both sets."""
    import torch as th

    if loss not in LOSSES:
        raise ValueError(f"loss = {loss!r}; allowed: {', '.join(LOSSES)}")
    th.manual_seed(seed)
    xtr, xte = (th.as_tensor(_features(d, advice, n_headings)) for d in (train, test))
    ytr = th.as_tensor(train["heading"])
    layers, width = [], xtr.shape[1]
    for size in net_arch:
        layers += [th.nn.Linear(width, size), th.nn.Tanh()]
        width = size
    net = th.nn.Sequential(*layers, th.nn.Linear(width, 2 if loss == "regression" else n_headings))
    angles = 2 * math.pi * ytr.double() / n_headings
    target = th.stack([th.cos(angles), th.sin(angles)], 1).float()
    opt = th.optim.Adam(net.parameters(), lr=1e-3)
    gen = th.Generator().manual_seed(seed)
    for _ in range(epochs):
        for idx in th.randperm(len(xtr), generator=gen).split(512):
            out = net(xtr[idx])
            if loss == "regression":
                err = ((out - target[idx]) ** 2).sum(1).mean()
            else:
                err = th.nn.functional.cross_entropy(out, ytr[idx])
            opt.zero_grad()
            err.backward()
            opt.step()

    def headings(x):
        with th.no_grad():
            out = net(x)
        if loss == "classification":
            return out.argmax(1).numpy()
        return (th.round(th.atan2(out[:, 1], out[:, 0]) / (2 * math.pi / n_headings)) % n_headings).long().numpy()

    htr, hte = headings(xtr), headings(xte)
    return {"loss": loss, "advice": advice, "train_agreement": float(np.mean(htr == train["heading"])),
            "test_agreement": float(np.mean(hte == test["heading"])), "test_regret": regret(hte, test["scores"])}


def main(argv: list[str] | None = None) -> int:
    from tqdm.auto import tqdm

    from uavsearch.scenario import load_scenario

    p = argparse.ArgumentParser(prog="python -m uavsearch.experiments.imitation", description=__doc__.split("\n")[0])
    p.add_argument("--scenario", default="surveillance")
    p.add_argument("--level", type=int, default=1)
    p.add_argument("--episodes", type=int, default=120, help="teacher episodes in each of the two sets")
    p.add_argument("--horizon", type=int, default=40, help="the rollout teacher's horizon")
    p.add_argument("--epochs", type=int, default=30)
    p.add_argument("--out", default="out/imitation")
    p.add_argument("--threads", type=int, default=1, help="torch threads (small nets: more cost more than they give)")
    p.add_argument("--students", nargs="*", default=[], metavar="RUN", help="trained run folders to play on their own "
                   "states (tuning episodes from 10,000)")
    p.add_argument("--student-episodes", type=int, default=30)
    p.add_argument("--no-progress", action="store_true")
    a = p.parse_args(argv)
    if a.episodes < 1 or a.epochs < 1:
        p.error(f"--episodes = {a.episodes}, --epochs = {a.epochs}; allowed: whole numbers >= 1")
    import torch

    torch.set_num_threads(max(1, a.threads))
    sc = load_scenario(a.scenario, a.level)
    if a.students:
        from uavsearch.evaluation import find_runs

        try:
            found = find_runs(a.students)
        except FileNotFoundError as err:
            p.error(str(err).replace("--runs", "--students"))
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    sets = {}
    with tqdm(total=2 * a.episodes, desc="teacher episodes", unit="ep", disable=a.no_progress) as bar:
        for name, seed in (("train", IMITATION_TRAIN_SEED), ("test", IMITATION_TEST_SEED)):
            path = out / f"{name}.npz"
            if path.is_file():  # a set already played (same command): reused
                sets[name] = dict(np.load(path))
                bar.update(a.episodes)
                continue
            sets[name] = collect(sc, a.episodes, seed, {"horizon": a.horizon}, progress=bar)
            np.savez_compressed(path, **sets[name])
    test = sets["test"]
    rows = [{"loss": "greedy's heading", "advice": "", "train_agreement": "",
             "test_agreement": float(np.mean(test["greedy"] == test["heading"])),
             "test_regret": regret(test["greedy"], test["scores"])}]
    rows += [fit(sets["train"], test, loss, advice, a.epochs, n_headings=sc.n_headings)
             for advice in (False, True) for loss in LOSSES]
    with open(out / "imitation.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    lines = [f"Teacher: rollout (horizon {a.horizon}, 2 search buoys), {a.scenario} level {a.level}; success "
             f"{float(sets['train']['success']):.1%} / {float(test['success']):.1%} on the train / test episodes; "
             f"{len(sets['train']['heading'])} / {len(test['heading'])} UAV states.", "",
             "| imitator | advice | train agreement | test agreement | test regret |", "|---|---|---|---|---|"]
    for r in rows:
        train = f"{r['train_agreement']:.3f}" if r["train_agreement"] != "" else ""
        advice = {True: "yes", False: "no"}.get(r["advice"], "")
        lines.append(f"| {r['loss']} | {advice} | {train} | {r['test_agreement']:.3f} | {r['test_regret']:.4f} |")
    if a.students:
        from uavsearch.training.tune import TUNE_SEED

        with tqdm(total=len(found) * a.student_episodes, desc="student episodes", unit="ep",
                  disable=a.no_progress) as bar:
            students = [on_student_states(run, a.student_episodes, TUNE_SEED, {"horizon": a.horizon}, bar)
                        for run in found]
        with open(out / "students.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(students[0]))
            w.writeheader()
            w.writerows(students)
        lines += ["", f"On each student's own states ({a.student_episodes} episodes from {TUNE_SEED}):", "",
                  "| run | success | UAV states | student = teacher | greedy = teacher | student regret | greedy regret |",
                  "|---|---|---|---|---|---|---|"]
        lines += [f"| {r['run']} | {r['success']:.1%} | {r['states']} | {r['student_agreement']:.3f} | "
                  f"{r['greedy_agreement']:.3f} | {r['student_regret']:.4f} | {r['greedy_regret']:.4f} |"
                  for r in students]
    (out / "imitation.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"wrote {out / 'imitation.md'} and {out / 'imitation.csv'}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
