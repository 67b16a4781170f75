"""Optuna studies on a real PostgreSQL server (the storage for workers on many machines): a worker killed with SIGKILL
in the middle of a trial has that trial failed by the heartbeat and retried, and the study still completes its trials.

It needs a server: ``.ci/run`` starts one and sets UAVSEARCH_TEST_PG_URL (e.g.
``postgresql+psycopg2://postgres@/postgres?host=/tmp/pgsocket``); without it these tests are skipped, never faked.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest
from conftest import TINY_LEARNING

PG_URL = os.environ.get("UAVSEARCH_TEST_PG_URL")
pytestmark = pytest.mark.skipif(not PG_URL, reason="no PostgreSQL server: set UAVSEARCH_TEST_PG_URL (.ci/run starts "
                                                   "one and sets it)")
ROOT = Path(__file__).resolve().parents[1]
GAME = {**TINY_LEARNING, "t_max_min": 5.0}


def _worker(tmp_path: Path, name: str, log: str) -> subprocess.Popen:
    """One 'machine': the same train.py --optimize command against the shared storage."""
    argv = [sys.executable, "train.py", "--algo", "madsac", "--optimize", "--storage", PG_URL, "--study-name", name,
            "--max-total-trials", "3", "--heartbeat-interval", "3", "--timesteps", "3000", "--n-envs", "2",
            "--n-evaluations", "2", "--eval-episodes", "8", "--pruner", "none", "--no-progress",
            "--log-dir", str(tmp_path), "--set", "learning_starts=60", "--set", "batch_size=16",
            "--set", "policy.net_arch=[16,16]", *(a for k, v in GAME.items() for a in ("--set", f"env_kwargs.{k}={v}"))]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    with open(tmp_path / log, "w") as out:  # the child keeps its own copy of the descriptor
        return subprocess.Popen(argv, cwd=ROOT, env=env, stdout=out, stderr=subprocess.STDOUT)


def test_a_killed_worker_s_trial_is_failed_retried_and_the_study_completes(tmp_path):
    import optuna
    from optuna.trial import TrialState

    name = f"kill-{uuid.uuid4().hex[:8]}"
    # one storage for all the polling: a study loaded with the URL each time opens a new engine (and pool) each
    # time, and the server's 100 connections ran out before they were collected (CI, 2026-12-24)
    storage = optuna.storages.RDBStorage(PG_URL)
    survivor = _worker(tmp_path, name, "survivor.log")
    victim = _worker(tmp_path, name, "victim.log")
    procs = [survivor, victim]
    try:
        killed = None
        deadline = time.monotonic() + 300  # generous: a busy 2-core machine is slow to start two workers
        # wait for the victim to be half-way through a trial (its first of two evaluations done), then kill it
        # the trials must last long enough to be caught half-way (the compiled game plays 360 steps in a second)
        while killed is None and time.monotonic() < deadline:
            assert victim.poll() is None, "the victim finished before it could be killed mid-trial: " + (
                tmp_path / "victim.log").read_text()[-2000:]
            time.sleep(0.1)
            try:
                study = optuna.load_study(study_name=name, storage=storage)
            except KeyError:  # not created yet
                continue
            for t in study.get_trials(states=(TrialState.RUNNING,)):
                if t.user_attrs.get("worker", "").endswith(f":{victim.pid}") and len(t.user_attrs.get(
                        "evaluations", [])) == 1:
                    os.kill(victim.pid, signal.SIGKILL)
                    killed = t.number
        assert killed is not None, "the victim never started a trial"
        victim.wait(10)
        assert survivor.wait(600) == 0, (tmp_path / "survivor.log").read_text()[-3000:]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    study = optuna.load_study(study_name=name, storage=storage)
    by_number = {t.number: t for t in study.trials}
    assert by_number[killed].state == TrialState.FAIL  # failed by the heartbeat: nobody else could have
    retries = [t for t in study.trials if t.system_attrs.get("failed_trial") == killed]
    assert len(retries) == 1 and retries[0].state == TrialState.COMPLETE
    assert retries[0].params == by_number[killed].params  # the same trial, run again
    assert retries[0].user_attrs["worker"].endswith(f":{survivor.pid}")
    done = study.get_trials(states=(TrialState.COMPLETE, TrialState.PRUNED))
    assert len(done) == 3 and len(study.trials) == 4  # exactly the trials asked for, plus the failed one
    storage.engine.dispose()
    assert (tmp_path / "optuna" / name / "trials.csv").exists() and (tmp_path / "optuna" / name / "best.yml").exists()
