# dynarm topic map: the authors' ROS system (jsk_dynarm_robot, SII 2026 branch).
# Schema: docs/robot-logs.md. "{ns}" stands for the robot namespace (--namespace overrides it).
# Quantities and units are dynarm's (SI): rad, rad/s, rad/s^2, N m, N, m, m/s, s.
version: 1
name: jsk_dynarm
description: >-
  Topics of the authors' ROS (Noetic) system for the rotor-distributed manipulator dynarm:
  measured joint states, joint and gimbal commands, the inverse-dynamics debug topics, the
  flight-controller thrust command and the per-rotor wrench.
namespace: /dynarm
# The ID debug topics are published every control cycle with one stamp: their stamps are the
# time grid (unless --rate is given).
grid_topic: "{ns}/debug/id_debug/torque"
topics:
  - topic: "{ns}/joint_states"
    type: sensor_msgs/msg/JointState
    note: measured joint state (encoders / simulator), about 50 Hz
    fields:
      position: q_meas
      velocity: qd_meas
      effort: tau_meas

  - topic: "{ns}/joints_ctrl"
    type: sensor_msgs/msg/JointState
    note: skeleton joint targets; effort = feed-forward torque
    fields:
      position: q_des
      velocity: qd_des
      effort: tau_ff

  - topic: "{ns}/gimbals_ctrl"
    type: sensor_msgs/msg/JointState
    note: gimbal (thrust-vectoring) joint targets; effort = feed-forward torque
    fields:
      position: q_des
      velocity: qd_des
      effort: tau_ff

  - topic: "{ns}/debug/id_debug/torque"
    type: sensor_msgs/msg/JointState
    note: target q the ID used (position) and the ID joint torque (effort)
    fields:
      position: q_id
      effort: tau

  - topic: "{ns}/debug/id_debug/velocity"
    type: sensor_msgs/msg/JointState
    fields:
      velocity: qd_id

  - topic: "{ns}/debug/id_debug/acceleration"
    type: sensor_msgs/msg/JointState
    note: the target joint acceleration is stored in the effort field
    fields:
      effort: qdd

  - topic: "{ns}/debug/id_debug/tau_by_thrust"
    type: sensor_msgs/msg/JointState
    fields:
      effort: tau_by_thrust

  - topic: "{ns}/debug/id_debug/rnea_solution"
    type: sensor_msgs/msg/JointState
    fields:
      effort: rnea

  - topic: "{ns}/debug/id_debug/solve_time"
    type: std_msgs/msg/Float32
    note: ID QP solve time, published in microseconds
    fields:
      data: {quantity: solve_time, scale: 1.0e-6}

  - topic: "{ns}/debug/target_ee_pos"
    type: geometry_msgs/msg/Vector3
    note: no header; the bag's receive time is used
    fields:
      "": ee_pos_target

  - topic: "{ns}/debug/target_ee_vel"
    type: geometry_msgs/msg/Vector3
    note: no header; the bag's receive time is used
    fields:
      "": ee_vel_target

  - topic: "{ns}/four_axes/command"
    type: spinal/msg/FourAxisCommand
    note: thrust sent to the flight controller, after clamping; rotor order thrust1..N
    names: "thrust{i}"
    fields:
      base_thrust: thrust

  - topic: "{ns}/rotor_wrench"
    type: geometry_msgs/msg/WrenchStamped
    note: one rotor per message, round-robin; frame_id <ns>/thrustN; thrust before clamping
    demux: frame_id
    fields:
      wrench.force.z: thrust_requested

  - topic: "{ns}/is_transforming"
    type: std_msgs/msg/Bool
    fields:
      data: is_transforming

  - topic: "{ns}/ee/ground_truth"
    type: nav_msgs/msg/Odometry
    note: simulator ground truth of the end effector (world frame); used instead of FK
    fields:
      pose.pose.position: ee_pos_gt
      twist.twist.linear: ee_vel_gt

  - topic: /tf
    type: tf2_msgs/msg/TFMessage
    note: >-
      link frames, composed from the TF root (link_pos, link_quat: for the animation); the
      end-effector pose still comes from forward kinematics of joint_states
    fields:
      transforms: link_pos

  - topic: /tf_static
    type: tf2_msgs/msg/TFMessage
    note: fixed transforms of the TF tree (held for the whole run)
    fields:
      transforms: link_pos
