"""Where a command's tasks run: here, on a pool of local workers, or on a Ray cluster (``--executor local|ray``).

A task is a function importable by name and its (picklable) arguments; :meth:`run` yields ``(index, result)`` as each
task finishes, so the caller keys results by index and merges them in a fixed order (the same tables whichever
executor ran them, and whatever the number of workers).

- :class:`LocalExecutor` (the default, no Ray needed): ``workers`` threads (tasks that wait on a subprocess, as
  ``reproduce``'s ``train.py`` runs) or ``workers`` spawned processes (tasks that compute, as ``evaluate.py``'s
  blocks of episodes; one process: every task in this one, in order).
- :class:`RayExecutor`: one Ray task per task, each asking for 1 CPU, on the cluster at ``--ray-address`` (default
  ``auto``: the one ``ray start`` started on this machine, or ``RAY_ADDRESS``). A task whose worker process or node
  dies is run again (up to :data:`MAX_RETRIES` times; a retried ``train.py`` run resumes from its run folder's last
  checkpoint, as ``--resume`` does); an ordinary error is not retried and is raised here as itself. Each task runs in
  this process's working directory, so relative paths must name the same folder on every node: a shared filesystem
  mounted at the same path. Ray is imported only here (``pip install -e ".[ray]"``).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from uavsearch.config import ConfigError

EXECUTORS = ("local", "ray")
RAY_INSTALL = 'pip install -e ".[ray]"'
MAX_RETRIES = 3  # runs of a task whose worker process (or node) died, after the first
MAX_WARM = 16  # workers started ahead of the tasks (RayExecutor.run's warm)
# Tests only: "MARKER:SECONDS" makes the first Ray task to start (the one that creates MARKER) kill its own worker
# process SECONDS after it starts, once; its retry then runs to the end (tests/test_executors.py)
KILL_ONCE_ENV = "UAVSEARCH_TEST_KILL_ONCE"


class TaskLost(RuntimeError):
    """A task whose worker died on every try (Ray: the task's process or node, MAX_RETRIES + 1 times)."""


def add_arguments(p) -> None:
    """``--executor`` and ``--ray-address`` on an argparse parser (``--workers`` is each command's own)."""
    p.add_argument("--executor", choices=EXECUTORS, default="local",
                   help="where the tasks run: local (a pool of --workers on this machine) or ray (one task per "
                        f"1 CPU on a Ray cluster, --workers unused; needs {RAY_INSTALL}) (default: %(default)s)")
    p.add_argument("--ray-address", default="auto", metavar="ADDRESS",
                   help="the Ray cluster (ray.init's address: auto is the one started on this machine by ray start "
                        "or RAY_ADDRESS's; host:port a remote head) (default: %(default)s)")


def check_executor(kind: str) -> None:
    """ConfigError (one line) when ``kind`` is not an executor, or is ``ray`` without Ray installed."""
    if kind not in EXECUTORS:
        raise ConfigError(f"--executor {kind!r}; allowed: {', '.join(EXECUTORS)}")
    if kind == "ray":
        import importlib.util

        if importlib.util.find_spec("ray") is None:
            raise ConfigError(f"--executor ray: Ray is not installed; install it with {RAY_INSTALL}")


def make_executor(kind: str = "local", workers: int = 1, address: str = "auto", processes: bool = False):
    """The executor of ``--executor kind``: a :class:`LocalExecutor` of ``workers`` (threads, or processes with
    ``processes``) or a :class:`RayExecutor` connected to ``address``. ConfigError (one line) for an unknown kind,
    Ray not installed, or no cluster at ``address``."""
    check_executor(kind)
    return RayExecutor(address) if kind == "ray" else LocalExecutor(workers, processes)


class LocalExecutor:
    """Tasks on ``workers`` threads or spawned processes of this machine (one process: this one, in order).

    Processes are spawned, not forked: a fork of a process that has run torch's thread pool may hang."""

    def __init__(self, workers: int = 1, processes: bool = False):
        self.workers, self.processes = max(1, int(workers)), processes

    @property
    def slots(self) -> int:
        """Tasks that run at a time."""
        return self.workers

    def describe(self) -> str:
        return f"{self.workers} worker(s)"

    def run(self, fn: Callable, arglist: Sequence[tuple], warm: Sequence[str] = ()) -> Iterator[tuple[int, Any]]:
        """``fn(*args)`` for each ``args`` of ``arglist``: ``(index, result)`` as each finishes (``warm``: see
        :meth:`RayExecutor.run`; here the modules are this process's)."""
        import concurrent.futures as cf

        if self.processes and (self.workers == 1 or len(arglist) <= 1):  # no process to spawn for one at a time
            for k, args in enumerate(arglist):
                yield k, fn(*args)
            return
        if self.processes:
            import multiprocessing

            pool = cf.ProcessPoolExecutor(min(self.workers, len(arglist)), multiprocessing.get_context("spawn"))
        else:  # threads even for one worker: Ctrl-C stays in the main thread, a train.py child saves its checkpoint
            pool = cf.ThreadPoolExecutor(max(1, min(self.workers, len(arglist))))
        with pool:
            futures = {pool.submit(fn, *args): k for k, args in enumerate(arglist)}
            try:
                for fut in cf.as_completed(futures):
                    yield futures[fut], fut.result()
            finally:  # an error or Ctrl-C: the tasks not started are dropped, the running ones finish
                for fut in futures:
                    fut.cancel()

    def close(self) -> None:
        pass


def _arm_kill_once(hook: str) -> None:
    """Tests: :data:`KILL_ONCE_ENV`'s hook; the first task to create the marker kills its own process later."""
    import signal
    import threading

    marker, _, seconds = hook.rpartition(":")
    try:
        os.close(os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except FileExistsError:  # killed once already: this is the retry (or another task)
        return
    timer = threading.Timer(float(seconds), os.kill, (os.getpid(), signal.SIGKILL))
    timer.daemon = True
    timer.start()


def _import(modules: Sequence[str]) -> None:
    """A Ray task that imports ``modules`` in a fresh worker, so that it is ready when a task comes."""
    import importlib

    for name in modules:
        importlib.import_module(name)


def _in_folder(cwd: str, kill_once: str | None, fn: Callable, args: tuple):
    """A Ray task: ``fn(*args)`` in the caller's working directory (relative paths as the caller meant them)."""
    if kill_once:
        _arm_kill_once(kill_once)
    os.chdir(cwd)
    return fn(*args)


class RayExecutor:
    """Tasks on a Ray cluster, one Ray task of 1 CPU each (see the module's docstring)."""

    def __init__(self, address: str = "auto"):
        import logging

        try:
            import ray
        except ImportError as err:
            raise ConfigError(f"--executor ray: Ray is not installed ({err}); install it with {RAY_INSTALL}") from None
        self.ray, self.address = ray, address
        try:
            # Ray's own lines (connecting ..., the workers' output) stay off this command's terminal
            ray.init(address=address, ignore_reinit_error=True, log_to_driver=False, logging_level=logging.WARNING)
        except (ConnectionError, RuntimeError, ValueError) as err:
            first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
            raise ConfigError(f"--ray-address {address}: no Ray cluster answers ({first}); start one with "
                              "`ray start --head` or give the head's address") from None
        self._task = ray.remote(num_cpus=1, max_retries=MAX_RETRIES, retry_exceptions=False)(_in_folder)
        self._import = ray.remote(num_cpus=1)(_import)
        self._warming: list = []

    @property
    def slots(self) -> int:
        """The cluster's CPUs (tasks that run at a time)."""
        return max(1, int(self.ray.cluster_resources().get("CPU", 1)))

    def describe(self) -> str:
        return f"a Ray cluster of {self.slots} CPU(s)"

    def run(self, fn: Callable, arglist: Sequence[tuple], warm: Sequence[str] = ()) -> Iterator[tuple[int, Any]]:
        """``fn(*args)`` for each ``args`` of ``arglist`` as Ray tasks: ``(index, result)`` as each finishes.

        :param warm: modules the tasks import (torch, SB3: seconds each): on the first call, the CPUs the tasks
            leave free (up to :data:`MAX_WARM`) start workers that import them meanwhile, so that the tasks of a
            later call find them ready rather than each starting one in turn"""
        ray = self.ray
        cwd, kill_once = os.getcwd(), os.environ.get(KILL_ONCE_ENV) or None
        refs = {self._task.remote(cwd, kill_once, fn, tuple(args)): k for k, args in enumerate(arglist)}
        if warm and not self._warming:
            self._warming = [self._import.remote(tuple(warm))
                             for _ in range(max(1, min(self.slots, MAX_WARM) - len(arglist)))]
        pending = list(refs)
        try:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for ref in done:
                    yield refs[ref], self._get(ref)
        finally:  # an error or Ctrl-C: the tasks not finished are cancelled
            for ref in pending:
                ray.cancel(ref)

    def _get(self, ref):
        from ray import exceptions

        try:
            return self.ray.get(ref)
        except exceptions.RayTaskError as err:  # the task's own error, raised here as itself
            cause = getattr(err, "cause", None)
            raise (cause if isinstance(cause, BaseException) else err) from None
        except (exceptions.WorkerCrashedError, exceptions.NodeDiedError, exceptions.ObjectLostError) as err:
            raise TaskLost(f"a Ray task's worker died {MAX_RETRIES + 1} times: "
                           f"{' '.join(str(err).split())[:300]}") from None

    def close(self) -> None:
        self.ray.shutdown()


__all__ = ["EXECUTORS", "KILL_ONCE_ENV", "LocalExecutor", "MAX_RETRIES", "RAY_INSTALL", "RayExecutor", "TaskLost",
           "add_arguments", "check_executor", "make_executor"]
