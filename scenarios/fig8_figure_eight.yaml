# Paper Fig. 8/9 (Sec. V-C-2): a figure-eight of two circles (radius 0.4 m) in the yz plane,
# tangent at [1.5, 0, 0.15] m, at a constant 2.5 m/s with 0.5 s smooth speed ramps; case C weights.
name: fig8_figure_eight
robot: dynarm3
rate_hz: 1000
task:
  type: figure_eight
  center: [1.5, 0.0, 0.15]
  radius: 0.4
  speed: 2.5
  plane: yz
  laps: 1
  ramp_time: 0.5
planner:
  kp: 100.0                 # eq. (7) acceleration PD [1/s^2] (closed loop only)
  kd: 20.0                  # [1/s]
  initial_posture: {joint1_pitch: 0.9, joint2_pitch: -1.2, joint3_pitch: -0.3}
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
