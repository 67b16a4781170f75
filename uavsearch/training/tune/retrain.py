"""Retrain a study's best configurations on fresh seeds at full budget (issue 33: the 3 best, 3 seeds each).

The study's own command with two flags more:

    python train.py ... --optimize --study-name madsac-discrete-s1 ... --retrain-best 3 --retrain-seeds 100,101,102

reads the study (no trial is started, failed or queued), takes its ``--retrain-best`` best complete trials (by the
objective, the earlier trial on a tie) and the untuned recipe's trial (the study's base trial: the row the tuned ones
are compared with, paired over the same seeds), writes each one's hparams file (``best.yml``'s format:
``retrain/trial_<n>.yml``), and trains each on every seed of ``--retrain-seeds`` (disjoint from the study's trial
seeds) with the study's budget (``--timesteps``, ``--episodes``), ``--n-jobs`` runs at a time, into
``retrain/trial_<n>/<algo>/<scenario>-<level>_s<seed>/``. Each run checkpoints every :data:`SAVE_FREQ` agent-steps;
the same command again keeps the finished runs and continues a killed one from its newest checkpoint.
``retrain/rows.md|csv`` list the rows (the trial, its study score, its folder) and the ``evaluate.py`` commands that
play them, paired with the untuned row, on Table 8's episodes and (for final claims only) the confirmation block;
then the same with each run's checkpoint chosen on tuning episodes (``select_checkpoint``, ``--load selected``).
"""

from __future__ import annotations

import csv
import dataclasses
import io
from pathlib import Path

from uavsearch.config import ConfigError
from uavsearch.training.tune import TUNE_SEED

SAVE_FREQ = 50_000  # agent-steps between a retrained run's checkpoints: a killed session loses at most these
SELECT_SEED = 20_000  # tuning episodes that choose a retrained run's checkpoint (the study's trials: 10,000 up)


def trial_seeds(spec) -> set[int]:
    """The training seeds the study's trials train on (``--seed`` .. ``--seed + --trial-seeds - 1``)."""
    first = spec.setup.train.seed
    return set(range(first, first + spec.setup.trial_seeds))


def chosen_trials(spec, study, best: int) -> tuple[list, object]:
    """(the ``best`` best complete trials (the objective, then the trial number), then the base trial (the untuned
    recipe) where it is not among them; the trial that is the untuned row): ConfigError when the study has no
    complete trial or no base trial."""
    from optuna.trial import TrialState

    done = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    if not done:
        raise ConfigError(f"--retrain-best: study {spec.study_name!r} has no complete trial yet")
    if len(spec.setup.objectives) > 1:
        raise ConfigError("--retrain-best: a study of one objective; allowed: --objectives success")
    sign = 1 if spec.directions[0] == "maximize" else -1
    ranked = sorted(done, key=lambda t: (-sign * t.value, t.number))[:best]
    base = [t for t in study.get_trials(deepcopy=False) if t.user_attrs.get("base_trial")]
    if not base:
        raise ConfigError(f"--retrain-best: study {spec.study_name!r} holds no base trial (the untuned recipe; "
                          "a study run with --no-base-trial); allowed: a study that queued it")
    # a retried base trial keeps the same parameters: the complete one, else the first
    untuned = min(base, key=lambda t: (t.state != TrialState.COMPLETE, t.number))
    same = [t for t in ranked if t.params == untuned.params]
    return ranked + ([] if same else [untuned]), (same[0] if same else untuned)


def _train(args, threads: int) -> int:
    """One retrained run, in a worker process (``train.py``'s own training, :func:`experiment.train`)."""
    import torch

    from uavsearch.training.experiment import train
    from uavsearch.training.tune.objective import train_argv

    torch.set_num_threads(threads)
    train(args, train_argv(args))
    return 0


def run_args(spec, hparams: Path, seed: int, log_dir: Path):
    """The :class:`TrainArgs` of one retrained run: the study's scenario and budget, the trial's hparams file
    (the study's ``--set`` values are in it), checkpoints every :data:`SAVE_FREQ` agent-steps; continued from its
    newest checkpoint where a killed run left one, trained again (the folder moved aside) where it left none."""
    from uavsearch.training.checkpoints import newest_complete
    from uavsearch.training.experiment import run_name

    args = dataclasses.replace(spec.setup.train, seed=seed, log_dir=str(log_dir), hparams=str(hparams), set=(),
                               save_freq=SAVE_FREQ, progress=False, resume=None, run_dir=None, overwrite=False,
                               eval_freq=0)
    run_dir = run_name(args, Path(str(args.scenario)).stem)
    if run_dir.exists() and newest_complete(run_dir) is not None:
        return dataclasses.replace(args, run_dir=str(run_dir), resume=str(run_dir))
    return dataclasses.replace(args, overwrite=run_dir.exists())  # a folder of this command's, killed early


def finished(run_dir: Path) -> bool:
    """The run trained to its end (its final model and config.yml, no checkpoint of a stop pending)."""
    from uavsearch.training.checkpoints import final_progress

    return (run_dir / "model.zip").is_file() and (run_dir / "config.yml").is_file() and \
        final_progress(run_dir) is not None


def retrain(spec, best: int, seeds: list[int], progress: bool = True) -> Path:
    """The module's docstring; returns the ``retrain`` folder."""
    import optuna

    from uavsearch.evaluation import executors
    from uavsearch.training.checkpoints import atomic_write_files
    from uavsearch.training.experiment import run_name
    from uavsearch.training.tune.study import check_scoring, make_storage, trial_text

    if clash := sorted(set(seeds) & trial_seeds(spec)):
        raise ConfigError(f"--retrain-seeds: {', '.join(map(str, clash))} trained the study's trials; allowed: "
                          f"fresh seeds (not {', '.join(map(str, sorted(trial_seeds(spec))))})")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    try:
        study = optuna.load_study(study_name=spec.study_name, storage=make_storage(spec))
    except KeyError:
        raise ConfigError(f"--study-name {spec.study_name}: no such study in its storage; allowed: a study this "
                          "command ran") from None
    check_scoring(spec, study)  # the budget it retrains at is the one its trials were scored at
    rows, untuned = chosen_trials(spec, study, best)
    out = Path(spec.study_dir) / "retrain"
    tr = spec.setup.train
    files, table, jobs = {}, [], []
    for t in rows:
        name = "untuned" if t is untuned else f"trial_{t.number}"
        hp = out / f"trial_{t.number:04d}.yml"
        files[hp] = trial_text(spec, t, hp, "untuned trial" if t is untuned else "trial")
        log_dir = out / f"trial_{t.number:04d}"
        runs = [run_name(dataclasses.replace(tr, seed=s, log_dir=str(log_dir)), Path(str(tr.scenario)).stem)
                for s in seeds]
        table.append({"row": name, "trial": t.number, "study_score": t.value, "hparams": str(hp),
                      "runs": str(log_dir / tr.algo)})
        jobs += [(hp, s, log_dir) for s, r in zip(seeds, runs) if not finished(r)]
    atomic_write_files({**files, **rows_files(table, out, tr)})
    print(f"retraining {len(rows)} rows x {len(seeds)} seeds: {len(jobs)} runs to train, {len(rows) * len(seeds) - len(jobs)} "
          f"finished before; {out}", flush=True)
    if jobs:
        from uavsearch.training.tune.objective import train_argv

        executor = executors.make_executor("local", min(spec.n_jobs, len(jobs)), None, processes=True)
        runs = [run_args(spec, hp, s, log_dir) for hp, s, log_dir in jobs]
        for k, _ in executor.run(_train, [(a, spec.threads) for a in runs]):
            print(f"trained: python train.py {' '.join(train_argv(runs[k]))}", flush=True)
    print((out / "rows.md").read_text(), end="")
    return out


def rows_files(table: list[dict], out: Path, tr) -> dict[Path, str]:
    """``rows.csv`` and ``rows.md`` (the rows and the evaluate.py commands that play them)."""
    text = io.StringIO(newline="")
    w = csv.DictWriter(text, fieldnames=["row", "trial", "study_score", "hparams", "runs"])
    w.writeheader()
    w.writerows(table)
    runs = " ".join(f"{r['row']}={r['runs']}" for r in table)
    md = ["| row | trial | study score | hparams | runs |", "|---|---|---|---|---|"]
    for r in table:
        score = "" if r["study_score"] is None else f"{r['study_score']:.4f}"
        md.append(f"| {r['row']} | {r['trial']} | {score} | {r['hparams']} | {r['runs']} |")
    md += ["", "Played paired with the untuned row (Table 8's episodes; the confirmation block for final claims only):",
           "", *_evaluate_lines(runs, tr, out, ""),
           "", "Each run's checkpoint chosen on tuning episodes other than the study's (its trials were scored on "
               f"{TUNE_SEED:,} up), then the same two tables with --load selected:", "",
           f"    python -m uavsearch.analysis.select_checkpoint {' '.join(r['runs'] for r in table)} --seed "
           f"{SELECT_SEED} --out {out / 'selection'}",
           *_evaluate_lines(runs, tr, out, "selected")]
    return {out / "rows.csv": text.getvalue(), out / "rows.md": "\n".join(md) + "\n"}


def _evaluate_lines(runs: str, tr, out: Path, load: str) -> list[str]:
    """The evaluate.py commands of the rows on Table 8's episodes and the confirmation block (``load``: '' for the
    final models, ``selected`` for the chosen checkpoints)."""
    flag, suffix = (f" --load {load}", f"-{load}") if load else ("", "")
    return [f"    python evaluate.py --runs {runs}{flag} --reference untuned --scenario {tr.scenario} --level {tr.level} "
            f"--episodes-block {block} --out {out / (block + suffix)}" for block in ("table8", "confirmation")]
