# A dynarm gate in GitHub Actions: copy to .github/workflows/dynarm-gate.yml in your repository.
# Fails the push or pull request when tracking, limits or speed get worse than the expect: block
# of your gate sweep, or when a metric moves from the recorded baseline (docs/sweeps.md, "Gates
# in CI"). Exit codes: 0 passed, 1 worse, 2 bad input, 3 points crashed.
#
# Your repository holds the gate sweep (e.g. ci/gate.yaml: base scenario, axes, expect:,
# baseline: tolerances), its scenario and robot files, and the baseline directory written by
#   dynarm sweep ci/gate.yaml -o out/gate --baseline ci/baseline --update-baseline
# (commit ci/baseline/ when a change is meant). To try the workflow on dynarm's own gate, set
# GATE to the shipped one: $(python -c 'from dynarm_cli.resources import scenarios_dir;
# print(scenarios_dir() / "sweeps" / "ci_gate.yaml")') and drop --baseline.
name: dynarm gate

on:
  push:
  pull_request:

jobs:
  gate:
    runs-on: ubuntu-24.04
    timeout-minutes: 30
    env:
      DYNARM: "dynarm==0.1.0"      # or git+https://…/dynarm@<tag>: the version you gate with
      GATE: ci/gate.yaml
      BASELINE: ci/baseline
      # numba's compiled kernels (cache=True) go here, and are cached between runs: about 6 s of
      # compilation saved per worker process. numba ignores entries of another CPU model or of a
      # changed source file, so a stale cache costs a recompile, never a wrong result.
      NUMBA_CACHE_DIR: ${{ github.workspace }}/.cache/numba
    steps:
      - uses: actions/checkout@v4

      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
          cache: pip

      - name: Cache numba's compiled kernels
        uses: actions/cache@v4
        with:
          path: .cache/numba
          key: numba-${{ runner.os }}-${{ runner.arch }}-py3.11-${{ env.DYNARM }}-${{ github.sha }}
          restore-keys: |
            numba-${{ runner.os }}-${{ runner.arch }}-py3.11-${{ env.DYNARM }}-
            numba-${{ runner.os }}-${{ runner.arch }}-py3.11-

      - name: Install dynarm
        run: python -m pip install "$DYNARM"

      - name: Gate sweep
        run: |
          dynarm sweep "$GATE" -o out/gate --workers 2 \
            --baseline "$BASELINE" \
            --junit out/gate/junit.xml --summary-md out/gate/summary.md

      - name: Step summary
        if: always()
        run: if [ -f out/gate/summary.md ]; then cat out/gate/summary.md >>"$GITHUB_STEP_SUMMARY"; fi

      - name: Publish the JUnit results
        if: always()
        uses: mikepenz/action-junit-report@v4
        with:
          report_paths: out/gate/junit.xml
          check_name: dynarm gate

      - name: Keep the reports
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: dynarm-gate
          path: |
            out/gate/junit.xml
            out/gate/summary.md
            out/gate/report.html
            out/gate/report.pdf
            out/gate/table.csv
            out/gate/table.parquet
            out/gate/sweep.json
          if-no-files-found: warn
