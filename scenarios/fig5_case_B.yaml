# Paper Fig. 5/6 (Sugihara & Okada, SII 2026, Sec. V-B): the end effector swings up from
# [1.5, 0, -0.5] m to [1.5, 0, 0.8] m along a minimum-jerk trajectory in 1.0 s.
# Table III case B: W1 = 1.0 E, W2 = 1.0 E.
name: fig5_case_B
robot: dynarm3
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
  case: B
  torque_limits: peak
  on_infeasible: stop
sim:
  controller: integrated    # integrated | separated | quasi_static (Table I baselines)
  step_hz: 1000             # DART step [Hz]
  joint_pd: {kp: 100.0, kd: 3.0}     # Sec. IV-B joint torque PD [N m/rad], [N m s/rad]
  gimbal_pd: {kp: 5.0, kd: 0.1}      # thrust-vectoring servos, PD only as in the paper
  gimbal_feedforward: false
  actuator_limits: peak
