"""The C² figure-eight option (``shape: lemniscate``) and the reference-acceleration step
diagnostic of ``dynarm plan``."""

from __future__ import annotations

import numpy as np
import pytest

from dynarm_cli.cli.main import main
from dynarm_cli.errors import ScenarioError
from dynarm_cli.metrics.summary import RunSummary, read_summary
from dynarm_cli.pipeline.build import build_trajectory
from dynarm_cli.scenario import load_scenario, with_edits
from dynarm_cli.scenario.tasks import LEMNISCATE_LAP_ARC_PER_RADIUS
from dynarm_cli.trajectory import (
    Circle,
    FigureEight,
    Lemniscate,
    MinimumJerk,
    Waypoints,
    acceleration_steps,
)
from dynarm_cli.trajectory.diagnostics import step_sizes
from dynarm_cli.trajectory.lemniscate import GERONO_LAP_ARC_PER_RADIUS
from tests.conftest import ROOT

CENTER, R, V = np.array([1.5, 0.0, 0.15]), 0.4, 2.5  # the paper's Fig. 8 eight
DT = 1e-3


def _sampled(traj: object) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    t = np.arange(0.0, traj.duration + DT / 2, DT)  # type: ignore[attr-defined]
    return (t, *traj.sample_many(t))  # type: ignore[attr-defined]


def test_lap_arc_constant_matches_the_trajectory() -> None:
    assert pytest.approx(GERONO_LAP_ARC_PER_RADIUS, rel=1e-14) == LEMNISCATE_LAP_ARC_PER_RADIUS
    # the Gerono integral by an independent quadrature
    from scipy.integrate import quad

    value, _ = quad(lambda p: 2 * np.hypot(np.cos(p), np.cos(2 * p)), 0, np.pi / 2, epsabs=1e-13)
    assert 4 * value == pytest.approx(GERONO_LAP_ARC_PER_RADIUS, rel=1e-11)


@pytest.mark.parametrize("laps", [1, 2])
def test_lemniscate_same_size_and_speed(laps: int) -> None:
    lem = Lemniscate(CENTER, R, V, "yz", laps, 0.5)
    t, pos, vel, _ = _sampled(lem)
    speed = np.linalg.norm(vel, axis=1)
    lo, hi = lem.profile.cruise_interval
    cruise = (t > lo + DT) & (t < hi - DT)
    assert speed[cruise] == pytest.approx(V, abs=1e-9)
    assert lem.duration == pytest.approx(laps * GERONO_LAP_ARC_PER_RADIUS * R / V + 0.5)
    # the bounding box of the two circles: 4r along y, 2r along z, x fixed
    dense = lem.curve(np.linspace(0, lem.length, 200_001))[0]
    assert dense[:, 0] == pytest.approx(CENTER[0], abs=1e-12)
    assert dense[:, 1].min() == pytest.approx(CENTER[1] - 2 * R, abs=1e-8)
    assert dense[:, 1].max() == pytest.approx(CENTER[1] + 2 * R, abs=1e-8)
    assert dense[:, 2].min() == pytest.approx(CENTER[2] - R, abs=1e-8)
    assert dense[:, 2].max() == pytest.approx(CENTER[2] + R, abs=1e-8)
    assert pos[0] == pytest.approx(CENTER, abs=1e-12) and pos[-1] == pytest.approx(CENTER, abs=1e-9)
    for tc in lem.crossing_times():
        assert lem.sample(tc).pos_world == pytest.approx(CENTER, abs=1e-9)
    # the +y lobe comes first, as circle 1 of the paper's eight
    assert pos[int(0.5 / DT) + 200, 1] > CENTER[1]


def test_lemniscate_is_c2_and_circles_are_not() -> None:
    """Finite differences: position → velocity → acceleration agree (C¹ and C²), and the
    sampled acceleration has no jump (its steps stay below 0.01 m/s² at 1 kHz), while the
    paper's circles jump by 2 v²/r = 31.25 m/s² at the crossing."""
    _, pos, vel, acc = _sampled(Lemniscate(CENTER, R, V, "yz", 1, 0.5))
    assert np.gradient(pos, DT, axis=0)[2:-2] == pytest.approx(vel[2:-2], abs=1e-3)
    assert np.gradient(vel, DT, axis=0)[2:-2] == pytest.approx(acc[2:-2], abs=0.05)
    assert np.abs(np.diff(acc, axis=0)).max() < 1.0  # |Δa| per 1 ms: jerk below 1000 m/s³
    assert step_sizes(acc).max() < 0.01
    _, _, _, acc8 = _sampled(FigureEight(CENTER, R, V, "yz", 1, 0.5))
    assert step_sizes(acc8).max() == pytest.approx(2 * V**2 / R, rel=1e-3)


def test_lemniscate_rejects_fractional_laps() -> None:
    with pytest.raises(ValueError, match="laps must be a positive integer for a figure-eight"):
        Lemniscate(CENTER, R, V, "yz", 1.5, 0.5)  # type: ignore[arg-type]


def test_step_diagnostic_fires_on_the_paper_eight_only() -> None:
    eight = FigureEight(CENTER, R, V, "yz", 1, 0.5)
    t, _, _, acc = _sampled(eight)
    steps = acceleration_steps(t, acc, 1.0)
    assert len(steps) == 1
    assert steps[0].t_before == pytest.approx(1.255, abs=1e-9)
    assert steps[0].t_before < eight.crossing_times()[1] < steps[0].t_after
    assert steps[0].size == pytest.approx(2 * V**2 / R, rel=1e-3)
    smooth = [
        Lemniscate(CENTER, R, V, "yz", 1, 0.5),
        MinimumJerk([1.5, 0, -0.5], [1.5, 0, 0.8], 1.0),
        Circle(CENTER, R, V, "yz", 1, 0.5),
        Waypoints([[1.5, 0, -0.5], [1.5, 0.3, 0.2], [1.5, 0, 0.8]], [0.0, 1.0, 2.0]),
    ]
    for traj in smooth:
        t, _, _, acc = _sampled(traj)
        assert acceleration_steps(t, acc, 1.0) == (), type(traj).__name__


def test_step_diagnostic_errors() -> None:
    t = np.arange(3) * DT
    with pytest.raises(ValueError, match="threshold must be > 0"):
        acceleration_steps(t, np.zeros((3, 3)), 0.0)
    with pytest.raises(ValueError, match=r"acc must have shape \(3, 3\)"):
        acceleration_steps(t, np.zeros((2, 3)), 1.0)
    assert acceleration_steps(t[:1], np.zeros((1, 3)), 1.0) == ()


def test_scenario_shape_key() -> None:
    s = load_scenario(ROOT / "scenarios" / "fig8_figure_eight.yaml")
    assert s.task.shape == "circles"  # type: ignore[union-attr]
    assert type(build_trajectory(s)) is FigureEight  # the paper's form stays the default
    lem = with_edits(s, {"task.shape": "lemniscate"})
    assert isinstance(build_trajectory(lem), Lemniscate)
    assert lem.task.motion_time() == pytest.approx(GERONO_LAP_ARC_PER_RADIUS * R / V + 0.5)
    with pytest.raises(
        ScenarioError, match=r"task\.shape: invalid value 'oval' \(allowed: circles, lemniscate\)"
    ):
        with_edits(s, {"task.shape": "oval"})
    with pytest.raises(
        ScenarioError,
        match=r"ramp_time: must be <= path length / speed = 1\.95111 s for shape lemniscate",
    ):
        with_edits(s, {"task.shape": "lemniscate", "task.ramp_time": 1.97})
    with pytest.raises(ScenarioError, match=r"planner\.acceleration_step_threshold: must be > 0"):
        with_edits(s, {"planner.acceleration_step_threshold": 0})


def test_plan_reports_the_step(tmp_path: object, capsys: pytest.CaptureFixture[str]) -> None:
    """``dynarm plan`` of the paper's Fig. 8 task: one step, at t = 1.256 s, in the summary and
    the output line; a threshold above it reports none."""
    out = tmp_path / "p"  # type: ignore[operator]
    assert main(["plan", str(ROOT / "scenarios" / "fig8_figure_eight.yaml"), "-o", str(out)]) == 0
    line = capsys.readouterr().out
    assert (
        "reference acceleration steps > 1 m/s²: 1 (largest 31.25 m/s² at t = 1.256 s)"
        in " ".join(line.split())
    )
    summary: RunSummary = read_summary(out / "summary.json")
    steps = summary.reference_steps
    assert steps is not None and steps.count == 1 and steps.threshold == 1.0
    assert steps.t_largest == pytest.approx(1.256) and steps.largest == pytest.approx(
        31.25, rel=1e-3
    )
    assert steps.times == (pytest.approx(1.256),)


def test_plan_of_smooth_tasks_reports_no_step(tmp_path: object) -> None:
    s = load_scenario(ROOT / "scenarios" / "fig8_figure_eight.yaml")
    for name, edits in {
        "lemniscate": {
            "task.shape": "lemniscate",
            "task.speed": 1.5,
            "id.on_infeasible": "least_violation",
        },
        "high_threshold": {"planner.acceleration_step_threshold": 40.0},
    }.items():
        path = tmp_path / f"{name}.yaml"  # type: ignore[operator]
        from dynarm_cli.scenario import scenario_to_yaml

        path.write_text(scenario_to_yaml(with_edits(s, edits)))
        out = tmp_path / name  # type: ignore[operator]
        assert main(["plan", str(path), "-o", str(out)]) == 0
        steps = read_summary(out / "summary.json").reference_steps
        assert steps is not None and steps.count == 0 and steps.largest is None, name
