"""Ray's overhead on a reproduction: the same ``reproduce table8 --quick`` on the local pool and on a Ray cluster, back
to back in one run, timed, and their tables compared byte for byte.

    python benchmarks/bench_executors.py [--only madsac,ippo] [--seeds 1] [--workers 2] [--ray-address auto]
                                         [--out /tmp/bench-executors] [--order local,ray]

Each executor trains the same runs from nothing into its own folder (OUT/local, OUT/ray, removed first), then
evaluates them: the wall-clock seconds of each, from the command's start (Ray's connection and its workers' start
included) to its end, and ray / local. The tables (Table 8 and its seeds, on episodes 0.. and on the confirmation
block) must be the same but for the run folders' paths (each names its own OUT folder): exit status 1 otherwise.
A busy machine slows both: read the ratio of one run, never figures of two. ``--order ray,local`` runs Ray first
(the page cache then favours local). Needs a cluster (``ray start --head --num-cpus 2``) and ``pip install -e
".[ray]"``.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import time
from pathlib import Path

TABLES = ("table8.md", "table8.csv", "table8_seeds.md", "table8_seeds.csv", "table8-confirmation.md",
          "table8-confirmation.csv", "table8-confirmation_seeds.md", "table8-confirmation_seeds.csv")


def reproduce(executor: str, out: Path, a: argparse.Namespace) -> float:
    """Seconds of one ``reproduce table8 --quick`` on ``executor`` into ``out`` (removed first)."""
    shutil.rmtree(out, ignore_errors=True)
    cmd = [sys.executable, "-m", "uavsearch.reproduce", "table8", "--quick", "--seeds", str(a.seeds),
           "--workers", str(a.workers), "--executor", executor, "--ray-address", a.ray_address, "--out", str(out),
           "--no-progress"] + (["--only", a.only] if a.only else [])
    start = time.monotonic()
    done = subprocess.run(cmd, capture_output=True, text=True)
    seconds = time.monotonic() - start
    if done.returncode != 0:
        sys.exit(f"bench_executors: {executor}: reproduce exited {done.returncode}: {done.stderr.strip()[-2000:]}")
    return seconds


def tables(out: Path) -> dict[str, str]:
    """The tables of ``out``, its own path written as OUT (the seeds tables name each run's folder)."""
    return {name: (out / name).read_text().replace(str(out), "OUT") for name in TABLES}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--only", default="madsac,ippo", help="learned rows (reproduce --only; '' for all 16)")
    p.add_argument("--seeds", type=int, default=1, help="seeds per row (1 or 2)")
    p.add_argument("--workers", type=int, default=2, help="the local pool's workers (the cluster's CPUs should match)")
    p.add_argument("--ray-address", default="auto")
    p.add_argument("--out", type=Path, default=Path("/tmp/bench-executors"))
    p.add_argument("--order", default="local,ray", choices=["local,ray", "ray,local"])
    a = p.parse_args(argv)
    seconds = {ex: reproduce(ex, a.out / ex, a) for ex in a.order.split(",")}
    same = tables(a.out / "local") == tables(a.out / "ray")
    print(f"reproduce table8 --quick --only {a.only or '(all)'} --seeds {a.seeds}: local pool of {a.workers} "
          f"{seconds['local']:.1f} s, Ray {seconds['ray']:.1f} s; ray / local = {seconds['ray'] / seconds['local']:.2f}; "
          f"tables {'identical' if same else 'DIFFERENT'}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
