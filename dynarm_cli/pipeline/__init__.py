"""Assemble the pipeline from a scenario and run it: scenario → robot, trajectory, planner, ID."""
