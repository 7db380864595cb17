"""The caption of each flight figure kind (``base: floating`` logs; docs/report.md, "Flight
figures"); :mod:`dynarm_cli.report.flight_select` prefixes the title."""

from __future__ import annotations

#: Caption of each flight figure kind: what its panels, lines and limits show.
FLIGHT_CAPTIONS: dict[str, str] = {
    "flight-motion": (
        "Floating base and end effector (plan: the planned state; simulation: the true DART "
        "state, solid, and the state the controller measured, dashed, equal without sensor "
        "noise). (a) Base position error p_base − p_target per world axis and its norm [mm]. "
        "(b) Base attitude error: the rotation vector of R_targetᵀ R_base per axis of the "
        "target frame and its angle [deg]. (c) End-effector position along the axis it moves "
        "most in (left axis) and velocity (right axis): target (thick, pale) and actual (thin). "
        "(d) End-effector position error p − p_target per axis and its norm [mm], the maximum "
        "marked."
    ),
    "flight-actuators": (
        "Thrust vectors, gimbals and joint torques. Left, one row per rotor: its thrust vector "
        "f in the world frame (x, y, z components) and its magnitude ‖f‖ (thick) against the "
        "thrust limit λ_max (dashed); plan: the ID's f_i, simulation: the thrust applied along "
        "the rotor's actual axis. Right: the rotor's gimbal angles (solid) against their "
        "commands (dashed; the direction of the desired f_i), with the largest lag "
        "|q − q_cmd| in the legend. Bottom: skeleton joint torque (simulation: applied) with "
        "the peak and rated limits, drawn where they fall within the panel's scale and named "
        "above it otherwise."
    ),
    "flight-compare": (
        "The same flight task simulated with the whole-body controller (the integrated flight "
        "inverse dynamics) and with the multirotor baseline (a rigid multirotor allocation "
        "each cycle, joints under separate servos), side by side; each row shares its scale. "
        "(a) End-effector error ‖p − p_target‖ [mm]. (b) Base position error ‖p_base − "
        "p_target‖ [mm]. (c) Base attitude error [deg]. (d) Thrust magnitude of every rotor "
        "against λ_max (dashed)."
    ),
}
