"""Regenerate the README figures from fresh runs.

    .venv/bin/python scripts/make_doc_figures.py [--out-dir docs] [--dpi 150]

Plans the paper's Fig. 5/6 task with the Table III cases A-D and simulates the figure-eight task
(case C, integrated controller), then writes ``fig6_grid.png`` (the Fig. 6 grid) and
``fig9.png`` (the Fig. 9 page) with :func:`dynarm_cli.report.render_png`; each run reaches the
report as a :class:`~dynarm_cli.runs.dataset.Dataset`, through the dynarm adapter. Takes about 15 s.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from dynarm_cli.log import LogData, StepRecord
from dynarm_cli.pipeline.plan import prepare_plan, run_plan
from dynarm_cli.pipeline.simulate import prepare_simulation, run_simulation
from dynarm_cli.report import render_png
from dynarm_cli.resources import scenarios_dir
from dynarm_cli.runs.dataset import Dataset
from dynarm_cli.runs.sources.dynarm import dataset_from_log
from dynarm_cli.scenario import load_scenario

REPO_ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = scenarios_dir()


def plan(name: str) -> Dataset:
    """Plan ``scenarios/<name>.yaml`` in memory."""
    s = load_scenario(SCENARIOS / f"{name}.yaml")
    records: list[StepRecord] = []
    meta = prepare_plan(s)
    run_plan(s, records.append)
    return dataset_from_log(LogData.from_records(meta, records))


def simulate(name: str) -> Dataset:
    """Simulate ``scenarios/<name>.yaml`` in memory."""
    s = load_scenario(SCENARIOS / f"{name}.yaml")
    records: list[StepRecord] = []
    meta = prepare_simulation(s)
    run_simulation(s, records.append)
    return dataset_from_log(LogData.from_records(meta, records))


def main() -> None:
    """Run the scenarios and write the two PNGs."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out-dir", type=Path, default=REPO_ROOT / "docs")
    parser.add_argument("--dpi", type=int, default=150)
    args = parser.parse_args()
    cases = [plan(f"fig5_case_{c}") for c in "ABCD"]
    figure_eight = simulate("fig8_figure_eight")
    for key, runs, name in (
        ("fig6", cases, "fig6_grid.png"),
        ("fig9", [figure_eight], "fig9.png"),
    ):
        result = render_png(key, runs, args.out_dir / name, dpi=args.dpi)
        for skipped in result.skipped:
            print(f"skipped {skipped.figure}: {skipped.reason}")
        print(args.out_dir / name)


if __name__ == "__main__":
    main()
