"""Report benchmark: time to build the full paper report from logs (PDF + HTML).

Run: ``python benchmarks/bench_report.py [--repeat N]``. Makes the paper suite's logs once (the
runs of ``dynarm run``, into a temporary directory), then times, median of N, loading the runs
(the logs through the dynarm adapter, as ``dynarm report`` does) and building ``report.pdf`` +
``report.html`` with every figure (Figs. 5-9 and the baselines).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
import warnings
from pathlib import Path

from dynarm_cli.pipeline.suite import load_suite, run_suite
from dynarm_cli.report import build_report
from dynarm_cli.resources import paper_suite_file
from dynarm_cli.runs.load import load_dataset


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        _, runs = load_suite(paper_suite_file())
        files = run_suite(runs, out / "runs")
        reads, builds = [], []
        for i in range(args.repeat):
            t0 = time.perf_counter()
            datasets = [load_dataset([f.log]) for f in files]
            t1 = time.perf_counter()
            result = build_report(datasets, out / f"report{i}")
            t2 = time.perf_counter()
            reads.append(t1 - t0)
            builds.append(t2 - t1)
        print(f"{len(files)} logs, figures: {', '.join(result.figures)}")
        print(f"load runs:    {statistics.median(reads):6.2f} s (median of {args.repeat})")
        print(f"build report: {statistics.median(builds):6.2f} s")
        print(
            f"total:        {statistics.median(r + b for r, b in zip(reads, builds, strict=True)):6.2f} s"
        )


if __name__ == "__main__":
    main()
