# The paper's figure-eight (Fig. 8/9, scenarios/fig8_figure_eight.yaml) on a less ideal robot:
# a 30 ms first-order rotor lag, 0.5 N thrust noise, joint sensor noise of 0.001 rad / 0.01 rad/s
# and a 10 % heavier simulated robot than the controller's model (issue #12, item 8).
# The controller sees only the noisy measurement; the log keeps the simulator's true state too,
# and the summary reports the error of both, side by side (docs/simulation.md,
# "Measured and true state"):
#   dynarm simulate scenarios/fig8_realism.yaml
name: fig8_realism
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
  # realism (docs/simulation.md): the simulated robot, not the controller's model
  rotor_time_constant: 0.03          # first-order thrust lag [s]
  thrust_noise: 0.5                  # thrust noise std [N], per physics step
  sensor_noise: {q: 0.001, qd: 0.01}   # joint measurement noise std [rad], [rad/s]
  model_mismatch: {mass_scale: 1.1, inertia_scale: 1.0}   # every DART body 10 % heavier
  seed: 0                            # seeds every noise source
