"""evaluate.py end to end: the table's columns and intervals, the paired comparison to a reference team,
reproducibility, and errors that name the bad input."""

from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import exit_status

import uavsearch
from uavsearch import evaluation
from uavsearch.cli import evaluate_main
from uavsearch.config import ConfigError
from uavsearch.evaluation import COLUMNS, REFERENCE_COLUMNS, Episode
from uavsearch.evaluation.stats import mcnemar_exact, t_interval, wilson_interval
from uavsearch.teams import make_team

ROOT = Path(__file__).resolve().parents[1]


def _run(tmp_path, *extra):
    out = tmp_path / "out"
    rc = evaluate_main(["--baselines", "rule,greedy,random", "--episodes", "6", "--seed", "3", "--out", str(out),
                        "--no-progress", *extra])
    return rc, out


def test_writes_markdown_and_csv_with_the_columns(tmp_path):
    rc, out = _run(tmp_path)
    assert rc == 0
    rows = list(csv.DictReader(open(out / "table.csv")))
    assert list(rows[0]) == COLUMNS
    assert [r["algorithm"] for r in rows] == ["rule", "greedy", "random"]
    for r in rows:
        assert r["scenario"] == "surveillance" and r["level"] == "1" and r["episodes"] == "6" and r["seeds"] == "1"
        # the rate is the share of these episodes the team wins, played again here; one seed: its Wilson interval
        eps = evaluation.evaluate(lambda: uavsearch.parallel_env("surveillance", 1),
                                  lambda env, seed, name=r["algorithm"]: make_team(name, env, seed), 6, 3)
        wins = sum(e.success for e in eps)
        assert float(r["detection_rate"]) == pytest.approx(wins / 6, abs=1e-4)
        assert r["ci95_method"] == "wilson"
        low, high = wilson_interval(wins, 6)
        for col in ("detection_rate_ci95", "detection_rate_wilson"):
            assert (float(r[f"{col}_low"]), float(r[f"{col}_high"])) == pytest.approx((low, high), abs=1e-4)
        assert all(r[c] == "" for c in REFERENCE_COLUMNS)  # no --reference
    md = (out / "table.md").read_text().splitlines()
    assert md[0].startswith("| team | scenario | level | seeds x episodes | success [95%] |") and len(md) == 5
    assert "vs " not in md[0]  # no --reference, no comparison columns
    for line, r in zip(md[2:], rows):  # each row's rate with its interval, as [low, high] in percent
        assert f"{100 * float(r['detection_rate']):.1f}% [{100 * float(r['detection_rate_ci95_low']):.1f}, " in line
    assert "evaluate.py" in (out / "command.txt").read_text()


def test_episodes_csv_holds_each_episode_as_played(tmp_path):
    """episodes.csv: one line per row and episode, each outcome the one the team has on that episode seed, so rows
    of different calls can be paired afterwards; the table's rate is their mean."""
    rc, out = _run(tmp_path)
    assert rc == 0
    lines = list(csv.DictReader(open(out / "episodes.csv")))
    assert list(lines[0]) == evaluation.EPISODE_COLUMNS
    assert [(r["algorithm"], int(r["episode_seed"])) for r in lines] == [(a, 3 + k) for a in ("rule", "greedy", "random")
                                                                       for k in range(6)]
    env = uavsearch.parallel_env("surveillance", 1)
    for r in lines[6:8]:  # greedy's first two, played again alone on their seeds
        e = evaluation.run_episode(env, make_team("greedy", env), int(r["episode_seed"]))
        assert (int(r["success"]), int(r["detected"]), int(r["steps"])) == (e.success, e.detected, e.steps)
    table = {r["algorithm"]: float(r["detection_rate"]) for r in csv.DictReader(open(out / "table.csv"))}
    for name, rate in table.items():
        assert rate == pytest.approx(np.mean([int(r["success"]) for r in lines if r["algorithm"] == name]), abs=1e-4)


def test_labelled_baselines_compare_two_settings_of_one_team(tmp_path):
    """LABEL=TEAM rows: two settings of greedy in one call, each with its own --team-set, paired on the same
    episodes; the labelled row plays what the team with that parameter plays."""
    out = tmp_path / "out"
    assert evaluate_main(["--baselines", "greedy,buoys=greedy", "--team-set", "buoys.search_buoys=2", "--reference",
                          "greedy", "--episodes", "4", "--seed", "10000", "--out", str(out), "--no-progress"]) == 0
    lines = list(csv.DictReader(open(out / "episodes.csv")))
    env = uavsearch.parallel_env("surveillance", 1)
    for r in lines:
        team = make_team("greedy", env, search_buoys=2 if r["algorithm"] == "buoys" else 0)
        e = evaluation.run_episode(env, team, int(r["episode_seed"]))
        assert (int(r["success"]), int(r["steps"])) == (e.success, e.steps)
    assert [r["algorithm"] for r in csv.DictReader(open(out / "table.csv"))] == ["greedy", "buoys"]


@pytest.mark.parametrize("baselines, message", [("greedy,greedy", "used once"), ("a.b=greedy", "without '.'"),
                                                ("rule=greedy", "not another team's name"),
                                                ("x=planner", "unknown team(s) ['planner']")])
def test_bad_labelled_baselines_name_the_item(tmp_path, capsys, baselines, message):
    rc = exit_status(evaluate_main, ["--baselines", baselines, "--episodes", "1", "--out", str(tmp_path / "out"),
                                     "--no-progress"])
    assert rc == 2 and message in capsys.readouterr().err and not (tmp_path / "out").exists()


def test_same_seed_same_table(tmp_path):
    _, a = _run(tmp_path / "a")
    _, b = _run(tmp_path / "b")
    assert (a / "table.csv").read_text() == (b / "table.csv").read_text()


def test_scenario_path_and_level(tmp_path):
    yml = tmp_path / "mine.yml"
    yml.write_text("mode: countermeasures\nwidth_km: 30\nheight_km: 20\ndatum_km: [15, 10]\nred_start_km: [10, 10]\n")
    rc, out = _run(tmp_path, "--scenario", str(yml))
    assert rc == 0
    row = next(csv.DictReader(open(out / "table.csv")))
    assert row["scenario"] == "mine"


@pytest.mark.parametrize("args, message", [
    (["--baselines", "rule,madsac"], "allowed: rule, greedy, random"),
    (["--scenario", "harbour"], "unknown scenario 'harbour'; allowed: countermeasures, interception, surveillance"),
    (["--level", "7"], "level 7 is not defined"),
    (["--threads", "0"], "argument --threads: 0 is out of range; allowed: an integer in [1, 1024]"),
    (["--seed", "-1"], "argument --seed: -1 is out of range"),
    (["--episodes", "-1"], "argument --episodes: -1 is out of range; allowed: an integer >= 1"),
])
def test_bad_input_is_a_clear_error(tmp_path, capsys, args, message):
    rc = exit_status(evaluate_main, ["--episodes", "1", "--out", str(tmp_path / "out"), "--no-progress", *args])
    assert rc == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


TINY_YML = ("width_km: 20.0\nheight_km: 10.0\ndatum_km: [10.0, 5.0]\nred_start_km: [5.0, 5.0]\n"
            "prior_sigma_km: 2.0\nintel_error_km: 2.0\nt_max_min: 10.0\n")


def test_reference_columns_end_to_end(tmp_path):
    """--reference greedy on 3 tiny episodes: greedy's own row reads 0, 0, 0, 1; random's holds its paired
    difference to greedy on the same episodes, with McNemar's p from those episodes' outcomes."""
    yml = tmp_path / "tiny.yml"
    yml.write_text(TINY_YML)
    out = tmp_path / "out"
    rc = evaluate_main(["--baselines", "random,greedy", "--reference", "greedy", "--scenario", str(yml),
                        "--episodes", "3", "--seed", "10003", "--out", str(out), "--no-progress"])
    assert rc == 0
    rows = {r["algorithm"]: r for r in csv.DictReader(open(out / "table.csv"))}
    assert list(next(iter(rows.values()))) == COLUMNS
    ref = rows["greedy"]
    assert ref["reference"] == "greedy"
    assert [ref[c] for c in REFERENCE_COLUMNS[1:]] == ["0.0000", "0.0000", "0.0000", "", "1", ""]

    def outcomes(name):
        eps = evaluation.evaluate(lambda: uavsearch.parallel_env(str(yml)),
                                  lambda env, seed: make_team(name, env, seed), 3, 10003)
        return np.array([float(e.success) for e in eps])

    random, greedy = outcomes("random"), outcomes("greedy")
    assert (random != greedy).any()  # a case where the difference and the test have something to show
    row = rows["random"]
    assert row["reference"] == "greedy"
    diff = float(row["diff_vs_reference"])
    assert diff == pytest.approx(random.mean() - greedy.mean(), abs=1e-4)
    assert float(row["diff_ci95_low"]) <= diff <= float(row["diff_ci95_high"])
    assert float(row["mcnemar_p"]) == pytest.approx(mcnemar_exact(random, greedy), rel=1e-3)
    md = (out / "table.md").read_text()
    assert "| vs greedy [95%] | McNemar p |" in md
    assert (f"| {100 * diff:+.1f} [{100 * float(row['diff_ci95_low']):.1f}, {100 * float(row['diff_ci95_high']):.1f}]"
            f" | {float(row['mcnemar_p']):.3g} |") in md


def test_unknown_reference_is_an_error_before_anything_runs(tmp_path, capsys, monkeypatch):
    def no_evaluation(*args, **kwargs):
        raise AssertionError("evaluated before --reference was checked")

    monkeypatch.setattr(evaluation, "evaluate", no_evaluation)
    out = tmp_path / "out"
    rc = evaluate_main(["--baselines", "rule,greedy", "--reference", "madsac", "--episodes", "1", "--out", str(out),
                        "--no-progress"])
    assert rc == 2
    assert "--reference: unknown team 'madsac'; allowed (the rows of this call): rule, greedy" in capsys.readouterr().err
    assert not out.exists()


def _episodes(outcomes, first_seed: int = 0, times=None) -> list[Episode]:
    times = times if times is not None else [5.0] * len(outcomes)
    return [Episode(first_seed + k, bool(s), bool(s), bool(s), False, t if s else math.nan, math.nan, 0.0, 10)
            for k, (s, t) in enumerate(zip(outcomes, times))]


def test_episodes_are_paired_by_their_seed_not_their_order():
    team, ref = [1, 1, 0, 0, 1, 0], [1, 0, 0, 1, 0, 0]
    in_order = evaluation.paired_difference({0: _episodes(team)}, {0: _episodes(ref)})
    shuffled = evaluation.paired_difference({0: _episodes(team)[::-1]}, {0: _episodes(ref)})
    assert shuffled == in_order
    assert in_order["mcnemar_p"] == pytest.approx(mcnemar_exact(team, ref))  # b = 2, c = 1
    with pytest.raises(ValueError, match="different episodes"):
        evaluation.paired_difference({0: _episodes(team, first_seed=1)}, {0: _episodes(ref)})


def test_trained_rows_take_the_wider_of_t_over_seeds_and_the_crossed_bootstrap():
    per_seed = [[1, 1, 1, 0, 1, 1, 1, 0], [0, 1, 0, 0, 1, 0, 1, 1], [1, 0, 1, 1, 0, 1, 0, 1]]
    runs = {(s, f"run{s}"): _episodes(o, times=[float(s + 1)] * 8) for s, o in enumerate(per_seed)}
    row = evaluation.summarize("madsac", "surveillance", 1, runs)
    rates = [np.mean(o) for o in per_seed]
    low, high = t_interval(rates)  # seeds this far apart (0.75, 0.5, 0.625 on 8 episodes): t is the wider
    assert row["ci95_method"] == "t_seeds" and row["seeds"] == 3 and row["episodes"] == 24
    assert row["detection_rate"] == pytest.approx(np.mean(rates))
    assert (row["detection_rate_ci95_low"], row["detection_rate_ci95_high"]) == pytest.approx((low, high))
    # the pooled Wilson interval stays, as a secondary column: much narrower than the seeds' spread
    wins = sum(map(sum, per_seed))
    assert (row["detection_rate_wilson_low"], row["detection_rate_wilson_high"]) == pytest.approx(
        wilson_interval(wins, 24))
    assert row["detection_rate_wilson_high"] - row["detection_rate_wilson_low"] < high - low
    # completion: the mean of the seeds' means (1, 2, 3 minutes), t over them
    assert row["completion_min_mean"] == pytest.approx(2.0)
    assert row["completion_min_ci95"] == pytest.approx(4.302653 * 1.0 / math.sqrt(3), rel=1e-5)
    # seeds far apart: the t interval is clipped to [0, 1], where a rate lies
    far = {(s, "run"): _episodes(o) for s, o in enumerate([[1] * 8, [0] * 8, [1] * 7 + [0]])}
    far_row = evaluation.summarize("madsac", "surveillance", 1, far)
    assert t_interval([1.0, 0.0, 7 / 8])[0] < 0.0
    assert far_row["detection_rate_ci95_low"] == 0.0 and far_row["detection_rate_ci95_high"] == 1.0


def test_reference_row_reads_zero_zero_zero_one_and_seed_rows_pair_each_seed():
    ref_eps = {0: _episodes([1, 0, 1, 0, 1, 0])}
    runs = {(s, f"run{s}"): _episodes(o) for s, o in enumerate([[1, 1, 1, 0, 1, 0], [1, 1, 1, 1, 1, 1]])}
    episodes = {"greedy": ref_eps, "madsac": runs}
    rows = [evaluation.summarize(name, "surveillance", 1, e) for name, e in episodes.items()]
    evaluation.compare_to_reference(rows, episodes, "greedy")
    assert [rows[0][c] for c in REFERENCE_COLUMNS] == ["greedy", 0.0, 0.0, 0.0, "", 1.0, ""]
    assert rows[1]["diff_vs_reference"] == pytest.approx((4 + 6) / 12 - 0.5)
    # McNemar per seed, the median of the seeds' p-values; never on the two seeds' episodes concatenated
    per_seed = [mcnemar_exact([1, 1, 1, 0, 1, 0], [1, 0, 1, 0, 1, 0]), mcnemar_exact([1] * 6, [1, 0, 1, 0, 1, 0])]
    assert rows[1]["mcnemar_p"] == pytest.approx(np.median(per_seed))
    assert rows[1]["mcnemar_method"] == "median_over_seeds"
    seeds = evaluation.seed_rows("madsac", runs, ref_eps, "greedy")
    assert [r["seed"] for r in seeds] == [0, 1, "mean"]
    diffs = [1 / 6, 0.5]
    assert [r["diff_vs_reference"] for r in seeds[:2]] == pytest.approx(diffs)
    # the mean row: the summary's difference and interval (here t over the two seeds' differences, the wider)
    assert seeds[2]["diff_ci95_method"] == rows[1]["diff_ci95_method"] == "t_seeds"
    assert (seeds[2]["diff_ci95_low"], seeds[2]["diff_ci95_high"]) == pytest.approx(t_interval(diffs))
    assert (rows[1]["diff_ci95_low"], rows[1]["diff_ci95_high"]) == pytest.approx(t_interval(diffs))
    with pytest.raises(ValueError, match="allowed: greedy, madsac"):
        evaluation.compare_to_reference(rows, episodes, "rule")


def test_script_runs(tmp_path):
    res = subprocess.run([sys.executable, str(ROOT / "evaluate.py"), "--baselines", "greedy", "--episodes", "2",
                          "--out", str(tmp_path), "--no-progress"], capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "table.md").exists()


def test_runs_share_a_row_only_when_they_are_seeds_of_one_recipe(tmp_path):
    """Two different models of one algorithm (the shipped interception and countermeasures students, both MAPPO)
    are two rows named after their folders; seeds of one recipe (a copy with another seed) are one row; a LABEL= over
    two recipes is refused, naming the keys that differ."""
    a, b = ROOT / "models" / "mappo-greedy-distill-interception", ROOT / "models" / "mappo-greedy-distill-countermeasures"
    assert evaluation.row_names([(None, a), (None, b)]) == ["mappo-greedy-distill-interception",
                                                             "mappo-greedy-distill-countermeasures"]
    assert evaluation.row_names([(None, a)]) == ["mappo"]  # one recipe of the algorithm: its name
    seeds = []
    for s in (0, 1):  # train.py's folder names: <scenario>-<level>_s<seed>
        run = tmp_path / "runs" / "mappo" / f"interception-1_s{s}"
        run.mkdir(parents=True)
        cfg = (a / "config.yml").read_text().replace("\nseed: 0\n", f"\nseed: {s}\n")
        assert f"\nseed: {s}\n" in cfg
        (run / "config.yml").write_text(cfg)
        seeds.append(run)
    assert evaluation.row_names([(None, seeds[0]), (None, seeds[1]), (None, b)]) == [
        "interception-1", "interception-1", "mappo-greedy-distill-countermeasures"]
    assert evaluation.row_names([("x", seeds[0]), ("x", seeds[1])]) == ["x", "x"]
    with pytest.raises(ConfigError, match=r"not seeds of one recipe \(they differ in .*scenario"):
        evaluation.row_names([("x", a), ("x", b)])
    # a seed trained before a field existed (its config.yml lacks it) is a seed of the recipe that records the
    # field at its default, and not of one that sets it otherwise
    recorded = yaml.safe_load((a / "config.yml").read_text())
    assert "gae_lambda" in recorded["hparams"] and "prior_uniform_weight" in recorded["scenario"]
    old = dict(recorded, hparams={k: v for k, v in recorded["hparams"].items() if k != "gae_lambda"},
               scenario={k: v for k, v in recorded["scenario"].items() if k != "prior_uniform_weight"}, seed=1)
    (seeds[1] / "config.yml").write_text(yaml.safe_dump(old, sort_keys=False))
    from uavsearch.training.checkpoints import recorded_defaults

    defaults = recorded_defaults("mappo")
    assert recorded["hparams"]["gae_lambda"] == defaults["hparams"]["gae_lambda"]  # the shipped value is the default
    assert recorded["scenario"]["prior_uniform_weight"] == defaults["scenario"]["prior_uniform_weight"]
    assert evaluation.row_names([("x", seeds[0]), ("x", seeds[1])]) == ["x", "x"]
    other = dict(old, hparams={**old["hparams"], "gae_lambda": 0.5})
    (seeds[1] / "config.yml").write_text(yaml.safe_dump(other, sort_keys=False))
    with pytest.raises(ConfigError, match=r"they differ in hparams.gae_lambda"):
        evaluation.row_names([("x", seeds[0]), ("x", seeds[1])])


def test_evaluate_gives_each_shipped_model_its_own_row(tmp_path, capsys):
    """`--runs models/*/`: one row per shipped model (they are all MAPPO, of different recipes), each named after
    its folder; the check runs before any episode is played, so an error would cost nothing."""
    out = tmp_path / "out"
    models = sorted(str(p) for p in (ROOT / "models").iterdir() if (p / "model.zip").is_file())
    surveillance = [m for m in models if "interception" not in m and "countermeasures" not in m]
    assert len(surveillance) >= 2 and {"madsac", "mappo"} <= {yaml.safe_load(open(Path(m) / "config.yml"))["algo"]
                                                                 for m in surveillance}
    rc = evaluate_main(["--baselines", "", "--runs", *surveillance, "--episodes", "2", "--seed", "10000", "--out",
                        str(out), "--no-progress"])
    assert rc == 0
    rows = list(csv.DictReader(open(out / "table.csv")))
    assert [r["algorithm"] for r in rows] == [Path(m).name for m in surveillance]
    # models of several games (the per-mode students): one scenario for all, said
    rc = evaluate_main(["--runs", *models, "--reference", "greedy", "--episodes", "1", "--seed", "10000", "--out",
                        str(tmp_path / "all"), "--no-progress"])
    assert rc == 0 and "playing them all on surveillance level 1" in capsys.readouterr().err
    rows = list(csv.DictReader(open(tmp_path / "all" / "table.csv")))
    assert [r["algorithm"] for r in rows] == ["rule", "greedy", "random", *[Path(m).name for m in models]]
    assert all(r["seeds"] == "1" for r in rows)


def test_three_identical_seeds_give_an_interval_as_wide_as_their_episodes(tmp_path):
    """Three training seeds that play alike: not a zero-width row, and McNemar no smaller than one seed's."""
    rng = np.random.default_rng(0)
    one = (rng.random(120) < 0.7).astype(int).tolist()
    ref_out = (rng.random(120) < 0.5).astype(int).tolist()
    runs = {(s, f"run{s}"): _episodes(one) for s in range(3)}
    ref = {0: _episodes(ref_out)}
    row = evaluation.summarize("mappo", "surveillance", 1, runs)
    assert row["ci95_method"] == "crossed_bootstrap"
    assert row["detection_rate_ci95_high"] - row["detection_rate_ci95_low"] > 0.1
    diff = evaluation.paired_difference(runs, ref)
    single = evaluation.paired_difference({0: _episodes(one)}, ref)
    assert diff["mcnemar_p"] == pytest.approx(single["mcnemar_p"])
    assert diff["diff_ci95_high"] - diff["diff_ci95_low"] > 0.1


@pytest.mark.parametrize("argv, message", [
    (["--episodes-block", "confirmation", "--seed", "3"], "give one of them"),
    (["--episodes-block", "confirmation", "--episodes", "5001"], "leave the confirmation block"),
    (["--episodes-block", "table8", "--episodes", "201"], "leave the table8 block"),
    (["--episodes-block", "final"], "invalid choice"),
])
def test_episodes_block_refusals(tmp_path, capsys, argv, message):
    rc = exit_status(evaluate_main, ["--baselines", "greedy", "--out", str(tmp_path / "o"), *argv])
    assert rc == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_the_confirmation_block_plays_from_90000(tmp_path):
    out = tmp_path / "out"
    assert evaluate_main(["--baselines", "greedy", "--episodes-block", "confirmation", "--episodes", "3", "--out",
                          str(out), "--no-progress"]) == 0
    seeds = sorted(int(r["episode_seed"]) for r in csv.DictReader(open(out / "episodes.csv")))
    assert seeds == [90000, 90001, 90002]


@pytest.mark.parametrize("argv", [
    [sys.executable, "-m", "uavsearch.experiments.misses", "--seed", "90000", "--episodes", "2"],
    [sys.executable, "-m", "uavsearch.analysis.critic_probe", "greedy", "--seed", "89999", "--episodes", "2"],
    [sys.executable, "-m", "uavsearch.experiments.headroom", "buoys", "--seed", "0", "--episodes", "2"],
])
def test_probes_stay_inside_the_tuning_block(tmp_path, argv):
    res = subprocess.run(argv, cwd=tmp_path, capture_output=True, text=True)
    assert res.returncode == 2 and "leave the tuning block" in res.stderr and not list(tmp_path.iterdir())


def _old_outputs(out: Path) -> dict:
    """An output folder that a previous call filled: name -> bytes."""
    out.mkdir(parents=True)
    names = ("table.csv", "table.md", "episodes.csv", "command.txt", "args.json")
    for name in names:
        (out / name).write_text(f"the previous call's {name}\n")
    return {name: (out / name).read_bytes() for name in names}


def test_ctrl_c_is_one_line_and_writes_nothing(tmp_path, monkeypatch, capsys):
    """Ctrl-C while the episodes play: exit status 130, one line, and the output folder as it was (a traceback on
    556e07b). The files are written all at once at the end, so there is nothing half-written to leave."""
    out = tmp_path / "out"
    old = _old_outputs(out)

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("uavsearch.evaluation.play.evaluate", interrupted)
    try:
        rc = evaluate_main(["--baselines", "random", "--episodes", "2", "--out", str(out), "--no-progress"])
    except KeyboardInterrupt:
        pytest.fail("Ctrl-C left evaluate.py as a traceback")
    assert rc == 130
    err = capsys.readouterr().err
    assert err.strip() == f"evaluate.py: interrupted: nothing written to {out} (its files are as they were)", err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == old


def test_a_full_disk_overwrites_nothing(tmp_path, monkeypatch, capsys):
    """No space left while the outputs are written (here the third of five): one line saying so, exit status 2, and
    every file of the previous call as it was, no temporary file left (on 556e07b table.csv and table.md were new
    and the rest old, after a traceback)."""
    import errno

    from uavsearch.training import checkpoints

    out = tmp_path / "out"
    old = _old_outputs(out)
    stage = checkpoints.stage

    def full_disk(path, write):
        def half_then_full(fh):
            fh.write(b"half of it")
            raise OSError(errno.ENOSPC, "No space left on device")

        return stage(path, half_then_full if Path(path).name == "episodes.csv" else write)

    monkeypatch.setattr(checkpoints, "stage", full_disk)
    assert evaluate_main(["--baselines", "random", "--episodes", "2", "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.strip() == (f"evaluate.py: error: no space left on the device of {out / 'episodes.csv'} (No space left "
                           "on device; nothing was overwritten): free some space and run it again"), err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == old
    monkeypatch.undo()
    assert evaluate_main(["--baselines", "random", "--episodes", "2", "--out", str(out), "--no-progress"]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(old)
    assert all((out / name).read_bytes() != data for name, data in old.items())
