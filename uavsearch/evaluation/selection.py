"""A run's checkpoint chosen on tuning episodes: which of its saved models plays best (early stopping, chosen on the
tuning block and reported on the others).

A run keeps a model every ``save_freq`` agent-steps (``checkpoints/``) and its final ``model.zip``. An off-policy
learner's success can peak mid-training and fall after (the discrete MADSAC study, docs/tuning.md). SB3's
EvalCallback keeps the best mean return on its own evaluation episodes (``best_model.zip``); this plays every
saved model of the run on the same tuning episodes (10,000..89,999: episodes that choose), takes the highest
success, and writes into the run folder:

- ``selection.csv``: one row per saved model (its file, agent-steps, successes out of the episodes, the Wilson 95%
  interval, mean completion time in minutes);
- ``selection.png``: success against agent-steps, the chosen model marked;
- ``selected.yml``: the chosen model's file, its steps and success, and the episodes it was chosen on.
  ``evaluate.py --load selected`` plays that file; Table 8's episodes and the confirmation block, which did not
  choose it, then say how well it plays.

The rule: the highest success on these episodes; on a tie the later model (more training for the same score).
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import yaml

from uavsearch.config import ConfigError

SELECTED = "selected.yml"
TABLE = "selection.csv"
CURVE = "selection.png"
FINAL = "model.zip"
LOADS = ("final", "selected")  # evaluate.py --load: the final model, or the one selected.yml names
COLUMNS = ["model", "num_timesteps", "episodes", "successes", "success", "success_ci95_low", "success_ci95_high",
           "completion_min"]


@dataclass(frozen=True)
class Candidate:
    """One saved model of a run: its file relative to the run folder, and the agent-steps it was saved at."""

    model: str
    num_timesteps: int


def candidates(run_dir: Path) -> list[Candidate]:
    """Every saved model of ``run_dir`` whose file is whole (the checkpoints' manifests, ``checkpoints/*.json``,
    and the final model's, ``model.json``: the model file they name, at the size they give; an older checkpoint's
    replay buffer, deleted once a newer one is saved, is not needed to play it), by agent-steps, the final model
    last on a tie. A final ``model.zip`` written before manifests existed counts too. ConfigError when there is
    none."""
    import json

    from uavsearch.training.checkpoints import CHECKPOINTS, FINAL_MANIFEST, Checkpoint, num_timesteps

    run_dir = Path(run_dir)
    found = []
    for manifest in [*sorted((run_dir / CHECKPOINTS).glob("*.json")), run_dir / FINAL_MANIFEST]:
        try:
            data = json.loads(manifest.read_text())
            entry = data["files"]["model"]
            path = manifest.parent / entry["name"]
            if path.is_file() and path.stat().st_size == entry["bytes"]:
                found.append(Candidate(path.relative_to(run_dir).as_posix(), int(data["num_timesteps"])))
        except (OSError, ValueError, KeyError, TypeError):
            continue  # no manifest, a pending final one, or not one of ours
    if not (run_dir / FINAL_MANIFEST).exists() and (run_dir / FINAL).is_file():
        found.append(Candidate(FINAL, num_timesteps(Checkpoint(run_dir / FINAL, None, None, None, None))))
    out = sorted(set(found), key=lambda c: (c.num_timesteps, c.model == FINAL, c.model))
    if not out:
        raise ConfigError(f"{run_dir}: no saved model (neither model.zip nor a checkpoint with its manifest); "
                          "allowed: a run folder train.py wrote")
    return out


def choose(rows: list[dict]) -> dict:
    """The row of the model to keep (:data:`COLUMNS`; ``rows`` by agent-steps): the highest success, the later on a
    tie."""
    return max(reversed(rows), key=lambda r: r["success"])


def table_rows(cands: list[Candidate], episodes: list[list]) -> list[dict]:
    """:data:`COLUMNS` rows, one per candidate, from its played episodes (``uavsearch.evaluation.Episode``)."""
    import numpy as np

    from uavsearch.evaluation.stats import wilson_interval

    out = []
    for c, eps in zip(cands, episodes):
        wins = sum(e.success for e in eps)
        low, high = wilson_interval(wins, len(eps))
        out.append({"model": c.model, "num_timesteps": c.num_timesteps, "episodes": len(eps), "successes": wins,
                    "success": wins / len(eps), "success_ci95_low": low, "success_ci95_high": high,
                    "completion_min": float(np.mean([e.completion_min for e in eps]))})
    return out


def selected_text(chosen: dict, final: dict | None, seed: int, command: str) -> str:
    """``selected.yml``: the chosen model and what it was chosen on."""
    data = {"model": chosen["model"], "num_timesteps": chosen["num_timesteps"],
            "success": round(chosen["success"], 6), "final_success": None if final is None else round(final["success"], 6),
            "block": "tuning", "seed": seed, "episodes": chosen["episodes"],
            "rule": "the highest success on these episodes; on a tie the later model", "command": command}
    return ("# The run's model chosen on tuning episodes (uavsearch.evaluation.selection); evaluate.py --load selected\n"
            "# plays `model`. Report it on episodes that did not choose it (table8, confirmation).\n"
            + yaml.safe_dump(data, sort_keys=False))


def csv_text(rows: list[dict]) -> str:
    text = io.StringIO(newline="")
    w = csv.DictWriter(text, fieldnames=COLUMNS)
    w.writeheader()
    w.writerows({k: (f"{v:.4f}" if isinstance(v, float) else v) for k, v in r.items()} for r in rows)
    return text.getvalue()


def curve_png(rows: list[dict], chosen: dict, title: str) -> bytes:
    """Success (Wilson 95% band) against agent-steps, the chosen model marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = [r["num_timesteps"] for r in rows]
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.fill_between(x, [r["success_ci95_low"] for r in rows], [r["success_ci95_high"] for r in rows], alpha=0.25,
                    label="Wilson 95%")
    ax.plot(x, [r["success"] for r in rows], marker="o", label="success")
    ax.plot([chosen["num_timesteps"]], [chosen["success"]], marker="*", markersize=16, linestyle="none",
            label=f"chosen ({chosen['model']})")
    ax.set(xlabel="agent-steps", ylabel=f"success on {rows[0]['episodes']} tuning episodes", ylim=(0, 1), title=title)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    png = io.BytesIO()
    fig.savefig(png, format="png", dpi=100)
    plt.close(fig)
    return png.getvalue()


def read_selected(run_dir: Path) -> dict:
    """The run's ``selected.yml``, checked: its model file exists in the run folder. ConfigError naming the run and
    the command that writes it otherwise."""
    run_dir = Path(run_dir)
    path = run_dir / SELECTED
    if not path.is_file():
        raise ConfigError(f"{run_dir}: no {SELECTED}; allowed: a run whose checkpoints were played on tuning "
                          f"episodes first (python -m uavsearch.analysis.select_checkpoint {run_dir})")
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as err:
        raise ConfigError(f"{path}: not readable as YAML ({' '.join(str(err).split())[:200]})") from None
    model = data.get("model") if isinstance(data, dict) else None
    if not isinstance(model, str) or Path(model).is_absolute() or ".." in Path(model).parts \
            or not (run_dir / model).is_file():
        raise ConfigError(f"{path}: model = {model!r}; allowed: a model file of this run folder (as "
                          "select_checkpoint writes it)")
    return data


def model_file(run_dir: Path, load: str) -> str:
    """The model file (relative to the run folder) that ``evaluate.py --load LOAD`` plays: ``final``, the run's
    ``model.zip``; ``selected``, the one its ``selected.yml`` names."""
    if load == "final":
        return FINAL
    if load == "selected":
        return read_selected(run_dir)["model"]
    raise ConfigError(f"--load {load!r}; allowed: {', '.join(LOADS)}")


__all__ = ["COLUMNS", "CURVE", "Candidate", "LOADS", "SELECTED", "TABLE", "candidates", "choose", "csv_text", "curve_png",
           "model_file", "read_selected", "selected_text", "table_rows"]
