"""The shipped sample robot bag: what scripts/make_sample_bag.py makes, and the commands read it."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

from dynarm_cli.cli.main import main
from dynarm_cli.metrics.summary import read_summary
from dynarm_cli.resources import samples_dir
from tests.conftest import ROOT

SAMPLE = samples_dir() / "robot_run.bag"

#: Differ between two runs of the script: measured solve times, and the file's own name and path.
_RUN_SPECIFIC = ("solve_time_us", "name", "scenario_name", "files")


def _script() -> ModuleType:
    spec = importlib.util.spec_from_file_location(
        "make_sample_bag", ROOT / "scripts" / "make_sample_bag.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _analyze(bag: Path, out: Path, capsys: pytest.CaptureFixture[str]) -> dict[str, Any]:
    code = main(["analyze", str(bag), "--robot", "dynarm3", "--no-report", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 0, err
    return dict(json.loads((out / "summary.json").read_text()))


def _rounding_level(value: Any) -> bool:
    """A maximum within rounding of zero (e.g. the ID check's |τ_log − τ_ID| of 1e-20–1e-14 N·m)."""
    return isinstance(value, float) and abs(value) <= 1e-12


def _differences(a: Any, b: Any, path: str = "") -> list[str]:
    """Paths where two JSON documents differ beyond 1e-9 relative, run-specific keys left out
    (and the time of a maximum that is itself at rounding level)."""
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            return [f"{path}: keys {sorted(set(a) ^ set(b))}"]
        skip = set(_RUN_SPECIFIC)
        if _rounding_level(a.get("max")) and _rounding_level(b.get("max")):
            skip.add("t_max")  # where a signal of rounding errors peaks says nothing of the run
        return [d for k in a if k not in skip for d in _differences(a[k], b[k], f"{path}.{k}")]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: lengths {len(a)} != {len(b)}"]
        return [
            d
            for i, (x, y) in enumerate(zip(a, b, strict=True))
            for d in _differences(x, y, f"{path}[{i}]")
        ]
    if isinstance(a, float) and isinstance(b, float):
        same = (math.isnan(a) and math.isnan(b)) or math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)
        return [] if same else [f"{path}: {a} != {b}"]
    return [] if a == b else [f"{path}: {a!r} != {b!r}"]


def test_sample_is_small_and_shipped_in_the_package() -> None:
    assert SAMPLE.is_file()
    assert SAMPLE.stat().st_size < 600_000  # well under 1 MB
    assert SAMPLE.read_bytes().startswith(b"#ROSBAG V2.0\n")


def test_info_reads_the_sample(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", str(SAMPLE)]) == 0
    out = capsys.readouterr().out
    assert "ros1" in out and "duration:  0.600 s" in out
    for topic in ("/dynarm/joint_states", "/dynarm/four_axes/command", "/dynarm/rotor_wrench"):
        assert topic in out


def test_sample_is_what_the_script_makes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fresh = _script().make_sample_bag(tmp_path / "robot_run.bag")
    capsys.readouterr()
    shipped_metrics = _analyze(SAMPLE, tmp_path / "shipped", capsys)
    fresh_metrics = _analyze(fresh, tmp_path / "fresh", capsys)
    assert _differences(shipped_metrics, fresh_metrics) == []
    # what the sample run is: 0.6 s at 500 Hz, the paper's controller tracking to well under 1 mm,
    # rotor 3 (the tip) carrying most (~27.6 N of its 38 N)
    shipped = read_summary(tmp_path / "shipped" / "summary.json").analysis
    assert shipped is not None and shipped.ee.pos_error is not None
    assert shipped.steps == 301
    assert shipped.duration == pytest.approx(0.6)
    assert shipped.rotor_totals.max_thrust == pytest.approx(27.58, abs=0.01)
    ee_error_max = shipped.ee.pos_error.norm.max
    assert ee_error_max is not None and ee_error_max < 1e-3


def test_analyze_writes_the_report_of_the_sample(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert main(["analyze", str(SAMPLE), "-o", str(out)]) == 0
    assert (out / "summary.json").is_file() and (out / "report.html").is_file()


def test_report_draws_the_sample(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """``dynarm report robot_run.bag --robot dynarm3`` (the README's line) draws the bag's
    figures with dynarm3's limits: the same files as the report ``dynarm analyze`` draws."""
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    report, analysis = tmp_path / "report", tmp_path / "analysis"
    assert main(["report", str(SAMPLE), "--robot", "dynarm3", "-o", str(report)]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""
    written = [f"report: {report / name}" for name in ("report.pdf", "report.html")]
    assert captured.out.splitlines() == written
    html = (report / "report.html").read_text(encoding="utf-8")
    # a recorded robot run: its own figures, labelled as a robot run (not a simulation)
    for key in ("tracking", "actuators", "id-check", "solve-time", "topics"):
        assert f'<figure id="robot-{key}"' in html, key
    assert '<figure id="fig7"' not in html and '<figure id="fig9"' not in html
    assert "(robot run, ROS 1 bag robot_run.bag)" in html and "in simulation" not in html
    # the metrics row names the robot: the limits and FK came from --robot
    assert "<td>dynarm3</td>" in html
    assert main(["analyze", str(SAMPLE), "--robot", "dynarm3", "-o", str(analysis)]) == 0
    for name in ("report.pdf", "report.html"):
        assert (report / name).read_bytes() == (analysis / name).read_bytes(), name
    # without --robot: the bag's own names, no limits, no robot
    assert main(["report", str(SAMPLE), "-o", str(tmp_path / "bare"), "--format", "html"]) == 0
    bare = (tmp_path / "bare" / "report.html").read_text(encoding="utf-8")
    assert "<td>dynarm3</td>" not in bare and "<td>unknown</td>" in bare


def test_export_compression_is_for_rosbag1_only(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["export", "plan.mcap", "--format", "csv", "--compression", "bz2"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        "dynarm: error: --compression bz2: applies to --format rosbag1 only (got --format csv)"
    )
