# dynarm's own CI gate (docs/sweeps.md, "Gates in CI"; docs/ci/ has GitHub and GitLab jobs):
# the paper's Fig. 5/6 swing-up, closed loop in DART at 500 Hz, for Table III cases B and C
# and two motion times (4 points, about 1 s each). It fails (exit code 1) when tracking, limits
# or speed get worse than the bounds below, or (with --baseline) when any metric moves:
#   dynarm sweep scenarios/sweeps/ci_gate.yaml -o out/ci_gate --workers 2 \
#     --junit out/ci_gate/junit.xml --summary-md out/ci_gate/summary.md \
#     --baseline tests/data/gate/ci_gate_baseline     # (the baseline: in the dynarm repository)
name: ci_gate
base: ../fig5_case_C.yaml
mode: simulate
set:
  rate_hz: 500
  sim.step_hz: 500
axes:
  id.case: {grid: [B, C]}
  task.duration: [0.8, 1.0]        # [s]
expect:
  # tracking of the true state (nominal: at most 1.5 mm, 0.0016 rad)
  tracking.ee_pos_error_max: {max: 0.0025}         # [m]
  tracking.skeleton_q_error_max: {max: 0.0025}     # [rad]
  # limits: no thrust at its maximum, no saturated command, no joint over its peak torque
  rotors.*.steps_at_max: {max: 0}
  derived.max_thrust: {max: 36.0}                  # [N], of thrust_max 38 N
  saturation.torque.applied: {max: 0}
  saturation.thrust.applied: {max: 0}
  joints.*.steps_over_peak: {max: 0}
  # the inverse dynamics: exact, never relaxed (least-violation steps)
  totals.max_residual: {max: 1.0e-6}               # [N·m]
  totals.flagged_steps: {max: 0}
  # speed: the median ID solve time (nominal: 2-3 µs). Its median, not timing.real_time_factor:
  # a process without numba's compiled kernels cached compiles them during its first steps.
  totals.solve_time_us.median: {max: 100.0}        # [µs]
baseline:
  # a baseline is exact on one machine (the same sweep twice gives bit-identical metrics);
  # these absorb another machine's BLAS, compiler and solver builds (docs/sweeps.md)
  rtol: 1.0e-6
  atol: 1.0e-9
