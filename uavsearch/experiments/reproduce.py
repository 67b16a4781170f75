"""``python -m uavsearch.reproduce PIECE``: the paper's evidence as fixed lists of runs and evaluations.

Pieces (each a :class:`~uavsearch.experiments.runs.Plan`, then its tables and figures):

- ``table8``: rule, greedy, random and every learner of :data:`LEARNERS` (3 seeds each) on surveillance level 1,
  evaluated on episodes 0..199 against greedy on the same episodes (``evaluate.py --reference greedy``), and again on
  the confirmation block (90,000..94,999, ``table8-confirmation``): the figures a final claim is made on;
- ``figures``: table8's runs, then Fig. 3 (MADSAC's completion time and success over training), Fig. 4 (the return
  of MADSAC, MADDPG and SAC over training, convergence marked), Table 8 as bars, and one episode per team;
- ``escalation``: rule, greedy and random on all 9 (mode, level) cells; MADSAC and each mode's best learned team
  (:func:`best_learner`: a student trained on that mode) trained on level 1 of each mode (3 seeds each) and
  evaluated on its levels 1-3; a table and a heat map;
- ``ablations``: MADSAC on surveillance level 1 without each of the paper's knowledge components
  (:data:`ABLATIONS`, 3 seeds each), each row against the full method on the same episodes;
- ``all``: the four.

Runs are shared between pieces (table8's MADSAC is escalation's surveillance row and the ablations' full method), a
finished run is skipped, an unfinished one resumed, a finished one of the same command elsewhere (``--reuse``) is
used as it is. ``--quick`` runs the same lists on tiny budgets (:data:`QUICK`): minutes, for tests and a first look.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
from dataclasses import dataclass, replace
from pathlib import Path

from uavsearch import cli
from uavsearch.config import ConfigError
from uavsearch.evaluation import executors
from uavsearch.evaluation.blocks import BLOCKS
from uavsearch.experiments.runs import REPO, EvalSpec, Plan, RunSpec, execute, format_plan, plan_status, write_timings
from uavsearch.scenario import MODES

PIECES = ("table8", "figures", "escalation", "ablations", "all")
BASELINES = ("rule", "greedy", "random")
LEVELS = (1, 2, 3)


@dataclass(frozen=True)
class Learner:
    """A learned row: ``train.py --algo ALGO --hparams hparams/recipes/RECIPE.yml`` (the recipe file that every
    shipped model and Table 8 row has: :func:`recipe_learner`), and ``--set`` overrides.

    :param family: ``off`` (the SAC family and MADDPG: the paper's 2,000 episodes) or ``on`` (PPO: 3M agent-steps)
    :param timesteps: this row's own budget (agent-steps, no episode cap) in the full budget, where its recipe gives
        none (a recipe's ``n_timesteps`` for the run's scenario is its budget, either family's: ``madsac-3m``);
        ``--quick`` gives every row a tiny one
    :param recipe: the name of its file in ``hparams/recipes/``
    """

    label: str
    algo: str
    title: str
    sets: tuple[str, ...] = ()
    family: str = "off"
    timesteps: int | None = None
    recipe: str | None = None

    @property
    def hparams(self) -> str | None:
        """Its recipe file, relative to the repository (``train.py --hparams``)."""
        return None if self.recipe is None else f"hparams/recipes/{self.recipe}.yml"


def recipe_learner(name: str, family: str = "off") -> Learner:
    """The learned row of ``hparams/recipes/<name>.yml``: its ``algo``, and its ``about`` as the title."""
    from uavsearch.config import read_yaml
    from uavsearch.training.hparams import recipe_path

    data = read_yaml(recipe_path(name), "a recipe: algo, about and hparams entries")
    return Learner(name, data["algo"], data.get("about", name), family=family, recipe=name)


# Table 8's learned rows, in order: every algorithm of train.py --algo, then the best learned teams so far; each row's
# recipe is its file in hparams/recipes/ (docs/training.md says what each adds). A new row is a new recipe and a name
# here.
LEARNERS: tuple[Learner, ...] = tuple(recipe_learner(name, family) for name, family in (
    ("madsac", "off"), ("madsac-tuned", "off"), ("sac-discrete", "off"), ("maddpg-discrete", "off"),
    ("sac-discrete-madsac-tuned", "off"), ("maddpg-discrete-madsac-tuned", "off"), ("madsac-3m", "off"),
    ("sac-discrete-3m", "off"), ("maddpg-discrete-3m", "off"), ("madsac-continuous", "off"),
    ("sac", "off"), ("maddpg", "off"), ("ippo", "on"), ("mappo", "on"), ("mappo-distill", "on"),
    ("mappo-rollout-distill", "on"), ("mappo-rollout-keep", "on"), ("mappo-plan-keep", "on"),
    ("mappo-plan4-keep", "on"), ("mappo-plan4-reports", "on"), ("mappo-plan4-late", "on"),
    ("mappo-plan4-advised", "on"), ("mappo-beam-advised", "on")))
# the best learned team so far on surveillance level 1 (README, Results): a distilled copy of the beam-searched plan
BEST = "mappo-beam-advised"
# Greedy with 2 search buoys as the teacher: the best learned team on interception (2M agent-steps) and
# countermeasures (4M, the recipe's countermeasures entry) level 1 (docs/results.md, "Per-mode students")
_GREEDY2 = recipe_learner("mappo-greedy2-distill", "on")
MODE_BEST: dict[str, Learner] = {"interception": _GREEDY2,
                                 "countermeasures": replace(_GREEDY2, label="mappo-greedy2-distill-4m")}
BEST_LABEL = "best-learned"  # escalation's row of each mode's own best learned team
FIG4 = ("madsac", "maddpg-discrete", "sac-discrete")  # the paper's Fig. 4: its three learners, on its actions


@dataclass(frozen=True)
class Ablation:
    """MADSAC without one knowledge component: ``--set`` overrides; ``game``: it changes the game the team plays
    (then it is evaluated on its own training scenario)."""

    label: str
    title: str
    sets: tuple[str, ...]
    game: bool = False


ABLATIONS: tuple[Ablation, ...] = (
    Ablation("uniform-prior", "uniform prior (no intelligence)", ("env_kwargs.prior_uniform_weight=1.0",), True),
    Ablation("no-bayes", "no Bayes update (belief = the predicted prior)", ("env_kwargs.belief_update=false",), True),
    Ablation("no-pheromone", "no pheromone term (l2 = 0)", ("env_kwargs.reward.explore=0.0",)),
    Ablation("one-critic", "one critic instead of the twin", ("n_critics=1",)),
    Ablation("own-critic", "decentralized critic (own observation only)", ("critic_observes=own",)),
)


@dataclass(frozen=True)
class Budget:
    """How big the runs and evaluations are.

    :param seeds: training seeds of every learned row
    :param eval_episodes: evaluation episodes per team and cell (seeds 0..eval_episodes - 1)
    :param confirm_episodes: Table 8's episodes on the confirmation block (seeds 90,000.., for final claims only)
    :param off_policy: (``--timesteps``, ``--episodes``) of the off-policy learners
    :param on_policy: ``--timesteps`` of PPO
    :param save_freq: ``--save-freq`` (agent-steps between crash-safe checkpoints)
    :param extra: more ``--set`` overrides per family (``off``, ``on``) and for distillation (``distill``)
    :param window: team episodes in the training curves' rolling mean
    """

    seeds: tuple[int, ...]
    eval_episodes: int
    confirm_episodes: int
    off_policy: tuple[int | None, int | None]
    on_policy: int
    save_freq: int
    extra: tuple[tuple[str, tuple[str, ...]], ...] = ()
    window: int = 100
    row_budgets: bool = True  # a learner's own budget counts (False: every row gets off_policy or on_policy)

    def sets(self, key: str) -> tuple[str, ...]:
        return dict(self.extra).get(key, ())


# The paper's budget: 2,000 episodes for its learners (capped at 1M agent-steps), 3M agent-steps for PPO (README)
FULL = Budget(seeds=(0, 1, 2), eval_episodes=200, confirm_episodes=5000, off_policy=(1_000_000, 2000),
              on_policy=3_000_000, save_freq=100_000)
# Minutes in all: a few thousand agent-steps, learning from the first few hundred, a short PPO rollout, one round
# of distillation on a few episodes, 10 evaluation episodes
QUICK = Budget(seeds=(0, 1), eval_episodes=10, confirm_episodes=10, off_policy=(3000, None), on_policy=3072,
               save_freq=0, window=5,
               row_budgets=False, extra=(
    ("off", ("learning_starts=300", "buffer_size=5000")), ("on", ("n_steps=32",)),
    ("distill", ("distill.rounds=1", "distill.episodes=3", "distill.epochs=2", "distill.value_timesteps=0"))))


def learner_run(learner: Learner, budget: Budget, seed: int, scenario: str = "surveillance", level: int = 1,
                sets: tuple[str, ...] = (), label: str | None = None) -> RunSpec:
    """The run of ``learner`` with ``seed`` on ``scenario`` level ``level`` under ``budget``."""
    from uavsearch.config import parse_assignments
    from uavsearch.training.hparams import load_hparams

    extra = budget.sets(learner.family)
    cfg = load_hparams(learner.algo, scenario, None if learner.hparams is None else REPO / learner.hparams,
                       parse_assignments(list(learner.sets)))
    if getattr(getattr(cfg, "distill", None), "teacher", "none") != "none":
        extra += budget.sets("distill")
    steps, episodes = budget.off_policy if learner.family == "off" else (budget.on_policy, None)
    if budget.row_budgets:
        own = learner.timesteps
        if own is None and learner.recipe is not None and cfg.n_timesteps != load_hparams(learner.algo, scenario).n_timesteps:
            own = cfg.n_timesteps  # the recipe's own budget for this scenario
        if own is not None:  # agent-steps alone: an off-policy row at PPO's budget has no episode cap
            steps, episodes = own, None
    merged: dict[str, str] = {}  # one --set per key, the last one's value (train.py would take the last anyway)
    for s in learner.sets + sets + extra:
        key, _, value = s.partition("=")
        merged[key] = value
    return RunSpec(label or learner.label, learner.algo, scenario, level, seed,
                   tuple(f"{k}={v}" for k, v in merged.items()), steps, episodes, budget.save_freq, learner.hparams)


def _learner(label: str) -> Learner:
    return next(lr for lr in LEARNERS if lr.label == label)


@dataclass(frozen=True)
class Choice:
    """What to reproduce: the budget, the learned rows and ablations kept (``--only``), the outputs."""

    budget: Budget
    learners: tuple[Learner, ...] = LEARNERS
    ablations: tuple[Ablation, ...] = ABLATIONS


def table8_plan(c: Choice) -> Plan:
    runs = {lr.label: [learner_run(lr, c.budget, s) for s in c.budget.seeds] for lr in c.learners}
    rows = tuple((label, r) for label, rs in runs.items() for r in rs)
    ev = EvalSpec("table8", BASELINES, rows, episodes=c.budget.eval_episodes)
    # the same rows on the confirmation block: the figures a claim is made on, never used to choose anything
    confirm = EvalSpec("table8-confirmation", BASELINES, rows, episodes=c.budget.confirm_episodes,
                       seed=BLOCKS["confirmation"].start)
    return Plan([r for rs in runs.values() for r in rs], [ev, confirm])


def best_learner(mode: str) -> Learner:
    """The best learned team of ``mode`` at level 1, trained on that mode (the surveillance student does not carry
    over to the other modes: docs/results.md)."""
    return MODE_BEST.get(mode) or _learner(BEST)


def escalation_learners(c: Choice, mode: str) -> tuple[tuple[str, Learner], ...]:
    """(row label, learner) of ``mode``: MADSAC as specified and the mode's best learned team (rows kept by
    ``--only``: ``madsac``, and the surveillance best's label for the best-learned row)."""
    rows = [("madsac", _learner("madsac"))] if any(lr.label == "madsac" for lr in c.learners) else []
    if any(lr.label == BEST for lr in c.learners):
        rows.append((BEST_LABEL, best_learner(mode)))
    return tuple(rows)


def escalation_plan(c: Choice) -> Plan:
    plan = Plan()
    for mode in MODES:
        runs = [(row, learner_run(lr, c.budget, s, mode, 1)) for row, lr in escalation_learners(c, mode)
                for s in c.budget.seeds]
        evals = [EvalSpec(f"escalation/{mode}-{level}", BASELINES, tuple(runs), mode, level, c.budget.eval_episodes)
                 for level in LEVELS]
        plan = plan + Plan([r for _, r in runs], evals)
    return plan


def ablation_plan(c: Choice) -> Plan:
    full = [("full", learner_run(_learner("madsac"), c.budget, s)) for s in c.budget.seeds]
    variants = [(ab.label, learner_run(_learner("madsac"), c.budget, s, sets=ab.sets, label=f"madsac-{ab.label}"))
                for ab in c.ablations for s in c.budget.seeds]
    ev = EvalSpec("ablations", (), tuple(full + variants), episodes=c.budget.eval_episodes, reference="full",
                  on_trained_scenario=any(ab.game for ab in c.ablations))
    return Plan([r for _, r in full + variants], [ev])


PLANS = {"table8": table8_plan, "figures": table8_plan, "escalation": escalation_plan, "ablations": ablation_plan}


def piece_plan(piece: str, c: Choice) -> Plan:
    pieces = [p for p in PIECES if p != "all"] if piece == "all" else [piece]
    plan = Plan()
    for p in pieces:
        plan = plan + PLANS[p](c)
    return plan


# -- outputs --------------------------------------------------------------------------------------------------------
def _eval_dir(out: Path, name: str) -> Path:
    return out / "evals" / name


def _write(files: dict[Path, str | bytes]) -> list[Path]:
    """Write a piece's outputs all at once (:func:`uavsearch.training.checkpoints.atomic_write_files`): a full disk
    or Ctrl-C leaves every old file as it was, never a partial set."""
    from uavsearch.training.checkpoints import atomic_write_files

    atomic_write_files(files)
    return list(files)


def _csv_text(header: list, rows: list) -> str:
    fh = io.StringIO(newline="")
    w = csv.writer(fh)
    w.writerow(header)
    w.writerows(rows)
    return fh.getvalue()


def _table_files(out: Path, name: str, stem: str) -> dict[Path, bytes]:
    """``evals/NAME/{table,seeds}.{md,csv}`` -> ``OUT/STEM{,_seeds}.{md,csv}``: the files to write, by path."""
    files = {}
    for src_stem, dst_stem in (("table", stem), ("seeds", f"{stem}_seeds")):
        for ext in ("md", "csv"):
            src = _eval_dir(out, name) / f"{src_stem}.{ext}"
            if src.is_file():
                files[out / f"{dst_stem}.{ext}"] = src.read_bytes()
    return files


def _commands(specs) -> str:
    """The train.py command of each row label (the first seed's; the others differ only in --seed)."""
    first = {}
    for s in specs:
        first.setdefault((s.label, s.scenario, s.level), s)
    lines = []
    for key, s in first.items():
        # the recipe as the repository names it (train.py runs from anywhere with the absolute path)
        argv = [a.removeprefix(f"{REPO}/") for a in s.train_argv("RUN") if a not in ("--run-dir", "RUN")]
        seeds = ", ".join(str(x.seed) for x in specs if (x.label, x.scenario, x.level) == key)
        lines.append(f"- `{s.label}`: `python train.py {' '.join(argv)}` (seeds {seeds})")
    return "\n".join(lines)


def report_table8(out: Path, c: Choice, folders: dict) -> list[Path]:
    plan = table8_plan(c)
    files = {}
    for stem, first, n in (("table8", 0, c.budget.eval_episodes),
                           ("table8-confirmation", BLOCKS["confirmation"].start, c.budget.confirm_episodes)):
        files |= _table_files(out, stem, stem)
        md = out / f"{stem}.md"
        if md in files:
            block = "" if first == 0 else ", the confirmation block"
            files[md] = (f"# Table 8 on surveillance level 1 ({n} evaluation episodes per team and seed, seeds "
                         f"{first}..{first + n - 1}{block}; each row against greedy on the same episodes)\n\n"
                         + files[md].decode() + "\nRuns:\n\n" + _commands(plan.runs) + "\n")
    return _write(files)


def report_figures(out: Path, c: Choice, folders: dict) -> list[Path]:
    """Table 8 (its runs and evaluation are the figures'), then the figures."""
    from uavsearch.experiments import plots

    plan = table8_plan(c)
    by_label: dict[str, list[Path]] = {}
    for spec in plan.runs:
        by_label.setdefault(spec.label, []).append(folders[spec])
    window = c.budget.window
    written, notes = report_table8(out, c, folders), []
    if "madsac" in by_label:
        written.append(plots.training_curves(by_label["madsac"], out / "fig3_madsac_training.png", window))
    curves = {lab: by_label[lab] for lab in FIG4 if lab in by_label}
    if curves:
        path, marks = plots.return_curves(curves, out / "fig4_returns.png", window)
        written.append(path)
        notes += [f"- {lab}: convergence episode {ep}" for lab, ep in marks.items()]
    table = _eval_dir(out, "table8") / "table.csv"
    if table.is_file():
        written.append(plots.table_bars(plots.read_table(table), out / "table8_bars.png"))
    written.append(episode_figure(out / "episode_teams.png", {lab: fs[0] for lab, fs in by_label.items()}))
    _write({out / "figures.md":
        "# Figures\n\n" + "\n".join(f"- `{p.name}`" for p in written if p.suffix == ".png") + "\n\n"
        f"Training curves: rolling mean over {window} team episodes, band = range over seeds. Convergence episode: "
        f"the first episode from which the seed-mean curve stays within {100 * plots.CONVERGENCE_TOL:g}% of its final "
        "value (uavsearch.experiments.plots.convergence_episode).\n\n" + "\n".join(notes) + "\n"})
    return written + [out / "figures.md"]


def episode_figure(path: Path, runs: dict[str, Path], seed: int = 0) -> Path:
    """:func:`plots.episode_panels` of the non-learned teams and one run per learned row, on episode ``seed`` of
    surveillance level 1."""
    from uavsearch import evaluation
    from uavsearch.experiments import plots
    import uavsearch
    from uavsearch.scenario import load_scenario
    from uavsearch.teams import make_team

    sc = load_scenario("surveillance", 1)
    episodes = {}
    for name in BASELINES:
        env = uavsearch.parallel_env(sc, 1, "continuous")
        episodes[name] = plots.play_episode(env, make_team(name, env, seed), seed)
    for label, run in runs.items():
        _, _, model = evaluation.load_run(run)
        env = evaluation.model_env(model, evaluation.scenario_for_run(run, sc, 1), 1)
        episodes[label] = plots.play_episode(env, model, seed)
    return plots.episode_panels(episodes, path, columns=3)


def report_escalation(out: Path, c: Choice, folders: dict) -> list[Path]:
    from uavsearch.experiments import plots

    rows, cells = [], {}
    for mode in MODES:
        for level in LEVELS:
            table = _eval_dir(out, f"escalation/{mode}-{level}") / "table.csv"
            if not table.is_file():
                continue
            for r in plots.read_table(table):
                rows.append(r | {"team": r["algorithm"], "mode": mode, "level": level})
                cells.setdefault(r["algorithm"], {})[f"{mode}-{level}"] = r["detection_rate"]
    if not rows:
        return []
    columns = ["team", "mode", "level", "seeds", "episodes", "detection_rate", "detection_rate_ci95_low",
               "detection_rate_ci95_high", "ci95_method", "completion_min_mean", "diff_vs_reference", "diff_ci95_low",
               "diff_ci95_high", "mcnemar_p"]
    table_csv = _csv_text(columns, [[r.get(k, "") for k in columns] for r in rows])
    names = list(dict.fromkeys(f"{m}-{lv}" for m in MODES for lv in LEVELS))
    title = (f"# Escalation: success (%) [95%] per (mode, level); learners trained on level 1 of each mode; "
             f"{c.budget.eval_episodes} episodes per cell")
    lines = [title, "", "| team | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    index = {(r["team"], f"{r['mode']}-{r['level']}"): r for r in rows}
    for team in cells:
        cell_text = []
        for n in names:
            r = index.get((team, n))
            cell_text.append("" if r is None else f"{100 * r['detection_rate']:.1f} [{100 * r['detection_rate_ci95_low']:.0f}, "
                             f"{100 * r['detection_rate_ci95_high']:.0f}]")
        lines.append(f"| {team} | " + " | ".join(cell_text) + " |")
    lines += ["", "Runs:", "", _commands(escalation_plan(c).runs)]
    _write({out / "escalation.csv": table_csv, out / "escalation.md": "\n".join(lines) + "\n"})
    return [out / "escalation.csv", out / "escalation.md", plots.escalation_heatmap(cells, out / "escalation.png")]


def report_ablations(out: Path, c: Choice, folders: dict) -> list[Path]:
    from uavsearch.experiments import plots

    table = _eval_dir(out, "ablations") / "table.csv"
    if not table.is_file():
        return []
    titles = {"full": ("the full method (MADSAC as specified)", "")} | {
        ab.label: (ab.title, " ".join(f"--set {s}" for s in ab.sets)) for ab in c.ablations}
    rows = plots.read_table(table)
    columns = ["ablation", "change", "seeds", "episodes", "detection_rate", "detection_rate_ci95_low",
               "detection_rate_ci95_high", "completion_min_mean", "diff_vs_reference", "diff_ci95_low",
               "diff_ci95_high", "mcnemar_p"]
    table_csv = _csv_text(columns, [[r["algorithm"], titles.get(r["algorithm"], ("", ""))[1]] + [r[k] for k in columns[2:]]
                                    for r in rows])
    title = (f"# Ablations: MADSAC on surveillance level 1, {len(c.budget.seeds)} seeds, {c.budget.eval_episodes} "
             "episodes each; each row against the full method on the same episodes")
    lines = [title, "", "| ablation | success [95%] | completion (min) | vs full [95%] | McNemar p | change |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        title, change = titles.get(r["algorithm"], (r["algorithm"], ""))
        diff = "" if r["algorithm"] == "full" else (
            f"{100 * r['diff_vs_reference']:+.1f} [{100 * r['diff_ci95_low']:+.1f}, {100 * r['diff_ci95_high']:+.1f}]")
        p = "" if r["algorithm"] == "full" or math.isnan(r["mcnemar_p"]) else f"{r['mcnemar_p']:.3g}"
        lines.append(f"| {title} | {100 * r['detection_rate']:.1f}% [{100 * r['detection_rate_ci95_low']:.1f}, "
                     f"{100 * r['detection_rate_ci95_high']:.1f}] | {r['completion_min_mean']:.1f} | {diff} | {p} | "
                     f"`{change}` |")
    files = {out / "ablations.csv": table_csv, out / "ablations.md": "\n".join(lines) + "\n"}
    return _write(files | _table_files(out, "ablations", "ablations_eval"))


REPORTS = {"table8": report_table8, "figures": report_figures, "escalation": report_escalation,
           "ablations": report_ablations}


# -- command line ---------------------------------------------------------------------------------------------------
def _existing_dir(text: str) -> str:
    """An argparse ``type``: a folder that exists (one to search for finished runs)."""
    if not text or not Path(text).is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is not a folder; allowed: an existing folder of run folders")
    return text


def parser() -> argparse.ArgumentParser:
    p = cli.ArgumentParser(
        prog="python -m uavsearch.reproduce",
        description="Reproduce a piece of the paper: table8 (Table 8 on surveillance level 1), figures (table8's runs, "
                    "then Fig. 3, Fig. 4, Table 8 as bars and one episode per team), escalation (9 mode x level cells), "
                    "ablations (MADSAC without each knowledge component), or all. Each is a fixed list of train.py runs "
                    "and evaluate.py calls: a finished run is skipped, an unfinished one resumed. See docs/reproduce.md.")
    p.add_argument("piece", choices=PIECES, help="what to reproduce")
    p.add_argument("--workers", type=cli.bounded_int(1, 256), default=1,
                   help="runs (train.py processes) at a time (default 1; with --executor ray: the cluster's CPUs)")
    executors.add_arguments(p)
    p.add_argument("--out", type=cli.output_dir, default=None,
                   help="tables and figures (default out/reproduce, out/reproduce-quick with --quick)")
    p.add_argument("--runs-dir", type=cli.output_dir, default=None, help="run folders (default OUT/runs)")
    p.add_argument("--reuse", nargs="+", type=_existing_dir, default=[], action="extend", metavar="DIR",
                   help="folders with finished runs to use where they are the same command (algorithm, scenario, "
                        "level, seed, budget, every hyperparameter and scenario field)")
    p.add_argument("--quick", action="store_true", help="tiny budgets, the same outputs (minutes in all)")
    p.add_argument("--dry-run", action="store_true", help="print the plan (done, reuse, resume, train) and stop")
    p.add_argument("--only", default=None, metavar="LABEL,...",
                   help=f"keep only these learned rows ({', '.join(lr.label for lr in LEARNERS)}) and ablations "
                        f"({', '.join(ab.label for ab in ABLATIONS)}); default: all")
    p.add_argument("--seeds", type=cli.bounded_int(1, 3), default=None, help="train only the first N seeds (default: all, 3; 2 with "
                                                           "--quick)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    return p


def choice(args: argparse.Namespace) -> Choice:
    budget = QUICK if args.quick else FULL
    if args.seeds is not None:
        if not 1 <= args.seeds <= len(budget.seeds):
            raise ConfigError(f"--seeds {args.seeds}; allowed: 1 to {len(budget.seeds)}")
        budget = replace(budget, seeds=budget.seeds[:args.seeds])
    learners, ablations = LEARNERS, ABLATIONS
    if args.only is not None:
        only = [s.strip() for s in args.only.split(",") if s.strip()]
        allowed = [lr.label for lr in LEARNERS] + [ab.label for ab in ABLATIONS]
        if bad := [s for s in only if s not in allowed]:
            raise ConfigError(f"--only: unknown row(s) {bad}; allowed: {', '.join(allowed)}")
        learners = tuple(lr for lr in LEARNERS if lr.label in only)
        ablations = tuple(ab for ab in ABLATIONS if ab.label in only)
    return Choice(budget, learners, ablations)


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        c = choice(args)
        plan = piece_plan(args.piece, c)
    except ConfigError as err:
        return cli.fail("python -m uavsearch.reproduce", err)
    out = Path(args.out or ("out/reproduce-quick" if args.quick else "out/reproduce"))
    runs_dir = Path(args.runs_dir) if args.runs_dir else out / "runs"
    reuse = [Path(r) for r in args.reuse]
    if args.dry_run:
        print(format_plan(plan, plan_status(plan, runs_dir, reuse), out))
        return 0
    try:
        ex = executors.make_executor(args.executor, args.workers, args.ray_address)
        where = ex.describe()
        try:
            runs, evals = execute(plan, runs_dir, out, args.workers, reuse, progress=not args.no_progress, executor=ex)
        finally:
            ex.close()
    except (ConfigError, executors.TaskLost) as err:
        return cli.fail("python -m uavsearch.reproduce", err)
    except KeyboardInterrupt:  # Ctrl-C, or a SIGTERM that runs.execute passed on to its train.py children
        print(f"python -m uavsearch.reproduce: interrupted: each run stopped saved a checkpoint; the same command "
              f"goes on from there (no table written to {out})", file=sys.stderr)
        return 130
    failed = [o for o in runs + evals if o.returncode != 0]
    for o in failed:
        print(f"reproduce: {o.name} ({o.folder}): {o.status}: {o.note}", file=sys.stderr)
    written = []
    pieces = [p for p in PIECES if p != "all"] if args.piece == "all" else [args.piece]
    ok_evals = {o.spec.name for o in evals if o.returncode == 0}
    try:  # every output is written whole or not at all: a full disk leaves the old ones, said in one line
        write_timings(runs + evals, out / f"timings-{args.piece}.csv")
        for p in pieces:
            needed = {ev.name for ev in PLANS[p](c).evals}
            if needed <= ok_evals:
                written += REPORTS[p](out, c, {o.spec: o.folder for o in runs})
    except OSError as err:
        if (message := cli.no_space(err, out, "free some space and run it again: finished runs are kept")) is None:
            raise
        return cli.fail("python -m uavsearch.reproduce", message)
    written = list(dict.fromkeys(written))  # all: table8 and figures both write Table 8
    seconds = sum(o.seconds for o in runs + evals)
    print(f"{len(runs)} runs ({sum(o.status in ('train', 'resume') for o in runs)} trained or resumed), "
          f"{len(evals)} evaluations; {seconds / 60:.1f} min of work on {where}")
    print("wrote " + ", ".join(str(p) for p in written) if written else "wrote no tables (see the errors above)")
    return 1 if failed else 0
