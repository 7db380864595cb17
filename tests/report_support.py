"""Logs, fixtures and tools of the report tests (``test_report*.py``; the fixtures are
registered in ``conftest.py``).

The logs come from the real pipeline, run in-process once per session. Most are stacked in
memory (:meth:`LogData.from_records`); the case A plan and the failing dynarm4x2 simulation go
through an MCAP file and :func:`read_log`, as the CLI does. The report takes runs: each log goes
through the dynarm adapter (:func:`_runs`). Chromium and poppler render the
outputs; those tests are skipped when the tools are missing, except on CI (``CI`` set), where
they fail.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import yaml

from dynarm_cli.errors import DynarmError, SimulationDivergedError
from dynarm_cli.log import LogData, McapLogWriter, StepRecord, partial_log_path, read_log
from dynarm_cli.pipeline.plan import prepare_plan, run_plan
from dynarm_cli.pipeline.simulate import prepare_simulation, run_simulation
from dynarm_cli.report import ReportResult, build_report
from dynarm_cli.runs.dataset import Dataset
from dynarm_cli.runs.sources.dynarm import dataset_from_log
from dynarm_cli.scenario import (
    Scenario,
    load_scenario,
    parse_scenario,
    scenario_to_yaml,
    with_overrides,
)

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
PDFTOPPM = shutil.which("pdftoppm")
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)

# --------------------------------------------------------------------------------------------
# logs


def _scenario(name: str, **overrides: str) -> Scenario:
    return with_overrides(load_scenario(SCENARIOS / f"{name}.yaml"), **overrides)


def _run(s: Scenario, kind: str) -> LogData:
    """Run the pipeline in memory and stack the records."""
    records: list[StepRecord] = []
    if kind == "plan":
        meta = prepare_plan(s)
        run_plan(s, records.append)
    else:
        meta = prepare_simulation(s)
        run_simulation(s, records.append)
    return LogData.from_records(meta, records)


def _run_to_file(s: Scenario, kind: str, path: Path) -> LogData:
    """Run the pipeline into an MCAP log like the CLI does (partial log kept on failure)."""
    meta = prepare_plan(s) if kind == "plan" else prepare_simulation(s)
    run: Callable[..., object] = run_plan if kind == "plan" else run_simulation
    try:
        with McapLogWriter(path, meta, keep_partial=kind == "sim") as writer:
            run(s, writer.write_step)
    except DynarmError:
        pass
    return read_log(path if path.exists() else partial_log_path(path))


@pytest.fixture(scope="session")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, LogData]:
    """Every log the tests use, keyed by a short name."""
    root = tmp_path_factory.mktemp("report_logs")
    out: dict[str, LogData] = {}
    out["A"] = _run_to_file(_scenario("fig5_case_A"), "plan", root / "A.mcap")
    for case in "BCD":
        out[case] = _run(_scenario(f"fig5_case_{case}"), "plan")
    doc = _scenario("fig5_case_C").spec_dict()
    doc["name"] = "fig5_custom_weights"
    doc["id"] = {**doc["id"], "case": None, "weights": {"torque": 1.0, "thrust": 0.5}}
    out["W05"] = _run(parse_scenario(doc, "custom.yaml", ROOT), "plan")
    out["f8"] = _run(_scenario("fig8_figure_eight"), "plan")
    out["sC"] = _run(_scenario("fig5_case_C"), "sim")
    out["sC_sep"] = _run(_scenario("fig5_case_C", controller="separated"), "sim")
    out["sC_qs"] = _run(_scenario("fig5_case_C", controller="quasi_static"), "sim")
    out["s8"] = _run(_scenario("fig8_figure_eight"), "sim")
    out["x2"] = _run(_scenario("dynarm4x2_swing"), "plan")
    out["x2_A"] = _run(_scenario("dynarm4x2_swing", case="A"), "plan")
    # The dynarm4x2 swing-up is infeasible in closed loop early on: a real partial log.
    # A diverging run of the other robot: the joint PD's kd = 3 chatters on the lighter
    # dynarm4x2 (its scenario uses kd = 1), so the ID becomes infeasible early.
    x2 = load_scenario(SCENARIOS / "dynarm4x2_swing.yaml")
    data = yaml.safe_load(scenario_to_yaml(x2))
    data["sim"]["joint_pd"]["kd"] = 3.0
    x2_div = parse_scenario(data, source="x2-diverging.yaml", base_dir=SCENARIOS)
    out["x2_sim"] = _run_to_file(x2_div, "sim", root / "x2_sim.mcap")
    return out


@pytest.fixture(scope="session")
def diverged(logs: dict[str, LogData], tmp_path_factory: pytest.TempPathFactory) -> LogData:
    """A case C simulation that stops at step 400 with a divergence error (through MCAP)."""
    path = tmp_path_factory.mktemp("diverged") / "sim.mcap"
    s = _scenario("fig5_case_C")
    meta = prepare_simulation(s)
    with pytest.raises(SimulationDivergedError), McapLogWriter(path, meta, keep_partial=True) as w:

        def sink(rec: StepRecord) -> None:
            if w.steps == 400:
                raise SimulationDivergedError("t=0.4000 s: the simulated state is not finite")
            w.write_step(rec)

        run_simulation(s, sink)
    log = read_log(partial_log_path(path))
    assert not log.complete and log.n_steps == 400
    return log


def _paper(logs: dict[str, LogData]) -> list[LogData]:
    """The full paper report: Fig. 5/6 plans, the figure-eight plan, the simulations."""
    names = ("A", "B", "C", "D", "f8", "sC", "sC_sep", "sC_qs", "s8")
    return [logs[n] for n in names]


def _runs(logs: list[LogData]) -> list[Dataset]:
    """The runs the report takes: each log through the dynarm adapter, as ``dynarm report`` has
    them."""
    return [dataset_from_log(log) for log in logs]


def _keys(result: ReportResult) -> tuple[str, ...]:
    return result.figures


def _html(
    tmp_path: Path, logs: list[LogData], title: str | None = None
) -> tuple[ReportResult, str]:
    result = build_report(_runs(logs), tmp_path, formats=("html",), title=title)
    return result, (tmp_path / "report.html").read_text(encoding="utf-8")


def _figure_blocks(text: str) -> dict[str, str]:
    """``<figure id=…>…</figure>`` blocks of a report by id."""
    return {
        m.group(1): m.group(2)
        for m in re.finditer(r'<figure id="([^"]+)">(.*?)</figure>', text, flags=re.S)
    }


def _png_colours(path: Path) -> int:
    """Number of distinct colours of a PNG (1 for a blank image)."""
    from matplotlib.image import imread

    img = imread(str(path))
    flat = img.reshape(-1, img.shape[-1]) if img.ndim == 3 else img.reshape(-1, 1)
    return len(np.unique(np.round(flat * 255).astype(np.uint8), axis=0))


@pytest.fixture(scope="session")
def full_report(
    logs: dict[str, LogData], tmp_path_factory: pytest.TempPathFactory
) -> tuple[ReportResult, Path, float]:
    out = tmp_path_factory.mktemp("full_report")
    t0 = time.perf_counter()
    result = build_report(_runs(_paper(logs)), out, title="dynarm paper report")
    return result, out, time.perf_counter() - t0


def _require(tool: str | None, name: str) -> str:
    """The tool's path; a missing tool skips the test locally and fails it on CI."""
    if tool is None:
        if os.environ.get("CI"):
            pytest.fail(f"{name} is required on CI")
        pytest.skip(f"{name} not installed")
    return tool


def _chromium(args: list[str], tmp_path: Path) -> subprocess.CompletedProcess[str]:
    chromium = _require(CHROMIUM, "chromium")
    return subprocess.run(
        [
            chromium,
            *CHROMIUM_FLAGS,
            f"--user-data-dir={tmp_path / 'chromium-profile'}",
            "--enable-logging=stderr",
            "--v=0",
            *args,
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
