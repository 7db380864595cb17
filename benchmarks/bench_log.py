"""Log-writer benchmark: µs per control step of :class:`McapLogWriter`, with and without the
robot-drawing channels (``/tf``, thrust markers) at several ``log.tf_rate_hz``.

Run: ``python benchmarks/bench_log.py [--steps N] [--repeat R]``. Writes ``N`` steps of a
simulation-shaped record of dynarm3 (every optional channel) at 1 kHz to a temporary file and
prints the fastest of ``R`` interleaved runs of each case (wall time per step), and the extra
cost of the scene channels over the log without them.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dynarm_cli.log import McapLogWriter  # noqa: E402
from dynarm_cli.log.records import LogMeta, StepRecord  # noqa: E402
from dynarm_cli.model.robot import RobotModel  # noqa: E402
from dynarm_cli.model.tf_tree import robot_scene  # noqa: E402


def _records(robot: RobotModel, n: int) -> tuple[LogMeta, list[StepRecord]]:
    rng = np.random.default_rng(0)
    nq, nr = robot.nq, robot.nr
    meta = LogMeta(
        kind="sim",
        robot_name=robot.name,
        joint_names=robot.joint_names,
        skeleton_joints=robot.skeleton_joints,
        vectoring_joints=robot.vectoring_joints,
        rotor_names=robot.rotor_names,
        torque_min=-robot.torque_peak,
        torque_max=robot.torque_peak,
        torque_rated=robot.torque_rated,
        torque_peak=robot.torque_peak,
        velocity_max=robot.velocity_max,
        thrust_min=robot.thrust_min,
        thrust_max=robot.thrust_max,
        rate_hz=1000.0,
        scenario_name="bench",
        scenario_yaml="name: bench\n",
        scenario_hash="sha256:0",
    )

    def j() -> np.ndarray:
        return rng.standard_normal(nq)

    def r() -> np.ndarray:
        return rng.uniform(0.0, 30.0, nr)

    def x() -> np.ndarray:
        return rng.standard_normal(3)

    records = [
        StepRecord(
            t=k / 1000.0,
            q=j(),
            qd=j(),
            qdd=j(),
            q_des=j(),
            qd_des=j(),
            tau=j(),
            tau_by_thrust=j(),
            rnea=j(),
            thrust=r(),
            ee_pos=x(),
            ee_vel=x(),
            ee_pos_target=x(),
            ee_vel_target=x(),
            ee_acc_target=x(),
            q_meas=j(),
            qd_meas=j(),
            q_true=j(),
            qd_true=j(),
            ee_pos_meas=x(),
            ee_vel_meas=x(),
            tau_cmd=j(),
            thrust_cmd=r(),
            tau_applied=j(),
            thrust_applied=r(),
            status="optimal",
            solve_time=1e-6,
            residual=0.0,
            active_limits=(),
            flagged=False,
        )
        for k in range(n)
    ]
    return meta, records


def _per_step_us(
    meta: LogMeta, records: list[StepRecord], robot: RobotModel | None, tf_rate_hz: float
) -> float:
    scene = robot_scene(robot) if robot is not None else None
    with (
        tempfile.TemporaryDirectory() as tmp,
        McapLogWriter(Path(tmp) / "b.mcap", meta, scene=scene, tf_rate_hz=tf_rate_hz) as log,
    ):
        t0 = time.perf_counter()
        for rec in records:
            log.write_step(rec)
        elapsed = time.perf_counter() - t0
    return elapsed / len(records) * 1e6


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    robot = RobotModel.from_file(ROOT / "robots" / "dynarm3" / "robot.yaml")
    meta, records = _records(robot, args.steps)
    cases: list[tuple[str, RobotModel | None, float]] = [
        ("no scene channels", None, 0.0),
        ("scene, tf 0 Hz (static only)", robot, 0.0),
        ("scene, tf 100 Hz (default)", robot, 100.0),
        ("scene, tf 1000 Hz (every step)", robot, 1000.0),
    ]
    _per_step_us(meta, records[:200], robot, 1000.0)  # warm-up
    # the cases interleaved, the fastest of R runs each: load spikes of a shared machine hit
    # every case alike and the minimum is the least disturbed run
    best = {label: float("inf") for label, _, _ in cases}
    for _ in range(args.repeat):
        for label, rob, rate in cases:
            best[label] = min(best[label], _per_step_us(meta, records, rob, rate))
    base = best[cases[0][0]]
    for label, _, _ in cases:
        us = best[label]
        print(f"{label:34s} {us:7.2f} µs/step  ({us - base:+6.2f} µs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
