"""Crash-safe checkpoints: atomic writes, the newest complete checkpoint, SIGKILL mid-write then --resume."""

from __future__ import annotations

import json
import os
import pickle
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from uavsearch.training import checkpoints
from uavsearch.training.checkpoints import CHECKPOINTS, newest_complete, save_checkpoint, save_final
from uavsearch.cli import train_main
from uavsearch.config import ConfigError

from test_train import TINY

pytestmark = pytest.mark.usefixtures("one_torch_thread")


class StubModel:
    """What the checkpoint code uses of an SB3 model: ``save(file)``, ``num_timesteps``, ``replay_buffer`` (absent
    for an on-policy learner) and ``get_vec_normalize_env()``."""

    def __init__(self, num_timesteps: int, buffer: bool = True):
        self.num_timesteps = num_timesteps
        if buffer:
            self.replay_buffer = {"transitions": list(range(num_timesteps))}

    def save(self, fh):
        fh.write(b"model at %d" % self.num_timesteps)

    def get_vec_normalize_env(self):
        return None


def _steps(ckpt):
    return None if ckpt is None else ckpt.num_timesteps


def test_only_the_newest_checkpoint_keeps_its_buffer(tmp_path):
    folder = tmp_path / CHECKPOINTS
    for n in (120, 240, 360):
        ckpt = save_checkpoint(StubModel(n), folder, "rl_model", episodes=n // 60)
    assert sorted(p.name for p in folder.glob("*.pkl")) == ["rl_model_replay_buffer_360_steps.pkl"]
    assert len(list(folder.glob("*.zip"))) == 3  # older models stay
    best = newest_complete(tmp_path)
    assert best == ckpt and (best.num_timesteps, best.episodes) == (360, 6)
    assert pickle.loads(best.replay_buffer.read_bytes())["transitions"][-1] == 359
    assert json.loads((folder / "rl_model_360_steps.json").read_text())["files"]["model"]["name"] == \
        "rl_model_360_steps.zip"


def test_a_partial_newest_checkpoint_is_passed_over(tmp_path):
    folder = tmp_path / CHECKPOINTS
    for n in (120, 240):
        save_checkpoint(StubModel(n), folder, "rl_model", episodes=0)
    # killed while writing checkpoint 360: its buffer written, the model a temporary file, no manifest
    checkpoints.atomic_write(folder / "rl_model_replay_buffer_360_steps.pkl", lambda fh: fh.write(b"buffer"))
    (folder / ".rl_model_360_steps.zip.abc.tmp").write_bytes(b"PK\x03")
    assert _steps(newest_complete(tmp_path)) == 240
    # a manifest that does not parse, or names a file of another size, is not complete either
    (folder / "rl_model_480_steps.json").write_text('{"num_timesteps": 480, "fi')
    (folder / "rl_model_540_steps.json").write_text('{"num_timesteps": 540, "files": {"model": "rl_model_540.zip"}}')
    (folder / "rl_model_600_steps.zip").write_bytes(b"cut")
    save = json.loads((folder / "rl_model_240_steps.json").read_text())
    save.update(num_timesteps=600, files={"model": {"name": "rl_model_600_steps.zip", "bytes": 4096}})
    (folder / "rl_model_600_steps.json").write_text(json.dumps(save))
    best = newest_complete(tmp_path)
    assert _steps(best) == 240 and best.replay_buffer.name == "rl_model_replay_buffer_240_steps.pkl"
    assert sorted(p.name for p in checkpoints.remove_partial_files(tmp_path)) == [".rl_model_360_steps.zip.abc.tmp"]
    # an older checkpoint whose buffer was deleted is not complete: resuming it by name is a clear error
    with pytest.raises(ConfigError, match="rl_model_120_steps.json is not complete"):
        checkpoints.checkpoint_to_resume(folder / "rl_model_120_steps.zip")


def test_the_final_save_and_its_pending_marker(tmp_path):
    save_checkpoint(StubModel(240), tmp_path / CHECKPOINTS, "rl_model", episodes=4)
    save_final(StubModel(240), tmp_path, episodes=4)
    best = newest_complete(tmp_path)
    assert best.model.name == "model.zip" and best.replay_buffer.name == "replay_buffer.pkl"  # a tie: the final
    assert [p.name for p in tmp_path.rglob("*.pkl")] == ["replay_buffer.pkl"]
    # resumed to 480, checkpointed at 360, killed while the final pair was being replaced: the checkpoint, not an
    # old model.zip beside a newer buffer
    save_checkpoint(StubModel(360), tmp_path / CHECKPOINTS, "rl_model", episodes=6)
    assert newest_complete(tmp_path).model.name == "rl_model_360_steps.zip"  # more steps than model.zip
    checkpoints.atomic_write_text(tmp_path / "model.json", '{"version": 1, "pending": true}')
    assert newest_complete(tmp_path).model.name == "rl_model_360_steps.zip"
    # a run written before manifests: model.zip is taken as it is, unless newer checkpoints came after it
    import zipfile

    legacy = tmp_path / "legacy"
    legacy.mkdir()
    with zipfile.ZipFile(legacy / "model.zip", "w") as archive:
        archive.writestr("data", json.dumps({"num_timesteps": 300}))
    best = newest_complete(legacy)
    assert best.model == legacy / "model.zip" and best.replay_buffer is None and best.num_timesteps is None
    save_checkpoint(StubModel(240), legacy / CHECKPOINTS, "rl_model", episodes=4)
    assert newest_complete(legacy).model == legacy / "model.zip"
    save_checkpoint(StubModel(360), legacy / CHECKPOINTS, "rl_model", episodes=6)
    assert newest_complete(legacy).model.name == "rl_model_360_steps.zip"
    with pytest.raises(ConfigError, match="no model there"):
        checkpoints.checkpoint_to_resume(tmp_path / "no_such_run")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ConfigError, match="no model there"):
        checkpoints.checkpoint_to_resume(tmp_path / "empty")
    # a run that train.py started (config.yml) and that died before its first checkpoint: trained from the start
    (tmp_path / "empty" / "config.yml").write_text("args: {}\n")
    assert checkpoints.checkpoint_to_resume(tmp_path / "empty") == (tmp_path / "empty", None)


def test_a_failed_write_keeps_the_old_file(tmp_path):
    path = tmp_path / "model.zip"
    checkpoints.atomic_write(path, lambda fh: fh.write(b"old"))

    def fail(fh):
        fh.write(b"half of the new")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        checkpoints.atomic_write(path, fail)
    assert path.read_bytes() == b"old" and os.listdir(tmp_path) == ["model.zip"]
    open(tmp_path / "plain", "w").close()
    assert path.stat().st_mode == (tmp_path / "plain").stat().st_mode  # the permissions of a file open() writes


def test_an_on_policy_checkpoint_is_the_model_alone(tmp_path):
    ckpt = save_checkpoint(StubModel(96, buffer=False), tmp_path / CHECKPOINTS, "rl_model", episodes=1)
    assert ckpt.replay_buffer is None and ckpt.vecnormalize is None
    assert list(json.loads(ckpt.manifest.read_text())["files"]) == ["model"]
    assert newest_complete(tmp_path) == ckpt


def _kill_while_writing(argv: list[str], name: str, folder: Path) -> None:
    """Run ``train.py ARGV`` (tiny) in a subprocess and SIGKILL it while it writes the file ``name`` in ``folder``
    (the write pauses there: :data:`checkpoints.PAUSE_ENV`)."""
    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, checkpoints.PAUSE_ENV: name, "UAVSEARCH_TEST_PAUSE_S": "120"}
    proc = subprocess.Popen([sys.executable, str(root / "train.py"), *argv, *TINY], cwd=root, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 300  # a cold numba cache compiles the kernels first (~30 s, more under load)
    try:
        while not list(folder.glob(f".{name}.*.tmp")):
            assert proc.poll() is None, proc.stderr.read()
            assert time.time() < deadline, f"the write of {name} never started"
            time.sleep(0.05)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.kill()
        proc.communicate(timeout=30)
    assert proc.returncode == -signal.SIGKILL


def test_sigkill_while_writing_a_checkpoint_then_resume(tmp_path, capsys):
    """A real training killed mid-write of its second checkpoint's replay buffer resumes from the first checkpoint,
    buffer included, to the run's requested step count."""
    steps, save_freq = 480, 120
    run = tmp_path / "madsac" / "surveillance-1_s0"
    folder = run / CHECKPOINTS
    _kill_while_writing(["--algo", "madsac", "--timesteps", str(steps), "--save-freq", str(save_freq), "--log-dir",
                         str(tmp_path)], "rl_model_replay_buffer_240_steps.pkl", folder)
    partial = list(folder.glob(".*.tmp"))
    # killed during the write: its temporary file is there (on a loaded machine the kill can come before its first
    # byte is flushed, so its size may be 0) and the final name is not
    assert len(partial) == 1
    assert not (folder / "rl_model_replay_buffer_240_steps.pkl").exists() and not (run / "model.zip").exists()
    first = checkpoints.read_manifest(folder / "rl_model_120_steps.json")
    buffer_at_120 = pickle.loads(first.replay_buffer.read_bytes())
    n = buffer_at_120.size()

    assert train_main(["--resume", str(run), "--no-progress"]) == 0  # --timesteps 480 etc. from its config.yml
    err = capsys.readouterr().err
    assert f"from {folder / 'rl_model_120_steps.zip'} (120 agent-steps" in err
    from uavsearch.algos import MADSAC

    model = MADSAC.load(run / "model.zip")
    assert model.num_timesteps == steps
    # the buffer came with the model: it begins with the checkpoint's transitions, then the resumed part's
    model.load_replay_buffer(run / "replay_buffer.pkl")
    assert n > 0 and model.replay_buffer.size() > 2 * n
    np.testing.assert_array_equal(model.replay_buffer.observations[:n], buffer_at_120.observations[:n])
    final = newest_complete(run)
    assert final.model == run / "model.zip" and final.num_timesteps == steps
    assert not list(run.rglob(".*.tmp")) and [p.name for p in run.rglob("*.pkl")] == ["replay_buffer.pkl"]
    # the monitor log kept the episodes up to the checkpoint resumed from, then the resumed part's
    assert checkpoints.monitor_rows(run / "monitor.csv") == first.monitor_rows
    assert final.episodes == checkpoints.episodes_logged(run) > first.episodes
    assert yaml.safe_load(open(run / "config.yml"))["resumes"][0]["from"] == str(folder / "rl_model_120_steps.zip")


def test_on_policy_resume_keeps_the_vecnormalize_statistics(tmp_path, capsys):
    """IPPO with reward normalization: the checkpoint is the model and the running return scale, no buffer."""
    tiny = ["--algo", "ippo", "--set", "n_steps=16", "--set", "batch_size=48", "--set", "n_epochs=1",
            "--set", "normalize_reward=true", "--set", "policy.net_arch=[16,16]", "--set", "env_kwargs.width_km=20.0",
            "--set", "env_kwargs.height_km=10.0", "--set", "env_kwargs.datum_km=[10.0,5.0]",
            "--set", "env_kwargs.red_start_km=[5.0,5.0]", "--set", "env_kwargs.t_max_min=5.0", "--n-envs", "2",
            "--no-progress", "--log-dir", str(tmp_path)]
    assert train_main([*tiny, "--timesteps", "192", "--save-freq", "96"]) == 0
    run = tmp_path / "ippo" / "surveillance-1_s0"
    ckpt = newest_complete(run)
    assert ckpt.replay_buffer is None and ckpt.vecnormalize == run / "vecnormalize.pkl"
    count = pickle.loads(ckpt.vecnormalize.read_bytes()).ret_rms.count
    assert train_main(["--resume", str(run), "--timesteps", "384", "--no-progress"]) == 0
    assert "(192 agent-steps" in capsys.readouterr().err
    resumed = newest_complete(run)
    assert resumed.num_timesteps == 384
    assert pickle.loads(resumed.vecnormalize.read_bytes()).ret_rms.count > count * 1.5  # continued, not restarted


def test_episodes_count_the_whole_run(tmp_path, capsys):
    """--episodes on a resumed run is the run's total of team episodes, as its monitor logs count them."""
    common = ["--algo", "madsac", "--timesteps", "100000", "--log-dir", str(tmp_path), *TINY]
    assert train_main([*common, "--episodes", "4"]) == 0
    run = tmp_path / "madsac" / "surveillance-1_s0"
    first = newest_complete(run)
    assert 4 <= first.episodes == checkpoints.episodes_logged(run) < 4 + 2  # two copies finish together
    assert train_main(["--resume", str(run), "--episodes", "8", "--no-progress"]) == 0
    final = newest_complete(run)
    assert 8 <= final.episodes == checkpoints.episodes_logged(run) < 8 + 2
    assert final.num_timesteps > first.num_timesteps
    capsys.readouterr()
    assert train_main(["--resume", str(run), "--no-progress"]) == 0  # --episodes 8 from its config.yml: met
    assert f"{final.episodes} of 8 team episodes); nothing to train" in capsys.readouterr().err


def test_a_run_killed_before_its_first_checkpoint_starts_again(tmp_path, capsys):
    assert train_main(["--algo", "madsac", "--timesteps", "240", "--log-dir", str(tmp_path), *TINY]) == 0
    run = tmp_path / "madsac" / "surveillance-1_s0"
    for name in ("model.zip", "model.json", "replay_buffer.pkl"):  # as if killed before the final save
        (run / name).unlink()
    (run / ".model.zip.x.tmp").write_bytes(b"PK")
    capsys.readouterr()
    assert train_main(["--resume", str(run), "--no-progress"]) == 0
    assert "no complete checkpoint yet; training the run from the start" in capsys.readouterr().err
    from uavsearch.algos import MADSAC

    assert MADSAC.load(run / "model.zip").num_timesteps == 240 and not list(run.glob(".*.tmp"))
    assert "--timesteps 240" in yaml.safe_load(open(run / "config.yml"))["command"]


def test_a_run_killed_in_its_final_save_is_finished_from_its_last_checkpoint(tmp_path, capsys):
    """Killed while writing model.zip after its last checkpoint had met the budget: the resume trains nothing and
    writes the final pair from that checkpoint."""
    run = tmp_path / "sac" / "surveillance-1_s0"
    _kill_while_writing(["--algo", "sac", "--timesteps", "240", "--save-freq", "240", "--log-dir", str(tmp_path)],
                        "model.zip", run)
    assert json.loads((run / "model.json").read_text()).get("pending") and not (run / "model.zip").exists()
    last = newest_complete(run)
    assert last.model.name == "rl_model_240_steps.zip" and last.replay_buffer is not None
    capsys.readouterr()
    assert train_main(["--resume", str(run), "--no-progress"]) == 0
    assert "budget met (240 of 240" in capsys.readouterr().err
    final = newest_complete(run)
    assert final.model == run / "model.zip" and (final.num_timesteps, final.episodes) == (240, last.episodes)
    assert (run / "model.zip").read_bytes() == last.model.read_bytes()
    assert [p.name for p in run.rglob("*.pkl")] == ["replay_buffer.pkl"] and not list(run.rglob(".*.tmp"))


def test_each_part_of_a_run_plays_games_of_its_own():
    from uavsearch.envs.vec import TRAIN_SEED_BASE, TRAIN_SEED_STRIDE

    n_envs = 8
    assert checkpoints.part_seed_base(0, n_envs) == TRAIN_SEED_BASE  # a run never resumed is as before
    firsts = [checkpoints.part_seed_base(k, n_envs) for k in range(TRAIN_SEED_STRIDE // n_envs)]
    seeds = {b + c for b in firsts for c in range(n_envs)}
    assert len(seeds) == len(firsts) * n_envs  # no copy of one part shares a first seed with another part's
    assert min(seeds) >= TRAIN_SEED_BASE and max(seeds) < TRAIN_SEED_BASE + TRAIN_SEED_STRIDE  # in the run's band


def test_resuming_one_checkpoint_twice_gives_the_same_model(tmp_path):
    import shutil

    import torch

    from uavsearch.algos import MADSAC

    assert train_main(["--algo", "madsac", "--timesteps", "240", "--log-dir", str(tmp_path / "a"), *TINY]) == 0
    a = tmp_path / "a" / "madsac" / "surveillance-1_s0"
    b = tmp_path / "b"
    shutil.copytree(a, b)
    for run in (a, b):
        assert train_main(["--resume", str(run), "--timesteps", "360", "--no-progress"]) == 0
    pa, pb = (MADSAC.load(r / "model.zip").policy.state_dict() for r in (a, b))
    assert all(torch.equal(pa[k], pb[k]) for k in pa)
    assert newest_complete(a).part == 1 and yaml.safe_load(open(a / "config.yml"))["resumes"][0]["part"] == 1


# Run folders (issue 30, item 1): a rerun never writes over a run, one process trains a folder at a time, and a
# resume continues the run its config.yml records.

def _files(run: Path) -> dict:
    """Every file of a run folder but its lock: name -> (bytes, mtime)."""
    return {str(p.relative_to(run)): (p.read_bytes(), p.stat().st_mtime_ns) for p in sorted(run.rglob("*"))
            if p.is_file() and p.name != checkpoints.LOCK_NAME}


def _tiny_run(tmp_path, *extra) -> tuple[list[str], Path]:
    run = tmp_path / "run"
    argv = ["--algo", "madsac", "--timesteps", "120", "--save-freq", "60", "--run-dir", str(run), *TINY, *extra]
    assert train_main(argv) == 0
    return argv, run


def test_a_rerun_into_a_finished_run_is_refused_and_overwrites_nothing(tmp_path, capsys):
    argv, run = _tiny_run(tmp_path)
    before = _files(run)
    assert {"model.zip", "config.yml", "monitor.csv"} <= set(before)
    capsys.readouterr()
    assert train_main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "already holds a run" in err
    assert f"--resume {run}" in err and "--overwrite" in err, err
    assert _files(run) == before
    # --run-dir at a copy of a shipped model: refused before anything is read or written
    import shutil

    shipped = tmp_path / "shipped"
    shutil.copytree(next(p.parent for p in sorted((Path(__file__).resolve().parents[1] / "models").glob("*/model.zip"))),
                    shipped)
    copy = _files(shipped)
    assert train_main(["--algo", "mappo", "--timesteps", "96", "--run-dir", str(shipped), "--no-progress"]) == 2
    assert "already holds a run" in capsys.readouterr().err and _files(shipped) == copy


def test_overwrite_moves_the_old_run_aside(tmp_path, capsys):
    argv, run = _tiny_run(tmp_path)
    before = _files(run)
    assert train_main([*argv, "--seed", "1", "--overwrite"]) == 0
    aside = [p for p in tmp_path.iterdir() if p.name.startswith("run.old-")]
    assert len(aside) == 1 and f"moved the run that was in {run} to {aside[0]}" in capsys.readouterr().err
    assert _files(aside[0]) == {k: v for k, v in before.items()}  # every file as it was, renamed not copied
    assert yaml.safe_load(open(run / "config.yml"))["seed"] == 1 and (run / "model.zip").is_file()
    assert train_main([*argv, "--overwrite", "--resume", str(run)]) == 2  # a resume has nothing to move aside
    assert "--overwrite with --resume" in capsys.readouterr().err


def test_a_second_process_on_a_run_folder_is_refused_with_the_holders_pid(tmp_path, capsys):
    """train.py holds its run folder's lock while it trains: a second train.py on the folder is refused (naming the
    holder's pid) and writes nothing; once the holder is killed (-9) the lock is gone with it."""
    run = tmp_path / "run"
    argv = ["--algo", "madsac", "--timesteps", "120", "--run-dir", str(run), *TINY]
    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, checkpoints.PAUSE_ENV: "config.yml", "UAVSEARCH_TEST_PAUSE_S": "120"}
    proc = subprocess.Popen([sys.executable, str(root / "train.py"), *argv], cwd=root, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 300
        # the first is inside its run, paused while writing config.yml: its temporary file exists from mkstemp on,
        # so wait until the data is flushed (non-empty, same size and mtime twice) before taking the snapshot
        seen = None
        while True:
            assert proc.poll() is None, proc.stderr.read()
            assert time.time() < deadline, "train.py never finished writing config.yml's data"
            tmps = list(run.glob(".config.yml.*.tmp"))
            stat = tmps[0].stat() if tmps else None
            now = (stat.st_size, stat.st_mtime_ns) if stat and stat.st_size else None
            if now is not None and now == seen:
                break
            seen = now
            time.sleep(0.25)
        before = _files(run)
        capsys.readouterr()
        assert train_main(argv) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and f"process {proc.pid} is training it" in err, err
        assert _files(run) == before
    finally:
        proc.kill()
        proc.communicate(timeout=30)
    assert train_main(argv) == 0 and (run / "model.zip").is_file()  # the killed holder's lock died with it


def test_a_resume_must_be_the_run_it_continues(tmp_path, capsys):
    """--resume with another algorithm, scenario or hyperparameter than the run's config.yml records is one line
    naming the keys, and the run stays as it was (it was a traceback, or a PPO model trained on as another run)."""
    run = tmp_path / "run"
    # --set keys that madsac has too: its config then loads, and the old code loaded the PPO model as MADSAC's
    tiny = ["--algo", "ippo", "--set", "n_steps=16", "--set", "batch_size=48", "--set", "policy.net_arch=[16,16]",
            *TINY[6:]]
    assert train_main([*tiny, "--timesteps", "96", "--save-freq", "48", "--run-dir", str(run)]) == 0
    before = _files(run)
    for extra, keys in ((["--algo", "madsac"], "algo: run 'ippo', now 'madsac'"),
                        (["--level", "2"], "level: run 1, now 2"),
                        (["--scenario", "countermeasures"], "scenario."),
                        (["--set", "gamma=0.5"], "hparams.gamma: run 0.99, now 0.5")):
        capsys.readouterr()
        assert train_main(["--resume", str(run), "--timesteps", "192", "--no-progress", *extra]) == 2, extra
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and "is not the run it resumes" in err and keys in err, err
        assert _files(run) == before
    assert train_main(["--resume", str(run), "--timesteps", "192", "--no-progress"]) == 0  # the run itself goes on


def test_reproduce_trains_a_real_run_under_the_lock_it_hands_to_train_py(tmp_path):
    """reproduce holds a run's lock and hands it to its train.py, which knows it for its own (not refused as
    another process's lock); the run is then done, and the lock free."""
    from uavsearch.experiments.runs import RunSpec, train_one

    sets = tuple(s for s in TINY if s != "--set" and "=" in s) + ("n_envs=2",)
    spec = RunSpec("madsac-tiny", "madsac", sets=sets, timesteps=120)
    got = train_one(spec, tmp_path)
    assert (got.status, got.returncode) == ("train", 0), (spec.run_dir(tmp_path) / "train.log").read_text()
    assert train_one(spec, tmp_path).status == "done" and not checkpoints.locked_elsewhere(spec.run_dir(tmp_path))


# Faults at a run's start, in its saves and on its signals (issue 30, items 6 and 7): one line, exit status 2 (130 for
# a signal), nothing of the run overwritten, and no trace of a run that never started.

@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    """A finished tiny run (120 agent-steps, a small replay buffer), copied by the tests that damage it."""
    run = tmp_path_factory.mktemp("finished") / "run"
    assert train_main(["--algo", "madsac", "--timesteps", "120", "--run-dir", str(run), *TINY,
                       "--set", "buffer_size=2000"]) == 0
    return run


def _copy(run: Path, tmp_path: Path) -> Path:
    import shutil

    shutil.copytree(run, tmp_path / "run")
    return tmp_path / "run"


def _full_disk(monkeypatch, name: str) -> None:
    """Writes of the file ``name`` run out of space half-way (what a write on a full disk raises)."""
    import errno

    stage = checkpoints.stage

    def full(path, write):
        def half_then_full(fh):
            fh.write(b"half of it")
            raise OSError(errno.ENOSPC, "No space left on device")

        return stage(path, half_then_full if Path(path).name == name else write)

    monkeypatch.setattr(checkpoints, "stage", full)


def test_a_full_disk_in_a_resumes_final_save_overwrites_nothing(finished, tmp_path, monkeypatch, capsys):
    """No space for model.zip at the end of a resume: one line, and the run's final pair (model.zip, its buffer,
    model.json) as it was, so the run still resumes from it (on 556e07b: a traceback, and model.json left pending)."""
    run = _copy(finished, tmp_path)
    kept = {name: (run / name).read_bytes() for name in ("model.zip", "replay_buffer.pkl", "model.json")}
    _full_disk(monkeypatch, "model.zip")
    capsys.readouterr()
    assert train_main(["--resume", str(run), "--timesteps", "180", "--no-progress"]) == 2
    err = capsys.readouterr().err  # after its line 'resuming RUN from ...'
    assert err.strip().splitlines()[-1] == (f"train.py: error: no space left on the device of {run / 'model.zip'} (No "
                                            "space left on device; nothing was overwritten): free some space and "
                                            f"continue with --resume {run}"), err
    assert {name: (run / name).read_bytes() for name in kept} == kept and not list(run.rglob(".*.tmp"))
    monkeypatch.undo()
    assert train_main(["--resume", str(run), "--timesteps", "180", "--no-progress"]) == 0
    assert f"from {run / 'model.zip'} (120 agent-steps" in capsys.readouterr().err
    assert newest_complete(run).num_timesteps == 180


def test_a_run_that_fails_to_start_leaves_no_folder(tmp_path, monkeypatch, capsys):
    """A full disk as the run writes its config.yml (its first file): one line, and no run folder, no empty
    monitor.csv, no lock file left (556e07b left all three, after a traceback)."""
    import errno

    def full(path, text):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(checkpoints, "atomic_write_text", full)
    run = tmp_path / "runs" / "madsac" / "run"
    assert train_main(["--algo", "madsac", "--timesteps", "120", "--run-dir", str(run), *TINY]) == 2
    err = capsys.readouterr().err
    assert err.strip() == (f"train.py: error: no space left on the device of {run} (No space left on device; nothing "
                           "was overwritten): free some space and run it again"), err
    assert list(tmp_path.iterdir()) == []


def test_a_damaged_replay_buffer_is_one_line_and_the_run_stays(finished, tmp_path, capsys):
    """--resume on a run whose replay buffer is damaged: its bytes changed (the size its manifest records), one line
    naming it, where 556e07b gave a traceback and left an empty resumed-120.monitor.csv; cut short (another size),
    one line too, where 556e07b trained the run again from the start over its model.zip."""
    run = _copy(finished, tmp_path)
    buffer = run / "replay_buffer.pkl"
    raw = buffer.read_bytes()
    buffer.write_bytes(b"\0" * 64 + raw[64:])
    before = _files(run)
    capsys.readouterr()
    assert train_main(["--resume", str(run), "--timesteps", "180", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()  # after its line 'resuming RUN from ...'
    assert len(err) == 2 and err[0].startswith("resuming "), err
    assert err[1].startswith(f"train.py: error: --resume: {buffer}: the replay buffer does not load (UnpicklingError: ")
    assert _files(run) == before  # and no resumed-*.monitor.csv
    buffer.write_bytes(raw[:len(raw) // 2])
    before = _files(run)
    assert train_main(["--resume", str(run), "--timesteps", "180", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"train.py: error: --resume {str(run)!r}: no complete checkpoint: {buffer} is "
                          f"{len(raw) // 2:,} bytes, model.json says {len(raw):,} (cut short or changed"), err
    assert _files(run) == before


class _Saved(StubModel):
    """A checkpoint of a real model: its bytes, its steps, and a stand-in replay buffer (copied, never loaded)."""

    def __init__(self, model_zip: Path, num_timesteps: int):
        super().__init__(num_timesteps)
        self.raw = model_zip.read_bytes()

    def save(self, fh):
        fh.write(self.raw)


def test_model_zip_copied_is_said_once_it_is(finished, tmp_path, monkeypatch, capsys):
    """A run killed in its final save after a checkpoint had met its budget: the resume copies that checkpoint to
    model.zip and says so only once it is done (556e07b said "model.zip copied" first, then failed on a full disk)."""
    import errno

    run = _copy(finished, tmp_path)
    save_checkpoint(_Saved(run / "model.zip", 120), run / CHECKPOINTS, "rl_model", episodes=4)
    checkpoints.atomic_write_text(run / "model.json", '{"version": 1, "pending": true}\n')  # as the kill left it

    def full(ckpt, run_dir):
        raise OSError(errno.ENOSPC, "No space left on device", str(Path(run_dir) / "model.zip"))

    monkeypatch.setattr(checkpoints, "finish_from", full)
    capsys.readouterr()
    assert train_main(["--resume", str(run), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "model.zip copied" not in err and f"no space left on the device of {run / 'model.zip'}" in err, err
    monkeypatch.undo()
    assert train_main(["--resume", str(run), "--no-progress"]) == 0
    assert f"model.zip copied from {run / CHECKPOINTS / 'rl_model_120_steps.zip'}" in capsys.readouterr().err
    assert newest_complete(run).model == run / "model.zip"


def test_sigterm_saves_a_checkpoint_as_ctrl_c_does(tmp_path, monkeypatch, capsys):
    """SIGTERM (a scheduler's kill, a timeout) in the middle of training: the interrupted checkpoint is saved and
    train.py exits 130, as on Ctrl-C. On 556e07b it reached the handler this test installs (in place of dying)."""
    from stable_baselines3.common.callbacks import BaseCallback

    from uavsearch.training import experiment

    class Terminated(Exception):
        pass

    def terminated(signum, frame):
        raise Terminated

    class SendSigterm(BaseCallback):
        def _on_step(self) -> bool:
            if self.n_calls == 5:
                os.kill(os.getpid(), signal.SIGTERM)
            return True

    run_, run = experiment.run, tmp_path / "run"
    monkeypatch.setattr(experiment, "run", lambda plan, argv=None, callbacks=(): run_(plan, argv, [SendSigterm()]))
    previous = signal.signal(signal.SIGTERM, terminated)
    try:
        rc = train_main(["--algo", "madsac", "--timesteps", "100000", "--run-dir", str(run), *TINY,
                         "--set", "buffer_size=2000"])
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert rc == 130 and signal.getsignal(signal.SIGTERM) is previous
    assert newest_complete(run).model.name.startswith("interrupted_")
    assert f"continue with --resume {run}" in capsys.readouterr().err
