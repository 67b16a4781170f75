"""The measurement behind docs/training.md's "Choosing a checkpoint on tuning episodes" (2026-12-25, the study at 28
complete trials): does the checkpoint a study run scored best at beat its final model on fresh tuning episodes?

    python docs/tuning/checkpoint_choice.py out/tune/optuna/madsac-discrete-s1 docs/tuning/checkpoint_choice.csv

For every seed-run of the study's complete trials: the checkpoint of its best study evaluation (tuning episodes
10,000..10,199, its trial_evaluations.json; the first on a tie), and its final model, each played on episodes
20,000..20,399. Columns: trial, seed, best (its index among the evaluations), evaluations, best_eval and final_eval
(their study scores), then each model's 400 outcomes as a string of 0/1 (empty where the best is the final model).
"""
import csv
import json
import sys
from pathlib import Path

import numpy as np
import torch
from scipy import stats

from uavsearch.algos.run_folder import read_policy_state
from uavsearch.evaluation.play import TrainedTeam, load_run, model_env, run_episode, trained_scenario

SEED, N = 20_000, 400


def main(study: Path, out: Path) -> None:
    torch.set_num_threads(1)
    done = {int(r["number"]) for r in csv.DictReader(open(study / "trials.csv")) if r["state"] == "COMPLETE"}
    rows = []
    for tdir in sorted((study / "trials").glob("trial_*")):
        if int(tdir.name[6:]) not in done:
            continue
        for sdir in sorted(tdir.glob("seed_*")):
            ev = json.load(open(sdir / "trial_evaluations.json"))
            k = int(np.argmax([e["success"] for e in ev]))
            row = [tdir.name, sdir.name, k, len(ev), ev[k]["success"], ev[-1]["success"], "", ""]
            if k < len(ev) - 1:
                _, _, model = load_run(sdir)
                sc = trained_scenario(sdir)
                for col, path in ((6, sdir / "checkpoints" / f"evaluation_{ev[k]['timesteps']}_steps.zip"),
                                  (7, sdir / "model.zip")):
                    model.policy.load_state_dict(read_policy_state(path, "cpu"))
                    env = model_env(model, sc, sc.level)
                    team = TrainedTeam(model, env)
                    row[col] = "".join("1" if run_episode(env, team, SEED + e).success else "0" for e in range(N))
                    env.close()
            print(*row[:6], flush=True)
            rows.append(row)
    with open(out, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["trial", "seed", "best", "evaluations", "best_eval", "final_eval", "best_outcomes", "final_outcomes"])
        w.writerows(rows)
    d = np.array([0.0 if not r[6] else np.mean([c == "1" for c in r[6]]) - np.mean([c == "1" for c in r[7]])
                  for r in rows])
    low, high = stats.t.interval(0.95, len(d) - 1, d.mean(), stats.sem(d))
    print(f"{len(d)} seed-runs: best checkpoint minus final {100 * d.mean():+.1f} [{100 * low:+.1f}, {100 * high:+.1f}]")


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
