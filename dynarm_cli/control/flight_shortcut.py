"""One compiled call for a condensed flight ID step up to its unconstrained shortcut.

:meth:`~dynarm_cli.control.flight_qp.FlightID.solve` with ``skip_qp_when_inactive`` (the flight
controller's two stages, every 1 kHz cycle) used to make five compiled calls per step — the
thrust rows, the condensation, the shortcut's test, the expansion to (q̈, τ, u) and the
result's consistency step — each unboxing its ~10-30 array arguments again (~0.1 µs per array).
:func:`condensed_step` makes the same calls, in the same order on the same arrays, inside one
compiled function: the numbers are bit for bit those of the separate calls
(``tests/test_flight_shortcut.py``). When the shortcut does not apply, P, q, A and b are filled
all the same and the backend solves the step from there.

Its constant inputs travel packed (:class:`PackedStep`): the QP's working arrays (P, q, A, b,
the condensation's Q, q0, T, t0, ẑ, the shortcut's d, the expanded x) are views of one buffer
that :class:`~dynarm_cli.control.flight_qp.FlightID` uses as its own arrays, and the constants
(weights, limits, facets, P's and b's static parts, the row indices and sizes) two more, so the
call unboxes 25 arrays instead of ~56 (−3 µs per call; docs/performance.md).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

from dynarm_cli.control.flight_condense import expand, fill_condensed, unconstrained_point
from dynarm_cli.control.flight_kernels import fill_thrust_rows, finish_step
from dynarm_cli.control.flight_layout import FlightLayout
from dynarm_cli.control.flight_types import FlightLimits, FlightWeights

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: :func:`condensed_step`'s first return value: P not definite (the QP not shifted), the
#: shortcut's point outside a limit (the backend decides), the shortcut's point is the optimum.
NOT_SHIFTED, TO_BACKEND, UNCONSTRAINED = 0, 1, 2
#: The leading entries of :attr:`PackedStep.ints` (then six per-rotor rows of Nr entries:
#: gimbal-equality row and count, thrust row, first facet and facet count, direction-cone row).
INT_FIELDS = (
    "n_base", "nv", "n", "nr", "nx", "rows", "nu", "facets", "n_eq", "n_ineq", "n_soc", "col_u",
    "joints_hard", "row_base", "row_ee", "row_tau", "vector", "polyhedral",
)  # fmt: skip


def work_shapes(nx: int, rows: int, nv: int, n: int, nu: int) -> list[tuple[int, ...]]:
    """Shapes of the working arrays P, q, A, b, Q, q0, T, t0, ẑ, d, x in :attr:`PackedStep.work`."""
    return [
        (nx, nx), (nx,), (rows, nx), (rows,), (nv, nx), (nv,), (n, nx), (n,), (nx,), (nx,),
        (nv + n + nu,),
    ]  # fmt: skip


def packed(arrays_or_shapes: list[FloatArray] | list[tuple[int, ...]]) -> tuple[
    FloatArray, list[FloatArray]
]:  # fmt: skip
    """One float buffer holding the given arrays (copied) or zeros of the given shapes, and its
    C-contiguous views in that order."""
    shapes = [a if isinstance(a, tuple) else np.shape(a) for a in arrays_or_shapes]
    sizes = [math.prod(shape) for shape in shapes]
    buffer = np.zeros(sum(sizes))
    views, start = [], 0
    for item, shape, size in zip(arrays_or_shapes, shapes, sizes, strict=True):
        view = buffer[start : start + size].reshape(shape)
        if not isinstance(item, tuple):
            view[...] = item
        views.append(view)
        start += size
    return buffer, views


class PackedStep:
    """The packed inputs of :func:`condensed_step` for one flight ID (constant after init).

    Attributes:
        work: the working arrays' buffer; ``views`` its arrays P, q, A, b, Q, q0, T, t0, ẑ, d,
            x (:func:`work_shapes`), which the flight ID uses as its own.
        consts: W1, W2, τ_min, τ_max, λ_min, λ_max, cos α, facet offsets, facets (F, 3),
            P_static, b_static, then ε, the shortcut's margin, the result's slack and tolerance.
        ints: :data:`INT_FIELDS`, then the per-rotor rows; ``apex``: facets through the apex.
        codes: the result's joint and rotor limit codes (n + Nr); ``joint``, ``rotor`` views.
    """

    @classmethod
    def of(
        cls,
        lay: FlightLayout,
        weights: FlightWeights,
        limits: FlightLimits,
        margin: float,
        slack: float,
    ) -> PackedStep:
        """The packed step of one flight ID's layout; ``margin``: the shortcut's (ACTIVE_TOL),
        ``slack``/tolerance of the result as :func:`finish_step` takes them."""
        sizes = {
            "n_base": lay.model.n_base, "nv": lay.model.nv, "n": lay.model.n_joints,
            "nr": lay.model.nr, "nx": lay.nx, "rows": lay.rows, "nu": lay.nu,
            "facets": len(lay.tight_args[4]), "n_eq": lay.n_eq, "n_ineq": lay.n_ineq,
            "n_soc": len(lay.soc), "col_u": lay.col_u, "joints_hard": int(lay.joints_hard),
            "row_base": lay.blocks.get("task.base", -1), "row_ee": lay.blocks.get("task.ee", -1),
            "row_tau": lay.blocks["tau"], "vector": int(lay.thrust_model == "vector"),
            "polyhedral": int(lay.form == "polyhedral"),
        }  # fmt: skip
        floats = [
            weights.torque, weights.thrust, limits.tau_min, limits.tau_max, limits.thrust_min,
            limits.thrust_max, lay.P_static, lay.b_static,
        ]  # fmt: skip
        scalars = (float(weights.acceleration), margin, slack, margin)
        return cls(sizes, lay.fill_args, lay.tight_args, floats, scalars)

    def __init__(
        self,
        sizes: dict[str, int],
        fill_args: tuple[Any, ...],
        tight_args: tuple[Any, ...],
        floats: list[FloatArray],
        scalars: tuple[float, float, float, float],
    ) -> None:
        shapes = work_shapes(sizes["nx"], sizes["rows"], sizes["nv"], sizes["n"], sizes["nu"])
        self.work, self.views = packed(shapes)
        _, dir_row, dir_count, thrust_row, start, count, facets, _, soc_row, cos, self.bases = (
            fill_args
        )
        offsets, self.apex = tight_args[4], np.ascontiguousarray(tight_args[5], dtype=np.bool_)
        w_torque, w_thrust, tau_min, tau_max, thrust_min, thrust_max, P_static, b_static = floats
        self.consts, _ = packed(
            [w_torque, w_thrust, tau_min, tau_max, thrust_min, thrust_max, cos, offsets, facets,
             P_static, b_static, np.array(scalars)]
        )  # fmt: skip
        head = [sizes[k] for k in INT_FIELDS]
        rotor_rows = [dir_row, dir_count, thrust_row, start, count, soc_row]
        self.ints = np.concatenate([np.array(head, dtype=np.int64), *rotor_rows]).astype(np.int64)
        n, nr = sizes["n"], sizes["nr"]
        self.codes = np.zeros(n + nr, dtype=np.int64)
        self.joint, self.rotor = self.codes[:n], self.codes[n:]
        self.tight = np.zeros((nr, 2), dtype=np.bool_)


@njit(cache=True, nogil=True)
def _work_views(
    work: FloatArray, nx: int, rows: int, nv: int, n: int, nu: int
) -> tuple[
    FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray,
    FloatArray, FloatArray, FloatArray, FloatArray,
]:  # fmt: skip
    """:attr:`PackedStep.work`'s arrays in :func:`work_shapes`' order."""
    o = 0
    P = work[o : o + nx * nx].reshape((nx, nx))
    o += nx * nx
    q = work[o : o + nx]
    o += nx
    A = work[o : o + rows * nx].reshape((rows, nx))
    o += rows * nx
    b = work[o : o + rows]
    o += rows
    Q = work[o : o + nv * nx].reshape((nv, nx))
    o += nv * nx
    q0 = work[o : o + nv]
    o += nv
    T = work[o : o + n * nx].reshape((n, nx))
    o += n * nx
    t0 = work[o : o + n]
    o += n
    z_hat = work[o : o + nx]
    o += nx
    d = work[o : o + nx]
    o += nx
    x = work[o : o + nv + n + nu]
    return P, q, A, b, Q, q0, T, t0, z_hat, d, x


@njit(cache=True, nogil=True)
def condensed_step(
    M: FloatArray,
    h: FloatArray,
    B: FloatArray,
    J_ee: FloatArray,
    rotor_axis_world: FloatArray,
    nominal_axis_world: FloatArray,
    roll_axis_world: FloatArray,
    targets: tuple[FloatArray, FloatArray, FloatArray],
    task_weights: tuple[FloatArray, FloatArray, FloatArray],
    out: tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray],
    work: FloatArray,
    consts: FloatArray,
    ints: IntArray,
    apex: NDArray[np.bool_],
    bases: FloatArray,
    codes: IntArray,
    tight: NDArray[np.bool_],
) -> tuple[int, float, float, float, bool, float, bool, bool]:
    """Fill this step's condensed QP and, when its unconstrained point is the optimum, finish it.

    The per-step inputs as :func:`fill_condensed` and
    :func:`~dynarm_cli.control.flight_kernels.finish_step` take them, ``out`` = (q̈, τ, thrust
    vectors, magnitudes, along-axis) written; the rest packed (:class:`PackedStep`).

    Returns (code, then finish_step's seven values when code is UNCONSTRAINED, zeros
    otherwise): NOT_SHIFTED / TO_BACKEND leave the filled QP for the backend.
    """
    n_base, nv, n, nr, nx, rows, nu, nf = ints[0], ints[1], ints[2], ints[3], ints[4], ints[5], ints[6], ints[7]  # fmt: skip
    n_eq, n_ineq, n_soc, col_u = ints[8], ints[9], ints[10], ints[11]
    joints_hard, row_base, row_ee, row_tau = ints[12] != 0, ints[13], ints[14], ints[15]
    vector, polyhedral = ints[16] != 0, ints[17] != 0
    k = 18
    dir_row, dir_count = ints[k : k + nr], ints[k + nr : k + 2 * nr]
    thrust_row, start = ints[k + 2 * nr : k + 3 * nr], ints[k + 3 * nr : k + 4 * nr]
    count, soc_row = ints[k + 4 * nr : k + 5 * nr], ints[k + 5 * nr : k + 6 * nr]
    o = 0
    w_torque = consts[o : o + n]
    w_thrust = consts[o + n : o + n + nr]
    tau_min = consts[o + n + nr : o + 2 * n + nr]
    tau_max = consts[o + 2 * n + nr : o + 3 * n + nr]
    o += 3 * n + nr
    thrust_min, thrust_max, cos = consts[o : o + nr], consts[o + nr : o + 2 * nr], consts[o + 2 * nr : o + 3 * nr]  # fmt: skip
    o += 3 * nr
    offsets = consts[o : o + nf]
    facets = consts[o + nf : o + 4 * nf].reshape((nf, 3))
    o += 4 * nf
    P_static = consts[o : o + nx * nx].reshape((nx, nx))
    b_static = consts[o + nx * nx : o + nx * nx + rows]
    o += nx * nx + rows
    eps, margin, slack, tol = consts[o], consts[o + 1], consts[o + 2], consts[o + 3]
    P, p, A, b, Q, q0, T, t0, z_hat, d, x_full = _work_views(work, nx, rows, nv, n, nu)
    if vector:
        fill_thrust_rows(
            A, rotor_axis_world, nominal_axis_world, roll_axis_world, col_u, dir_row, dir_count,
            thrust_row, start, count, facets, polyhedral, soc_row, cos, bases,
        )  # fmt: skip
    layout = (n_base, col_u, joints_hard, row_base, row_ee, row_tau)
    shifted = fill_condensed(
        M, h, B, J_ee, targets, task_weights, w_torque, eps, layout, tau_min, tau_max,
        P_static, b_static, P, p, A, b, (Q, q0, T, t0, z_hat),
    )  # fmt: skip
    if not shifted:
        return NOT_SHIFTED, 0.0, 0.0, 0.0, False, 0.0, False, False
    if not unconstrained_point(P, A, b, n_eq, n_ineq, n_soc, margin, d):
        return TO_BACKEND, 0.0, 0.0, 0.0, False, 0.0, False, False
    expand(d, z_hat, Q, q0, T, t0, col_u, x_full)
    correction, residual, solver_residual, outside, objective, anything, inside = finish_step(
        M, h, B, x_full, (n_base, nv, nv + n, vector, slack, tol), rotor_axis_world,
        nominal_axis_world, out, (codes[:n], codes[n:], tight),
        (tau_min, tau_max, thrust_min, thrust_max), (bases, start, count, facets, offsets, apex),
        (w_torque, w_thrust, eps), J_ee, targets, task_weights,
    )  # fmt: skip
    return (
        UNCONSTRAINED,
        correction,
        residual,
        solver_residual,
        outside,
        objective,
        anything,
        inside,
    )
