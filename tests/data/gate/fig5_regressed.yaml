# scenarios/fig5_case_C.yaml deliberately made worse, for the regressed twin of the CI gate
# (tests/data/gate/ci_gate_regressed.yaml): a joint PD 5x weaker (kp 20, kd 0.6 instead of
# 100, 3) and rotors with a lower thrust limit (25 N instead of 38 N). Everything else is
# fig5_case_C (tests/test_gate_cli.py checks that).
name: fig5_regressed
robot: dynarm3_low_thrust.yaml
rate_hz: 1000
task:
  type: min_jerk
  start: [1.5, 0.0, -0.5]
  goal: [1.5, 0.0, 0.8]
  duration: 1.0
planner:
  kp: 100.0                 # eq. (7) acceleration PD [1/s^2] (closed loop only)
  kd: 20.0                  # [1/s]
  # IK seed at t = 0 (docs/model.md, "Initial posture"): link 1 hanging ~68 deg below the
  # horizontal, links 2-3 near horizontal. The swing-up from here saturates rotor 2 in case D.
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
  controller: integrated    # integrated | separated | quasi_static (Table I baselines)
  step_hz: 1000             # DART step [Hz]
  joint_pd: {kp: 20.0, kd: 0.6}      # weaker than Sec. IV-B (kp 100, kd 3) [N m/rad], [N m s/rad]
  gimbal_pd: {kp: 5.0, kd: 0.1}      # thrust-vectoring servos, PD only as in the paper
  gimbal_feedforward: false
  actuator_limits: peak
