"""Design tools (``dynarm size``): how strong joints and rotors must be, how fast a task can go.

Pure computation, no printing: every function takes a :class:`~dynarm_cli.scenario.Scenario`
or the planned motion of one (:class:`~dynarm_cli.design.motion.PlannedMotion`) and returns a
frozen result with ``to_json()``. The formulations are in docs/design.md.

- :mod:`~dynarm_cli.design.motion`: the planned states of a scenario (the real planner);
- :mod:`~dynarm_cli.design.lp`: the per-step linear programs, all steps in one sparse LP;
- :mod:`~dynarm_cli.design.sizing`: joint ratings (with thrust, without, hover-only, by
  priority) and rotor ratings;
- :mod:`~dynarm_cli.design.pareto`: the joint-rating / rotor-rating trade-off;
- :mod:`~dynarm_cli.design.fastest`: the shortest feasible duration by bisection;
- :mod:`~dynarm_cli.design.verify`: the independent re-plan of every answer.
"""
