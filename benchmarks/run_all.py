"""Every benchmark in one command, in sequence; prints each script's own figures.

Run: ``python benchmarks/run_all.py`` (about 3 minutes on a 2-core machine). The figures in
docs/performance.md come from these scripts; run them one at a time for more repeats.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
SCRIPTS = (
    ("bench_id.py", "--repeat", "3"),
    ("bench_flight.py", "--repeat", "3"),
    ("bench_plan.py", "--repeat", "3"),
    ("bench_sim.py", "--repeat", "3"),
    ("bench_report.py", "--repeat", "2"),
    ("bench_sweep.py",),
)


def main() -> int:
    for script, *args in SCRIPTS:
        load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
        print(f"\n=== {script} {' '.join(args)}  ({time.strftime('%H:%M:%S')}, load {load:.2f})")
        sys.stdout.flush()
        done = subprocess.run([sys.executable, str(HERE / script), *args], check=False)
        if done.returncode != 0:
            print(f"{script} failed with exit code {done.returncode}", file=sys.stderr)
            return done.returncode
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
