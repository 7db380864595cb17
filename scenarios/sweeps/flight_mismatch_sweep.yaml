# Flight (issue #15, docs/flight.md "Sweeps"): dragon4 hovering 1.5 s in DART with a 10 % heavier
# simulated robot, the base PD alone against the PD with the base task's integral action
# (flight.base_ki), at the swing's base gains 100 /s², 20 /s. 4 points, a few seconds each.
# The table's flight_metrics.* columns are summary.json's flight_metrics section (flight.json).
# Run: dynarm sweep scenarios/sweeps/flight_mismatch_sweep.yaml -o out/flight_mismatch --workers 2
name: flight_mismatch_sweep
base: ../flight_hover.yaml
mode: simulate
set:
  task.hold_after: 1.4          # 1.5 s hover
  flight.base_kp: 100.0
  flight.base_kd: 20.0
axes:
  sim.model_mismatch.mass_scale: [1.0, 1.1]
  flight.base_ki: [0.0, 200.0]  # poles −13.8, −3.1 ± 2.2j /s with these gains
expect:
  flight_metrics.max_thrust_ratio: {max: 1.0}
  flight_metrics.max_base_attitude_error: {max: 0.0087}   # 0.5°
  flight_metrics.max_base_position_error: {max: 0.012}    # the PD's sag: 0.1 g / kp = 9.8 mm
