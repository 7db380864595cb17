# A dynarm gate in GitLab CI: add this job to your .gitlab-ci.yml (or `include:` this file).
# Fails the pipeline when tracking, limits or speed get worse than the expect: block of your gate
# sweep, or when a metric moves from the recorded baseline (docs/sweeps.md, "Gates in CI").
# Exit codes: 0 passed, 1 worse, 2 bad input, 3 points crashed.
#
# Your repository holds the gate sweep (e.g. ci/gate.yaml), its scenario and robot files, and the
# baseline directory written by
#   dynarm sweep ci/gate.yaml -o out/gate --baseline ci/baseline --update-baseline
# (commit ci/baseline/ when a change is meant).

dynarm-gate:
  stage: test
  image: python:3.11            # glibc image: pinocchio and dartpy install as wheels
  timeout: 30 minutes
  variables:
    DYNARM: "dynarm==0.1.0"     # or git+https://…/dynarm@<tag>: the version you gate with
    GATE: ci/gate.yaml
    BASELINE: ci/baseline
    # numba's compiled kernels (cache=True) and pip's downloads, cached between pipelines: about
    # 6 s of compilation saved per worker process. numba ignores entries of another CPU model or
    # of a changed source file: a stale cache costs a recompile, never a wrong result.
    NUMBA_CACHE_DIR: "$CI_PROJECT_DIR/.cache/numba"
    PIP_CACHE_DIR: "$CI_PROJECT_DIR/.cache/pip"
  cache:
    key: dynarm-gate-py311
    paths:
      - .cache/numba
      - .cache/pip
  script:
    - python -m pip install "$DYNARM"
    - dynarm sweep "$GATE" -o out/gate --workers 2
        --baseline "$BASELINE"
        --junit out/gate/junit.xml --summary-md out/gate/summary.md
  artifacts:
    when: always                # the reports of a failed gate are the ones you need
    expire_in: 30 days
    expose_as: dynarm gate
    paths:
      - out/gate/summary.md
      - out/gate/junit.xml
      - out/gate/report.html
      - out/gate/report.pdf
      - out/gate/table.csv
      - out/gate/table.parquet
    reports:
      junit: out/gate/junit.xml   # shown in the merge request's test summary
