# Embedded default scenario: the paper's Fig. 5/6 dynamic deformation (Sugihara & Okada, SII 2026,
# Sec. V-B): the end effector swings up from [1.5, 0, -0.5] m to [1.5, 0, 0.8] m along a
# minimum-jerk trajectory in 1.0 s, inverse dynamics with Table III case C weights.
# Parsed with base_dir = the repository root; `robot: dynarm3` is the builtin robots/dynarm3.
name: fig5_default
robot: dynarm3
rate_hz: 1000            # [Hz]
task:
  type: min_jerk
  start: [1.5, 0.0, -0.5]   # [m], world frame {W}
  goal: [1.5, 0.0, 0.8]     # [m]
  duration: 1.0             # [s]
  hold_after: 0.0           # [s]
planner:
  kp: 100.0                 # eq. (7) acceleration PD [1/s^2] (closed loop only)
  kd: 20.0                  # [1/s]
  initial_posture:          # IK seed at t = 0 [rad]; link 1 hanging, links 2-3 near horizontal
    joint1_pitch: 1.19
    joint2_pitch: -1.19
    joint3_pitch: 0.0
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
  joint_pd: {kp: 100.0, kd: 3.0}     # Sec. IV-B joint torque PD [N m/rad], [N m s/rad]
  gimbal_pd: {kp: 5.0, kd: 0.1}      # thrust-vectoring servos, PD only as in the paper
  gimbal_feedforward: false
  actuator_limits: peak
