# Second robot (robots/dynarm4x2: four links, two roll-gimballed rotors per link, 8 rotors,
# 16 joints): a 0.9 m minimum-jerk swing-up in 1.2 s with case C weights.
name: dynarm4x2_swing
robot: dynarm4x2
rate_hz: 1000
task:
  type: min_jerk
  start: [1.3, 0.0, -0.4]
  goal: [1.3, 0.2, 0.5]
  duration: 1.2
planner:
  kp: 100.0                 # eq. (7) acceleration PD [1/s^2] (closed loop only)
  kd: 20.0                  # [1/s]
  initial_posture: {joint1_pitch: 0.9, joint2_pitch: -0.6, joint3_pitch: -0.3}
id:
  case: C
sim:
  controller: integrated    # integrated | separated | quasi_static (Table I baselines)
  step_hz: 1000             # DART step [Hz]
  joint_pd: {kp: 100.0, kd: 1.0}     # Sec. IV-B joint PD; kd 3 chatters on this lighter arm (docs/simulation.md)
  gimbal_pd: {kp: 5.0, kd: 0.1}      # thrust-vectoring servos, PD only as in the paper
  gimbal_feedforward: false
  actuator_limits: peak
