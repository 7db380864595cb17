#!/usr/bin/env python3
"""Make dynarm's sample robot bag, ``dynarm_cli/data/samples/robot_run.bag``.

A short closed-loop run of the built-in robot dynarm3 recorded in the authors' ROS 1 topic layout
(the ``jsk_dynarm`` topic map), so ``dynarm info`` and ``dynarm analyze`` have a robot bag to read
on any machine. Made by dynarm itself, with the commands a user would type:

    dynarm simulate sample_run.yaml -o SIM          # DART, the paper's controller, 500 Hz
    dynarm export SIM/sim.mcap --format rosbag1 --compression bz2 -o robot_run.bag

The run is the Fig. 5/6 task's first part: the end effector swings from [1.5, 0, -0.5] m up to
[1.5, 0, 0] m in 0.6 s (Table III case C weights), logged at 500 Hz instead of the paper's 1 kHz and
stored with bz2 chunks (as ``rosbag record --bz2``), about 0.4 MB. Deterministic but for one
topic: no clock and no randomness enter the run, so every message is the same each time except
``debug/id_debug/solve_time``, the ID solve times measured on the machine that ran it
(``tests/test_sample_bag.py`` checks that a fresh bag analyses to the shipped one's metrics).

Usage: ``python scripts/make_sample_bag.py [-o PATH]`` (default: the shipped sample's path).
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
from pathlib import Path

#: The sample run's scenario (keys: docs/scenario.md).
SAMPLE_SCENARIO = """\
# dynarm's sample robot run (scripts/make_sample_bag.py): the Fig. 5/6 task's first part in DART.
name: robot_run
robot: dynarm3
rate_hz: 500              # control and log rate [Hz] (the paper: 1000)
task:
  type: min_jerk
  start: [1.5, 0.0, -0.5]   # [m]
  goal: [1.5, 0.0, 0.0]     # [m]
  duration: 0.6             # [s]
planner:
  kp: 100.0
  kd: 20.0
  initial_posture: {joint1_pitch: 1.19, joint2_pitch: -1.19, joint3_pitch: 0.0}
  acceleration: pinv
  vectoring: vertical
id:
  form: reduced
  solver: daqp
  case: C
  torque_limits: peak
  on_infeasible: stop
sim:
  controller: integrated
  step_hz: 1000
  joint_pd: {kp: 100.0, kd: 3.0}
  gimbal_pd: {kp: 5.0, kd: 0.1}
  gimbal_feedforward: false
  actuator_limits: peak
"""


def default_sample_path() -> Path:
    """Where the package ships the sample bag."""
    from dynarm_cli.resources import samples_dir

    return samples_dir() / "robot_run.bag"


def make_sample_bag(out: Path) -> Path:
    """Simulate the sample run and write its bag to ``out`` (replaced whole, never half-written)."""
    from dynarm_cli.cli.main import main

    out = Path(out)
    with tempfile.TemporaryDirectory(prefix="dynarm-sample-") as tmp_name:
        tmp = Path(tmp_name)
        scenario = tmp / "robot_run.yaml"
        scenario.write_text(SAMPLE_SCENARIO, encoding="utf-8")
        sim_dir = tmp / "sim"
        if main(["simulate", str(scenario), "-o", str(sim_dir)]) != 0:
            raise SystemExit("make_sample_bag: the sample simulation failed")
        bag = tmp / "robot_run.bag"
        code = main(
            [
                "export",
                str(sim_dir / "sim.mcap"),
                "--format",
                "rosbag1",
                "--compression",
                "bz2",
                "-o",
                str(bag),
            ]
        )
        if code != 0:
            raise SystemExit("make_sample_bag: the bag export failed")
        out.parent.mkdir(parents=True, exist_ok=True)
        staged = out.with_name(f".{out.name}.{os.getpid()}.tmp")
        shutil.copyfile(bag, staged)
        os.replace(staged, out)
    return out


def _main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--out", type=Path, default=None, help="bag path to write")
    args = parser.parse_args(argv)
    out = make_sample_bag(args.out if args.out is not None else default_sample_path())
    print(f"sample bag: {out} ({out.stat().st_size / 1e6:.2f} MB)")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    sys.exit(_main())
