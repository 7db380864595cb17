"""Steps in a sampled reference acceleration: the diagnostic ``dynarm plan`` reports.

A reference whose acceleration jumps (the paper's figure-eight at each crossing of its two
circles) asks the joints for a torque step within one control period. At the control instants
t_k with accelerations a_k [m/s²], the *step* between t_k and t_{k+1} is

    e_k = ‖Δa_k − (Δa_{k−1} + Δa_{k+1}) / 2‖,      Δa_k = a_{k+1} − a_k,

the change across the step beyond what its neighbours' changes predict (one neighbour at the
ends). A smooth reference gives e_k of the order of the third derivative of its acceleration
times dt³, a step of the jerk J' gives about J'·dt/2 (the paper's Fig. 5 min-jerk at 1 kHz:
5e-4 m/s² at its start and end, where the jerk steps); a step J of the acceleration gives
e_k ≈ J at its step and about J/2 at the two neighbours, so each run of consecutive steps above
the threshold is reported once, at its largest e_k.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

__all__ = ["DEFAULT_ACCELERATION_STEP_THRESHOLD", "AccelerationStep", "acceleration_steps"]

#: Default threshold of :func:`acceleration_steps` (``planner.acceleration_step_threshold``) [m/s²].
DEFAULT_ACCELERATION_STEP_THRESHOLD = 1.0


@dataclass(frozen=True)
class AccelerationStep:
    """One step of the reference acceleration: between ``t_before`` and ``t_after`` [s], of
    size ``size`` [m/s²] (e_k of the module docstring)."""

    t_before: float
    t_after: float
    size: float


def step_sizes(acc: FloatArray) -> FloatArray:
    """e_k [m/s²] (N − 1,) of the accelerations ``acc`` (N, 3) (module docstring)."""
    delta = np.diff(np.asarray(acc, dtype=float), axis=0)
    n = delta.shape[0]
    if n < 2:
        return np.linalg.norm(delta, axis=1)
    prev = np.vstack([delta[1:2], delta[:-1]])  # at k = 0 the only neighbour is Δa_1
    nxt = np.vstack([delta[1:], delta[-2:-1]])  # at the end, Δa_{n−2}
    return np.linalg.norm(delta - 0.5 * (prev + nxt), axis=1)


def acceleration_steps(
    times: FloatArray, acc: FloatArray, threshold: float
) -> tuple[AccelerationStep, ...]:
    """The steps of the reference acceleration larger than ``threshold`` [m/s²], one per run of
    consecutive steps above it (its largest), in time order.

    Args:
        times: control instants [s] (N,).
        acc: the reference acceleration at them [m/s²] (N, 3); NaN rows are ignored.
        threshold: the largest step not reported [m/s²], > 0.

    Raises:
        ValueError: ``threshold`` is not > 0, or the shapes do not match.
    """
    if not threshold > 0:
        raise ValueError(f"threshold must be > 0, got {threshold!r}")
    times = np.asarray(times, dtype=float)
    acc = np.asarray(acc, dtype=float)
    if acc.shape != (times.size, 3):
        raise ValueError(f"acc must have shape ({times.size}, 3), got {acc.shape}")
    e = np.nan_to_num(step_sizes(acc), nan=0.0)
    above = e > threshold
    out: list[AccelerationStep] = []
    k = 0
    while k < e.size:
        if not above[k]:
            k += 1
            continue
        end = k
        while end + 1 < e.size and above[end + 1]:
            end += 1
        best = k + int(np.argmax(e[k : end + 1]))
        out.append(AccelerationStep(float(times[best]), float(times[best + 1]), float(e[best])))
        k = end + 1
    return tuple(out)
