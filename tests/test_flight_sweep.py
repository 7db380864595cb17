"""Sweeps and tuning on ``base: floating`` scenarios (issue #15, docs/flight.md "Sweeps"): points
checked by the flight pipeline, the ``flight_metrics`` section of the summary as table columns
and gate metrics, ``dynarm tune`` refused in one line. DART runs ≤ 1.5 s per point, 2 points."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import pytest

from dynarm_cli.cli.main import main
from dynarm_cli.metrics.catalog import check_template, metric_templates
from dynarm_cli.metrics.flight import FlightMetrics, final_errors, flight_metrics
from dynarm_cli.metrics.summary import read_summary
from dynarm_cli.scenario import load_scenario
from dynarm_cli.sweep import LocalEngine, SweepError, expand_points, load_sweep, run_sweep
from dynarm_cli.sweep.errors import TuneError
from dynarm_cli.sweep.table import read_table_csv

ROOT = Path(__file__).resolve().parents[1]
HOVER = ROOT / "scenarios" / "flight_hover.yaml"
SHIPPED = ROOT / "scenarios" / "sweeps" / "flight_mismatch_sweep.yaml"
G = 9.81  # [m/s²]


def _sweep(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "flight_sweep.yaml"
    path.write_text(
        f"name: flight_sweep\nbase: {HOVER}\nmode: simulate\n" + textwrap.dedent(body),
        encoding="utf-8",
    )
    return path


def test_the_shipped_flight_sweep_expands_through_the_flight_checks() -> None:
    """Every point passes the flight pipeline's checks (before the fix: every point was refused
    by the fixed-base check, "the fixed-base pipeline does not fly")."""
    points = expand_points(load_sweep(SHIPPED))
    assert [p.values for p in points] == [
        {"sim.model_mismatch.mass_scale": m, "flight.base_ki": ki}
        for m in (1.0, 1.1)
        for ki in (0.0, 200.0)
    ]
    assert all(p.spec["base"] == "floating" and p.spec["task"]["hold_after"] == 1.4 for p in points)


def test_a_flight_point_invalid_for_the_flight_pipeline_names_its_axis(tmp_path: Path) -> None:
    """flight.base_ki = 300 >= kp·kd = 250 is valid for the schema, refused by flight_setup."""
    path = _sweep(tmp_path, "axes:\n  flight.base_ki: [0.0, 300.0]\n")
    with pytest.raises(
        SweepError,
        match=r"flight_sweep\.yaml: axes\.flight\.base_ki: value 300\.0: .*base_ki < base_kp · "
        r"base_kd = 250",
    ):
        expand_points(load_sweep(path))
    path = _sweep(tmp_path, "axes:\n  sim.step_hz: [1000, 2000]\n")
    with pytest.raises(
        SweepError, match=r"axes\.sim\.step_hz: value 2000: .*allowed with base: floating: rate_hz"
    ):
        expand_points(load_sweep(path))


@pytest.fixture(scope="module")
def swept(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 2-point simulated sweep: 1.5 s hover, base gains 100 /s², 20 /s, nominal vs 10 %
    heavier, with a gate on the flight metrics."""
    tmp = tmp_path_factory.mktemp("flight_sweep")
    path = _sweep(
        tmp,
        """\
        set:
          task.hold_after: 1.4
          flight.base_kp: 100.0
          flight.base_kd: 20.0
        axes:
          sim.model_mismatch.mass_scale: [1.0, 1.1]
        expect:
          flight_metrics.final_base_position_error: {max: 0.005}
          flight_metrics.max_thrust_ratio: {max: 1.0}
        """,
    )
    out = tmp / "out"
    code = main(
        ["sweep", str(path), "-o", str(out), "--workers", "2", "--no-report", "--summary-md",
         str(tmp / "gate.md")]
    )  # fmt: skip
    assert code == 1  # the heavier point sags 9.8 mm > 5 mm: the gate fails on it
    return out


def test_the_sweep_table_has_the_flight_metrics_of_every_point(swept: Path) -> None:
    rows = read_table_csv(swept / "table.csv")
    assert [r["point.status"] for r in rows] == ["ok", "ok"]
    assert [float(r["sim.model_mismatch.mass_scale"]) for r in rows] == [1.0, 1.1]
    nominal, heavy = (float(r["flight_metrics.final_base_position_error"]) for r in rows)
    assert nominal < 1e-4
    assert heavy == pytest.approx(0.1 * G / 100.0, rel=0.01)  # Δm g / (m kp)
    for r in rows:
        assert 0.5 < float(r["flight_metrics.max_thrust_ratio"]) < 1.0
        assert r["flight_metrics.max_residual"] == ""  # a plan's metric: empty in a simulation
        point = swept / "points" / r["point.id"]
        numbers = json.loads((point / "flight.json").read_text())
        summary = read_summary(point / "summary.json")
        assert summary.flight_metrics == flight_metrics(numbers)
        assert (
            float(r["flight_metrics.max_base_position_error"]) == numbers["max_base_position_error"]
        )


def test_the_gate_bounds_a_flight_metric_and_names_the_failing_point(
    swept: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    md = (swept.parent / "gate.md").read_text()
    assert "dynarm sweep gate `flight_sweep`: failed" in md
    assert (
        "| #1 " in md
        and "(sim.model_mismatch.mass_scale=1.1) | `flight_metrics.final_base_position_error` |"
        in md
    )
    assert "- expectation checks (point × expectation): 4, failed: 1" in md


def test_flight_metrics_are_catalogue_metrics_and_a_misspelt_one_is_refused() -> None:
    for name in ("max_base_position_error", "final_base_attitude_error", "max_thrust_ratio"):
        assert f"flight_metrics.{name}" in metric_templates()
    with pytest.raises(ValueError, match=r"did you mean flight_metrics\.max_ee_error\?"):
        check_template("flight_metrics.max_ee_eror")


def test_final_errors_of_one_step() -> None:
    """Base 3-4-0 mm off, rotated 0.2 rad about z from an identity target; ee 1 mm off."""
    import numpy as np

    half = 0.1
    pose = np.array([0.003, 0.004, 1.5, 0.0, 0.0, np.sin(half), np.cos(half)])
    target = np.array([0.0, 0.0, 1.5, 0.0, 0.0, 0.0, 1.0])
    e = final_errors(pose, target, np.array([0.0, 0.0, 0.001]), np.zeros(3))
    assert e["final_base_position_error"] == pytest.approx(0.005, rel=1e-12)
    assert e["final_base_attitude_error"] == pytest.approx(0.2, rel=1e-12)
    assert e["final_ee_error"] == pytest.approx(0.001, rel=1e-12)
    assert flight_metrics({"max_ee_error": 0.1}) == FlightMetrics(None, None, 0.1)


def test_tune_refuses_a_floating_base_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from dynarm_cli.sweep.tune import tune

    with pytest.raises(
        TuneError,
        match=r"flight_hover\.yaml: base: 'floating': dynarm tune supports fixed-base scenarios "
        r"only \(allowed: base: fixed; .*dynarm sweep",
    ):
        tune(load_scenario(HOVER))
    code = main(["tune", str(HOVER), "-o", str(tmp_path / "tune")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "dynarm tune supports fixed-base scenarios only" in err
    assert not (tmp_path / "tune").exists()


def test_run_sweep_api_on_a_flight_plan(tmp_path: Path) -> None:
    """mode: plan through the flight planner: residual ≤ 1e-6 on all rows in flight_metrics."""
    path = _sweep(
        tmp_path,
        "mode: plan\nset:\n  task.hold_after: 0.1\naxes:\n  flight.ee_weight: [10.0, 100.0]\n",
    )
    path.write_text(path.read_text().replace("mode: simulate\n", "", 1))
    result = run_sweep(path, tmp_path / "out", engine=LocalEngine(workers=1), report=False)
    assert [r.status for r in result.results] == ["ok", "ok"]
    rows = read_table_csv(result.table_csv)
    for r in rows:
        assert float(r["flight_metrics.max_residual"]) <= 1e-6
        assert r["flight_metrics.max_thrust_ratio"] == ""
