# A dynarm robot file: the robot's rotor data and actuator limits, next to its URDF.
# Written by `dynarm init` as a copy of the built-in robot dynarm3 (Sugihara & Okada, SII 2026,
# Table II); edit it and the URDF together. Every key is explained below; docs/model.md has the
# frames and sign conventions. Check your edits with `dynarm robots robots/my_robot`.
#
# Units: torque [N·m], angular velocity [rad/s], thrust [N], sigma [m]. Joint position limits
# [rad] and every mass and inertia come from the URDF, not from this file.

# Name of the robot, shown in reports and logs (letters, digits, underscores).
name: my_robot

# The URDF, relative to this file. Every joint in it must be a 1-DoF revolute joint listed below,
# either as a skeleton joint or as a rotor's vectoring joint (fixed joints are free).
urdf: my_robot.urdf

# URDF frame whose position the task moves (the planner's inverse kinematics target). It must sit
# on the skeleton: no vectoring joint may move it.
end_effector_frame: ee

# Skeleton joints move the end effector. Their order here is the order used in reports.
skeleton_joints:
  - name: joint1_yaw          # a revolute joint of the URDF
    rated_torque: 20          # continuous torque [N·m] (id.torque_limits: rated)
    peak_torque: 60           # short-time torque [N·m] (id.torque_limits: peak, the default)
    velocity: 18.8            # velocity limit [rad/s]
    motor_constant: 3.651     # optional, power model of `dynarm tune`: k_m at the joint output
                              # [N·m/√W], copper loss τ²/k_m² (docs/robots.md, "Power model")
  - name: joint1_pitch
    rated_torque: 20
    peak_torque: 60
    velocity: 18.8
    motor_constant: 3.651
  - name: joint2_yaw
    rated_torque: 20
    peak_torque: 56
    velocity: 6.9
    motor_constant: 3.651
  - name: joint2_pitch
    rated_torque: 20
    peak_torque: 56
    velocity: 6.9
    motor_constant: 3.651
  - name: joint3_yaw
    rated_torque: 20
    peak_torque: 56
    velocity: 6.9
    motor_constant: 3.651
  - name: joint3_pitch
    rated_torque: 20
    peak_torque: 56
    velocity: 6.9
    motor_constant: 3.651

# Air density ρ [kg/m³] of the rotor power model (optional; 1.225: sea level, 15 °C).
air_density: 1.225

# Rotors, in this order (never sorted). Each thrusts along the +z axis of its frame and makes a
# counter-torque sigma * thrust about that axis (paper eq. 1).
rotors:
  - name: thrust1             # the rotor's name in logs and reports
    frame: thrust1            # URDF frame of the rotor: thrust along its +z
    thrust_min: 0.0           # smallest thrust [N] (>= 0: propellers do not reverse)
    thrust_max: 38            # largest thrust [N]
    sigma: 0.0156             # counter-torque coefficient [m]; its sign is the spin direction
    diameter: 0.2286          # optional, power model: propeller diameter [m] (9 inch)
    figure_of_merit: 0.5      # optional, power model: P = λ^1.5 / √(2ρA) / FoM, 0 < FoM <= 1
    # Joints that tilt the rotor (thrust vectoring), from the link outwards: a roll about the
    # link's x axis, then optionally a pitch about the rolled y axis; [] for a fixed rotor.
    # The rotor frame must be moved by the last of them. Each has the limits of a joint above.
    vectoring_joints:
      - {name: gimbal1_roll, rated_torque: 1.4, peak_torque: 1.4, velocity: 5.96903}
      - {name: gimbal1_pitch, rated_torque: 1.4, peak_torque: 1.4, velocity: 5.96903}
  - name: thrust2
    frame: thrust2
    thrust_min: 0.0
    thrust_max: 38
    sigma: -0.0156            # spins the other way
    diameter: 0.2286
    figure_of_merit: 0.5
    vectoring_joints:
      - {name: gimbal2_roll, rated_torque: 1.4, peak_torque: 1.4, velocity: 5.96903}
      - {name: gimbal2_pitch, rated_torque: 1.4, peak_torque: 1.4, velocity: 5.96903}
  - name: thrust3
    frame: thrust3
    thrust_min: 0.0
    thrust_max: 38
    sigma: 0.0156
    diameter: 0.2286
    figure_of_merit: 0.5
    vectoring_joints:
      - {name: gimbal3_roll, rated_torque: 1.4, peak_torque: 1.4, velocity: 5.96903}
      - {name: gimbal3_pitch, rated_torque: 1.4, peak_torque: 1.4, velocity: 5.96903}
