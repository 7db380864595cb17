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
  initial_posture: {joint1_pitch: 0.9, joint2_pitch: -0.6, joint3_pitch: -0.3}
id:
  case: C
