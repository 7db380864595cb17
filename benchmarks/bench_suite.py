"""Paper suite benchmark: ``dynarm run`` (11 runs of Figs. 5-9 and the report), warm.

Run: ``python benchmarks/bench_suite.py [--repeat N]``. One untimed run first (compiled kernels
and the OS file cache warm), then N timed runs of ``python -m dynarm_cli.cli run -o DIR`` into
fresh directories, as a user types it; prints the median wall time [s] and the CPU time of the
command and all its processes [s] (what it costs a machine whose cores are busy): the pool's
workers are children of its forkserver, which outlives the command by a moment, so this
process is their subreaper (Linux ``PR_SET_CHILD_SUBREAPER``) and waits for every one of them
before it reads their CPU time. Nothing is carried from one run to the next but the kernels'
numba cache.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import emit

ROOT = Path(__file__).resolve().parents[1]


#: prctl option that makes orphaned descendants children of this process (Linux).
PR_SET_CHILD_SUBREAPER = 36


def become_subreaper() -> bool:
    """Make this process the subreaper of its descendants (False where that is unavailable:
    then the CPU time misses the processes that outlive the command)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return bool(libc.prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0) == 0)
    except (OSError, AttributeError):
        return False


def wall_and_cpu(cmd: list[str], env: dict[str, str] | None = None) -> tuple[float, float]:
    """(wall time [s] of ``cmd``, CPU time [s] of it and of every process it started, those
    that outlive it included — call :func:`become_subreaper` first)."""
    before = os.times()
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, env=env)
    wall = time.perf_counter() - t0
    while True:  # the descendants it left, reparented to this process: wait for them all
        try:
            os.wait()
        except ChildProcessError:
            break
    after = os.times()
    cpu = (after.children_user - before.children_user) + (
        after.children_system - before.children_system
    )
    return wall, cpu


def _once(out: Path) -> tuple[float, float]:
    """(wall [s], CPU of all its processes [s]) of one ``dynarm run``."""
    return wall_and_cpu(
        [sys.executable, "-m", "dynarm_cli.cli", "run", "-o", str(out)],
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    if not become_subreaper():
        print("(no subreaper: the CPU time misses the processes that outlive the command)")
    with tempfile.TemporaryDirectory() as tmp:
        _once(Path(tmp) / "warm")
        runs = [_once(Path(tmp) / f"run{k}") for k in range(args.repeat)]
    wall = statistics.median(r[0] for r in runs)
    cpu = statistics.median(r[1] for r in runs)
    print(
        f"`dynarm run` (paper suite, warm): {wall:.2f} s wall, {cpu:.2f} s CPU (median of "
        f"{args.repeat}; each: {', '.join(f'{r[0]:.2f}' for r in runs)} s)"
    )
    if hasattr(os, "getloadavg"):
        print(f"1-min load average at the end: {os.getloadavg()[0]:.2f}")
    emit("suite_s", wall)
    emit("suite_cpu_s", cpu)


if __name__ == "__main__":
    main()
