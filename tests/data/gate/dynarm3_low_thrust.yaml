# dynarm3 with weaker rotors (thrust_max 25 N instead of 38 N): the lower thrust limit of the
# regressed gate twin (tests/data/gate/ci_gate_regressed.yaml). The same URDF as dynarm3.
name: dynarm3_low_thrust
urdf: ../../../robots/dynarm3/dynarm3.urdf
end_effector_frame: ee
# Skeleton joints move the end effector; order as written here is the order used in reports.
skeleton_joints:
  - {name: joint1_yaw, rated_torque: 20, peak_torque: 60, velocity: 18.8}
  - {name: joint1_pitch, rated_torque: 20, peak_torque: 60, velocity: 18.8}
  - {name: joint2_yaw, rated_torque: 20, peak_torque: 56, velocity: 6.9}
  - {name: joint2_pitch, rated_torque: 20, peak_torque: 56, velocity: 6.9}
  - {name: joint3_yaw, rated_torque: 20, peak_torque: 56, velocity: 6.9}
  - {name: joint3_pitch, rated_torque: 20, peak_torque: 56, velocity: 6.9}
# Rotors in this order (never sorted); thrust along the rotor frame's +z, counter-torque
# sigma*lambda about it; sigma [m] signed by the propeller's spin direction.
rotors:
  - name: thrust1
    frame: thrust1
    thrust_min: 0.0
    thrust_max: 25
    sigma: 0.0156
    vectoring_joints:
      - {name: gimbal1_roll, rated_torque: 1.4, peak_torque: 1.4, velocity: 5.96903}
      - {name: gimbal1_pitch, rated_torque: 1.4, peak_torque: 1.4, velocity: 5.96903}
  - name: thrust2
    frame: thrust2
    thrust_min: 0.0
    thrust_max: 25
    sigma: -0.0156
    vectoring_joints:
      - {name: gimbal2_roll, rated_torque: 1.4, peak_torque: 1.4, velocity: 5.96903}
      - {name: gimbal2_pitch, rated_torque: 1.4, peak_torque: 1.4, velocity: 5.96903}
  - name: thrust3
    frame: thrust3
    thrust_min: 0.0
    thrust_max: 25
    sigma: 0.0156
    vectoring_joints:
      - {name: gimbal3_roll, rated_torque: 1.4, peak_torque: 1.4, velocity: 5.96903}
      - {name: gimbal3_pitch, rated_torque: 1.4, peak_torque: 1.4, velocity: 5.96903}
