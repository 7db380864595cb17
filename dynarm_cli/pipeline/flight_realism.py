"""The realism options of ``dynarm simulate`` for a floating base (docs/flight.md, "Realism").

The same ``sim:`` keys as the fixed-base simulation (:mod:`dynarm_cli.pipeline.simulate`), applied
the same way, all noise drawn from one generator seeded by ``sim.seed``:

* ``sim.sensor_noise.q`` / ``qd`` [rad, rad/s] — Gaussian noise on the measured joint state;
* ``sim.sensor_noise.base_position`` [m] / ``base_attitude`` [rad] — on the measured base pose
  (world-frame position; the attitude as R_meas = R exp(δθ), δθ a base-frame rotation vector);
* ``sim.sensor_noise.base_velocity`` [m/s] / ``base_angular_velocity`` [rad/s] — on the measured
  base twist [v_B; ω_B];
* ``sim.rotor_time_constant`` T [s] — first-order lag of each rotor's thrust magnitude towards the
  clipped command, λ ← λ + α (λ_cmd − λ) with α = Δt / (T + Δt) per physics step (implicit Euler
  of T λ̇ = λ_cmd − λ, as the fixed-base simulation);
* ``sim.thrust_noise`` [N] — Gaussian noise on each applied thrust, clipped to the rotor limits;
* ``sim.model_mismatch.mass_scale`` / ``inertia_scale`` — every simulated body's mass and
  rotational inertia scaled in DART while the controller keeps the nominal model.

The controller sees only the measured state; the flight metrics come from the true DART state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from dynarm_cli.scenario.schema import SimConfig

FloatArray = NDArray[np.float64]


def lag_factor(time_constant: float, dt: float) -> float:
    """α = Δt / (T + Δt) of the first-order rotor lag (1 without lag); T, Δt [s]."""
    return 1.0 if time_constant == 0.0 else dt / (time_constant + dt)


class RotorThrust:
    """Applied rotor thrusts [N]: first-order lag on each magnitude, then noise, in the limits."""

    def __init__(
        self,
        cfg: SimConfig,
        dt: float,
        thrust_min: FloatArray,
        thrust_max: FloatArray,
        rng: np.random.Generator,
    ) -> None:
        self.alpha = lag_factor(cfg.rotor_time_constant, dt)
        self.noise = cfg.thrust_noise
        self.lo, self.hi = thrust_min, thrust_max
        self.rng = rng
        #: the lagged thrust before noise [N]; None until the first command.
        self.state: FloatArray | None = None

    def apply(self, command: FloatArray) -> FloatArray:
        """The thrusts the rotors exert this step for the command λ_cmd (Nr,) [N]."""
        target = np.minimum(np.maximum(command, self.lo), self.hi)
        if self.state is None or self.alpha == 1.0:
            self.state = target.copy()
        else:
            self.state = self.state + self.alpha * (target - self.state)
        if self.noise == 0.0:
            return self.state.copy()
        noisy = self.state + self.rng.normal(0.0, self.noise, self.state.shape)
        return np.minimum(np.maximum(noisy, self.lo), self.hi)


@dataclass(frozen=True)
class MeasuredState:
    """The state the controller sees: free-flyer q (7 + n), v (6 + n); ``noisy`` False if exact."""

    q: FloatArray
    v: FloatArray
    noisy: bool


def measure(
    cfg: SimConfig, rng: np.random.Generator, q_true: FloatArray, v_true: FloatArray
) -> MeasuredState:
    """The true free-flyer state plus ``sim.sensor_noise`` (joints, base pose and twist)."""
    noise = cfg.sensor_noise
    n = len(q_true) - 7
    q, v = np.array(q_true, dtype=float), np.array(v_true, dtype=float)
    noisy = False
    if noise.q > 0.0:
        q[7:] += rng.normal(0.0, noise.q, n)
        noisy = True
    if noise.qd > 0.0:
        v[6:] += rng.normal(0.0, noise.qd, n)
        noisy = True
    if noise.base_position > 0.0:
        q[:3] += rng.normal(0.0, noise.base_position, 3)
        noisy = True
    if noise.base_attitude > 0.0:
        quat = pin.Quaternion(q[3:7])
        R = np.array(quat.toRotationMatrix()) @ pin.exp3(rng.normal(0.0, noise.base_attitude, 3))
        q[3:7] = pin.Quaternion(R).coeffs()
        noisy = True
    if noise.base_velocity > 0.0:
        v[:3] += rng.normal(0.0, noise.base_velocity, 3)
        noisy = True
    if noise.base_angular_velocity > 0.0:
        v[3:6] += rng.normal(0.0, noise.base_angular_velocity, 3)
        noisy = True
    return MeasuredState(q, v, noisy)


def base_noise_realism(cfg: SimConfig) -> dict[str, float]:
    """The base-noise entries of the log's ``sim_realism`` metadata."""
    noise = cfg.sensor_noise
    return {
        "sensor_noise_base_position": float(noise.base_position),
        "sensor_noise_base_attitude": float(noise.base_attitude),
        "sensor_noise_base_velocity": float(noise.base_velocity),
        "sensor_noise_base_angular_velocity": float(noise.base_angular_velocity),
    }
