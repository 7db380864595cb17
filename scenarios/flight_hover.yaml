# Flight (issue #15, docs/flight.md): dragon4 (4 links, 2-DoF-gimballed rotor per link, floating
# base) hovers 10 s in a deformed posture: the three link joints yawed 0.8 rad and joint3 pitched
# 0.3 rad, so the links stand at different heights and the thrust of each rotor differs.
name: flight_hover
robot: dragon4
base: floating
rate_hz: 1000
task:
  type: min_jerk          # the end effector holds its place (start = goal) for 10 s
  start: [0.44751659, 1.11198927, 1.25932266]
  goal: [0.44751659, 1.11198927, 1.25932266]
  duration: 0.1
  hold_after: 9.9
planner:
  kp: 0.0
  kd: 0.0
  initial_posture: {joint2_yaw: 0.8, joint3_yaw: 0.8, joint4_yaw: 0.8, joint3_pitch: 0.3}
id:
  case: C                 # W1 = E, W2 = 0.1 E (Table III)
  solver: clarabel        # the thrust-magnitude and gimbal cones as second-order cones
flight:
  controller: whole_body  # whole_body | multirotor (the baseline)
  base_position: [0.0, 0.0, 1.5]
sim:
  step_hz: 1000
