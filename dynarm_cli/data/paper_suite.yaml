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
