# Speed study: the paper's Fig. 8/9 figure-eight (two 0.4 m circles in the yz plane, 0.5 s speed
# ramps, case C weights) simulated in closed loop in DART at 0.5, 1.0, 1.5, 2.0 and 2.5 m/s
# (2.5 m/s is the paper's run). The report shows the end-effector tracking error against speed.
# Slow speeds take longer (10.5 s of simulated time at 0.5 m/s).
# Run: dynarm sweep scenarios/sweeps/speed_sweep.yaml -o out/speed_sweep
name: speed_sweep
base: ../fig8_figure_eight.yaml
mode: simulate
axes:
  task.speed: {linspace: {start: 0.5, stop: 2.5, num: 5}}
