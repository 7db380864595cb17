# The embedded default of `dynarm run`: everything needed to reproduce the paper's Figs. 5-9
# (Sugihara & Okada, SII 2026), plus the Table I baselines on both tasks. Scenario paths are
# relative to this file's folder (the package's data/, where scenarios/ ships).
name: paper
runs:
  - {scenario: scenarios/fig5_case_A.yaml, mode: plan}       # Fig. 5 and Fig. 6, case A
  - {scenario: scenarios/fig5_case_B.yaml, mode: plan}       # Fig. 6, case B
  - {scenario: scenarios/fig5_case_C.yaml, mode: plan}       # Fig. 6, case C
  - {scenario: scenarios/fig5_case_D.yaml, mode: plan}       # Fig. 6, case D
  - {scenario: scenarios/fig5_case_C.yaml, mode: simulate}   # Fig. 7
  - {scenario: scenarios/fig5_case_C.yaml, mode: simulate, controller: separated}
  - {scenario: scenarios/fig5_case_C.yaml, mode: simulate, controller: quasi_static}
  - {scenario: scenarios/fig8_figure_eight.yaml, mode: plan}      # Fig. 8
  - {scenario: scenarios/fig8_figure_eight.yaml, mode: simulate}  # Fig. 9
  - {scenario: scenarios/fig8_figure_eight.yaml, mode: simulate, controller: separated}
  - {scenario: scenarios/fig8_figure_eight.yaml, mode: simulate, controller: quasi_static}
  # Flight (issue 15, docs/flight.md): dragon4's aerial swing (1.5 s) with the whole-body
  # controller, the multirotor baseline on the same task and the planned trajectory; a hover of
  # 2 s (the shipped flight_hover is 10 s, the must-show run: `dynarm simulate
  # scenarios/flight_hover.yaml`). The report's flight figures (Fig. F…) and flight table.
  - {scenario: scenarios/flight_swing.yaml, mode: simulate}                # Fig. F1, F2
  - {scenario: scenarios/flight_swing.yaml, mode: simulate, set: {flight.controller: multirotor}, label: multirotor}
  - {scenario: scenarios/flight_swing.yaml, mode: plan}
  - {scenario: scenarios/flight_hover.yaml, mode: simulate, set: {task.hold_after: 1.9}, label: 2s}
