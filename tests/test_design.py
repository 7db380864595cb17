"""``dynarm size``: the design LPs against closed forms and brute force, the checks, the CLI."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

from dynarm_cli.cli.main import main
from dynarm_cli.design.fastest import NoFeasibleDurationError, fastest_duration
from dynarm_cli.design.lp import InfeasibleDesignError, StepLP, solve_step_lps
from dynarm_cli.design.motion import PlannedMotion, plan_motion, scaled_scenario
from dynarm_cli.design.pareto import pareto_curve
from dynarm_cli.design.rotors import size_rotors
from dynarm_cli.design.sizing import DesignInputError, JointSizing, priority_order, size_joints
from dynarm_cli.model.dynamics import rnea_batch, thrust_map_at
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.pipeline.build import load_robot
from dynarm_cli.scenario import Scenario, load_scenario, with_edits
from tests.conftest import ONE_LINK_D, ONE_LINK_L, ONE_LINK_M, ONE_LINK_URDF, ONE_LINK_YAML, ROOT

G = 9.81
MGD = ONE_LINK_M * G * ONE_LINK_D  # holding the link horizontal [N·m]
I_PIVOT = 0.02 + ONE_LINK_M * ONE_LINK_D**2  # the link's inertia about the joint [kg·m²]
P = 1  # index of the pitch joint (after the turret's yaw)

HOLD = "task: {type: min_jerk, start: [0.6, 0.0, 0.0], goal: [0.6, 0.0, 0.0], duration: 0.5}\n"


#: The one-link robot of conftest on a yaw turret: the planner needs two joints (Pinocchio gives a
#: 1-DoF model's Jacobians as vectors, which the planner's kernels do not take). The yaw joint
#: carries nothing in these tasks (the link swings in the xz plane, B_yaw = 0).
TURRET_URDF = ONE_LINK_URDF.replace(
    '<joint name="pitch" type="revolute"><parent link="base"/>',
    '<link name="turret"><inertial><origin xyz="0 0 0"/><mass value="0.1"/>'
    '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>'
    '<joint name="yaw" type="revolute"><parent link="base"/><child link="turret"/>'
    '<origin xyz="0 0 0"/><axis xyz="0 0 1"/><limit lower="-1.5" upper="1.5" effort="10" '
    'velocity="5"/></joint>'
    '<joint name="pitch" type="revolute"><parent link="turret"/>',
)
TURRET_YAML = ONE_LINK_YAML.replace(
    "skeleton_joints:\n",
    "skeleton_joints:\n  - {name: yaw, rated_torque: 5, peak_torque: 10, velocity: 5}\n",
)


def one_link_scenario(tmp_path: Path, task: str, thrust_max: float = 30.0) -> Scenario:
    """The one-link robot of conftest (on a turret, λ_max = ``thrust_max``), 200 Hz."""
    (tmp_path / "onelink.urdf").write_text(TURRET_URDF)
    (tmp_path / "robot.yaml").write_text(
        TURRET_YAML.replace("thrust_max: 30.0", f"thrust_max: {thrust_max!r}")
    )
    path = tmp_path / "onelink.yaml"
    path.write_text(f"name: onelink\nrobot: robot.yaml\nrate_hz: 200\n{task}id: {{case: C}}\n")
    return load_scenario(path)


def _sized(s: Scenario) -> tuple[RobotModel, PlannedMotion, JointSizing]:
    robot = load_robot(s)
    motion = plan_motion(s, robot)
    return robot, motion, size_joints(s, robot, motion, motion, "absolute")


# --------------------------------------------------------------------------------------------
# Closed forms: one link, one rotor (τ = rnea − Bλ with B = −L, rnea = −M g D when horizontal)
# --------------------------------------------------------------------------------------------


def test_one_link_hold_closed_form(tmp_path: Path) -> None:
    """Holding still: without thrust M g D; with λ ≤ 5 N, M g D − 5 L; hover only (case C:
    W1 = 1, W2 = 0.1) τ = M g D·w2 / (w1 L² + w2) while λ stays inside its limits."""
    s = one_link_scenario(tmp_path, HOLD, thrust_max=5.0)
    _, motion, js = _sized(s)
    assert motion.rnea[:, P] == pytest.approx(-MGD, rel=1e-6)
    assert motion.thrust_map[:, P, 0] == pytest.approx(-ONE_LINK_L, rel=1e-12)
    assert np.abs(motion.thrust_map[:, 1 - P, 0]).max() < 1e-12  # the yaw joint: B = 0
    assert js.without_thrust.needed["pitch"] == pytest.approx(MGD, rel=1e-6)
    assert js.without_thrust.needed["yaw"] == pytest.approx(0.0, abs=1e-9)
    assert js.with_thrust.needed["pitch"] == pytest.approx(MGD - 5.0 * ONE_LINK_L, rel=1e-6)
    # hover: λ = w1 L MgD / (w1 L² + w2) = 6.31 N > 5 N, so it is clipped to 5 N
    assert js.hover_only.needed["pitch"] == pytest.approx(MGD - 5.0 * ONE_LINK_L, rel=1e-6)
    for answer in js.answers:
        assert answer.check.ok, answer.label
        assert answer.check.torque_ratio["pitch"] == pytest.approx(1.0, abs=1e-5)


def test_one_link_hover_and_rotor_closed_form(tmp_path: Path) -> None:
    """λ_max 30 N: hover only τ = M g D·w2/(w1 L² + w2); with thrust 0; the rotor for a 1 N·m
    joint needs (M g D − 1)/L, and none for a joint rated above M g D."""
    s = one_link_scenario(tmp_path, HOLD)
    robot, motion, js = _sized(s)
    w1, w2 = 1.0, 0.1
    assert js.hover_only.needed["pitch"] == pytest.approx(
        MGD * w2 / (w1 * ONE_LINK_L**2 + w2), rel=1e-6
    )
    assert js.with_thrust.needed["pitch"] == pytest.approx(0.0, abs=1e-7)
    rs = size_rotors(s, robot, motion, motion, np.array([5.0, 1.0]), "given")
    assert rs.common_scale.needed["rotor1"] == pytest.approx((MGD - 1.0) / ONE_LINK_L, rel=1e-6)
    assert rs.common_scale.scale == pytest.approx((MGD - 1.0) / ONE_LINK_L / 30.0, rel=1e-6)
    assert rs.by_priority.needed["rotor1"] == pytest.approx((MGD - 1.0) / ONE_LINK_L, rel=1e-6)
    assert rs.common_scale.check.ok and rs.by_priority.check.ok
    strong = size_rotors(s, robot, motion, motion, np.array([5.0, 5.0]), "rated")
    assert strong.common_scale.needed["rotor1"] == pytest.approx(0.0, abs=1e-7)


def _swing(robot: RobotModel) -> PlannedMotion:
    """q(t) = 0.6 sin(πt) rad of the pitch joint over 1 s at 100 Hz, the turret still."""
    times = np.linspace(0.0, 1.0, 101)
    q = np.zeros((times.size, 2))
    qd, qdd = np.zeros_like(q), np.zeros_like(q)
    q[:, P] = 0.6 * np.sin(np.pi * times)
    qd[:, P] = 0.6 * np.pi * np.cos(np.pi * times)
    qdd[:, P] = -0.6 * np.pi**2 * np.sin(np.pi * times)
    data = robot.model.createData()
    zeros = np.zeros_like(q)
    return PlannedMotion(
        times=times,
        q=q,
        qd=qd,
        qdd=qdd,
        rnea=rnea_batch(robot, q, qd, qdd),
        static=rnea_batch(robot, q, zeros, zeros),
        thrust_map=np.array([thrust_map_at(robot, data, qk) for qk in q]),
        duration=1.0,
    )


def test_one_link_swing_per_step_closed_form(tmp_path: Path) -> None:
    """A swing q(t) = 0.6 sin(πt) rad: Pinocchio's rnea is I q̈ − M g D cos q, and the LP's
    per-step optimum is the distance of 0 from [rnea, rnea + L λ_max] (τ = rnea + L λ,
    0 ≤ λ ≤ λ_max)."""
    lam_max = 9.0  # L λ_max = 4.5 N·m: enough to hold still, not for the swing's middle
    s = one_link_scenario(tmp_path, HOLD, thrust_max=lam_max)
    robot = load_robot(s)
    motion = _swing(robot)
    q, qdd = motion.q[:, P], motion.qdd[:, P]
    assert motion.rnea[:, P] == pytest.approx(I_PIVOT * qdd - MGD * np.cos(q), rel=1e-6)
    assert motion.thrust_map[:, P, 0] == pytest.approx(-ONE_LINK_L, rel=1e-12)
    scale = np.zeros(2)
    scale[P] = 1.0
    lp = StepLP(scale, np.zeros(2), np.zeros(1), np.zeros(1), np.array([lam_max]))
    sol = solve_step_lps(motion.rnea, motion.thrust_map, lp, motion.times)
    lo, hi = motion.rnea[:, P], motion.rnea[:, P] + ONE_LINK_L * lam_max
    expected = np.where(lo > 0, lo, np.where(hi < 0, -hi, 0.0))
    assert sol.z == pytest.approx(expected, abs=1e-7)
    assert expected.max() > 0.01 and np.any(expected == 0.0)  # both regimes occur


def test_rotor_sizing_reports_unmeetable_joint_limits(tmp_path: Path) -> None:
    """A thrust pushing up (τ = rnea + Lλ, λ ≥ 0) cannot lower a positive rnea: with the pitch
    joint bounded to 0.1 N·m the first step with rnea > 0.1 is named, with rnea / 0.1."""
    s = one_link_scenario(tmp_path, HOLD)
    robot = load_robot(s)
    motion = _swing(robot)
    motion = PlannedMotion(**{**motion.__dict__, "rnea": motion.rnea + np.array([0.0, 5.0])})
    rs = size_rotors(s, robot, motion, motion, np.array([5.0, 0.1]), "given")
    assert rs.common_scale is None and rs.by_priority is None and rs.unmeetable is not None
    first = int(np.flatnonzero(motion.rnea[:, P] > 0.1)[0])
    worst = int(np.argmax(motion.rnea[:, P]))
    assert rs.unmeetable.first_time == pytest.approx(motion.times[first])
    assert rs.unmeetable.time == pytest.approx(motion.times[worst])
    assert rs.unmeetable.ratio == pytest.approx(motion.rnea[worst, P] / 0.1, rel=1e-6)
    assert rs.unmeetable.joints == ("pitch",)
    assert rs.to_json()["unmeetable"] == rs.unmeetable.to_json()


# --------------------------------------------------------------------------------------------
# The LP against brute force
# --------------------------------------------------------------------------------------------


def _vertex_optimum(rnea: np.ndarray, B: np.ndarray, lp: StepLP) -> float:
    """min z over the vertices of the feasible polyhedron in (λ, z): all (Nr+1)-subsets of the
    constraints taken as equalities, the feasible solutions kept."""
    nq, nr = B.shape
    rows, rhs = [], []
    for j in range(nq):  # ±(rnea − Bλ) ≤ a z + c
        rows.append(np.concatenate([B[j], [-lp.joint_scale[j]]]))
        rhs.append(lp.joint_fixed[j] + rnea[j])
        rows.append(np.concatenate([-B[j], [-lp.joint_scale[j]]]))
        rhs.append(lp.joint_fixed[j] - rnea[j])
    for i in range(nr):
        e = np.zeros(nr + 1)
        e[i] = -1.0
        rows.append(e)
        rhs.append(-lp.rotor_lower[i])
        e = np.zeros(nr + 1)
        e[i] = 1.0
        e[nr] = -lp.rotor_scale[i]
        rows.append(e)
        rhs.append(lp.rotor_fixed[i])
    rows.append(np.concatenate([np.zeros(nr), [-1.0]]))
    rhs.append(-lp.z_min)
    A, b = np.array(rows), np.array(rhs)
    best = np.inf
    for active in itertools.combinations(range(len(b)), nr + 1):
        M = A[list(active)]
        if abs(np.linalg.det(M)) < 1e-10:
            continue
        x = np.linalg.solve(M, b[list(active)])
        if np.all(A @ x <= b + 1e-9):
            best = min(best, float(x[-1]))
    return best


@pytest.mark.parametrize("seed", range(5))
def test_lp_optimum_matches_vertex_enumeration(seed: int) -> None:
    """Random steps (3 joints, 2 rotors, one joint with a fixed bound, one rotor sized with z):
    the block LP's optimum of every step equals the best vertex."""
    rng = np.random.default_rng(seed)
    n, nq, nr = 12, 3, 2
    rnea = rng.normal(0.0, 10.0, (n, nq))
    B = rng.normal(0.0, 1.0, (n, nq, nr))
    lp = StepLP(
        joint_scale=np.array([1.0, 2.0, 0.0]),
        joint_fixed=np.array([0.0, 0.0, 40.0]),
        rotor_lower=np.array([0.0, -2.0]),
        rotor_scale=np.array([0.0, 0.5]),
        rotor_fixed=np.array([8.0, 0.0]),
    )
    sol = solve_step_lps(rnea, B, lp, np.arange(n) * 0.01)
    for k in range(n):
        assert sol.z[k] == pytest.approx(_vertex_optimum(rnea[k], B[k], lp), abs=1e-6)
        tau = rnea[k] - B[k] @ sol.thrust[k]
        assert np.all(np.abs(tau) <= lp.joint_scale * sol.z[k] + lp.joint_fixed + 1e-6)


def test_infeasible_step_is_named() -> None:
    """A fixed bound no thrust can meet (B = 0) at step 3 only: the error names t = 0.03 s."""
    rnea = np.zeros((6, 1))
    rnea[3, 0] = 2.0
    lp = StepLP(np.zeros(1), np.array([1.0]), np.zeros(1), np.ones(1), np.zeros(1))
    with pytest.raises(InfeasibleDesignError, match=r"t = 0\.0300 s \(step 3\)") as info:
        solve_step_lps(rnea, np.zeros((6, 1, 1)), lp, np.arange(6) * 0.01)
    assert info.value.step == 3


def test_step_lp_rejects_bad_bounds() -> None:
    with pytest.raises(ValueError, match="finite constant part"):
        StepLP(np.ones(1), np.array([np.inf]), np.zeros(1), np.zeros(1), np.ones(1))
    with pytest.raises(ValueError, match=">= 0"):
        StepLP(-np.ones(1), np.zeros(1), np.zeros(1), np.zeros(1), np.ones(1))


# --------------------------------------------------------------------------------------------
# dynarm3 (paper Fig. 5 task, coarse rate to stay quick)
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def fig5() -> Scenario:
    s = load_scenario(ROOT / "scenarios" / "fig5_case_C.yaml")
    return with_edits(s, {"rate_hz": 100.0})


def test_with_thrust_needs_no_more_than_without(fig5: Scenario) -> None:
    robot = load_robot(fig5)
    motion = plan_motion(fig5, robot)
    js = size_joints(fig5, robot, motion, plan_motion(fig5, robot), "rated")
    ratio = {a.label: max(a.needed[j] / js.reference[j] for j in js.joints) for a in js.answers}
    assert ratio["with_thrust"] <= ratio["without_thrust"] + 1e-9
    assert ratio["with_thrust"] <= ratio["hover_only"] + 1e-9
    assert js.with_thrust.scale == pytest.approx(ratio["with_thrust"], rel=1e-12)
    # the first joint of the priority is minimised first: no answer gives it less
    first = js.priority[0]
    for a in js.answers:
        assert js.with_thrust_priority.needed[first] <= a.needed[first] + 1e-6
    assert js.without_thrust.needed["joint1_pitch"] > 10 * js.with_thrust.needed["joint1_pitch"]
    for a in js.answers:
        assert a.check.ok, a.label
        assert a.check.max_residual < 1e-6
        assert max(a.check.torque_ratio.values()) <= 1.0 + 1e-6  # the QP's own tolerance


def test_priority_changes_the_order(fig5: Scenario) -> None:
    robot = load_robot(fig5)
    motion = plan_motion(fig5, robot)
    default = size_joints(fig5, robot, motion, motion, "rated")
    last_first = size_joints(fig5, robot, motion, motion, "rated", ("joint3_pitch",))
    assert last_first.priority[0] == "joint3_pitch"
    assert (
        last_first.with_thrust_priority.needed["joint3_pitch"]
        <= default.with_thrust_priority.needed["joint3_pitch"] + 1e-6
    )


def test_pareto_curve_is_monotone_and_checked(fig5: Scenario) -> None:
    robot = load_robot(fig5)
    motion = plan_motion(fig5, robot)
    curve = pareto_curve(fig5, robot, motion, motion, "rated", points=5)
    s = np.array([p.joint_scale for p in curve.points])
    t = np.array([p.rotor_scale for p in curve.points])
    assert t[0] == 0.0 and 1.0 in t  # today's rotors are a point of the curve
    assert np.all(np.diff(t) > 0) and np.all(np.diff(s) <= 1e-9)
    assert s[-1] == pytest.approx(curve.unlimited_joint_scale, rel=1e-4, abs=1e-6)
    assert s[0] == pytest.approx(np.abs(motion.rnea).max(0)[1] / 20.0, rel=1e-6)
    assert all(p.check.ok for p in curve.points)
    with pytest.raises(ValueError, match="at least 2 points"):
        pareto_curve(fig5, robot, motion, motion, "rated", points=1)


def test_fastest_duration_is_bracketed_by_plans(fig5: Scenario) -> None:
    robot = load_robot(fig5)
    f = fastest_duration(fig5, robot, "peak", rel_tol=1e-2)
    assert f.faster_motion_time < f.motion_time <= f.faster_motion_time / (1 - 1e-2) + 1e-12
    assert f.load_ratio <= 1.0
    assert f.plan_at_answer.ok and f.plan_at_answer.max_residual < 1e-6
    assert not f.plan_faster.ok  # the faster end really is infeasible for dynarm plan
    assert f.binding_joints and 0.0 < f.binding_fraction <= 1.0


def test_scaled_scenario_scales_each_task_type(fig5: Scenario, tmp_path: Path) -> None:
    assert scaled_scenario(fig5, 0.5).task.motion_time() == pytest.approx(0.5)
    eight = load_scenario(ROOT / "scenarios" / "fig8_figure_eight.yaml")
    assert scaled_scenario(eight, 2.0).task.motion_time() == pytest.approx(
        2.0 * eight.task.motion_time()
    )
    wp = with_edits(
        fig5,
        {"task": {"type": "waypoints", "points": [[1.5, 0, -0.5], [1.5, 0, 0.8]], "times": [0, 1]}},
    )
    assert scaled_scenario(wp, 1.5).task.motion_time() == pytest.approx(1.5)


# --------------------------------------------------------------------------------------------
# Error branches
# --------------------------------------------------------------------------------------------


def test_priority_order_errors() -> None:
    names = ("a", "b", "c")
    assert priority_order(("c",), names, "joint") == ("c", "a", "b")
    with pytest.raises(
        DesignInputError, match=r"--joint-priority: unknown joint 'x' \(allowed: a, b, c\)"
    ):
        priority_order(("x",), names, "joint")
    with pytest.raises(DesignInputError, match="--rotor-priority: rotor 'a' listed twice"):
        priority_order(("a", "a"), names, "rotor")


def test_no_duration_feasible(tmp_path: Path) -> None:
    """λ_max = 0.1 N and a 2 N·m rated joint cannot hold M g D = 4.4 N·m still: no duration."""
    s = one_link_scenario(tmp_path, HOLD, thrust_max=0.1)
    (tmp_path / "robot.yaml").write_text(
        (tmp_path / "robot.yaml").read_text().replace("rated_torque: 5", "rated_torque: 2")
    )
    with pytest.raises(NoFeasibleDurationError, match="no duration is feasible within the rated"):
        fastest_duration(s, load_robot(s), "rated")


def test_hold_task_is_feasible_at_any_speed(tmp_path: Path) -> None:
    s = one_link_scenario(tmp_path, HOLD)
    with pytest.raises(NoFeasibleDurationError, match="feasible within the peak limits even at"):
        fastest_duration(s, load_robot(s), "peak")


# --------------------------------------------------------------------------------------------
# CLI
# --------------------------------------------------------------------------------------------


def test_cli_size_writes_json_and_figure(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The Fig. 5 task at 100 Hz (quick): table, sentences, size.json and the figure."""
    text = (ROOT / "scenarios" / "fig5_case_C.yaml").read_text()
    scenario = tmp_path / "fig5.yaml"
    scenario.write_text(text.replace("rate_hz: 1000", "rate_hz: 100"))
    out = tmp_path / "out"
    code = main(
        [
            "size",
            str(scenario),
            "-o",
            str(out),
            "--fastest",
            "rated",
            "--pareto-points",
            "3",
            "--tolerance",
            "0.01",
            "--format",
            "png",
        ]
    )
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert sorted(p.name for p in out.iterdir()) == ["pareto.png", "size.json"]
    data = json.loads((out / "size.json").read_text())
    needed = {
        k: data["joints"][k]["needed"]["joint1_pitch"] for k in ("without_thrust", "with_thrust")
    }
    assert needed["without_thrust"] > 10 * needed["with_thrust"]
    assert data["fastest"][0]["plan_at_answer"]["flagged_steps"] == 0
    assert "joint1_pitch needs" in captured.out and "N·m without thrust" in captured.out
    assert "fastest within the rated limits" in captured.out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--format", "gif"], "--format gif: unknown format gif (allowed: png, pdf, svg"),
        (["--fastest", "fast"], "--fastest fast: allowed: rated, peak, rated,peak or none"),
        (
            ["--joint-priority", "elbow"],
            "--joint-priority: unknown joint 'elbow' (allowed: yaw, pitch)",
        ),
        (["--rotor-priority", "rotor9"], "--rotor-priority: unknown rotor 'rotor9'"),
    ],
)
def test_cli_size_bad_options(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    s = one_link_scenario(tmp_path, HOLD)
    out = tmp_path / "out"
    code = main(["size", s.source, "-o", str(out), "--fastest", "none", *args])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and message in err and "Traceback" not in err
    assert not out.exists() or not any(out.iterdir())


def test_cli_size_output_is_checked_first(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    s = one_link_scenario(tmp_path, HOLD)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code = main(["size", s.source, "-o", str(blocker)])
    err = capsys.readouterr().err
    assert code == 2 and "is a file, not a directory" in err


def test_cli_size_no_rotor_rating(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The paper's figure-eight: its root yaw joint needs twice its rated torque whatever the
    thrust, so the rotor answer says so (and the rest is still computed)."""
    text = (ROOT / "scenarios" / "fig8_figure_eight.yaml").read_text()
    scenario = tmp_path / "fig8.yaml"
    scenario.write_text(text.replace("rate_hz: 1000", "rate_hz: 100"))
    out = tmp_path / "out"
    code = main(["size", str(scenario), "-o", str(out), "--fastest", "none", "--format", "svg"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    line = " ".join(captured.out.split())
    assert "no rotor rating suffices, whatever the thrust" in line
    assert "joint1_yaw" in line.split("no rotor rating suffices")[1].split("trade-off")[0]
    data = json.loads((out / "size.json").read_text())
    assert data["rotors"]["common_scale"] is None
    assert "joint1_yaw" in data["rotors"]["unmeetable"]["joints"]
    assert data["rotors"]["unmeetable"]["ratio"] > 1.5
    assert data["fastest"] == [] and (out / "pareto.svg").is_file()


def test_cli_size_interrupted_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """SIGINT while sizing: exit 130, the one line, no size.json and no figure."""
    from dynarm_cli.design import report
    from dynarm_cli.interrupts import Interrupted

    def interrupted(*args: object, **kwargs: object) -> None:
        raise Interrupted(2)

    monkeypatch.setattr(report, "size_scenario", interrupted)
    s = one_link_scenario(tmp_path, HOLD)
    out = tmp_path / "out"
    code = main(["size", s.source, "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 130
    assert err.strip() == "dynarm: interrupted (SIGINT); nothing written"
    assert not out.exists() or not any(out.iterdir())


def test_write_size_outputs_rejects_unknown_formats(tmp_path: Path) -> None:
    from dynarm_cli.design.report import write_size_outputs

    with pytest.raises(ValueError, match="unknown figure format 'gif'"):
        write_size_outputs(None, tmp_path, ("png", "gif"))  # type: ignore[arg-type]
    assert list(tmp_path.iterdir()) == []
