"""Robot-log ingestion on synthetic authors'-format bags with known values.

The bags are written with rosbags' writers (ROS 1 Noetic, ROS 2 Humble with sqlite3 and MCAP
storage) and carry exactly the topics and quirks of the authors' system: 50 Hz joint_states,
500 Hz control topics, q̈ in the effort field, headerless Vector3 targets, a custom
spinal/FourAxisCommand, and round-robin rotor_wrench messages demultiplexed by frame_id.
"""

from __future__ import annotations

import math
import sqlite3
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from dynarm_cli.ingest.convert import writer_store
from dynarm_cli.metrics.analysis import analyze
from dynarm_cli.metrics.ee import ee_actual
from dynarm_cli.metrics.summary import RunSummary
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.runs.load import load_dataset

T0 = 1_700_000_000 * 10**9  # bag clock of t = 0 [ns]
NS = 10**9
CTRL_HZ = 500.0
JS_HZ = 50.0
DURATION = 1.0
LATENCY_NS = 700_000  # receive time − header stamp [ns]
NS_NAME = "/dynarm"
ROTORS = ("thrust1", "thrust2", "thrust3")
THRUST_MAX = 38.0
OVER_RATED = ("joint1_pitch", 0.2, 0.4, 30.0)  # ID τ = 30 N·m (rated 20) on [0.2, 0.4) s
SATURATED = ("joint2_pitch", 0.5, 0.6, 56.0)  # measured effort at the 56 N·m peak on [0.5, 0.6]
CLAMPED = ("thrust2", 0.3, 0.5, 45.0)  # requested 45 N > 38 N max on [0.3, 0.5) s


# -- known signals --------------------------------------------------------------------------------


def joint_names(robot: RobotModel) -> tuple[str, ...]:
    return robot.joint_names


def q_des(t: float, j: int) -> float:
    """Commanded joint angle [rad]."""
    return 0.3 * math.sin(math.pi * t + 0.4 * j)


def qd_des(t: float, j: int) -> float:
    return 0.3 * math.pi * math.cos(math.pi * t + 0.4 * j)


def qdd_des(t: float, j: int) -> float:
    return -0.3 * math.pi**2 * math.sin(math.pi * t + 0.4 * j)


def meas_offset(j: int) -> float:
    """Constant measured − commanded angle of joint j [rad]."""
    return 0.002 * (j + 1)


def tau_id(t: float, j: int, name: str) -> float:
    joint, start, stop, value = OVER_RATED
    if name == joint and start <= t < stop:
        return value
    return 2.0 * math.sin(2.0 * t + j) + 0.1 * j


def tau_meas(t: float, j: int, name: str) -> float:
    joint, start, stop, value = SATURATED
    if name == joint and start - 1e-9 <= t <= stop + 1e-9:
        return value
    return 1.0 + 0.05 * j


def thrust_req(t: float, r: int) -> float:
    rotor, start, stop, value = CLAMPED
    if ROTORS[r] == rotor and start <= t < stop:
        return value
    return 10.0 + 2.0 * r + 3.0 * math.sin(3.0 * t + r)


def solve_us(k: int) -> float:
    """ID solve time of control step k [µs]."""
    return 40.0 + 10.0 * (k % 7) + (150.0 if k == 123 else 0.0)


def ee_target(t: float) -> tuple[float, float, float]:
    """Linear in t, so interpolation of the receive-time samples is exact [m]."""
    return (1.5, 0.01 * t, -0.5 + 1.3 * t)


EE_VEL_TARGET = (0.0, 0.01, 1.3)


# -- bag writing ----------------------------------------------------------------------------------


@dataclass
class BagSpec:
    """What a synthetic bag holds."""

    robot_names: tuple[str, ...]
    skeleton: tuple[str, ...]
    gimbals: tuple[str, ...]
    namespace: str = NS_NAME
    start: float = 0.0
    stop: float = DURATION + 1e-9
    ground_truth: Callable[[float], tuple[np.ndarray, np.ndarray]] | None = None
    topics: frozenset[str] | None = None  # only these relative topics (None: all)


def _messages(
    store: Any, ros1: bool, spec: BagSpec
) -> tuple[dict[str, str], list[tuple[int, str, Any]]]:
    """Topic → type and (receive time, topic, message) of the synthetic run."""
    T = store.types
    seq = [0]

    def header(t_ns: int, frame: str = "") -> Any:
        stamp = T["builtin_interfaces/msg/Time"](sec=t_ns // NS, nanosec=t_ns % NS)
        if ros1:
            seq[0] += 1
            return T["std_msgs/msg/Header"](seq=seq[0], stamp=stamp, frame_id=frame)
        return T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)

    def js(t_ns: int, names: tuple[str, ...], pos: Any = (), vel: Any = (), eff: Any = ()) -> Any:
        return T["sensor_msgs/msg/JointState"](
            header=header(t_ns),
            name=list(names),
            position=np.asarray(pos, dtype=np.float64),
            velocity=np.asarray(vel, dtype=np.float64),
            effort=np.asarray(eff, dtype=np.float64),
        )

    def v3(x: float, y: float, z: float) -> Any:
        return T["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)

    names = spec.robot_names
    idx = {n: i for i, n in enumerate(names)}
    jsn = "sensor_msgs/msg/JointState"
    types = {
        "joint_states": jsn,
        "joints_ctrl": jsn,
        "gimbals_ctrl": jsn,
        "debug/id_debug/torque": jsn,
        "debug/id_debug/velocity": jsn,
        "debug/id_debug/acceleration": jsn,
        "debug/id_debug/tau_by_thrust": jsn,
        "debug/id_debug/rnea_solution": jsn,
        "debug/id_debug/solve_time": "std_msgs/msg/Float32",
        "debug/target_ee_pos": "geometry_msgs/msg/Vector3",
        "debug/target_ee_vel": "geometry_msgs/msg/Vector3",
        "four_axes/command": "spinal/msg/FourAxisCommand",
        "rotor_wrench": "geometry_msgs/msg/WrenchStamped",
        "is_transforming": "std_msgs/msg/Bool",
    }
    if spec.ground_truth is not None:
        types["ee/ground_truth"] = "nav_msgs/msg/Odometry"
    if spec.topics is not None:
        types = {k: v for k, v in types.items() if k in spec.topics}
    out: list[tuple[int, str, Any]] = []

    def put(rel: str, stamp_ns: int, msg: Any) -> None:
        if rel in types:
            out.append((stamp_ns + LATENCY_NS, f"{spec.namespace}/{rel}", msg))

    n_ctrl = round(DURATION * CTRL_HZ) + 1
    every_js = round(CTRL_HZ / JS_HZ)
    for k in range(n_ctrl):
        t = k / CTRL_HZ
        if not spec.start <= t < spec.stop:
            continue
        tn = T0 + round(t * NS)
        qd_all = [q_des(t, j) for j in range(len(names))]
        qdot = [qd_des(t, j) for j in range(len(names))]
        taus = [tau_id(t, j, n) for j, n in enumerate(names)]
        sk = [idx[n] for n in spec.skeleton]
        gi = [idx[n] for n in spec.gimbals]
        if k % every_js == 0:
            put(
                "joint_states",
                tn,
                js(
                    tn,
                    names,
                    [qd_all[j] + meas_offset(j) for j in range(len(names))],
                    [qdot[j] for j in range(len(names))],
                    [tau_meas(t, j, n) for j, n in enumerate(names)],
                ),
            )
        put(
            "joints_ctrl",
            tn,
            js(
                tn,
                spec.skeleton,
                [qd_all[j] for j in sk],
                [qdot[j] for j in sk],
                [taus[j] for j in sk],
            ),
        )
        put(
            "gimbals_ctrl",
            tn,
            js(
                tn,
                spec.gimbals,
                [qd_all[j] for j in gi],
                [qdot[j] for j in gi],
                [taus[j] for j in gi],
            ),
        )
        put("debug/id_debug/torque", tn, js(tn, names, pos=qd_all, eff=taus))
        put("debug/id_debug/velocity", tn, js(tn, names, vel=qdot))
        put(
            "debug/id_debug/acceleration",
            tn,
            js(tn, names, eff=[qdd_des(t, j) for j in range(len(names))]),
        )
        put(
            "debug/id_debug/tau_by_thrust",
            tn,
            js(tn, names, eff=[0.5 * j for j in range(len(names))]),
        )
        put(
            "debug/id_debug/rnea_solution",
            tn,
            js(tn, names, eff=[0.5 * j + taus[j] for j in range(len(names))]),
        )
        put("debug/id_debug/solve_time", tn, T["std_msgs/msg/Float32"](data=solve_us(k)))
        put("debug/target_ee_pos", tn, v3(*ee_target(t)))
        put("debug/target_ee_vel", tn, v3(*EE_VEL_TARGET))
        req = [thrust_req(t, r) for r in range(len(ROTORS))]
        put(
            "four_axes/command",
            tn,
            T["spinal/msg/FourAxisCommand"](
                angles=np.zeros(3, dtype=np.float32),
                base_thrust=np.clip(np.array(req, dtype=np.float32), 0.0, THRUST_MAX),
            ),
        )
        r = k % len(ROTORS)
        wrench = T["geometry_msgs/msg/Wrench"](force=v3(0.0, 0.0, req[r]), torque=v3(0.0, 0.0, 0.0))
        put(
            "rotor_wrench",
            tn,
            T["geometry_msgs/msg/WrenchStamped"](
                header=header(tn, f"dynarm/{ROTORS[r]}"), wrench=wrench
            ),
        )
        if k % 50 == 0:
            put("is_transforming", tn, T["std_msgs/msg/Bool"](data=t < 0.5))
        if spec.ground_truth is not None:
            pos, vel = spec.ground_truth(t)
            pose = T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=pos[0], y=pos[1], z=pos[2]),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
            )
            twist = T["geometry_msgs/msg/Twist"](linear=v3(*vel), angular=v3(0.0, 0.0, 0.0))
            put(
                "ee/ground_truth",
                tn,
                T["nav_msgs/msg/Odometry"](
                    header=header(tn, "world"),
                    child_frame_id="ee",
                    pose=T["geometry_msgs/msg/PoseWithCovariance"](
                        pose=pose, covariance=np.zeros(36)
                    ),
                    twist=T["geometry_msgs/msg/TwistWithCovariance"](
                        twist=twist, covariance=np.zeros(36)
                    ),
                ),
            )
    out.sort(key=lambda m: m[0])
    return {f"{spec.namespace}/{k}": v for k, v in types.items()}, out


def write_bag(
    path: Path,
    spec: BagSpec,
    ros_version: int,
    storage: str = "sqlite3",
    strip_definitions: bool = False,
    extra: Callable[[Any, Any, Any], None] | None = None,
) -> Path:
    """Write the synthetic run with rosbags' writers; ``extra(writer, store, serialize)`` may
    add connections and messages."""
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as Writer2

    store = writer_store(ros_version)
    types, stream = _messages(store, ros_version == 1, spec)
    if ros_version == 1:
        ser = store.serialize_ros1
        with Writer1(path) as w1:
            c1 = {t: w1.add_connection(t, typ, typestore=store) for t, typ in types.items()}
            for ts, topic, msg in stream:
                w1.write(c1[topic], ts, ser(msg, types[topic]))
            if extra is not None:
                extra(w1, store, ser)
        return path
    ser = store.serialize_cdr
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer2(path, version=9, storage_plugin=plugin) as w2:
        c2 = {t: w2.add_connection(t, typ, typestore=store) for t, typ in types.items()}
        for ts, topic, msg in stream:
            w2.write(c2[topic], ts, ser(msg, types[topic]))
        if extra is not None:
            extra(w2, store, ser)
    if strip_definitions:
        for db in path.glob("*.db3"):
            con = sqlite3.connect(db)
            con.execute("DELETE FROM message_definitions")
            con.commit()
            con.close()
    return path


def spec_for(robot: RobotModel, **kw: Any) -> BagSpec:
    return BagSpec(
        robot_names=robot.joint_names,
        skeleton=robot.skeleton_joints,
        gimbals=robot.vectoring_joints,
        **kw,
    )


# -- fixtures -------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory, dynarm3: RobotModel) -> dict[str, Path]:
    """The same synthetic run as ROS 1, ROS 2 sqlite3 (no definitions) and ROS 2 MCAP."""
    root = tmp_path_factory.mktemp("bags")
    spec = spec_for(dynarm3)
    return {
        "ros1": write_bag(root / "run.bag", spec, 1),
        "ros2_sqlite3": write_bag(root / "run_sqlite", spec, 2, strip_definitions=True),
        "ros2_mcap": write_bag(root / "run_mcap", spec, 2, storage="mcap"),
    }


@pytest.fixture(scope="module")
def datasets(bags: dict[str, Path]) -> dict[str, Any]:
    return {name: load_dataset([path]) for name, path in bags.items()}


@pytest.fixture(scope="module")
def result(datasets: dict[str, Any], dynarm3: RobotModel) -> RunSummary:
    return analyze(datasets["ros1"], dynarm3, id_check=False)


GRID_T = np.arange(round(DURATION * CTRL_HZ) + 1) / CTRL_HZ


# -- tests ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["ros1", "ros2_sqlite3", "ros2_mcap"])
def test_grid_and_alignment(datasets: dict[str, Any], kind: str, dynarm3: RobotModel) -> None:
    ds = datasets[kind]
    # Grid: the stamps of debug/id_debug/torque (header stamps, not the later receive times).
    assert ds.n_steps == GRID_T.size
    np.testing.assert_allclose(ds.t, GRID_T, atol=1e-12)
    assert ds.t0_ns == T0
    assert "id_debug/torque" in ds.grid
    assert ds.topics["/dynarm/joint_states"].time_source == "header"
    assert ds.topics["/dynarm/debug/target_ee_pos"].time_source == "receive"
    assert ds.alignment["linear"].startswith("linear interpolation")
    assert "zero-order hold" in ds.alignment["hold"]
    names = dynarm3.joint_names
    # 500 Hz quantities are exact on the grid; q̈ came from the effort field.
    qdd = ds.get("qdd", names)
    expect = np.array([[qdd_des(t, j) for j in range(len(names))] for t in GRID_T])
    np.testing.assert_allclose(qdd, expect, rtol=0, atol=1e-12)
    q_des_all = ds.get("q_des", names)  # skeleton from joints_ctrl + gimbals from gimbals_ctrl
    np.testing.assert_allclose(
        q_des_all, [[q_des(t, j) for j in range(len(names))] for t in GRID_T], atol=1e-12
    )
    assert set(ds.quantities["q_des"].topics) == {"/dynarm/joints_ctrl", "/dynarm/gimbals_ctrl"}
    # 50 Hz joint_states: exact at its own stamps, linear in between (error ≤ a ω² h² / 8).
    q_meas = ds.get("q_meas", names)
    truth = np.array([[q_des(t, j) + meas_offset(j) for j in range(len(names))] for t in GRID_T])
    at_js = np.arange(0, GRID_T.size, round(CTRL_HZ / JS_HZ))
    np.testing.assert_allclose(q_meas[at_js], truth[at_js], atol=1e-12)
    assert np.nanmax(np.abs(q_meas - truth)) < 0.3 * math.pi**2 * (1 / JS_HZ) ** 2 / 8 + 1e-9
    assert np.nanmax(np.abs(q_meas - truth)) > 1e-6  # really interpolated, not copied
    # Headerless Vector3: receive time = stamp + latency, so the values lag by the latency.
    target = ds.get("ee_pos_target")
    lag = LATENCY_NS / NS
    ok = lag <= GRID_T
    np.testing.assert_allclose(target[ok, 2], -0.5 + 1.3 * (GRID_T[ok] - lag), atol=1e-9)


def test_rotor_wrench_demultiplexed(datasets: dict[str, Any]) -> None:
    ds = datasets["ros1"]
    assert ds.rotor_names == ROTORS
    assert ds.topics["/dynarm/rotor_wrench"].time_source == "header"
    for r, rotor in enumerate(ROTORS):
        raw = ds.raw[f"thrust_requested.{rotor}"]
        # Round robin: each rotor has every third control step.
        assert raw.size == len(range(r, GRID_T.size, 3))
        times = (raw.t_ns - T0) / NS
        np.testing.assert_allclose(times, GRID_T[r::3], atol=1e-12)
        np.testing.assert_allclose(raw.values, [thrust_req(t, r) for t in GRID_T[r::3]], atol=1e-12)
        # Zero-order hold between its own samples; the edge before the first one holds it too.
        held = ds.get("thrust_requested", [rotor])[:, 0]
        latest = np.maximum((np.arange(GRID_T.size) - r) // 3, 0)
        np.testing.assert_array_equal(held, raw.values[latest])


def test_ros1_and_ros2_give_the_same_dataset(datasets: dict[str, Any]) -> None:
    ref = datasets["ros1"]
    for kind in ("ros2_sqlite3", "ros2_mcap"):
        ds = datasets[kind]
        assert ds.columns() == ref.columns()
        np.testing.assert_array_equal(ds.matrix(), ref.matrix())
    # The sqlite3 bag stores no definitions: FourAxisCommand came from dynarm's shipped .msg.
    src = datasets["ros2_sqlite3"].topics["/dynarm/four_axes/command"].type_source
    assert src.endswith("spinal/msg/FourAxisCommand.msg")
    assert datasets["ros2_sqlite3"].topics["/dynarm/joint_states"].type_source == "store"
    assert datasets["ros1"].topics["/dynarm/four_axes/command"].type_source == "bag"
    assert datasets["ros2_mcap"].topics["/dynarm/four_axes/command"].type_source == "bag"


def test_solve_time_stats_in_microseconds(datasets: dict[str, Any], result: RunSummary) -> None:
    us = np.array([solve_us(k) for k in range(GRID_T.size)], dtype=np.float32).astype(np.float64)
    st = result.analysis.solve_time_us
    assert st.count == GRID_T.size
    assert st.median == pytest.approx(np.median(us), rel=1e-9)
    assert st.p95 == pytest.approx(np.percentile(us, 95), rel=1e-9)
    assert st.max == pytest.approx(230.0, rel=1e-9)  # step 123: 40 + 10·(123 mod 7) + 150
    assert st.mean == pytest.approx(np.mean(us), rel=1e-9)
    # Seconds in the dataset.
    assert np.nanmax(datasets["ros1"].get("solve_time")) == pytest.approx(230e-6, rel=1e-9)


def test_torque_usage_and_saturation(result: RunSummary) -> None:
    joint, start, stop, _ = OVER_RATED
    usage = result.analysis.joints[joint].torques["tau"]
    assert usage.peak_abs == pytest.approx(30.0)
    assert usage.ratio_to_rated == pytest.approx(30.0 / 20.0)
    assert usage.ratio_to_peak == pytest.approx(30.0 / 60.0)
    assert usage.time_over_rated == pytest.approx(stop - start, abs=1e-9)
    assert usage.time_saturated == 0.0
    other = result.analysis.joints["joint1_yaw"].torques["tau"]
    assert other.time_over_rated == 0.0
    # Measured effort at the 56 N·m peak on [0.5, 0.6] (50 Hz samples, linear in between).
    joint, start, stop, _ = SATURATED
    meas = result.analysis.joints[joint].torques["tau_meas"]
    assert meas.time_saturated == pytest.approx(stop - start, abs=2.5 / CTRL_HZ)
    assert meas.ratio_to_peak == pytest.approx(1.0)
    # Gimbal joints (rated 1.4 N·m) are over rated whenever |2 sin(2t + j) + 0.1 j| > 1.4.
    gimbal = result.analysis.joints["gimbal1_roll"].torques["tau"]
    j = 2
    over = [abs(tau_id(t, j, "gimbal1_roll")) > 1.4 for t in GRID_T]
    assert gimbal.time_over_rated == pytest.approx(sum(over) / CTRL_HZ, abs=1.5 / CTRL_HZ)


def test_clamped_vs_requested_thrust(result: RunSummary) -> None:
    rotor, start, stop, value = CLAMPED
    entry = result.analysis.rotors[rotor]
    req = entry.requested
    assert req.max == pytest.approx(value)
    assert req.max_excess == pytest.approx(value - THRUST_MAX)
    n_clamped = sum(1 for t in GRID_T[1::3] if start <= t < stop)
    assert req.samples_clamped == n_clamped
    assert req.time_clamped == pytest.approx(stop - start, abs=3 / CTRL_HZ)
    # The command is the clamped request (float32 on the wire).
    assert entry.command_vs_clamped_request.max < 1e-5
    assert entry.thrust.max == pytest.approx(THRUST_MAX)
    assert entry.thrust.time_at_max == pytest.approx(stop - start, abs=1e-9)
    for other in ("thrust1", "thrust3"):
        assert result.analysis.rotors[other].requested.samples_clamped == 0
    assert result.analysis.rotor_totals.time_saturated == pytest.approx(stop - start, abs=1e-9)


def test_joint_tracking_errors(result: RunSummary, dynarm3: RobotModel) -> None:
    interp = 0.3 * math.pi**2 * (1 / JS_HZ) ** 2 / 8
    for j, name in enumerate(dynarm3.joint_names):
        err = result.analysis.joints[name].q_error
        assert err.max == pytest.approx(meas_offset(j), abs=interp + 1e-9)
        assert err.rms == pytest.approx(meas_offset(j), abs=interp + 1e-9)
        assert result.analysis.joints[name].qd_error.max < 0.3 * math.pi**2 / JS_HZ
    assert result.analysis.joint_totals.skeleton_q_error_max == pytest.approx(
        max(meas_offset(dynarm3.index[n]) for n in dynarm3.skeleton_joints), abs=interp + 1e-9
    )


def _fk(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    return np.array(pin.updateFramePlacement(robot.model, data, robot.ee_frame_id).translation)


def test_ee_position_by_forward_kinematics(
    datasets: dict[str, Any], result: RunSummary, dynarm3: RobotModel
) -> None:
    ds = datasets["ros1"]
    pos, _vel, source, _ = ee_actual(ds, dynarm3)
    assert source == "fk" and result.analysis.ee.source == "fk"
    assert pos is not None
    n = len(dynarm3.joint_names)
    at_js = np.arange(0, GRID_T.size, round(CTRL_HZ / JS_HZ))
    for k in at_js[::7]:
        q = np.array([q_des(GRID_T[k], j) + meas_offset(j) for j in range(n)])
        np.testing.assert_allclose(pos[k], _fk(dynarm3, q), atol=1e-12)
    # ee error against the (lagged, headerless) target, from the analytic joint motion.
    lag = LATENCY_NS / NS
    expect = []
    for t in GRID_T[lag <= GRID_T]:
        q = np.array([q_des(t, j) + meas_offset(j) for j in range(n)])
        expect.append(np.linalg.norm(_fk(dynarm3, q) - np.array(ee_target(t - lag))))
    got = result.analysis.ee.pos_error.norm
    assert got.max == pytest.approx(max(expect), rel=2e-3)
    assert got.rms == pytest.approx(float(np.sqrt(np.mean(np.square(expect)))), rel=2e-3)


def test_ground_truth_wins_over_fk(tmp_path: Path, dynarm3: RobotModel) -> None:
    def gt(t: float) -> tuple[np.ndarray, np.ndarray]:
        return np.array(ee_target(t)) + np.array([0.01, 0.0, 0.0]), np.array(EE_VEL_TARGET)

    spec = spec_for(
        dynarm3,
        ground_truth=gt,
        topics=frozenset(
            {
                "joint_states",
                "debug/target_ee_pos",
                "debug/target_ee_vel",
                "ee/ground_truth",
                "debug/id_debug/torque",
            }
        ),
    )
    ds = load_dataset([write_bag(tmp_path / "gt.bag", spec, 1)])
    res = analyze(ds, dynarm3, id_check=False)
    assert res.analysis.ee.source == "ground_truth"
    # The target lags the ground truth by the latency (receive time): 1.3 m/s · 0.7 ms in z.
    dz = 1.3 * LATENCY_NS / NS
    assert res.analysis.ee.pos_error.x.max == pytest.approx(0.01, abs=1e-9)
    assert res.analysis.ee.pos_error.z.max == pytest.approx(dz, abs=1e-9)
    assert res.analysis.ee.fk_vs_ground_truth.max > 0.01  # FK of joint_states is elsewhere


def test_is_transforming_and_dynarm_summary(result: RunSummary) -> None:
    assert result.analysis.is_transforming.time == pytest.approx(0.5, abs=1.5 / CTRL_HZ)
    summary = result
    assert summary.tracking is not None
    assert summary.kind == "sim"
    assert summary.totals.steps == GRID_T.size
    assert summary.joints["joint1_pitch"].peak_abs_tau == pytest.approx(30.0)
    assert summary.totals.solve_time_us.max == pytest.approx(230.0, rel=1e-9)
    assert summary.tracking.ee_pos_error_max == pytest.approx(result.analysis.ee.pos_error.norm.max)
    assert [s.to_json() for s in result.analysis.skipped] == [
        {"what": "topic /dynarm/ee/ground_truth", "reason": "not in the bag"},
        {"what": "topic /tf", "reason": "not in the bag"},
        {"what": "topic /tf_static", "reason": "not in the bag"},
        {"what": "id_check", "reason": "not requested"},
        {"what": "log field ee_acc_target", "reason": "no data in the bag: NaN in the report"},
    ]


def test_id_check_flags_an_inconsistent_log(datasets: dict[str, Any], dynarm3: RobotModel) -> None:
    # The synthetic τ and λ are not what dynarm's QP gives for these targets.
    check = analyze(datasets["ros1"], dynarm3, id_max_steps=20).analysis.id_check
    assert check.steps_checked == 20
    assert check.inputs.q == "q_id" and check.inputs.qdd == "qdd"
    assert check.consistent is False
    assert check.tau_diff_max > 1.0


def test_split_bags_load_as_one_run(
    tmp_path: Path, datasets: dict[str, Any], dynarm3: RobotModel
) -> None:
    first = write_bag(tmp_path / "run_0.bag", spec_for(dynarm3, stop=0.5), 1)
    second = write_bag(tmp_path / "run_1.bag", spec_for(dynarm3, start=0.5), 1)
    split = load_dataset([first, second])
    ref = datasets["ros1"]
    assert split.files == (str(first), str(second))
    assert split.columns() == ref.columns()
    np.testing.assert_array_equal(split.matrix(), ref.matrix())
    # ROS 2: two bag directories of one run.
    a = write_bag(tmp_path / "r2_0", spec_for(dynarm3, stop=0.5), 2, storage="mcap")
    b = write_bag(tmp_path / "r2_1", spec_for(dynarm3, start=0.5), 2, storage="mcap")
    np.testing.assert_array_equal(load_dataset([b, a]).matrix(), ref.matrix())


def test_bare_mcap_file_and_user_rate(bags: dict[str, Path], datasets: dict[str, Any]) -> None:
    bare = next(bags["ros2_mcap"].glob("*.mcap"))
    ds = load_dataset([bare])
    np.testing.assert_array_equal(ds.matrix(), datasets["ros1"].matrix())
    slow = load_dataset([bags["ros1"]], rate_hz=100.0)
    assert slow.n_steps == 101
    assert "uniform 100 Hz" in slow.grid
    np.testing.assert_allclose(slow.t, np.arange(101) / 100.0, atol=1e-12)
    np.testing.assert_allclose(
        slow.get("qdd", ["joint1_yaw"])[:, 0], [qdd_des(t, 0) for t in slow.t], atol=1e-12
    )


def test_namespace_option(tmp_path: Path, dynarm3: RobotModel) -> None:
    path = write_bag(
        tmp_path / "other.bag",
        spec_for(
            dynarm3, namespace="/arm2", topics=frozenset({"joint_states", "debug/id_debug/torque"})
        ),
        1,
    )
    ds = load_dataset([path], namespace="arm2")
    assert "/arm2/joint_states" in ds.topics
    assert ds.has("q_meas") and ds.has("tau")
