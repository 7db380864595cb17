# The paper's weight study (Sugihara & Okada, SII 2026, Sec. V-B, Fig. 6 / Table III) as a curve:
# the Fig. 5 min-jerk swing-up (1.0 s, 1 kHz) planned with W1 = 1 E and the thrust weight W2
# log-spaced over 0.01 ... 10 (13 points, 4 per decade; Table III cases D, C, B, A are points
# 0, 4, 8, 12). The report shows peak joint torque and peak thrust against W2 and their Pareto front.
# Run: dynarm sweep scenarios/sweeps/paper_weight_sweep.yaml -o out/paper_weight_sweep
name: paper_weight_sweep
base: ../fig5_case_C.yaml
mode: plan
axes:
  id.weights.thrust: {logspace: {start: 0.01, stop: 10, num: 13}}
