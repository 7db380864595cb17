"""Sweep benchmark: throughput of the local process pool with 1 and 2 workers, and the scaling.

Run: ``python benchmarks/bench_sweep.py [--points N] [--repeat R] [--rate HZ]``.

The sweep plans the Fig. 5 task (1 s, ``--rate`` Hz, default 1000) at ``--points`` log-spaced
thrust weights (default 16), into a fresh directory each repeat (no resume), without the report.
The 1- and 2-worker sweeps alternate repeat by repeat, so a change of the machine's load hits
both. Figures, medians over the repeats:

- ``run [s]``: the whole :func:`~dynarm_cli.sweep.api.run_sweep` call (validation of every point,
  worker start-up, the points, the table);
- ``points [s]``: from the first progress call (points validated, pool starting) to the last
  point finished — the engine phase;
- ``pts/s``: points / ``points [s]`` (and points / ``run [s]`` end to end);
- the scaling ratio: 2-worker / 1-worker throughput (2.0 = perfect).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
import warnings
from pathlib import Path

from dynarm_cli.sweep import LocalEngine, SweepProgress, default_workers, load_sweep, run_sweep

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import emit

ROOT = Path(__file__).resolve().parents[1]


def _sweep_file(directory: Path, points: int, rate: float) -> Path:
    path = directory / "bench_sweep.yaml"
    path.write_text(
        f"name: bench_sweep\nbase: {ROOT / 'scenarios' / 'fig5_case_C.yaml'}\nmode: plan\n"
        f"set: {{rate_hz: {rate}}}\n"
        f"axes:\n  id.weights.thrust: {{logspace: {{start: 0.01, stop: 10, num: {points}}}}}\n",
        encoding="utf-8",
    )
    return path


def _once(sweep_path: Path, out: Path, workers: int) -> tuple[float, float]:
    """(whole run [s], engine phase [s]) of one sweep."""
    marks: list[float] = []

    def progress(_: SweepProgress) -> None:
        marks.append(time.perf_counter())

    t0 = time.perf_counter()
    result = run_sweep(
        load_sweep(sweep_path),
        out,
        engine=LocalEngine(workers=workers),
        progress=progress,
        resume=False,
        report=False,
    )
    total = time.perf_counter() - t0
    if result.failed:
        raise SystemExit(f"{result.failed} point(s) failed: {result.failures()[0].error}")
    return total, marks[-1] - marks[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--points", type=int, default=16)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--rate", type=float, default=1000.0)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    print(
        f"{args.points} planned points (Fig. 5 task, {args.rate:g} Hz), {args.repeat} repeats, "
        f"{default_workers()} core(s) available"
    )
    print(f"{'workers':>7s} {'run [s]':>8s} {'points [s]':>10s} {'pts/s':>7s} {'pts/s e2e':>9s}")
    throughput: dict[int, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        directory = Path(tmp)
        sweep_path = _sweep_file(directory, args.points, args.rate)
        runs: dict[int, list[tuple[float, float]]] = {1: [], 2: []}
        for k in range(args.repeat):
            for workers in (1, 2):
                runs[workers].append(_once(sweep_path, directory / f"out-{workers}-{k}", workers))
        for workers in (1, 2):
            total = statistics.median(r[0] for r in runs[workers])
            phase = statistics.median(r[1] for r in runs[workers])
            throughput[workers] = args.points / phase
            print(
                f"{workers:7d} {total:8.2f} {phase:10.2f} {args.points / phase:7.2f} "
                f"{args.points / total:9.2f}"
            )
        pairs = [
            (args.points / two[1]) / (args.points / one[1])
            for one, two in zip(runs[1], runs[2], strict=True)
        ]
        print(
            f"scaling of each repeat (2 vs 1, side by side): {', '.join(f'{p:.2f}' for p in pairs)}"
        )
    print(f"scaling 2 vs 1 worker: {throughput[2] / throughput[1]:.2f}x (2.00 = perfect)")
    emit(f"sweep_scaling_{args.rate:g}hz", throughput[2] / throughput[1])
    emit(f"sweep_pair_median_{args.rate:g}hz", statistics.median(pairs))
    if hasattr(os, "getloadavg"):
        load = os.getloadavg()[0]
        print(f"1-min load average at the end: {load:.2f} (other processes skew the ratio)")


if __name__ == "__main__":
    main()
