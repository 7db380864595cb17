# Flight (issue #15, docs/flight.md "The aerial swing"): dragon4 swings its end effector 0.50 m
# in the horizontal plane in 1.2 s (minimum jerk, peak 2.0 m/s²) while the base holds its pose.
# Horizontal: the links yaw, so no rotor has to lift more than in hover; the reaction of the
# swinging links on the base (< 8 N, < 4 N·m) is taken by vectoring the thrust (docs/flight.md).
name: flight_swing
robot: dragon4
base: floating
rate_hz: 1000
task:
  type: min_jerk
  start: [0.94103581, 1.18585401, 1.5]
  goal: [0.60, 0.82, 1.5]
  duration: 1.2
  hold_after: 0.3
planner:
  kp: 0.0
  kd: 0.0
  initial_posture: {joint2_yaw: 0.6, joint3_yaw: 0.6, joint4_yaw: 0.6}
id:
  case: C
  solver: clarabel
flight:
  controller: whole_body  # whole_body | multirotor (the baseline)
  base_position: [0.0, 0.0, 1.5]
  base_kp: 100.0           # base pose PD [1/s²]
  base_kd: 20.0            # [1/s]
sim:
  step_hz: 1000
  joint_pd: {kp: 100.0, kd: 10.0}   # the multirotor baseline's joint PD [N·m/rad, N·m·s/rad]
