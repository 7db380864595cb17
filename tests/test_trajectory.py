"""Tests of dynarm_cli.trajectory: closed forms, finite differences, geometry and validation."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.integrate import trapezoid

from dynarm_cli.trajectory import (
    Circle,
    EEReference,
    FigureEight,
    MinimumJerk,
    SpeedProfile,
    Trajectory,
    Waypoints,
    plane_axes,
)

FloatArray = NDArray[np.float64]

SEED = 20260101

# Finite-difference step [s] and tolerances. With h = 1e-5 s the truncation error of a central
# difference is h²/6·|third derivative| (< 1e-7 for every trajectory here) and the round-off
# error is about eps·|value|/h (< 1e-10), so these bounds leave a wide margin but still catch any
# wrong derivative (an error in a formula shows up at the 1e-2 level or above).
FD_STEP = 1e-5
FD_VEL_TOL = 1e-6  # [m/s]
FD_ACC_TOL = 1e-5  # [m/s^2]

PAPER_RADIUS = 0.4  # [m], Sec. V-C-2
PAPER_SPEED = 2.5  # [m/s]


def _random_waypoints(stop: bool) -> Waypoints:
    rng = np.random.default_rng(SEED)
    points = rng.uniform(-1.0, 1.0, size=(6, 3))
    times = 0.2 + np.cumsum(rng.uniform(0.3, 1.0, size=6))
    return Waypoints(points, times, stop_at_waypoints=stop)


TRAJECTORIES: dict[str, Callable[[], Trajectory]] = {
    "minjerk": lambda: MinimumJerk([1.5, 0.0, -0.5], [1.5, 0.0, 0.8], 1.0),
    "minjerk_3d": lambda: MinimumJerk([0.1, -0.2, 0.3], [-0.4, 0.5, 1.0], 0.7),
    "circle_yz": lambda: Circle([1.5, 0.0, 0.3], 0.4, 2.5, plane="yz", laps=1.5, ramp_time=0.5),
    "circle_xy": lambda: Circle([0.0, 1.0, 0.5], 0.3, 1.0, plane="xy", start_angle=0.7),
    "circle_xz": lambda: Circle([0.2, 0.0, 0.0], 0.5, 1.5, plane="xz", ramp_time=0.3),
    "figure_eight": lambda: FigureEight([1.5, 0.0, 0.3], PAPER_RADIUS, PAPER_SPEED),
    "figure_eight_xy_2laps": lambda: FigureEight(
        [0.0, 0.0, 1.0], 0.25, 1.2, plane="xy", laps=2, ramp_time=0.4
    ),
    "waypoints_spline": lambda: _random_waypoints(stop=False),
    "waypoints_stop": lambda: _random_waypoints(stop=True),
}


def _dense_grid(traj: Trajectory, n: int = 4001) -> FloatArray:
    """Grid covering the trajectory plus a margin before and after (to test the clamping)."""
    return np.linspace(-0.2, traj.duration + 0.2, n)


# --------------------------------------------------------------------------------------------------
# Minimum jerk closed forms
# --------------------------------------------------------------------------------------------------


def test_minjerk_endpoints_and_rest() -> None:
    start, goal, T = np.array([1.5, 0.0, -0.5]), np.array([1.5, 0.0, 0.8]), 1.0
    traj = MinimumJerk(start, goal, T)
    for t, p in [(0.0, start), (T, goal), (-1.0, start), (T + 3.0, goal)]:
        ref = traj.sample(t)
        np.testing.assert_allclose(ref.pos_world, p, atol=1e-15)
        np.testing.assert_allclose(ref.vel_world, 0.0, atol=1e-15)
        np.testing.assert_allclose(ref.acc_world, 0.0, atol=1e-15)
    # Midpoint is halfway by symmetry of the quintic.
    np.testing.assert_allclose(traj.sample(T / 2).pos_world, (start + goal) / 2, atol=1e-15)


def test_minjerk_peak_speed_and_acceleration() -> None:
    start, goal, T = np.array([0.1, -0.2, 0.3]), np.array([-0.4, 0.5, 1.0]), 0.7
    D = float(np.linalg.norm(goal - start))
    traj = MinimumJerk(start, goal, T)
    # Analytic values at the analytic instants.
    mid = traj.sample(T / 2)
    assert np.linalg.norm(mid.vel_world) == pytest.approx(1.875 * D / T, rel=1e-12)
    np.testing.assert_allclose(mid.acc_world, 0.0, atol=1e-12)
    direction = (goal - start) / D
    np.testing.assert_allclose(mid.vel_world / np.linalg.norm(mid.vel_world), direction, atol=1e-12)
    t_acc = T * (0.5 - np.sqrt(3.0) / 6.0)
    a_peak = 10.0 / np.sqrt(3.0) * D / T**2
    assert a_peak == pytest.approx(5.7735 * D / T**2, rel=1e-4)
    assert np.linalg.norm(traj.sample(t_acc).acc_world) == pytest.approx(a_peak, rel=1e-12)
    # They are the maxima over a dense grid.
    _, vel, acc = traj.sample_many(np.linspace(0.0, T, 20001))
    assert np.linalg.norm(vel, axis=1).max() == pytest.approx(1.875 * D / T, rel=1e-9)
    assert np.linalg.norm(acc, axis=1).max() == pytest.approx(a_peak, rel=1e-6)
    assert traj.peak_speed == pytest.approx(1.875 * D / T, rel=1e-12)
    assert traj.peak_acceleration == pytest.approx(a_peak, rel=1e-12)


def test_minjerk_paper_setting_peak_speed() -> None:
    # Sec. V-B: [1.5 0 -0.5] -> [1.5 0 0.8] in 1.0 s, "maximum end-effector velocity of 2.5 m/s".
    traj = MinimumJerk([1.5, 0.0, -0.5], [1.5, 0.0, 0.8], 1.0)
    assert traj.peak_speed == pytest.approx(2.4375, abs=1e-12)
    _, vel, _ = traj.sample_many(np.linspace(0.0, 1.0, 1001))
    np.testing.assert_allclose(vel[:, :2], 0.0, atol=1e-15)  # motion purely along z


# --------------------------------------------------------------------------------------------------
# Finite differences for every class
# --------------------------------------------------------------------------------------------------


def _discontinuities(traj: Trajectory) -> tuple[FloatArray, FloatArray]:
    """Times [s] where the acceleration jumps, and where only the jerk jumps.

    A central difference whose stencil straddles a jump in the n-th derivative has an O(h) error
    there, so those instants are excluded from the respective check:

    * figure-eight: the centripetal acceleration flips at each interior crossing (velocity
      check near it is affected too, error ≈ h·|Δa|/4);
    * minimum-jerk segments: the jerk jumps from 0 to ±60·D/T³ at each segment end (rest-to-rest
      waypoints, and the start/end of ``MinimumJerk``), affecting the acceleration check;
    * the waypoint spline: its jerk is non-zero at the first and last waypoint, where the
      trajectory clamps to rest.

    ``Circle``/``FigureEight`` speed ramps are C² in speed (pos is C³), so they need no exclusion.
    """
    none = np.empty(0)
    if isinstance(traj, FigureEight):
        return traj.crossing_times()[1:-1], none
    if isinstance(traj, MinimumJerk):
        return none, np.array([0.0, traj.duration])
    if isinstance(traj, Waypoints):
        times = traj.times
        return none, (times if traj.stop_at_waypoints else times[[0, -1]])
    return none, none


def _away_from(t: FloatArray, instants: FloatArray, margin: float) -> NDArray[np.bool_]:
    keep = np.ones(t.shape, dtype=bool)
    for tc in instants:
        keep &= np.abs(t - tc) > margin
    return keep


@pytest.mark.parametrize("name", sorted(TRAJECTORIES))
def test_finite_differences(name: str) -> None:
    traj = TRAJECTORIES[name]()
    t = _dense_grid(traj)
    h = FD_STEP
    acc_jumps, jerk_jumps = _discontinuities(traj)
    # Put grid points exactly on the discontinuities so that the exclusion is really exercised.
    t = np.sort(np.concatenate([t, acc_jumps, jerk_jumps]))
    p_plus, v_plus, _ = traj.sample_many(t + h)
    p_minus, v_minus, _ = traj.sample_many(t - h)
    _, vel, acc = traj.sample_many(t)
    vel_fd = (p_plus - p_minus) / (2.0 * h)
    acc_fd = (v_plus - v_minus) / (2.0 * h)
    keep_vel = _away_from(t, acc_jumps, 2.0 * h)
    keep_acc = keep_vel & _away_from(t, jerk_jumps, 2.0 * h)
    assert keep_acc.sum() > 0.99 * t.size
    assert np.abs(vel_fd[keep_vel] - vel[keep_vel]).max() < FD_VEL_TOL
    assert np.abs(acc_fd[keep_acc] - acc[keep_acc]).max() < FD_ACC_TOL
    # The check is not vacuous: the trajectory really moves and accelerates.
    assert np.abs(vel).max() > 0.1
    assert np.abs(acc).max() > 0.1


@pytest.mark.parametrize("name", sorted(TRAJECTORIES))
def test_sample_agrees_with_sample_many(name: str) -> None:
    traj = TRAJECTORIES[name]()
    rng = np.random.default_rng(SEED)
    t = np.concatenate(
        [rng.uniform(-0.5, traj.duration + 0.5, size=25), [0.0, traj.duration, traj.duration / 2]]
    )
    pos, vel, acc = traj.sample_many(t)
    assert pos.shape == vel.shape == acc.shape == (t.size, 3)
    for i, ti in enumerate(t):
        ref = traj.sample(float(ti))
        assert isinstance(ref, EEReference)
        assert ref.pos_world.shape == (3,)
        np.testing.assert_allclose(ref.pos_world, pos[i], rtol=0, atol=1e-14)
        np.testing.assert_allclose(ref.vel_world, vel[i], rtol=0, atol=1e-14)
        np.testing.assert_allclose(ref.acc_world, acc[i], rtol=0, atol=1e-14)


@pytest.mark.parametrize("name", sorted(TRAJECTORIES))
def test_at_rest_outside_duration(name: str) -> None:
    traj = TRAJECTORIES[name]()
    first, last = traj.sample(0.0), traj.sample(traj.duration)
    for t, ref in [(-1.0, first), (-1e-3, first), (traj.duration + 1e-3, last)]:
        out = traj.sample(t)
        np.testing.assert_allclose(out.pos_world, ref.pos_world, atol=1e-14)
        np.testing.assert_allclose(out.vel_world, 0.0, atol=1e-12)
        np.testing.assert_allclose(out.acc_world, 0.0, atol=1e-12)
    for ref in (first, last):
        np.testing.assert_allclose(ref.vel_world, 0.0, atol=1e-12)
        np.testing.assert_allclose(ref.acc_world, 0.0, atol=1e-12)


def test_sample_many_accepts_scalar_and_list() -> None:
    traj = Circle([0.0, 0.0, 0.0], 1.0, 1.0)
    pos, vel, acc = traj.sample_many(0.3)
    assert pos.shape == vel.shape == acc.shape == (1, 3)
    pos_list, _, _ = traj.sample_many([0.3, 0.4])
    np.testing.assert_allclose(pos_list[0], pos[0], atol=0)


# --------------------------------------------------------------------------------------------------
# Speed profile
# --------------------------------------------------------------------------------------------------


def test_speed_profile_shape() -> None:
    L, v, tr = 3.0, 1.5, 0.8
    prof = SpeedProfile(length=L, speed=v, ramp_time=tr)
    assert prof.duration == pytest.approx(tr + L / v, rel=1e-15)
    t = np.linspace(0.0, prof.duration, 20001)
    s, sd, sdd = prof.evaluate(t)
    assert s[0] == 0.0
    assert s[-1] == pytest.approx(L, abs=1e-14)
    assert np.all(np.diff(s) >= 0.0)
    assert sd.max() == pytest.approx(v, rel=1e-15)
    cruise = (t > tr) & (t < prof.duration - tr)
    np.testing.assert_allclose(sd[cruise], v, rtol=1e-15)
    np.testing.assert_allclose(sdd[cruise], 0.0, atol=1e-15)
    # Each ramp covers v·tr/2; the profile is smooth: speed and s̈ continuous at ramp ends, s̈
    # vanishes there (C² speed from the min-jerk shape).
    assert prof.evaluate(tr)[0][0] == pytest.approx(0.5 * v * tr, rel=1e-14)
    eps = 1e-9
    for tb in (tr, prof.duration - tr):
        (_, sd_a, sdd_a), (_, sd_b, sdd_b) = prof.evaluate(tb - eps), prof.evaluate(tb + eps)
        assert sd_a[0] == pytest.approx(sd_b[0], abs=1e-8)
        assert abs(sdd_a[0]) < 1e-6 and abs(sdd_b[0]) < 1e-6
    # Peak |s̈| of the min-jerk-shaped speed ramp is 1.875·v/tr at the ramp middle.
    assert np.abs(sdd).max() == pytest.approx(1.875 * v / tr, rel=1e-6)
    # Integral of the speed is the arc length.
    assert trapezoid(sd, t) == pytest.approx(L, rel=1e-8)


@pytest.mark.parametrize("s_query", [0.0, 0.1, 0.6, 1.7, 2.5, 2.95, 3.0])
def test_speed_profile_time_at_inverts_evaluate(s_query: float) -> None:
    prof = SpeedProfile(length=3.0, speed=1.5, ramp_time=0.8)
    t = prof.time_at(s_query)
    assert 0.0 <= t <= prof.duration
    assert prof.evaluate(t)[0][0] == pytest.approx(s_query, abs=1e-12)


def test_speed_profile_zero_ramp_is_constant_speed() -> None:
    prof = SpeedProfile(length=2.0, speed=4.0, ramp_time=0.0)
    s, sd, sdd = prof.evaluate(np.array([0.0, 0.25, 0.5, 0.6]))
    np.testing.assert_allclose(s, [0.0, 1.0, 2.0, 2.0], atol=1e-15)
    np.testing.assert_allclose(sd, [4.0, 4.0, 4.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(sdd, 0.0, atol=1e-15)


# --------------------------------------------------------------------------------------------------
# Circle
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("plane", ["xy", "yz", "xz"])
def test_circle_geometry_and_cruise(plane: str) -> None:
    center, r, v, tr = np.array([1.5, -0.2, 0.3]), 0.4, 2.5, 0.5
    traj = Circle(center, r, v, plane=plane, laps=2, ramp_time=tr, start_angle=0.3)  # type: ignore[arg-type]
    u, w = plane_axes(plane)
    normal = np.cross(u, w)
    t = np.linspace(-0.1, traj.duration + 0.1, 8001)
    pos, vel, acc = traj.sample_many(t)
    np.testing.assert_allclose(np.linalg.norm(pos - center, axis=1), r, rtol=0, atol=1e-12)
    np.testing.assert_allclose((pos - center) @ normal, 0.0, atol=1e-12)
    np.testing.assert_allclose(vel @ normal, 0.0, atol=1e-12)
    np.testing.assert_allclose(acc @ normal, 0.0, atol=1e-12)
    cruise = (t > tr) & (t < traj.duration - tr)
    assert cruise.sum() > 1000
    speed = np.linalg.norm(vel, axis=1)
    np.testing.assert_allclose(speed[cruise], v, rtol=1e-12)
    assert speed.max() == pytest.approx(v, rel=1e-12)
    np.testing.assert_allclose(np.linalg.norm(acc[cruise], axis=1), v**2 / r, rtol=1e-12)
    # Centripetal: acceleration points from the position to the centre in cruise.
    radial_in = (center - pos[cruise]) / r
    np.testing.assert_allclose(acc[cruise], radial_in * v**2 / r, atol=1e-10)
    # Start point at start_angle and turning from u towards w.
    np.testing.assert_allclose(
        traj.sample(0.0).pos_world, center + r * (np.cos(0.3) * u + np.sin(0.3) * w), atol=1e-14
    )
    tangent = traj.sample(1.0).vel_world
    radial = traj.sample(1.0).pos_world - center
    assert np.dot(np.cross(radial, tangent), normal) > 0.0
    # Whole-lap count: after 2 laps back at the start point; arc length 2·2πr.
    np.testing.assert_allclose(
        traj.sample(traj.duration).pos_world, traj.sample(0.0).pos_world, atol=1e-12
    )
    assert trapezoid(speed, t) == pytest.approx(2 * 2 * np.pi * r, rel=1e-7)


def test_circle_duration() -> None:
    traj = Circle([0.0, 0.0, 0.0], radius=0.5, speed=2.0, laps=1.5, ramp_time=0.25)
    assert traj.duration == pytest.approx(0.25 + 1.5 * 2 * np.pi * 0.5 / 2.0, rel=1e-15)
    assert traj.length == pytest.approx(1.5 * np.pi, rel=1e-15)


# --------------------------------------------------------------------------------------------------
# Figure-eight
# --------------------------------------------------------------------------------------------------


def _paper_eight(laps: int = 1) -> FigureEight:
    return FigureEight([1.5, 0.0, 0.3], PAPER_RADIUS, PAPER_SPEED, plane="yz", laps=laps)


def test_figure_eight_starts_and_ends_at_center_at_rest() -> None:
    traj = _paper_eight()
    for t in (0.0, traj.duration):
        ref = traj.sample(t)
        np.testing.assert_allclose(ref.pos_world, [1.5, 0.0, 0.3], atol=1e-12)
        np.testing.assert_allclose(ref.vel_world, 0.0, atol=1e-12)
        np.testing.assert_allclose(ref.acc_world, 0.0, atol=1e-12)


def test_figure_eight_crossing_midway_and_both_circles() -> None:
    traj = _paper_eight()
    center = traj.center
    r, v = PAPER_RADIUS, PAPER_SPEED
    c1, c2 = traj.circle_centers
    np.testing.assert_allclose(c1, center + np.array([0.0, r, 0.0]), atol=0)  # u = y for "yz"
    np.testing.assert_allclose(c2, center - np.array([0.0, r, 0.0]), atol=0)
    T = traj.duration
    np.testing.assert_allclose(traj.sample(T / 2).pos_world, center, atol=1e-12)
    np.testing.assert_allclose(traj.crossing_times(), [0.0, T / 2, T], atol=1e-12)
    t = np.linspace(0.0, T, 8001)
    pos, vel, _ = traj.sample_many(t)
    first, second = t < T / 2, t > T / 2
    np.testing.assert_allclose(np.linalg.norm(pos[first] - c1, axis=1), r, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(pos[second] - c2, axis=1), r, atol=1e-12)
    np.testing.assert_allclose(pos[:, 0], center[0], atol=1e-15)  # stays in the yz plane
    assert pos[:, 1].max() == pytest.approx(center[1] + 2 * r, abs=1e-6)
    assert pos[:, 1].min() == pytest.approx(center[1] - 2 * r, abs=1e-6)
    # Opposite senses: the angular momentum about each circle centre has opposite sign.
    h1 = np.cross(pos[first] - c1, vel[first])[:, 0]
    h2 = np.cross(pos[second] - c2, vel[second])[:, 0]
    assert np.all(h1[1:] > 0.0) and np.all(h2[:-1] < 0.0)
    # Crossing at T/2: velocity continuous (tangent ±z), centripetal acceleration flips.
    eps = 1e-7
    before, after = traj.sample(T / 2 - eps), traj.sample(T / 2 + eps)
    np.testing.assert_allclose(before.vel_world, after.vel_world, atol=1e-5)
    np.testing.assert_allclose(np.abs(before.vel_world), [0.0, 0.0, v], atol=1e-5)
    np.testing.assert_allclose(before.acc_world, [0.0, v**2 / r, 0.0], atol=1e-4)
    np.testing.assert_allclose(after.acc_world, [0.0, -(v**2) / r, 0.0], atol=1e-4)


def test_figure_eight_paper_centripetal_acceleration() -> None:
    traj = _paper_eight()
    t = np.linspace(traj.ramp_time, traj.duration - traj.ramp_time, 4001)[1:-1]
    _, vel, acc = traj.sample_many(t)
    np.testing.assert_allclose(np.linalg.norm(vel, axis=1), 2.5, rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(acc, axis=1), 15.625, rtol=1e-12)


@pytest.mark.parametrize("laps", [1, 2, 3])
def test_figure_eight_arc_length(laps: int) -> None:
    traj = _paper_eight(laps)
    t = np.linspace(0.0, traj.duration, 200001)
    _, vel, _ = traj.sample_many(t)
    arc = trapezoid(np.linalg.norm(vel, axis=1), t)
    assert arc == pytest.approx(2 * 2 * np.pi * PAPER_RADIUS * laps, rel=1e-8)
    crossings = traj.crossing_times()
    assert crossings.size == 2 * laps + 1
    pos, _, _ = traj.sample_many(crossings)
    np.testing.assert_allclose(pos, np.tile(traj.center, (crossings.size, 1)), atol=1e-11)


# --------------------------------------------------------------------------------------------------
# Waypoints
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("stop", [False, True])
def test_waypoints_pass_through_points_at_times(stop: bool) -> None:
    traj = _random_waypoints(stop)
    pos, vel, acc = traj.sample_many(traj.times)
    np.testing.assert_allclose(pos, traj.points, atol=1e-12)
    assert traj.duration == traj.times[-1]
    for i in (0, -1):
        np.testing.assert_allclose(vel[i], 0.0, atol=1e-12)
        np.testing.assert_allclose(acc[i], 0.0, atol=1e-12)
    # Before times[0] (> 0 here) the reference waits at the first point.
    assert traj.times[0] > 0.0
    early = traj.sample(0.5 * traj.times[0])
    np.testing.assert_allclose(early.pos_world, traj.points[0], atol=0)
    np.testing.assert_allclose(early.vel_world, 0.0, atol=0)


def test_waypoints_stop_mode_rests_at_each_waypoint() -> None:
    traj = _random_waypoints(stop=True)
    _, vel, acc = traj.sample_many(traj.times)
    np.testing.assert_allclose(vel, 0.0, atol=1e-12)
    np.testing.assert_allclose(acc, 0.0, atol=1e-12)
    # Between waypoints it moves on the straight segment.
    times, points = traj.times, traj.points
    tm = 0.5 * (times[1] + times[2])
    np.testing.assert_allclose(traj.sample(tm).pos_world, 0.5 * (points[1] + points[2]), atol=1e-12)


def test_waypoints_spline_does_not_stop_in_between() -> None:
    traj = _random_waypoints(stop=False)
    _, vel, _ = traj.sample_many(traj.times[1:-1])
    assert np.linalg.norm(vel, axis=1).min() > 1e-3


def test_waypoints_two_points_spline_equals_minimum_jerk() -> None:
    a, b = np.array([0.2, -0.1, 0.4]), np.array([1.0, 0.3, -0.2])
    spline = Waypoints([a, b], [0.0, 1.3])
    mj = MinimumJerk(a, b, 1.3)
    t = np.linspace(-0.1, 1.4, 301)
    for x, y in zip(spline.sample_many(t), mj.sample_many(t), strict=True):
        np.testing.assert_allclose(x, y, atol=1e-11)


# --------------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------------

ORIGIN = [0.0, 0.0, 0.0]
X_UNIT = [1.0, 0.0, 0.0]


@pytest.mark.parametrize(
    ("factory", "match"),
    [
        (lambda: MinimumJerk(ORIGIN, X_UNIT, 0.0), "duration must be positive"),
        (lambda: MinimumJerk(ORIGIN, X_UNIT, -1.0), "duration must be positive"),
        (lambda: MinimumJerk(ORIGIN, X_UNIT, float("nan")), "duration must be finite"),
        (lambda: MinimumJerk([0, 0], X_UNIT, 1.0), "start must be a 3-vector"),
        (lambda: MinimumJerk(ORIGIN, [1, np.inf, 0], 1.0), "goal must be finite"),
        (lambda: Circle(ORIGIN, 0.0, 1.0), "radius must be positive"),
        (lambda: Circle(ORIGIN, 1.0, 0.0), "speed must be positive"),
        (lambda: Circle(ORIGIN, 1.0, 1.0, plane="ab"), "plane must be one of"),  # type: ignore[arg-type]
        (lambda: Circle(ORIGIN, 1.0, 1.0, laps=0), "laps must be positive"),
        (lambda: Circle(ORIGIN, 1.0, 1.0, ramp_time=-0.1), "ramp_time must be non-negative"),
        (lambda: Circle(ORIGIN, 0.1, 5.0, ramp_time=1.0), "ramp_time .* is too long"),
        (lambda: FigureEight(ORIGIN, 0.4, 2.5, laps=1.5), "laps must be a positive integer"),  # type: ignore[arg-type]
        (lambda: FigureEight(ORIGIN, -0.4, 2.5), "radius must be positive"),
        (lambda: Waypoints([ORIGIN, X_UNIT], [0.0, 0.0]), "strictly increasing"),
        (lambda: Waypoints([ORIGIN, X_UNIT, ORIGIN], [0.0, 2.0, 1.0]), "strictly increasing"),
        (lambda: Waypoints([ORIGIN, X_UNIT], [0.0, 1.0, 2.0]), "times has 3 entries"),
        (lambda: Waypoints([ORIGIN], [0.0]), "at least 2 waypoints"),
        (lambda: Waypoints([ORIGIN, X_UNIT], [-1.0, 1.0]), r"times\[0\] must be >= 0"),
        (lambda: Waypoints([[0, 0], [1, 0]], [0.0, 1.0]), r"points must have shape \(N, 3\)"),
        (lambda: Waypoints([ORIGIN, X_UNIT], [0.0, np.nan]), "times must be finite"),
        (lambda: SpeedProfile(length=0.0, speed=1.0), "length must be positive"),
        (lambda: SpeedProfile(length=1.0, speed=1.0).time_at(2.0), "s must lie in"),
    ],
)
def test_bad_arguments_raise(factory: Callable[[], object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        factory()


def test_bad_sample_times_raise() -> None:
    traj = MinimumJerk(ORIGIN, [1.0, 0.0, 0.0], 1.0)
    with pytest.raises(ValueError, match="sample times must be finite"):
        traj.sample_many(np.array([0.0, np.nan]))
    with pytest.raises(ValueError, match="sample times must be finite"):
        traj.sample(float("inf"))
    with pytest.raises(ValueError, match="1-D"):
        traj.sample_many(np.zeros((2, 2)))
