# A scenario on the robot template robots/my_robot (written by `dynarm init`): the paper's
# Fig. 5/6 task. The end effector swings up from [1.5, 0, -0.5] m to [1.5, 0, 0.8] m along a
# minimum-jerk trajectory in 1.0 s; Table III case C weights. Every key: docs/scenario.md.
#   dynarm plan my_robot_swing.yaml        -> out/my_robot_swing/plan/
#   dynarm simulate my_robot_swing.yaml    -> out/my_robot_swing/sim/
name: my_robot_swing
robot: robots/my_robot      # a robot folder (with robot.yaml) relative to this file, or a built-in name
rate_hz: 1000               # control rate [Hz]
task:
  type: min_jerk
  start: [1.5, 0.0, -0.5]   # [m], world frame (the root module's)
  goal: [1.5, 0.0, 0.8]     # [m]
  duration: 1.0             # [s]
planner:
  kp: 100.0                 # eq. (7) acceleration PD [1/s^2] (closed loop only)
  kd: 20.0                  # [1/s]
  initial_posture: {joint1_pitch: 1.19, joint2_pitch: -1.19, joint3_pitch: 0.0}   # IK seed [rad]
  acceleration: pinv
  vectoring: vertical
id:
  form: reduced
  solver: daqp              # any installed QP backend (`dynarm solvers`)
  case: C                   # Table III weight case (or weights: {torque: 1.0, thrust: 0.1})
  torque_limits: peak       # peak | rated limit set of the robot file
  on_infeasible: stop
sim:
  controller: integrated    # integrated | separated | quasi_static (Table I baselines)
  step_hz: 1000             # DART step [Hz]
  joint_pd: {kp: 100.0, kd: 3.0}     # joint torque PD [N m/rad], [N m s/rad]
  gimbal_pd: {kp: 5.0, kd: 0.1}      # thrust-vectoring servos
  gimbal_feedforward: false
  actuator_limits: peak
