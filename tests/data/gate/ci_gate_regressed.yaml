# The regressed twin of scenarios/sweeps/ci_gate.yaml: the same sweep (set, axes, expect,
# baseline) on fig5_regressed.yaml (a weaker joint PD, a lower thrust limit). It must fail the
# gate (exit code 1) naming the point, the metric, the bound and the value (tests/test_gate_cli.py).
name: ci_gate_regressed
base: fig5_regressed.yaml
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
