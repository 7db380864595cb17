"""Robot model: Pinocchio kinematics/dynamics, rotors, and the thrust map B(q) (paper eq. 2)."""

from dynarm_cli.model.dynamics import DynamicsTerms, thrust_map
from dynarm_cli.model.robot import RobotModel, Rotor

__all__ = ["DynamicsTerms", "RobotModel", "Rotor", "thrust_map"]
