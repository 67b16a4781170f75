"""Crash-safe checkpoints of a run folder, and which one ``train.py --resume`` continues from.

A *checkpoint* is a model (``.zip``), its replay buffer (``.pkl``, off-policy learners only) and, where the env is
wrapped in SB3's ``VecNormalize``, its running statistics (``.pkl``), followed by a *manifest*: a small JSON file
written last that names those files with their sizes in bytes, the agent-steps and the team episodes done. Every file
is written to a temporary file in the same folder, flushed to disk and renamed over its name (``os.replace``), so a
killed process leaves either the old file or the new one, never a truncated one; at worst a ``.*.tmp`` file, which the
next resume removes. A checkpoint's files (its manifest too) are all on disk under temporary names before the first is
renamed, so a full disk leaves every old file as it was. A checkpoint is *complete* when its manifest parses and every
file it names exists with the size it records. The layout, in a run folder:

- ``checkpoints/<prefix>_<N>_steps.zip``, ``<prefix>_replay_buffer_<N>_steps.pkl`` (SB3's ``CheckpointCallback``
  names), ``<prefix>_vecnormalize_<N>_steps.pkl``, then ``<prefix>_<N>_steps.json``; the prefix is ``rl_model`` every
  ``--save-freq`` agent-steps, ``interrupted`` on Ctrl-C;
- ``replay_buffer.pkl``, ``vecnormalize.pkl``, ``model.zip``, then ``model.json``: the run's latest final save. Before
  they are rewritten ``model.json`` is made *pending* (it names no files), so a kill while saving them cannot pass an
  old model off with a new buffer; when they cannot be written (a full disk), the old ``model.json`` is put back.

Only the newest complete checkpoint keeps its replay buffer (~136 MB at 100k transitions): once a new one is complete,
the older buffers in the run folder are deleted. Older models and manifests stay (they are small); their checkpoint is
then incomplete, which is what it is: a model without the buffer it was trained with.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import pickle
import re
import shutil
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from stable_baselines3.common.callbacks import CheckpointCallback

from uavsearch.algos.run_folder import check_model_file, load_model  # noqa: F401 (re-exported: training loads through here)
from uavsearch.config import ConfigError, to_dict

MANIFEST_VERSION = 1
FINAL_MANIFEST = "model.json"
CHECKPOINTS = "checkpoints"
TMP_SUFFIX = ".tmp"
# Test hook: while writing a file whose name is this variable's value, sleep (UAVSEARCH_TEST_PAUSE_S seconds,
# default 600) after the data is written and before the rename, so that a test can kill the process mid-write.
PAUSE_ENV = "UAVSEARCH_TEST_PAUSE_WRITE"
_MONITOR_HEADER_LINES = 2  # SB3's monitor CSV: a '#{json}' line, then the column names


def _file_mode() -> int:
    """The mode ``open()`` gives a new file under this process's umask (os.umask only reads by setting)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


_FILE_MODE = _file_mode()


def _fsync_dir(folder: Path) -> None:
    """Make a rename in ``folder`` durable (POSIX; a no-op where directories cannot be opened)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


NO_SPACE = (errno.ENOSPC, errno.EDQUOT)  # a full disk, or a full quota


def stage(path: Path, write: Callable[[BinaryIO], None]) -> Path:
    """Write ``write(binary file)``'s data to a hidden temporary file beside ``path`` (fsynced) and return its name,
    for :func:`commit` to rename over ``path``; on an exception the temporary file is removed. A full disk is an
    OSError (``errno`` ENOSPC or EDQUOT) whose ``filename`` is ``path``."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=TMP_SUFFIX)
    except OSError as err:
        raise _named(err, path) from None
    try:
        os.fchmod(fd, _FILE_MODE)  # mkstemp's 0600 otherwise: run folders stay readable as open() leaves them
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            if os.environ.get(PAUSE_ENV) == path.name:
                time.sleep(float(os.environ.get("UAVSEARCH_TEST_PAUSE_S", "600")))
            os.fsync(fh.fileno())
    except BaseException as err:  # KeyboardInterrupt too: no stray temporary file from a clean exit
        Path(tmp).unlink(missing_ok=True)
        if isinstance(err, OSError):
            raise _named(err, path) from None
        raise
    return Path(tmp)


def _named(err: OSError, path: Path) -> OSError:
    """``err`` with ``path`` as its file name when it is a full disk that names none (a write's ENOSPC)."""
    if err.errno in NO_SPACE and not err.filename:
        return OSError(err.errno, err.strerror or os.strerror(err.errno), str(path))
    return err


def commit(tmp: Path, path: Path) -> int:
    """Rename ``tmp``, a file :func:`stage` wrote, over ``path`` (atomic within one file system); its size in bytes."""
    os.replace(tmp, path)
    _fsync_dir(Path(path).parent)
    return Path(path).stat().st_size


def atomic_write(path: Path, write: Callable[[BinaryIO], None]) -> int:
    """Write ``path`` through ``write(binary file)`` so that it appears whole or not at all; returns its size in bytes.

    The data goes to a hidden temporary file in the same folder (a rename is atomic within one file system), which is
    fsynced, then renamed over ``path``; on an exception the temporary file is removed (:func:`stage`,
    :func:`commit`).
    """
    tmp = stage(path, write)
    try:
        return commit(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: Path, text: str) -> int:
    return atomic_write(path, lambda fh: fh.write(text.encode()))


def atomic_write_files(files: dict[Path, str | bytes]) -> None:
    """Write a set of files (path -> text or bytes) all or nothing as far as a full disk goes: every one is staged
    first (:func:`stage`), and only when all are on disk are they renamed over their paths, so a full disk or an
    error leaves every old file as it was. Ctrl-C and SIGTERM are held until the set is written, then delivered as
    they would have been: the set is never half new, half old."""
    import signal
    import threading

    held: list[int] = []
    main = threading.current_thread() is threading.main_thread()  # where Python lets a handler be set
    previous = {sig: signal.signal(sig, lambda signum, _: held.append(signum))
                for sig in (signal.SIGINT, signal.SIGTERM)} if main else {}
    staged: list[tuple[Path, Path]] = []
    try:
        for path, content in files.items():
            data = content.encode() if isinstance(content, str) else content
            staged.append((stage(path, lambda fh, data=data: fh.write(data)), Path(path)))
        for tmp, path in staged:
            os.replace(tmp, path)
        for folder in {path.parent for _, path in staged}:
            _fsync_dir(folder)
    finally:
        for tmp, _ in staged:
            tmp.unlink(missing_ok=True)  # those not renamed (after an error)
        for sig, handler in previous.items():
            signal.signal(sig, signal.SIG_DFL if handler is None else handler)
        for sig in dict.fromkeys(held):
            signal.raise_signal(sig)  # to the handler it would have met: Ctrl-C's KeyboardInterrupt, say


def remove_partial_files(run_dir: Path) -> list[Path]:
    """Delete the temporary files that killed writes left in a run folder and its checkpoints; returns them."""
    run_dir = Path(run_dir)
    stale = [p for folder in (run_dir, run_dir / CHECKPOINTS) if folder.is_dir()
             for p in folder.glob(f".*{TMP_SUFFIX}")]
    for p in stale:
        p.unlink(missing_ok=True)
    return stale


@dataclass(frozen=True)
class Checkpoint:
    """A complete checkpoint: its files (None where it has none), agent-steps and team episodes done.

    ``monitor``/``monitor_rows``: the monitor CSV of the training part that wrote it and that part's episodes at the
    time; ``episodes`` is None for a model without a manifest (written before this module), counted from the logs.
    """

    model: Path
    replay_buffer: Path | None
    vecnormalize: Path | None
    num_timesteps: int | None
    episodes: int | None
    monitor: Path | None = None
    monitor_rows: int | None = None
    manifest: Path | None = None
    part: int = 0  # the training part that wrote it: 0 for the run's first, k for its k-th resume


def _manifest_files(manifest: Path) -> dict | None:
    """The manifest's content if it is complete (parses, names a model, every named file exists with its size)."""
    try:
        data = json.loads(manifest.read_text())
    except (OSError, ValueError):
        return None
    files = data.get("files") if isinstance(data, dict) else None
    if not isinstance(files, dict) or "model" not in files:
        return None  # a pending final manifest, or not one of ours
    try:
        int(data["num_timesteps"]), int(data["episodes"])
        for entry in files.values():
            p = manifest.parent / entry["name"]
            if not p.is_file() or p.stat().st_size != entry["bytes"]:
                return None
    except (KeyError, TypeError, ValueError):
        return None
    return data


def read_manifest(manifest: Path) -> Checkpoint | None:
    """The checkpoint a manifest describes, or None when it is not complete."""
    data = _manifest_files(Path(manifest))
    if data is None:
        return None
    named = {k: Path(manifest).parent / v["name"] for k, v in data["files"].items()}
    monitor = data.get("monitor")
    return Checkpoint(named["model"], named.get("replay_buffer"), named.get("vecnormalize"),
                      int(data["num_timesteps"]), int(data["episodes"]),
                      _run_dir_of(Path(manifest)) / monitor if monitor else None, data.get("monitor_rows"),
                      Path(manifest), int(data.get("part", 0)))


def _run_dir_of(path: Path) -> Path:
    """The run folder of a file in it or in its ``checkpoints/``."""
    return path.parent.parent if path.parent.name == CHECKPOINTS else path.parent


def manifest_for(model_path: Path) -> Path:
    """The manifest beside a model: ``model.json`` for ``model.zip``, ``<stem>.json`` for a checkpoint."""
    model_path = Path(model_path)
    return model_path.with_name(FINAL_MANIFEST) if model_path.name == "model.zip" else model_path.with_suffix(".json")


def newest_complete(run_dir: Path) -> Checkpoint | None:
    """The run's newest complete checkpoint: the most agent-steps among ``model.json`` and ``checkpoints/*.json``,
    the final save on a tie. A legacy ``model.zip`` (no ``model.json`` at all, written before manifests existed) is
    one too, with ``replay_buffer.pkl`` where there is one; a *pending* ``model.json`` is not."""
    run_dir = Path(run_dir)
    final = run_dir / FINAL_MANIFEST
    found = [c for c in map(read_manifest, sorted((run_dir / CHECKPOINTS).glob("*.json"))) if c is not None]
    if final.exists():
        c = read_manifest(final)
        found += [c] if c is not None else []
    elif (run_dir / "model.zip").is_file():
        buffer, norm = run_dir / "replay_buffer.pkl", run_dir / "vecnormalize.pkl"
        found.append(Checkpoint(run_dir / "model.zip", buffer if buffer.is_file() else None,
                                norm if norm.is_file() else None, None, None, part=_legacy_part(run_dir)))
    if not found:
        return None
    return max(found, key=lambda c: (num_timesteps(c), c.model.name == "model.zip"))


def final_progress(run_dir: Path) -> tuple[int, int] | None:
    """(agent-steps, team episodes) of a run's final save (``model.zip`` with a complete ``model.json``; a legacy
    ``model.zip`` without one counts its steps from the model and its episodes from the monitor logs), or None when
    the run has no final model: it is still training, was killed, or ended with a checkpoint only."""
    run_dir = Path(run_dir)
    if (run_dir / FINAL_MANIFEST).exists():
        c = read_manifest(run_dir / FINAL_MANIFEST)
        return None if c is None else (c.num_timesteps, c.episodes)
    if not (run_dir / "model.zip").is_file():
        return None
    steps = num_timesteps(Checkpoint(run_dir / "model.zip", None, None, None, None))
    return (steps, episodes_logged(run_dir)) if steps >= 0 else None


def num_timesteps(ckpt: Checkpoint) -> int:
    """A checkpoint's agent-steps: its manifest's, else the ``num_timesteps`` SB3 saved in the model's ``data``."""
    if ckpt.num_timesteps is not None:
        return ckpt.num_timesteps
    import zipfile

    try:
        with zipfile.ZipFile(ckpt.model) as archive:
            return int(json.loads(archive.read("data"))["num_timesteps"])
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return -1  # unreadable: any complete checkpoint is newer


def checkpoint_to_resume(path: Path) -> tuple[Path, Checkpoint | None]:
    """(run folder, checkpoint) for ``--resume PATH``: a run folder (its newest complete checkpoint) or a model .zip
    (its own manifest must then be complete; a .zip without one is taken with the buffer SB3 named beside it).

    The checkpoint is None for a run folder that ``train.py`` started (it has ``config.yml``) but that died before
    its first checkpoint: there is nothing to continue, and the run is trained from the start."""
    path = Path(path)
    if path.is_dir():
        ckpt = newest_complete(path)
        if ckpt is None and (damaged := _damaged_files(path)):
            # not a run killed before its first checkpoint: one whose files were cut or changed since (training it
            # from the start would write over its model)
            raise ConfigError(f"--resume {str(path)!r}: no complete checkpoint: {damaged[0]} (cut short or changed "
                              "since it was written); allowed: a run whose checkpoint files are as train.py wrote "
                              "them (put the file back from a copy), or a new run (--overwrite moves this one aside)")
        if ckpt is None and not (path / "config.yml").is_file():
            # train.py writes config.yml before it trains: without it the run's arguments are unknown
            hint = "; train.py was killed before it wrote config.yml: run its own command again, without --resume" \
                if (path / "monitor.csv").is_file() else ""
            raise ConfigError(f"--resume {str(path)!r}: no model there: neither model.zip with a complete model.json "
                              f"nor a complete checkpoint in {CHECKPOINTS}/ (a manifest naming files that exist){hint}")
        return path, ckpt
    if path.suffix != ".zip" or not path.is_file():
        raise ConfigError(f"--resume {str(path)!r}: no model there (a run folder, or a model .zip)")
    run_dir = _run_dir_of(path)
    manifest = manifest_for(path)
    if manifest.exists():
        ckpt = read_manifest(manifest)
        if ckpt is None:
            raise ConfigError(f"--resume {str(path)!r}: {manifest.name} is not complete (a file it names is missing or "
                              "was cut short; only the newest checkpoint keeps its replay buffer): resume the run "
                              f"folder {str(run_dir)!r} instead")
        return run_dir, ckpt
    buffer = _sb3_buffer_beside(path)
    return run_dir, Checkpoint(path, buffer, None, None, None, part=_legacy_part(run_dir))


def _damaged_files(run_dir: Path) -> list[str]:
    """The files that a run's manifests (``model.json``, ``checkpoints/*.json``) name and that exist with another size
    than recorded, described ("FILE is N bytes, its manifest M says R"). A file that is missing is not damaged: only
    the newest checkpoint keeps its replay buffer."""
    out = []
    run_dir = Path(run_dir)
    for manifest in [run_dir / FINAL_MANIFEST, *sorted((run_dir / CHECKPOINTS).glob("*.json"))]:
        try:
            files = json.loads(manifest.read_text()).get("files") or {}
            named = [(manifest.parent / e["name"], int(e["bytes"])) for e in files.values()]
        except (OSError, ValueError, AttributeError, KeyError, TypeError):
            continue
        out += [f"{p} is {p.stat().st_size:,} bytes, {manifest.name} says {size:,}" for p, size in named
                if p.is_file() and p.stat().st_size != size]
    return out


def _legacy_part(run_dir: Path) -> int:
    """The part of a model written before manifests: the last of its run's monitor logs (one per part)."""
    return max(0, len(list(Path(run_dir).glob("*monitor.csv"))) - 1)


def part_seed_base(part: int, n_envs: int) -> int:
    """``seed_base`` of training part ``part`` (:class:`uavsearch.envs.vec.TeamVecEnv`): its copies start on seeds of the
    run's band that the earlier parts did not (a resumed part would otherwise replay the run's first games); the
    band holds ``TRAIN_SEED_STRIDE // n_envs`` parts, then they wrap around."""
    from uavsearch.envs.vec import TRAIN_SEED_BASE, TRAIN_SEED_STRIDE

    return TRAIN_SEED_BASE + (part % (TRAIN_SEED_STRIDE // n_envs)) * n_envs


def _sb3_buffer_beside(model_path: Path) -> Path | None:
    """SB3's name for a model's replay buffer: ``replay_buffer.pkl`` beside ``model.zip``,
    ``<prefix>_replay_buffer_<N>_steps.pkl`` beside ``<prefix>_<N>_steps.zip``."""
    m = re.fullmatch(r"(.+)_(\d+)_steps", model_path.stem)
    name = "replay_buffer.pkl" if model_path.name == "model.zip" else \
        f"{m.group(1)}_replay_buffer_{m.group(2)}_steps.pkl" if m else None
    return model_path.with_name(name) if name and model_path.with_name(name).is_file() else None


# train.py's arguments that make the run what it is, restored from its config.yml by --resume
RESUMED_ARGS = ("algo", "scenario", "level", "timesteps", "episodes", "seed", "hparams", "set", "n_envs", "save_freq",
                "eval_freq", "eval_episodes", "device")


def saved_train_args(path: str | Path) -> dict:
    """The :data:`RESUMED_ARGS` of the run that ``--resume PATH`` names, from its ``config.yml`` (``{}`` without one)."""
    from uavsearch.algos.run_folder import read_run_config

    path = Path(path)
    config = (path if path.is_dir() else _run_dir_of(path)) / "config.yml"
    if not config.is_file():
        return {}
    try:
        saved = read_run_config(config).get("args") or {}
    except ConfigError as err:
        raise ConfigError(f"--resume {str(path)!r}: {err}") from None
    if not isinstance(saved, dict):
        raise ConfigError(f"--resume {str(path)!r}: {config}: args = {saved!r}; allowed: the mapping train.py writes")
    out = {k: saved[k] for k in RESUMED_ARGS if k in saved}
    if "set" in out:
        if not isinstance(out["set"], (list, tuple)) or not all(isinstance(v, str) for v in out["set"]):
            raise ConfigError(f"--resume {str(path)!r}: {config}: args.set = {out['set']!r}; allowed: a list of "
                              "KEY=VALUE strings")
        out["set"] = list(out["set"])
    return out


def monitor_rows(path: Path) -> int:
    """Episode rows of one SB3 monitor CSV."""
    with open(path) as fh:
        return max(0, sum(1 for _ in fh) - _MONITOR_HEADER_LINES)


def episodes_logged(run_dir: Path) -> int:
    """Team episodes in a run folder's monitor logs (``monitor.csv`` and every ``resumed-*.monitor.csv``)."""
    return sum(monitor_rows(p) for p in sorted(Path(run_dir).glob("*monitor.csv")))


def trim_monitor(ckpt: Checkpoint) -> None:
    """Cut the monitor log of the part that wrote ``ckpt`` back to the episodes it had then: the episodes after it
    were played by a policy the resume throws away, and would otherwise be counted twice."""
    if ckpt.monitor is None or ckpt.monitor_rows is None or not ckpt.monitor.is_file():
        return
    lines = ckpt.monitor.read_text().splitlines(keepends=True)
    keep = _MONITOR_HEADER_LINES + ckpt.monitor_rows
    if len(lines) > keep:
        atomic_write_text(ckpt.monitor, "".join(lines[:keep]))


FINAL_NAMES = {"model": "model.zip", "replay_buffer": "replay_buffer.pkl", "vecnormalize": "vecnormalize.pkl"}


def _write_pair(manifest: Path, parts: dict[str, tuple[str, Callable[[BinaryIO], None]]], num_timesteps: int,
                episodes: int, monitor: str | None, monitor_rows: int | None, part: int,
                pending: bool = False) -> Checkpoint:
    """Write ``parts`` (kind -> (file name, writer), in order) beside ``manifest``, then the manifest naming them;
    then delete the run's older replay buffers.

    Every file is staged first (:func:`stage`) and renamed only once all are on disk, so a full disk (or any error)
    while writing them replaces nothing. ``pending``: ``manifest`` (the final ``model.json``) is made pending while
    they are written, and put back as it was when they fail before the first rename."""
    manifest = Path(manifest)
    folder = manifest.parent
    kept = _keep_aside(manifest) if pending else None
    staged: list[tuple[Path, Path]] = []  # (path, its staged file), the manifest last
    renaming = False
    try:
        if pending:
            _mark_pending(folder)
        for name, write in parts.values():
            staged.append((folder / name, stage(folder / name, write)))
        files = {kind: {"name": name, "bytes": tmp.stat().st_size}
                 for (kind, (name, _)), (_, tmp) in zip(parts.items(), staged)}
        data = {"version": MANIFEST_VERSION, "num_timesteps": int(num_timesteps), "episodes": int(episodes),
                "files": files, "monitor": monitor, "monitor_rows": monitor_rows, "part": int(part)}
        text = json.dumps(data, indent=1) + "\n"
        staged.append((manifest, stage(manifest, lambda fh: fh.write(text.encode()))))
        renaming = True
        for path, tmp in staged:
            os.replace(tmp, path)
        _fsync_dir(folder)
    except BaseException:
        if kept is not None and not renaming:
            os.replace(kept, manifest)  # the old final pair is the run's again: nothing was overwritten
        raise
    finally:
        for _, tmp in staged:
            tmp.unlink(missing_ok=True)  # those not renamed
        if kept is not None:
            kept.unlink(missing_ok=True)
    ckpt = read_manifest(manifest)
    _delete_older_buffers(_run_dir_of(manifest), keep=ckpt.replay_buffer)
    return ckpt


def _keep_aside(manifest: Path) -> Path | None:
    """A hard link to ``manifest`` under a temporary name (None when there is none, or links are not supported):
    the old manifest, to put back without writing a byte (a full disk) if its pair's replacement fails."""
    if not manifest.is_file():
        return None
    aside = manifest.with_name(f".{manifest.name}.kept{TMP_SUFFIX}")
    try:
        aside.unlink(missing_ok=True)
        os.link(manifest, aside)
    except OSError:
        return None
    return aside


def save_pair(model, manifest: Path, names: dict[str, str], episodes: int, monitor=None, part: int = 0,
              pending: bool = False) -> Checkpoint:
    """Write a model with its replay buffer (and VecNormalize statistics) beside ``manifest``, then the manifest.

    :param manifest: the manifest's path, written last
    :param names: file names for ``model`` and, when the model has them, ``replay_buffer`` and ``vecnormalize``
    :param episodes: team episodes of the run so far (all parts)
    :param monitor: the TeamMonitor of the part being trained (its log file and episodes), or None
    :param part: the part being trained (0: the run's first)
    :param pending: the manifest is the final ``model.json``, pending while the files are replaced (:func:`_write_pair`)
    """
    parts = {}
    # the large buffer first: a kill then leaves at most a buffer without a model or a manifest
    if getattr(model, "replay_buffer", None) is not None:
        parts["replay_buffer"] = (names["replay_buffer"],
                                  lambda fh: pickle.dump(model.replay_buffer, fh, protocol=pickle.HIGHEST_PROTOCOL))
    norm = model.get_vec_normalize_env()
    if norm is not None:
        parts["vecnormalize"] = (names["vecnormalize"], lambda fh: pickle.dump(norm, fh))
    parts["model"] = (names["model"], model.save)
    log = getattr(getattr(monitor, "results_writer", None), "file_handler", None)
    return _write_pair(manifest, parts, model.num_timesteps, episodes, Path(log.name).name if log else None,
                       int(monitor.episode_count) if monitor is not None else None, part, pending)


def _delete_older_buffers(run_dir: Path, keep: Path | None) -> None:
    if keep is None:
        return
    for p in [run_dir / "replay_buffer.pkl", *(run_dir / CHECKPOINTS).glob("*_replay_buffer_*_steps.pkl")]:
        if p.is_file() and p.resolve() != keep.resolve():
            p.unlink()


def save_checkpoint(model, folder: Path, prefix: str, episodes: int, monitor=None, part: int = 0) -> Checkpoint:
    """A checkpoint in ``folder`` with SB3's ``CheckpointCallback`` names, ``<prefix>_<N>_steps.json`` last."""
    n = int(model.num_timesteps)
    names = {"model": f"{prefix}_{n}_steps.zip", "replay_buffer": f"{prefix}_replay_buffer_{n}_steps.pkl",
             "vecnormalize": f"{prefix}_vecnormalize_{n}_steps.pkl"}
    return save_pair(model, Path(folder) / f"{prefix}_{n}_steps.json", names, episodes, monitor, part)


def _mark_pending(run_dir: Path) -> None:
    """``model.json`` naming no files: the final pair is being replaced and is not to be resumed from."""
    atomic_write_text(Path(run_dir) / FINAL_MANIFEST, json.dumps({"version": MANIFEST_VERSION, "pending": True}) + "\n")


def save_final(model, run_dir: Path, episodes: int, monitor=None, part: int = 0) -> Checkpoint:
    """``replay_buffer.pkl`` (``vecnormalize.pkl``), ``model.zip``, then ``model.json``; pending while they are
    being replaced (as it was if they could not be written). Checkpoint buffers are then deleted: the final pair is
    the newest."""
    return save_pair(model, Path(run_dir) / FINAL_MANIFEST, FINAL_NAMES, episodes, monitor, part, pending=True)


def _copy_of(src: Path) -> Callable[[BinaryIO], None]:
    def write(fh: BinaryIO) -> None:
        with open(src, "rb") as inp:
            shutil.copyfileobj(inp, fh, 1 << 20)

    return write


def finish_from(ckpt: Checkpoint, run_dir: Path) -> Checkpoint:
    """Copy a complete checkpoint to the run's final pair: for a run killed during its final save, whose last
    checkpoint met its budget, so that it ends with a ``model.zip`` without training again."""
    parts = {kind: (FINAL_NAMES[kind], _copy_of(src)) for kind, src in
             (("replay_buffer", ckpt.replay_buffer), ("vecnormalize", ckpt.vecnormalize), ("model", ckpt.model))
             if src is not None}
    return _write_pair(Path(run_dir) / FINAL_MANIFEST, parts, ckpt.num_timesteps, ckpt.episodes,
                       ckpt.monitor.name if ckpt.monitor else None, ckpt.monitor_rows, ckpt.part, pending=True)


def team_monitor(env):
    """The :class:`uavsearch.envs.vec.TeamMonitor` inside a (wrapped) VecEnv, or None."""
    from uavsearch.envs.vec import TeamMonitor

    while env is not None and not isinstance(env, TeamMonitor):
        env = getattr(env, "venv", None)
    return env


class AtomicCheckpointCallback(CheckpointCallback):
    """SB3's CheckpointCallback (same schedule, folder and names), its save made crash-safe by
    :func:`save_checkpoint`: atomic files, a manifest last, and only the newest replay buffer kept.

    :param save_freq: save every this many calls (vec steps: ``n_envs * n_agents`` agent-steps each)
    :param start_episodes: team episodes the run had done before this part of its training
    :param part: this part of the run's training (0: the first)
    """

    def __init__(self, save_freq: int, save_path: str, name_prefix: str = "rl_model", start_episodes: int = 0,
                 part: int = 0, verbose: int = 0):
        super().__init__(save_freq, save_path, name_prefix, save_replay_buffer=True, save_vecnormalize=True,
                         verbose=verbose)
        self.start_episodes, self.part = start_episodes, part

    def _on_step(self) -> bool:
        if self.n_calls % self.save_freq == 0:
            monitor = team_monitor(self.training_env)
            ckpt = save_checkpoint(self.model, Path(self.save_path), self.name_prefix,
                                   self.start_episodes + (monitor.episode_count if monitor else 0), monitor, self.part)
            if self.verbose >= 2:
                print(f"Saving checkpoint {ckpt.manifest}")
        return True


# The run folder as a whole: who trains it (its lock), whether it already holds a run, and whether a resume is the
# run its config.yml records. train.py and reproduce's workers share these, so that they agree on all three.

LOCK_NAME = ".train.lock"  # an exclusive flock for as long as a process trains the run (train.py, reproduce)
# A descriptor of the run folder's lock that a parent process took and handed to its train.py (reproduce: it
# holds the lock from its check of the folder to train.py's end, so no other process slips in between)
LOCK_FD_ENV = "UAVSEARCH_RUN_LOCK_FD"
# What a started run leaves: a folder holding any of these is another run's, never trained into again unasked
RUN_FILES = ("config.yml", "model.zip", FINAL_MANIFEST, "replay_buffer.pkl", "best_model.zip")


def take_lock(run_dir: Path, blocking: bool = False) -> int | None:
    """Take a run folder's exclusive lock (``flock`` of its :data:`LOCK_NAME`; the folder is made): its descriptor,
    or None when another process holds it. Closing the descriptor releases the lock, and so does the death of every
    process that holds it (the kernel drops a flock with its last descriptor): ``kill -9`` leaves no stale lock.
    The holder's pid goes into the file, for the message of whoever is refused."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    fd = os.open(run_dir / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
    except BlockingIOError:
        os.close(fd)
        return None
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
    return fd


def locked_elsewhere(run_dir: Path) -> bool:
    """Whether another process holds the run folder's lock (made by nothing: a folder without a lock file is free)."""
    lock = Path(run_dir) / LOCK_NAME
    if not lock.exists():
        return False
    fd = os.open(lock, os.O_RDWR)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)  # closing releases a lock taken just now
    return False


def _inherited_lock(run_dir: Path) -> int | None:
    """The descriptor of ``run_dir``'s lock that the parent handed over (:data:`LOCK_FD_ENV`), or None: another
    folder's, closed, or none. It is the parent's own open file, so its flock is already this process's too."""
    try:
        fd = int(os.environ[LOCK_FD_ENV])
        ours, lock = os.fstat(fd), os.stat(Path(run_dir) / LOCK_NAME)
    except (KeyError, ValueError, OSError):
        return None
    return fd if (ours.st_dev, ours.st_ino) == (lock.st_dev, lock.st_ino) else None


@contextlib.contextmanager
def run_lock(run_dir: Path):
    """Hold ``run_dir``'s lock for the block (ConfigError naming the holder's pid when another process has it)."""
    if _inherited_lock(run_dir) is not None:
        yield  # the parent's lock, released by the parent
        return
    fd = take_lock(run_dir)
    if fd is None:
        try:
            pid = (Path(run_dir) / LOCK_NAME).read_text().strip()
        except OSError:
            pid = ""
        holder = f"process {pid}" if pid.isdigit() else "another process"
        raise ConfigError(f"run folder {str(run_dir)!r} is in use: {holder} is training it (it holds "
                          f"{LOCK_NAME} there); wait for it to end, or give another --run-dir")
    try:
        yield
    finally:
        os.close(fd)


def run_contents(run_dir: Path) -> list[str]:
    """What of a started run ``run_dir`` holds (:data:`RUN_FILES`, ``checkpoints/``); empty for a folder that a run
    may start in. A run killed before its config.yml (its first seconds) left nothing to keep, and is started again
    by its own command (``checkpoint_to_resume`` says so)."""
    run_dir = Path(run_dir)
    found = [n for n in RUN_FILES if (run_dir / n).exists()]
    if (run_dir / CHECKPOINTS).is_dir() and any((run_dir / CHECKPOINTS).iterdir()):
        found.append(f"{CHECKPOINTS}/")
    return found


def check_fresh(run_dir: Path, overwrite: bool) -> None:
    """ConfigError when ``run_dir`` holds a run (:func:`run_contents`) and ``overwrite`` is not given: a rerun
    never writes over a run (its model, its config.yml, its logs)."""
    if (held := run_contents(run_dir)) and not overwrite:
        raise ConfigError(f"run folder {str(run_dir)!r} already holds a run ({', '.join(held)}): continue it with "
                          f"--resume {run_dir}, or give --overwrite to move it aside to {Path(run_dir).name}"
                          f"{ASIDE}<time> and train a new one")


ASIDE = ".old-"  # an overwritten run folder moves to <run>.old-<time>, beside it


def move_aside(run_dir: Path) -> Path | None:
    """Move everything in ``run_dir`` but its lock into ``<run_dir>.old-<time>`` beside it (nothing is deleted);
    returns that folder, or None when there was nothing to move. The lock file stays, held by this process, so no
    other process can start in the folder meanwhile."""
    run_dir = Path(run_dir)
    entries = [p for p in run_dir.iterdir() if p.name != LOCK_NAME] if run_dir.is_dir() else []
    if not entries:
        return None
    stamp = time.strftime("%Y%m%d-%H%M%S")
    aside = run_dir.with_name(f"{run_dir.name}{ASIDE}{stamp}")
    k = 1
    while aside.exists():  # two overwrites within a second
        aside, k = run_dir.with_name(f"{run_dir.name}{ASIDE}{stamp}-{k}"), k + 1
    aside.mkdir()
    for p in entries:
        os.replace(p, aside / p.name)  # one file system: a rename, nothing copied
    _fsync_dir(run_dir)
    return aside


def recorded_defaults(algo: str) -> dict:
    """Every field's default (``hparams`` of ``algo``, ``scenario``), as a config.yml records them: the value of a
    field that a run's config predates."""
    from uavsearch.scenario import Scenario
    from uavsearch.training.hparams import CONFIGS

    return as_recorded({"hparams": to_dict(CONFIGS[algo]()), "scenario": to_dict(Scenario())})


def as_recorded(data):
    """A config as its YAML gives it back (tuples as lists)."""
    return json.loads(json.dumps(data))


def recorded_difference(ours, theirs, default, prefix: str = "") -> list[str]:
    """The dotted keys where ``theirs`` (a run's recorded config) differs from ``ours``: a key that ``theirs``
    lacks (a field added since that run) matches its default; one that ``ours`` lacks (a field that no longer
    exists) differs."""
    if not (isinstance(ours, dict) and isinstance(theirs, dict)):
        return [] if ours == theirs else [prefix.rstrip(".") or "(all)"]
    default = default if isinstance(default, dict) else {}
    out = [f"{prefix}{k}" for k in theirs if k not in ours]
    for k, v in ours.items():
        if k in theirs:
            out += recorded_difference(v, theirs[k], default.get(k), f"{prefix}{k}.")
        elif v != default.get(k, object()):
            out.append(f"{prefix}{k}")
    return out


def check_same_run(previous: dict, algo: str, level: int, cfg, scenario, where: str) -> None:
    """ConfigError naming the differing keys when the run that ``previous`` (its config.yml) records is not the one
    this command resumes: another algorithm, level, hyperparameter or scenario field. A checkpoint is that run's
    model and replay buffer; continued under another config it would be another run under the old one's name."""
    ours = as_recorded({"algo": algo, "level": level, "hparams": to_dict(cfg), "scenario": to_dict(scenario)})
    theirs = {k: previous[k] for k in ours if k in previous}  # what a config.yml of train.py records
    diff = recorded_difference({k: ours[k] for k in theirs}, theirs, recorded_defaults(algo))
    if not diff:
        return

    def value(data, key):
        for part in key.split("."):
            data = data.get(part, "(unset)") if isinstance(data, dict) else "(unset)"
        return data

    shown = "; ".join(f"{k}: run {value(theirs, k)!r}, now {value(ours, k)!r}" for k in diff[:4])
    more = f"; and {len(diff) - 4} more" if len(diff) > 4 else ""
    raise ConfigError(f"{where}: this command is not the run it resumes ({shown}{more}): resume without those "
                      "arguments, or train a new run in another --run-dir")
