"""uavsearch.evaluation.executors and evaluate.py's blocks (uavsearch.evaluation.spread): the same tables on one
process, on a local pool and on a Ray cluster; a Ray task whose worker is killed is run again and the work is
complete; Ray stays optional. The Ray tests need a cluster at RAY_ADDRESS (or `auto`: `ray start --head` on this
machine; .ci/run starts one) and skip without it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from uavsearch.config import ConfigError
from uavsearch.evaluation import executors
from uavsearch.evaluation.spread import blocks

REPO = Path(__file__).resolve().parents[1]
TABLES = ("table.md", "table.csv", "episodes.csv")
# non-learned teams only: a trained run's blocks are checked in this process (test_a_runs_block_is_its_episodes),
# without torch started in every worker
EVALUATE = ["--baselines", "rule,greedy,random", "--reference", "greedy", "--episodes", "12", "--no-progress"]
MODEL = REPO / "models" / "madsac-surveillance-1"


@pytest.fixture(scope="module")
def ray_cluster():
    """Skips the test without Ray or without a cluster at RAY_ADDRESS (or ``auto``)."""
    try:
        import ray
    except ImportError:
        pytest.skip(f"Ray is not installed ({executors.RAY_INSTALL})")
    try:
        ray.init(address=os.environ.get("RAY_ADDRESS", "auto"), log_to_driver=False, logging_level="ERROR")
    except (ConnectionError, RuntimeError, ValueError) as err:
        pytest.skip(f"no Ray cluster at RAY_ADDRESS or auto ({str(err).splitlines()[0] if str(err) else err})")
    ray.shutdown()


def _tables(out: Path) -> dict[str, str]:
    return {name: (out / name).read_text() for name in TABLES}


def _evaluate(out: Path, *extra: str) -> dict[str, str]:
    rc = subprocess.run([sys.executable, str(REPO / "evaluate.py"), *EVALUATE, "--out", str(out), *extra],
                        cwd=REPO, capture_output=True, text=True)
    assert rc.returncode == 0, rc.stderr
    return _tables(out)


@pytest.fixture(scope="module")
def one_process(tmp_path_factory) -> dict[str, str]:
    """The 12-episode tables as evaluate.py plays them today: one process, in order."""
    return _evaluate(tmp_path_factory.mktemp("eval") / "one")


@pytest.mark.parametrize("processes", [False, True])
def test_local_executor_gives_every_result_by_index(processes):
    ex = executors.make_executor("local", 2, processes=processes)
    # a builtin: a spawned process need not import this test file to run it
    assert sorted(ex.run(pow, [(k, 2) for k in range(7)])) == [(k, k * k) for k in range(7)]


def test_blocks_cover_the_episodes_once():
    for episodes in (1, 7, 20, 200):
        for slots in (1, 2, 3, 16, 500):
            cut = blocks(episodes, slots)
            assert len(cut) <= slots
            assert [e for s, n in cut for e in range(s, s + n)] == list(range(episodes))


def test_a_runs_block_is_its_episodes():
    """A trained run's block (loaded in the worker as evaluate.py loads it) plays its episodes as one call does."""
    import uavsearch.evaluation as ev
    from uavsearch.evaluation.spread import Row, play_block
    from uavsearch.scenario import load_scenario

    sc = ev.scenario_for_run(MODEL, load_scenario("surveillance", 1), 1)
    _, _, model = ev.load_run(MODEL)
    whole = ev.evaluate(lambda: ev.model_env(model, sc, 1), lambda env, _: ev.TrainedTeam(model, env), 6, 40)
    assert play_block(Row(sc, 1, run=str(MODEL)), 40, 3, 3) == whole[3:]


def test_ray_is_optional(monkeypatch, capsys, tmp_path):
    """Without Ray, --executor ray is one line naming the extra to install; local needs no Ray."""
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` fails, as without the package
    with pytest.raises(ConfigError, match=r'pip install -e "\.\[ray\]"'):
        executors.make_executor("ray")
    with pytest.raises(ConfigError, match="allowed: local, ray"):
        executors.make_executor("threads")
    from uavsearch.cli import evaluate_main
    from uavsearch.experiments import reproduce

    assert evaluate_main(["--baselines", "random", "--episodes", "1", "--executor", "ray",
                          "--out", str(tmp_path / "e")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and 'pip install -e ".[ray]"' in err
    assert reproduce.main(["table8", "--quick", "--only", "madsac", "--seeds", "1", "--executor", "ray",
                           "--out", str(tmp_path / "r"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and 'pip install -e ".[ray]"' in err
    assert not (tmp_path / "e").exists() and not (tmp_path / "r").exists()


def test_evaluate_on_two_workers_gives_the_same_tables(one_process, tmp_path):
    """Blocks of episodes on two processes: every table byte for byte as one process writes it (the random team's
    episodes, which carry over from one to the next, in one block)."""
    assert _evaluate(tmp_path / "two", "--workers", "2") == one_process


def test_evaluate_on_ray_with_a_killed_worker_gives_the_same_tables(ray_cluster, one_process, tmp_path, monkeypatch):
    """On the Ray cluster, the first task's worker process is killed (SIGKILL) a second into its block: Ray runs
    the block again and the tables are complete and byte for byte one process's."""
    marker = tmp_path / "killed"
    monkeypatch.setenv(executors.KILL_ONCE_ENV, f"{marker}:1")
    assert _evaluate(tmp_path / "ray", "--executor", "ray") == one_process
    assert marker.is_file()  # a worker was killed, once


FAKE_TRAIN = '''
"""A stand-in for train.py (no uavsearch import: fast on a busy machine): a run's config.yml from the JSON file
argv[1] (run folder -> config), a pause of argv[2] seconds, then the final model; logs "train|resume RUN PID"."""
import json, os, sys, time
from pathlib import Path

configs, pause, log, argv = Path(sys.argv[1]), float(sys.argv[2]), Path(sys.argv[3]), sys.argv[4:]
resume = "--resume" in argv
run = Path(argv[argv.index("--resume" if resume else "--run-dir") + 1])
cfg = json.loads(configs.read_text())[str(run)]
run.mkdir(parents=True, exist_ok=True)
(run / "config.yml").write_text(json.dumps(cfg))
with open(log, "a") as fh:
    fh.write(f"{'resume' if resume else 'train'} {run} {os.getpid()}\\n")
time.sleep(pause)
steps = cfg["args"]["timesteps"]
(run / "model.zip").write_bytes(b"x" * 10)
(run / "model.json").write_text(json.dumps({"version": 1, "num_timesteps": steps, "episodes": 5,
                                           "files": {"model": {"name": "model.zip", "bytes": 10}}}))
'''

FAKE_EVAL = '''
import shlex, sys
from pathlib import Path

argv = sys.argv[1:]
out = Path(argv[argv.index("--out") + 1])
out.mkdir(parents=True, exist_ok=True)
(out / "table.csv").write_text("algorithm,detection_rate\\n")
(out / "command.txt").write_text(" ".join(shlex.quote(a) for a in ["python", "evaluate.py", *argv]) + "\\n")
'''


def test_reproduce_on_ray_retries_a_run_whose_worker_was_killed(ray_cluster, tmp_path, monkeypatch):
    """reproduce's runs as Ray tasks: the worker of the first is killed while its train.py runs; the task runs
    again, finds the run's lock held by the orphaned train.py (or the run unfinished, if the child died too), takes
    the run as it was left, and every run and evaluation ends finished, none trained twice at once."""
    from uavsearch.experiments.runs import EvalSpec, Plan, RunSpec, execute, run_identity

    specs = [RunSpec("madsac", "madsac", seed=s, timesteps=600 + s) for s in range(2)]
    runs, out = tmp_path / "runs", tmp_path / "out"
    configs = {}
    for spec in specs:
        ident = run_identity(spec)
        configs[str(spec.run_dir(runs))] = {
            "algo": ident["algo"], "level": ident["level"], "seed": ident["seed"],
            "args": {"timesteps": spec.timesteps, "episodes": None}, "hparams": ident["hparams"],
            "scenario": ident["scenario"]}
    (tmp_path / "configs.json").write_text(json.dumps(configs))
    (tmp_path / "train.py").write_text(FAKE_TRAIN)
    (tmp_path / "eval.py").write_text(FAKE_EVAL)
    log = tmp_path / "calls.log"
    train_cmd = [sys.executable, str(tmp_path / "train.py"), str(tmp_path / "configs.json"), "3", str(log)]
    plan = Plan(specs, [EvalSpec("t", ("greedy",), tuple(("madsac", s) for s in specs), episodes=2)])
    marker = tmp_path / "killed"
    monkeypatch.setenv(executors.KILL_ONCE_ENV, f"{marker}:1")
    ex = executors.make_executor("ray")
    try:
        got, evals = execute(plan, runs, out, progress=False, train_cmd=train_cmd,
                             eval_cmd=[sys.executable, str(tmp_path / "eval.py")], executor=ex)
    finally:
        ex.close()
    assert marker.is_file()
    assert [o.returncode for o in got + evals] == [0, 0, 0]
    assert all(o.status in ("train", "resume", "done") for o in got) and evals[0].status == "evaluate"
    assert all((s.run_dir(runs) / "model.zip").is_file() for s in specs)
    calls = [line.split() for line in log.read_text().splitlines()]
    for spec in specs:  # trained once, or trained and then resumed after the kill took its train.py with it
        assert [c[0] for c in calls if c[1] == str(spec.run_dir(runs))] in (["train"], ["train", "resume"])
    assert (out / "evals" / "t" / "table.csv").is_file()
