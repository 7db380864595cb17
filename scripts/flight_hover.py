#!/usr/bin/env python3
"""Hover dynarm3 with a floating base in DART and print its drift (issue #15, first closed loop).

The robot (7.46 kg on 3 × 38 N, thrust-to-weight 1.55) holds a deformed posture — joint1_pitch
0.2 rad, links 2 and 3 folded back by 2 rad of yaw, so its centre of mass lies between the rotors —
under :class:`dynarm_cli.control.flight_controller.FlightController` (desired thrust vectors steer
the gimbals; the wrench applied each cycle is the one the rotors' actual axes can produce).

Usage: ``python scripts/flight_hover.py [--duration 10] [--rate 1000] [--gimbal-offset 0]
[--naive]``. Prints one line: max base drift [mm], max attitude error [deg], final drift, peak
thrust, peak dynamics residual and the wall time.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np


def main() -> int:
    """Run the hover and print its numbers."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0, help="[s]")
    parser.add_argument("--rate", type=float, default=1000.0, help="control and DART rate [Hz]")
    parser.add_argument("--gimbal-offset", type=float, default=0.0, help="initial lag [rad]")
    parser.add_argument("--naive", action="store_true", help="ignore gimbal lag")
    args = parser.parse_args()
    from dynarm_cli.errors import DynarmError
    from dynarm_cli.model.robot import RobotModel
    from dynarm_cli.pipeline.flight_hover import simulate_hover
    from dynarm_cli.resources import builtin_robot_file

    robot_file = builtin_robot_file("dynarm3")
    if robot_file is None:
        print("flight_hover: the built-in robot dynarm3 is missing", file=sys.stderr)
        return 1
    robot = RobotModel.from_file(robot_file)
    posture = {"joint1_pitch": 0.2, "joint2_yaw": 2.0, "joint3_yaw": 2.0}
    start = time.perf_counter()
    try:
        out = simulate_hover(
            robot, posture, args.duration, args.rate, None, args.gimbal_offset, args.naive
        )
    except DynarmError as exc:
        print(f"flight_hover: {exc}", file=sys.stderr)
        return 1
    wall = time.perf_counter() - start
    print(
        f"hover {args.duration:g} s at {args.rate:g} Hz: max drift "
        f"{out.max_position_drift * 1e3:.3f} mm, max attitude "
        f"{np.degrees(out.max_attitude_error):.4f} deg, final drift "
        f"{np.linalg.norm(out.base_pos_error[-1]) * 1e3:.3f} mm, peak thrust "
        f"{out.thrust.max():.2f} N, peak residual {out.residual.max():.1e}, wall {wall:.1f} s "
        f"({args.duration / wall:.2f}x real time)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
