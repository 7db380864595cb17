"""Regenerate the README figures and the "after" figures of issue 13 from fresh runs.

    .venv/bin/python scripts/make_doc_figures.py [--out-dir docs] [--dpi 150]

Plans the paper's Fig. 5/6 task with the Table III cases A-D and simulates it (Fig. 7) and the
figure-eight task (Fig. 9; case C, integrated controller), then writes with
:func:`dynarm_cli.report.render_png`:

- ``fig6_grid.png``, ``fig7.png`` and ``fig9.png`` (the README's figures);
- ``figures/after/fig6.png``, ``fig7.png`` and ``fig9.png`` (the report as it is now, next to
  ``figures/before/``, the same figures drawn by the report before issue 13).

Each run reaches the report as a :class:`~dynarm_cli.runs.dataset.Dataset`, through the dynarm
adapter. Takes about 20 s.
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
    """Run the scenarios and write the PNGs."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out-dir", type=Path, default=REPO_ROOT / "docs")
    parser.add_argument("--dpi", type=int, default=150, help="README figures [dpi]")
    parser.add_argument(
        "--after-dpi", type=int, default=110, help="figures/after/ (as figures/before/) [dpi]"
    )
    args = parser.parse_args()
    cases = [plan(f"fig5_case_{c}") for c in "ABCD"]
    swing = simulate("fig5_case_C")
    figure_eight = simulate("fig8_figure_eight")
    after = args.out_dir / "figures" / "after"
    after.mkdir(parents=True, exist_ok=True)
    for key, runs, names in (
        ("fig6", cases, ("fig6_grid.png", "figures/after/fig6.png")),
        ("fig7", [swing], ("fig7.png", "figures/after/fig7.png")),
        ("fig9", [figure_eight], ("fig9.png", "figures/after/fig9.png")),
    ):
        for name, dpi in zip(names, (args.dpi, args.after_dpi), strict=True):
            result = render_png(key, runs, args.out_dir / name, dpi=dpi)
            for skipped in result.skipped:
                print(f"skipped {skipped.figure}: {skipped.reason}")
            print(args.out_dir / name)


if __name__ == "__main__":
    main()
