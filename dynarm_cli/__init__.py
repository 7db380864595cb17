"""dynarm: torque-thrust integrated inverse dynamics for rotor-distributed manipulators.

Implements Sugihara & Okada, "Torque-Thrust Integrated Inverse Dynamics for Rotor Distributed
Manipulator toward Dynamic Deformation" (SII 2026). See ``docs/model.md``.
"""

__version__ = "0.1.0"
