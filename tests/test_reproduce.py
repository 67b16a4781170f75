"""uavsearch.reproduce: the plan (skip finished runs, resume unfinished ones, reuse matching runs found elsewhere,
refuse a folder of another run), no double training by two processes on one runs folder, and --quick end to end."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml

from uavsearch.experiments import reproduce as rp
from uavsearch.experiments.runs import (EvalSpec, Plan, RunSpec, eval_command, execute, format_plan, plan_status,
                                        run_identity, run_status)

REPO = Path(__file__).resolve().parents[1]

FAKE_TRAIN = textwrap.dedent('''
    """A stand-in for train.py: writes what train.py writes of a finished run (config.yml, model.zip, model.json),
    after a pause, and logs every call to TRAIN_LOG. It imports nothing of uavsearch (fast to start on a busy
    machine): a run's config.yml comes from FAKE_CONFIGS, a JSON file of run folder -> config (see _expect)."""
    import fcntl, json, os, signal, sys, time
    from pathlib import Path

    import yaml

    def stopped(signum, frame):  # as train.py saves its checkpoint on SIGTERM and exits
        with open(os.environ["TRAIN_LOG"], "a") as log:
            log.write(f"stopped {run} {os.getpid()}\\n")
        sys.exit(143)

    signal.signal(signal.SIGTERM, stopped)
    argv = sys.argv[1:]
    if "--resume" in argv:
        run = Path(argv[argv.index("--resume") + 1])
        cfg = yaml.safe_load((run / "config.yml").read_text())
        action = "resume"
    else:
        run = Path(argv[argv.index("--run-dir") + 1])
        cfg = json.loads(Path(os.environ["FAKE_CONFIGS"]).read_text())[str(run)]
        action = "train"
    run.mkdir(parents=True, exist_ok=True)
    (run / "config.yml").write_text(json.dumps(cfg))
    with open(os.environ["TRAIN_LOG"], "a") as log:
        fcntl.flock(log, fcntl.LOCK_EX)
        log.write(f"{action} {run} {os.getpid()}\\n")
    time.sleep(float(os.environ.get("FAKE_TRAIN_S", "0")))
    if os.environ.get("FAKE_TRAIN_FAIL") == run.name:
        sys.exit(3)
    steps = cfg["args"]["timesteps"] or cfg["hparams"]["n_timesteps"]
    (run / "model.zip").write_bytes(b"x" * 10)
    (run / "model.json").write_text(json.dumps({"version": 1, "num_timesteps": steps, "episodes": 5,
                                               "files": {"model": {"name": "model.zip", "bytes": 10}}}))
''')

FAKE_EVAL = textwrap.dedent('''
    """A stand-in for evaluate.py: writes command.txt and table.csv as evaluate.py does, logs to TRAIN_LOG."""
    import os, shlex, sys
    from pathlib import Path

    argv = sys.argv[1:]
    out = Path(argv[argv.index("--out") + 1])
    out.mkdir(parents=True, exist_ok=True)
    (out / "table.csv").write_text("algorithm,detection_rate\\n")
    (out / "command.txt").write_text(" ".join(shlex.quote(a) for a in ["python", "evaluate.py", *argv]) + "\\n")
    with open(os.environ["TRAIN_LOG"], "a") as log:
        log.write(f"evaluate {out}\\n")
''')


@pytest.fixture
def fakes(tmp_path, monkeypatch):
    """(train command, evaluate command, log path): fake train.py / evaluate.py that log their calls."""
    (tmp_path / "fake_train.py").write_text(FAKE_TRAIN)
    (tmp_path / "fake_eval.py").write_text(FAKE_EVAL)
    log = tmp_path / "calls.log"
    log.touch()
    monkeypatch.setenv("TRAIN_LOG", str(log))
    monkeypatch.setenv("FAKE_CONFIGS", str(tmp_path / "configs.json"))
    return [sys.executable, str(tmp_path / "fake_train.py")], [sys.executable, str(tmp_path / "fake_eval.py")], log


def _calls(log: Path) -> list[list[str]]:
    return [line.split() for line in log.read_text().splitlines()]


def _config(spec: RunSpec) -> dict:
    """The parts of config.yml that train.py would write for ``spec`` and that a run's identity is read from."""
    ident = run_identity(spec)
    return {"algo": ident["algo"], "level": ident["level"], "seed": ident["seed"],
            "args": {"timesteps": spec.timesteps, "episodes": spec.episodes}, "hparams": ident["hparams"],
            "scenario": ident["scenario"]}


def _expect(specs, runs: Path) -> None:
    """Tell the fake train.py the config.yml of each run (FAKE_CONFIGS)."""
    import os

    Path(os.environ["FAKE_CONFIGS"]).write_text(json.dumps({str(s.run_dir(runs)): _config(s) for s in specs}))


def _finish(run_dir: Path, spec: RunSpec, steps: int | None = None, drop: str | None = None, **hparams) -> Path:
    """A run folder as train.py leaves it: config.yml of ``spec`` (``hparams`` changed, the field ``drop`` left
    out as by an older version), and a final model of ``steps`` agent-steps (None: no final model yet)."""
    cfg = _config(spec)
    cfg["hparams"].update(hparams)
    if drop:
        del cfg["hparams"][drop]
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "config.yml").write_text(yaml.safe_dump(cfg))
    if steps is not None:
        (run_dir / "model.zip").write_bytes(b"m" * 7)
        (run_dir / "model.json").write_text(json.dumps({"version": 1, "num_timesteps": steps, "episodes": 3, "files": {
            "model": {"name": "model.zip", "bytes": 7}}}))
    return run_dir


def test_run_status_plan(tmp_path):
    runs = tmp_path / "runs"
    spec = RunSpec("sac", "sac", seed=0, timesteps=600)
    assert run_status(spec, runs).kind == "train"
    _finish(spec.run_dir(runs), spec)
    assert run_status(spec, runs).kind == "resume"  # config.yml, no final model: killed, or still training
    _finish(spec.run_dir(runs), spec, steps=300)
    assert run_status(spec, runs).kind == "resume"  # a final model short of the budget
    _finish(spec.run_dir(runs), spec, steps=600)
    assert run_status(spec, runs).kind == "done"
    by_episodes = RunSpec("sac", "sac", seed=4, timesteps=10_000, episodes=3)  # stopped by its episode budget
    _finish(by_episodes.run_dir(runs), by_episodes, steps=900)
    assert run_status(by_episodes, runs).kind == "done"

    other = RunSpec("sac", "sac", seed=1, timesteps=600)
    _finish(other.run_dir(runs), other, steps=600, batch_size=64)  # the folder of seed 1 holds another command
    st = run_status(other, runs)
    assert st.kind == "conflict" and "config.yml" in st.note

    # elsewhere: the same command (trained before a field existed, its default then), another seed, another budget
    elsewhere = tmp_path / "old"
    wanted = RunSpec("sac", "sac", seed=2, timesteps=600)
    from uavsearch.experiments.runs import index_runs

    _finish(elsewhere / "a", wanted, steps=600, drop="n_critics")
    _finish(elsewhere / "b", RunSpec("sac", "sac", seed=3, timesteps=600), steps=600)
    _finish(elsewhere / "c", RunSpec("sac", "sac", seed=2, timesteps=900), steps=900)
    found = index_runs([elsewhere])
    st = run_status(wanted, runs, found)
    assert st.kind == "reuse" and st.run_dir == elsewhere / "a"
    assert run_status(RunSpec("sac", "sac", seed=2, timesteps=600, sets=("n_critics=1",)), runs, found).kind == "train"
    assert run_status(RunSpec("sac", "sac", seed=3, timesteps=600, sets=("gamma=0.9",)), runs, found).kind == "train"
    _finish(elsewhere / "a", wanted, steps=600, n_critics=1)  # a field that differs: not the same run
    assert run_status(wanted, runs, index_runs([elsewhere])).kind == "train"

    plan = Plan([spec, wanted, other])
    text = format_plan(plan, plan_status(plan, runs, [elsewhere]), tmp_path)
    assert "1 done" in text and "1 conflict" in text and "1 train" in text


def test_execute_trains_resumes_skips_and_evaluates_once(tmp_path, fakes):
    train_cmd, eval_cmd, log = fakes
    runs, out = tmp_path / "runs", tmp_path / "out"
    specs = [RunSpec("sac", "sac", seed=s, timesteps=600) for s in range(3)]
    _finish(specs[0].run_dir(runs), specs[0], steps=600)  # done
    _finish(specs[1].run_dir(runs), specs[1])  # killed: resumed
    _expect(specs, runs)
    ev = EvalSpec("t", ("greedy",), tuple(("sac", s) for s in specs), episodes=5)
    plan = Plan(specs, [ev])
    got, evals = execute(plan, runs, out, workers=2, progress=False, train_cmd=train_cmd, eval_cmd=eval_cmd)
    assert [o.status for o in got] == ["done", "resume", "train"] and all(o.returncode == 0 for o in got)
    calls = sorted(c[:2] for c in _calls(log) if c[0] != "evaluate")
    assert calls == [["resume", str(specs[1].run_dir(runs))], ["train", str(specs[2].run_dir(runs))]]
    assert [o.status for o in evals] == ["evaluate"]
    argv = ev.argv({s: s.run_dir(runs) for s in specs}, out)
    assert (out / "evals" / "t" / "command.txt").read_text().strip() == eval_command(argv)
    assert "--reference" in argv and argv[argv.index("--runs") + 1] == f"sac={specs[0].run_dir(runs)}"
    # again: everything is done, nothing runs
    got, evals = execute(plan, runs, out, workers=2, progress=False, train_cmd=train_cmd, eval_cmd=eval_cmd)
    assert [o.status for o in got] == ["done"] * 3 and [o.status for o in evals] == ["done"]
    assert len(_calls(log)) == 3


def test_a_failed_run_skips_its_evaluations(tmp_path, fakes, monkeypatch):
    train_cmd, eval_cmd, _ = fakes
    specs = [RunSpec("sac", "sac", seed=s, timesteps=600) for s in range(2)]
    monkeypatch.setenv("FAKE_TRAIN_FAIL", specs[1].run_dir(tmp_path).name)
    _expect(specs, tmp_path / "runs")
    plan = Plan(specs, [EvalSpec("t", ("greedy",), (("sac", specs[0]),)), EvalSpec("u", (), (("sac", specs[1]),))])
    got, evals = execute(plan, tmp_path / "runs", tmp_path / "out", 2, progress=False, train_cmd=train_cmd,
                         eval_cmd=eval_cmd)
    assert [o.returncode for o in got] == [0, 3] and "train.log" in got[1].note
    assert [(o.status, o.returncode) for o in evals] == [("evaluate", 0), ("skipped", 1)]


SPECS = [RunSpec("sac", "sac", seed=s, timesteps=600) for s in range(4)]
DRIVER = textwrap.dedent('''
    import sys
    from uavsearch.experiments.runs import Plan, RunSpec, execute

    specs = [RunSpec("sac", "sac", seed=s, timesteps=600) for s in range(4)]
    runs, evals = execute(Plan(specs), sys.argv[1], sys.argv[2], workers=2, progress=False,
                          train_cmd=[sys.executable, sys.argv[3]])
    assert all(o.returncode == 0 for o in runs), runs
    print(" ".join(o.status for o in runs))
''')


def test_two_processes_never_train_one_run_twice(tmp_path, fakes, monkeypatch):
    train_cmd, _, log = fakes
    monkeypatch.setenv("FAKE_TRAIN_S", "1.0")
    monkeypatch.setenv("PYTHONPATH", str(REPO))  # the drivers import this checkout's uavsearch
    _expect(SPECS, tmp_path / "runs")
    (tmp_path / "driver.py").write_text(DRIVER)
    procs = [subprocess.Popen([sys.executable, str(tmp_path / "driver.py"), str(tmp_path / "runs"),
                               str(tmp_path / f"out{k}"), train_cmd[1]], stdout=subprocess.PIPE, text=True)
             for k in range(2)]
    outs = [p.communicate(timeout=600)[0] for p in procs]  # seconds alone; minutes on a machine at load 10
    assert [p.returncode for p in procs] == [0, 0]
    trained = [c[1] for c in _calls(log) if c[0] == "train"]
    assert len(trained) == 4 and len(set(trained)) == 4  # each run once, by one process or the other
    statuses = [s for o in outs for s in o.split()]
    assert statuses.count("train") == 4 and statuses.count("done") == 4  # the other waited and found it done


STOP_DRIVER = textwrap.dedent('''
    import sys
    from uavsearch.experiments.runs import Plan, RunSpec, execute

    specs = [RunSpec("sac", "sac", seed=s, timesteps=600) for s in range(4)]
    try:
        execute(Plan(specs), sys.argv[1], sys.argv[2], workers=2, progress=False, train_cmd=[sys.executable, sys.argv[3]])
    except KeyboardInterrupt:
        sys.exit(130)
    sys.exit(0)
''')


def test_a_sigterm_stops_the_runs_it_started_and_starts_no_other(tmp_path, fakes, monkeypatch):
    """``kill`` on the process that runs a plan reaches its train.py children (each saves its checkpoint, as on
    Ctrl-C), the runs not started stay so, and it exits 130; none trains on orphaned."""
    import os
    import signal
    import time

    train_cmd, _, log = fakes
    monkeypatch.setenv("FAKE_TRAIN_S", "120")
    monkeypatch.setenv("PYTHONPATH", str(REPO))
    _expect(SPECS, tmp_path / "runs")
    (tmp_path / "driver.py").write_text(STOP_DRIVER)
    proc = subprocess.Popen([sys.executable, str(tmp_path / "driver.py"), str(tmp_path / "runs"),
                             str(tmp_path / "out"), train_cmd[1]])
    deadline = time.monotonic() + 300
    while len(_calls(log)) < 2 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.2)
    started = _calls(log)
    assert [c[0] for c in started] == ["train", "train"]  # two workers: two runs under way
    os.kill(proc.pid, signal.SIGTERM)
    assert proc.wait(timeout=60) == 130
    calls = _calls(log)
    assert sorted(c[0] for c in calls) == ["stopped", "stopped", "train", "train"]
    assert {c[1] for c in calls if c[0] == "stopped"} == {c[1] for c in started}  # the runs it had started
    for c in started:
        with pytest.raises(ProcessLookupError):
            os.kill(int(c[2]), 0)
        assert not (Path(c[1]) / "model.zip").exists()


def test_pieces_share_runs_and_the_cli_checks_its_input(capsys):
    c = rp.Choice(rp.FULL)
    table8, escalation, ablations = rp.table8_plan(c), rp.escalation_plan(c), rp.ablation_plan(c)
    assert len(table8.runs) == 3 * len(rp.LEARNERS) and [ev.name for ev in table8.evals] == ["table8",
                                                                                         "table8-confirmation"]
    # the same rows on Table 8's episodes and on the confirmation block (final claims only)
    (first, confirm) = table8.evals
    assert (first.seed, first.episodes, confirm.seed, confirm.episodes) == (0, 200, 90_000, 5_000)
    assert confirm.runs == first.runs and confirm.baselines == first.baselines
    madsac = [s for s in table8.runs if s.label == "madsac"]
    assert set(madsac) <= set(escalation.runs) and set(madsac) <= set(ablations.runs)
    assert madsac[0].timesteps == 1_000_000 and madsac[0].episodes == 2000
    for label in ("madsac-tuned", "sac-discrete", "maddpg-discrete", "sac-discrete-madsac-tuned",
                  "maddpg-discrete-madsac-tuned"):  # the paper's budget: a tuned recipe's n_timesteps would be its own
        spec = next(s for s in table8.runs if s.label == label)
        assert (spec.timesteps, spec.episodes) == (1_000_000, 2000), label
    distill = next(s for s in table8.runs if s.label == "mappo-distill")
    # a row is its recipe file, which train.py reads as reproduce does
    assert distill.algo == "mappo" and distill.hparams == "hparams/recipes/mappo-distill.yml"
    assert distill.timesteps == 3_000_000 and "--hparams" in distill.train_argv("RUN")
    from uavsearch.training.hparams import load_hparams

    assert load_hparams("mappo", "surveillance", rp.REPO / distill.hparams).distill.teacher == "greedy"
    assert {(ev.scenario, ev.level) for ev in escalation.evals} == {(m, lv) for m in rp.MODES for lv in (1, 2, 3)}
    assert {s.scenario for s in escalation.runs} == set(rp.MODES) and {s.level for s in escalation.runs} == {1}
    for ev in escalation.evals:  # each mode's best-learned row is the student trained on that very mode
        best = [spec for row, spec in ev.runs if row == rp.BEST_LABEL]
        assert len(best) == 3 and {spec.scenario for spec in best} == {ev.scenario}
    best = {s.scenario: s for s in escalation.runs if s.label != "madsac" and s.seed == 0}
    assert best["surveillance"].label == rp.BEST and best["surveillance"].timesteps == 2_000_000
    assert load_hparams("mappo", "countermeasures", rp.REPO / best["countermeasures"].hparams).distill.teacher_kwargs \
        == {"search_buoys": 2}
    assert best["countermeasures"].timesteps == 4_000_000 and best["interception"].timesteps == 2_000_000
    assert rp.learner_run(rp.MODE_BEST["countermeasures"], rp.QUICK, 0).timesteps == rp.QUICK.on_policy
    assert len(ablations.runs) == 3 * (1 + len(rp.ABLATIONS)) and ablations.evals[0].reference == "full"
    every = rp.piece_plan("all", c)
    assert len(every.runs) == len(set(table8.runs) | set(escalation.runs) | set(ablations.runs))
    for spec in every.runs:
        run_identity(spec)  # every --set is a valid hyperparameter or scenario field
    quick = rp.learner_run(rp.LEARNERS[-1], rp.QUICK, 0)
    assert [s.split("=")[0] for s in quick.sets].count("distill.rounds") == 1 and "distill.rounds=1" in quick.sets

    assert rp.main(["table8", "--only", "madsac,nope"]) == 2
    assert "nope" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_:  # argparse's own error: one line, status 2
        rp.main(["table8", "--seeds", "4"])
    assert exit_.value.code == 2 and "allowed: an integer in [1, 3]" in capsys.readouterr().err
    assert rp.main(["table8", "--quick", "--seeds", "3", "--dry-run"]) == 2  # --quick trains 2 seeds
    assert "allowed: 1 to 2" in capsys.readouterr().err



@pytest.mark.parametrize("name", ["madsac", "sac-discrete", "maddpg-discrete"])
def test_off_policy_rows_at_ppos_budget(name, tmp_path, capsys):
    """The paper's discrete learners at PPO's budget (issue 33): each -3m row is its 2,000-episode recipe but for
    n_timesteps, and trains PPO's agent-steps with no episode cap; --quick gives it the tiny budget of every row."""
    import dataclasses

    from uavsearch.training.hparams import load_hparams

    episodes, steps = rp._learner(name), rp._learner(f"{name}-3m")
    assert rp.LEARNERS.index(steps) > rp.LEARNERS.index(rp._learner("maddpg-discrete"))
    assert steps.algo == episodes.algo and steps.family == episodes.family == "off"
    cfg, cfg3m = (load_hparams(lr.algo, "surveillance", rp.REPO / lr.hparams) for lr in (episodes, steps))
    assert cfg3m.n_timesteps == rp.FULL.on_policy and dataclasses.replace(cfg3m, n_timesteps=cfg.n_timesteps) == cfg
    full, full3m = (rp.learner_run(lr, rp.FULL, 0) for lr in (episodes, steps))
    assert (full.timesteps, full.episodes) == rp.FULL.off_policy  # the 2,000-episode row as it was
    assert (full3m.timesteps, full3m.episodes) == (rp.FULL.on_policy, None) and full3m.sets == full.sets
    argv = full3m.train_argv("RUN")
    assert argv[argv.index("--timesteps") + 1] == str(rp.FULL.on_policy) and "--episodes" not in argv
    for lr in (episodes, steps):  # --quick: the same tiny budget for both
        quick = rp.learner_run(lr, rp.QUICK, 0)
        assert (quick.timesteps, quick.episodes) == rp.QUICK.off_policy and quick.sets == rp.QUICK.sets("off")
    # a Learner's own timesteps counts for an off-policy row too, and drops the episode cap
    own = rp.learner_run(dataclasses.replace(episodes, timesteps=12_345), rp.FULL, 0)
    assert (own.timesteps, own.episodes) == (12_345, None)

    for quick in (False, True):  # the CLI: --only NAME-3m plans that row alone, with its budget
        args = ["table8", "--dry-run", "--only", steps.label, "--out", str(tmp_path)] + ["--quick"] * quick
        assert rp.main(args) == 0
        train = [ln.split() for ln in capsys.readouterr().out.splitlines() if "train.py" in ln]
        budget = rp.QUICK.off_policy[0] if quick else rp.FULL.on_policy
        assert len(train) == len((rp.QUICK if quick else rp.FULL).seeds)
        assert all(f"hparams/recipes/{steps.label}.yml" in ln[ln.index("--hparams") + 1] for ln in train)
        assert all(ln[ln.index("--timesteps") + 1] == str(budget) and "--episodes" not in ln for ln in train)

@pytest.mark.slow
def test_quick_end_to_end(tmp_path, capsys):
    """figures --quick with one learner and one seed: the run, table8's evaluation, tables and every figure."""
    out = tmp_path / "q"
    args = ["figures", "--quick", "--only", "madsac", "--seeds", "1", "--out", str(out), "--workers", "2",
            "--no-progress"]
    assert rp.main(args) == 0
    printed = capsys.readouterr().out
    assert "wrote" in printed and str(out / "table8.md") in printed
    rows = (out / "table8.csv").read_text().splitlines()
    assert [r.split(",")[0] for r in rows[1:]] == ["rule", "greedy", "random", "madsac"]
    for name in ("fig3_madsac_training.png", "fig4_returns.png", "table8_bars.png", "episode_teams.png"):
        assert (out / name).stat().st_size > 5000
    run = out / "runs" / "madsac" / "surveillance-1_s0"
    assert (run / "model.zip").is_file() and "3,000/3,000" in (run / "train.log").read_text()
    assert rp.main(args[:-1] + ["--no-progress", "--dry-run"]) == 0
    assert "1 runs: 1 done" in capsys.readouterr().out


def test_a_full_disk_leaves_a_pieces_old_tables(tmp_path, monkeypatch):
    """The outputs of a piece are written all at once: a full disk on one of them leaves every old one as it was."""
    import errno

    from uavsearch.training import checkpoints

    c = rp.Choice(rp.QUICK)
    for name in ("table8", "table8-confirmation"):
        (tmp_path / "evals" / name).mkdir(parents=True)
        for stem in ("table", "seeds"):
            for ext in ("md", "csv"):
                (tmp_path / "evals" / name / f"{stem}.{ext}").write_text(f"new {name} {stem}.{ext}\n")
    old = {p: p.write_text(f"old {p.name}\n") and p.read_text()
           for p in (tmp_path / "table8.md", tmp_path / "table8-confirmation_seeds.csv")}
    real, calls = checkpoints.stage, []

    def stage(path, write):
        calls.append(path)
        if len(calls) == 5:  # a few files in: the disk fills up
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        return real(path, write)

    monkeypatch.setattr(checkpoints, "stage", stage)
    with pytest.raises(OSError) as err:
        rp.report_table8(tmp_path, c, {})
    assert {p: p.read_text() for p in old} == old  # nothing overwritten, the first staged files included
    assert not [p for p in tmp_path.glob(".*") if p.is_file()]  # no temporary file left
    assert "nothing was overwritten" in rp.cli.no_space(err.value, tmp_path)
    monkeypatch.setattr(checkpoints, "stage", real)
    written = rp.report_table8(tmp_path, c, {})
    assert (tmp_path / "table8.md").read_text().startswith("# Table 8") and len(written) == 8
