"""The caption of each figure kind: what its panels, lines and limits show (the paper's
figure captions, extended; :mod:`dynarm_cli.report.select` prefixes the title)."""

from __future__ import annotations

#: Caption of each figure kind: what its panels, lines and limits show.
CAPTIONS: dict[str, str] = {
    "fig5": (
        "(1) Robot snapshots along the planned trajectory, viewed across the arm (in the plane "
        "of the end effector's main motion and the arm's widest extent), early (light) to late "
        "(dark): links as lines between joint origins, "
        "joints as dots, each rotor as a bar across its thrust axis with an arrow proportional "
        "to its planned thrust λ; dashed: end-effector path. (2) End-effector position (left "
        "axis) and velocity (right axis) along the axis it moves most in: target (thick, pale) "
        "and planned (thin). (3) onwards: angle (left axis) and velocity (right axis) of each "
        "skeleton joint whose range exceeds 0.05 rad."
    ),
    "fig6": (
        "One row per weight case (Table III order, then by decreasing W2), labelled with its "
        "thrust weight W2. Left: planned thrust λ of every rotor, with the thrust limit "
        "(dashed). Middle: planned joint torque τ of the skeleton joints; each panel has its own "
        "scale, the peak and rated torque limits are drawn (dashed) where they fall within it "
        "and named in the panel otherwise. Right: moment of the thrust on each skeleton joint, "
        "Bλ. The thrust and Bλ columns share their scale."
    ),
    "fig7": (
        "Closed-loop simulation of the point-to-point task. (a) End-effector position along the "
        "axis it moves most in, target (dashed) and simulated (solid). (b) End-effector position "
        "error p − p_target per axis and its norm, in mm: what (a) cannot show. (c) Joint "
        "tracking error q − q_des of each skeleton joint."
    ),
    "fig8": (
        "Reference end-effector path of the task: (a) in 3D with equal axis scales, the robot "
        "base marked; (b) in the task's plane. Colour runs from start to end, arrows give the "
        "direction of travel, the circle marks the start."
    ),
    "fig9": (
        "Closed-loop simulation of the path task. (a) Target (pale band) and simulated (thin) "
        "end-effector path in the task's plane. (b) Joint torque applied to the skeleton joints "
        "with the peak and rated limits (dashed); the largest one-step torque jump is marked. "
        "(c) Skeleton joint velocity with the speed limits (dashed). (d) Thrust applied by each "
        "rotor with the thrust limit (dashed)."
    ),
    "baselines": (
        "The same task and weights simulated with each controller (paper Table I). (a) Norm of "
        "the end-effector position error, one line style per controller (controllers whose "
        "curves coincide are named in the legend). (b) Peak applied torque |τ| per skeleton "
        "joint and controller, with the rated and peak limits (dashed). (c) The largest applied "
        "rotor thrust at each instant, with the thrust limit (dashed)."
    ),
    "robot-tracking": (
        "Recorded robot run. (a) End effector: the target and the measured (ground truth, else "
        "forward kinematics of the measured joints) path in its plane for a closed path, else "
        "the position along the axis it moves most in. (b) End-effector position error per axis "
        "and its norm [mm]. (c) Joint angle error q_meas − q_des of each skeleton joint (a "
        "constant offset shows as a flat line). (d) Joint velocity error q̇_meas − q̇_des."
    ),
    "robot-actuators": (
        "Recorded robot run. (a) Joint torque of the skeleton joints: the measured effort "
        "(solid) and the ID's torque (thin, dashed), with the rated and peak limits (grey "
        "dashed where within the panel's scale, named above it otherwise). "
        "(b) Thrust of each rotor: the command after clamping (solid) and the request before "
        "(thin, dotted), with the thrust limits (dashed)."
    ),
    "robot-id-check": (
        "Recorded robot run: dynarm's inverse dynamics re-solved on the logged targets (q, q̇, "
        "q̈) and compared with the logged solution. (a) Logged τ minus recomputed τ per "
        "skeleton joint [N·m]. (b) Logged λ minus recomputed λ per rotor [N]. Differences are "
        "shown to 1e-4 of the tolerance (smaller ones as 0); the tolerance of the check is "
        "dashed; the text gives the ID settings it used."
    ),
    "robot-solve-time": (
        "Recorded robot run: wall time of the logged inverse-dynamics solves (raw samples, on "
        "the machine that ran the robot). (a) Distribution on a log scale, with the median and "
        "95th percentile (dashed). (b) Over time."
    ),
    "robot-topics": (
        "Recorded robot run: the bag's topics. (a) Interval from each message to the previous "
        "one of its topic, in the topic's median periods (1 = on time; the gap threshold "
        "dashed). (b) Coverage of each topic (bar) and its gaps: every interval longer than 1.5 "
        "median periods (a dropout) as a mark at its time, sized by its length; the right "
        "column gives each topic's median rate and gap count."
    ),
}
