# spinal/FourAxisCommand (jsk_aerial_robot): attitude and thrust command to the flight controller.
# angles: roll, pitch, yaw targets [rad]; base_thrust: per-rotor thrust after clamping [N].
float32[3] angles
float32[] base_thrust
