# Small, fast planned sweep for CI (8 points, ~0.3 s each): the Fig. 5/6 task at 200 Hz, the
# thrust weight W2 at 4 log-spaced values times both joint-acceleration rules.
# Run: dynarm sweep scenarios/sweeps/ci_sweep.yaml -o out/ci_sweep --workers 2
name: ci_sweep
base: ../fig5_case_C.yaml
mode: plan
set:
  rate_hz: 200
axes:
  id.weights.thrust: {logspace: {start: 0.01, stop: 10, num: 4}}
  planner.acceleration: {grid: [pinv, consistent]}
