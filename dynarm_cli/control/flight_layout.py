"""The structure of the flight ID's QP (control/flight_qp.py), built once per :class:`FlightID`.

Columns, row blocks, the entries that never change, the sparsity pattern of every changing block
and the CSC patterns Clarabel is built with, for either formulation:

* **full** — x = (q̈ (nv), τ (n), u); equality rows: the dynamics (nv), the hard tasks, the gimbal
  equalities; the torque limits are bounds on τ;
* **condensed** — x = z = (q̈_j (n, absent when the joint task is hard), u) (see
  :mod:`~dynarm_cli.control.flight_condense`); equality rows: the hard base / end-effector tasks
  (dense in z) and the gimbal equalities; the torque limits are dense rows in z.

Both: the thrust rows (f·n ≥ λ_min, the polytope facets or the axis bounds) and the second-order
cones act on the u columns only, and are filled by the same compiled kernel.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from dynarm_cli.control.flight_polytope import stacked_facets
from dynarm_cli.control.flight_types import (
    TASK_NAMES,
    ConeForm,
    FlightLimits,
    FlightTargets,
    FlightWeights,
    TaskName,
    ThrustModel,
)
from dynarm_cli.model.floating import FlightModel, FlightTerms

FloatArray = NDArray[np.float64]
Polytope = tuple[FloatArray, FloatArray, NDArray[np.bool_]]
HALF_SPACE = np.pi / 2 - 1e-9  # a gimbal range at least this is the half-space f·n ≥ 0


class FlightLayout:
    """Sizes, row blocks, static entries and patterns of one flight ID QP; read-only after init.

    Attributes (the ones the solver and the tests use): ``nx`` unknowns; ``col_qdd`` (−1:
    none), ``col_tau`` (−1 in the condensed form), ``col_u`` first columns of the q̈ (full: all
    nv; condensed: the n joint accelerations), τ and u blocks; ``n_eq``, ``n_ineq`` rows, then
    4 per cone in ``soc``; ``blocks`` first row per block name; ``A_static``/``b_static`` the
    constant entries; ``mask`` the pattern of A; ``P_static`` the constant part of P (full).
    """

    def __init__(
        self,
        model: FlightModel,
        weights: FlightWeights,
        limits: FlightLimits,
        thrust_model: ThrustModel,
        form: ConeForm,
        hard: tuple[TaskName, ...],
        polytopes: list[Polytope | None],
        condensed: bool,
    ) -> None:
        self.model, self.limits, self.thrust_model, self.form = model, limits, thrust_model, form
        self.hard, self.polytopes, self.condensed = hard, polytopes, condensed
        nv, n, nr = model.nv, model.n_joints, model.nr
        self.nu = 3 * nr if thrust_model == "vector" else nr
        if condensed:
            self.joints_hard = "joints" in hard
            self.col_qdd = -1 if self.joints_hard else 0
            self.col_tau = -1
            self.col_u = 0 if self.joints_hard else n
        else:
            self.joints_hard = False
            self.col_qdd, self.col_tau, self.col_u = 0, nv, nv + n
        self.nx = self.col_u + self.nu
        #: hard tasks with equality rows (condensed: the joint task is eliminated instead)
        self.eq_tasks = tuple(t for t in hard if not (condensed and t == "joints"))
        self._rows()
        self.A_static = np.zeros((self.rows, self.nx))
        self.b_static = np.zeros(self.rows)
        self.mask = np.zeros((self.rows, self.nx), dtype=bool)
        self._fill_static()
        self._kernel_args(weights)
        cols, rows = np.nonzero(self.mask.T)  # column-major (CSC) order
        self.csc_rows, self.csc_cols = rows, cols
        self.csc_indptr = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=self.nx))])
        pcols, prows = np.nonzero(
            np.triu(np.ones((self.nx, self.nx), dtype=bool)).T & self._p_mask().T
        )
        self.p_rows, self.p_cols = prows, pcols
        self.p_indptr = np.concatenate([[0], np.cumsum(np.bincount(pcols, minlength=self.nx))])

    def task_dim(self, task: TaskName) -> int:
        """Rows of a task: 6 (base; 0 with a fixed base), 3 (end effector), n (joints)."""
        return {"base": self.model.n_base, "ee": 3, "joints": self.model.n_joints}[task]

    def rotor_cols(self, i: int) -> slice:
        """Columns of rotor i's thrust vector (vector model)."""
        return slice(self.col_u + 3 * i, self.col_u + 3 * i + 3)

    def _rows(self) -> None:
        """Row blocks: equalities (zero cone), inequalities (nonnegative cone), SOCs (4 rows each)."""
        m, nr = self.model, self.model.nr
        rows: dict[str, int] = {"dyn": 0 if self.condensed else m.nv}
        for t in self.eq_tasks:
            rows[f"task.{t}"] = self.task_dim(t)
        self.dir_eq: list[int] = []  # equality rows per rotor (vector model)
        if self.thrust_model == "vector":
            self.dir_eq = [{0: 2, 1: 1}.get(r.gimbal_dofs, 0) for r in m.rotors]
        rows["dir_eq"] = sum(self.dir_eq)
        self.n_eq = sum(rows.values())
        rows["tau"] = 2 * m.n_joints
        self.thrust_rows: list[int] = []
        if self.thrust_model == "axis":
            rows["thrust"] = 2 * nr
        else:
            for poly in self.polytopes:
                count = 1  # f·n ≥ λ_min
                if self.form == "polyhedral":
                    count += 1 if poly is None else poly[0].shape[0]
                self.thrust_rows.append(count)
            rows["thrust"] = sum(self.thrust_rows)
        self.n_ineq = rows["tau"] + rows["thrust"]
        self.soc: list[tuple[int, str]] = []  # (rotor, "magnitude" | "direction")
        if self.thrust_model == "vector" and self.form == "cone":
            for i, r in enumerate(m.rotors):
                self.soc.append((i, "magnitude"))
                if r.gimbal_dofs > 0 and r.gimbal_range < HALF_SPACE:
                    self.soc.append((i, "direction"))
        self.rows = self.n_eq + self.n_ineq + 4 * len(self.soc)
        start, self.blocks = 0, {}
        for name, size in rows.items():
            self.blocks[name] = start
            start += size

    def _p_mask(self) -> NDArray[np.bool_]:
        """Structural pattern of P: full: dense on q̈, diagonal on τ and u; condensed: dense."""
        if self.condensed:
            return np.ones((self.nx, self.nx), dtype=bool)
        mask = np.zeros((self.nx, self.nx), dtype=bool)
        nv = self.model.nv
        mask[:nv, :nv] = True
        mask[np.arange(self.nx), np.arange(self.nx)] = True
        return mask

    def _fill_static(self) -> None:
        """Entries that never change, and the sparsity pattern of every changing block."""
        m, A, b, mask = self.model, self.A_static, self.b_static, self.mask
        nv, n, nb = m.nv, m.n_joints, m.n_base
        iu, it = self.col_u, self.col_tau
        if not self.condensed:
            r0 = self.blocks["dyn"]
            mask[r0 : r0 + nv, :nv] = True  # M
            mask[r0 : r0 + nv, iu : self.nx] = True  # −B
            A[r0 + nb + np.arange(n), it + np.arange(n)] = -1.0  # −Sᵀ
            mask[r0 + nb + np.arange(n), it + np.arange(n)] = True
        for t in self.eq_tasks:
            r = self.blocks[f"task.{t}"]
            if self.condensed:
                mask[r : r + self.task_dim(t), :] = True  # A_k Q
            elif t == "base":
                A[r + np.arange(6), np.arange(6)] = 1.0
                mask[r + np.arange(6), np.arange(6)] = True
            elif t == "joints":
                A[r + np.arange(n), nb + np.arange(n)] = 1.0
                mask[r + np.arange(n), nb + np.arange(n)] = True
            else:
                mask[r : r + 3, :nv] = True
        r = self.blocks["dir_eq"]
        for i, count in enumerate(self.dir_eq):
            mask[r : r + count, self.rotor_cols(i)] = True
            r += count
        r, lim = self.blocks["tau"], self.limits
        if self.condensed:
            mask[r : r + 2 * n, :] = True  # ±T, b = τ_max − t0, t0 − τ_min (per step)
        else:
            A[r + np.arange(n), it + np.arange(n)] = 1.0
            A[r + n + np.arange(n), it + np.arange(n)] = -1.0
            b[r : r + n], b[r + n : r + 2 * n] = lim.tau_max, -lim.tau_min
            mask[r + np.arange(2 * n), it + np.tile(np.arange(n), 2)] = True
        r = self.blocks["thrust"]
        if self.thrust_model == "axis":
            nr = m.nr
            A[r + np.arange(nr), iu + np.arange(nr)] = 1.0
            A[r + nr + np.arange(nr), iu + np.arange(nr)] = -1.0
            b[r : r + nr], b[r + nr : r + 2 * nr] = lim.thrust_max, -lim.thrust_min
            mask[r + np.arange(2 * nr), iu + np.tile(np.arange(nr), 2)] = True
        else:
            for i, count in enumerate(self.thrust_rows):
                mask[r : r + count, self.rotor_cols(i)] = True
                b[r] = -lim.thrust_min[i]
                poly = self.polytopes[i]
                if self.form == "polyhedral":
                    b[r + 1 : r + count] = lim.thrust_max[i] if poly is None else poly[1]
                r += count
        r = self.n_eq + self.n_ineq
        for i, kind in self.soc:
            cols = self.rotor_cols(i)
            A[r + 1 + np.arange(3), cols.start + np.arange(3)] = -1.0
            mask[r + 1 + np.arange(3), cols.start + np.arange(3)] = True
            if kind == "magnitude":
                b[r] = lim.thrust_max[i]
            else:
                mask[r, cols] = True
            r += 4

    def _kernel_args(self, weights: FlightWeights) -> None:
        """Row indices and facet data of the thrust rows for ``fill_thrust_rows``; P's constant
        part (full form) and the u-diagonal of W2."""
        m, nr = self.model, self.model.nr
        n, it, iu = m.n_joints, self.col_tau, self.col_u
        self.w2_u = weights.thrust if self.thrust_model == "axis" else np.repeat(weights.thrust, 3)
        self.P_static = np.zeros((self.nx, self.nx))
        if not self.condensed:
            self.P_static[np.arange(m.nv), np.arange(m.nv)] = 2.0 * weights.acceleration
            self.P_static[it + np.arange(n), it + np.arange(n)] = 2.0 * weights.torque
        self.P_static[iu + np.arange(self.nu), iu + np.arange(self.nu)] = 2.0 * self.w2_u
        self.bases = np.zeros((nr, 3, 3))  # perpendicular_basis(n_i, roll_i) of this step
        dir_count = np.array(self.dir_eq or [0] * nr, dtype=np.int64)
        dir_row = self.blocks["dir_eq"] + np.concatenate([[0], np.cumsum(dir_count)[:-1]])
        per = np.array(self.thrust_rows or [0] * nr, dtype=np.int64)
        thrust_row = self.blocks["thrust"] + np.concatenate([[0], np.cumsum(per)[:-1]])
        start, count, facets, offsets, apex = stacked_facets(self.polytopes)
        soc_row = np.full(nr, -1, dtype=np.int64)
        for k, (i, kind) in enumerate(self.soc):
            if kind == "direction":
                soc_row[i] = self.n_eq + self.n_ineq + 4 * k
        self.cos_range = np.cos([r.gimbal_range for r in m.rotors])
        self.fill_args = (
            iu, dir_row, dir_count, thrust_row, start, count, facets, self.form == "polyhedral",
            soc_row, self.cos_range, self.bases,
        )  # fmt: skip
        self.tight_args = (self.bases, start, count, facets, offsets, apex)
        self.polytope_any = any(p is not None for p in self.polytopes)
        self.cone_gimbal = [
            self.thrust_model == "vector"
            and self.form == "cone"
            and r.gimbal_dofs > 0
            and r.gimbal_range < HALF_SPACE
            for r in m.rotors
        ]


def hard_and_soft(
    hard_tasks: tuple[TaskName, ...], dims: dict[TaskName, int]
) -> tuple[tuple[TaskName, ...], tuple[TaskName, ...]]:
    """(hard, soft) tasks in TASK_NAMES order, dropping tasks without rows."""
    hard = tuple(t for t in TASK_NAMES if t in hard_tasks and dims[t] > 0)
    soft = tuple(t for t in TASK_NAMES if t not in hard and dims[t] > 0)
    return hard, soft


def fill_full(
    lay: FlightLayout,
    weights: FlightWeights,
    soft: tuple[TaskName, ...],
    task_maps: dict[str, FloatArray | None],
    terms: FlightTerms,
    targets: FlightTargets,
    P: FloatArray,
    q: FloatArray,
    A: FloatArray,
    b: FloatArray,
) -> None:
    """One step of the full formulation (``condensed=False``, the reference) into P, q, A, b:
    the dynamics' equality rows, the hard tasks' rows and the soft tasks' cost (numpy)."""
    nv = lay.model.nv
    B = terms.thrust_map_vector if lay.thrust_model == "vector" else terms.thrust_map_axis
    ee = None if targets.ee is None else np.asarray(targets.ee) - terms.ee_drift_world
    tasks: dict[str, tuple[FloatArray | None, FloatArray | None]] = {
        "base": (task_maps["base"], targets.base),
        "ee": (terms.ee_jacobian_world, ee),
        "joints": (task_maps["joints"], targets.joints),
    }
    r0 = lay.blocks["dyn"]
    A[r0 : r0 + nv, :nv] = terms.mass_matrix
    A[r0 : r0 + nv, lay.col_u :] = -B
    b[r0 : r0 + nv] = -terms.bias
    for t in lay.eq_tasks:
        r = lay.blocks[f"task.{t}"]
        Jt, at = tasks[t]
        if t == "ee":
            A[r : r + 3, :nv] = Jt
        b[r : r + lay.task_dim(t)] = at
    P[:] = lay.P_static
    q[:] = 0.0
    for t in soft:
        Jt, at = tasks[t]
        if Jt is None or at is None:
            continue
        w = getattr(weights, t)
        P[:nv, :nv] += 2.0 * Jt.T @ (w[:, None] * Jt)
        q[:nv] -= 2.0 * Jt.T @ (w * at)


def screen_pattern(
    lay: FlightLayout,
) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.intp], NDArray[np.intp], int] | None:
    """The CSC pattern of A without the torque-limit rows: (kept rows, the full-A row of each
    stored value, its column, indptr, inequality rows left); None when there is nothing to screen
    (no joints, or no other inequality row)."""
    n = lay.model.n_joints
    if n == 0 or lay.n_ineq - 2 * n <= 0:
        return None
    keep = np.ones(lay.rows, dtype=bool)
    keep[lay.blocks["tau"] : lay.blocks["tau"] + 2 * n] = False
    kept = np.flatnonzero(keep)
    cols, rows = np.nonzero(lay.mask[keep].T)  # column-major (CSC) order
    indptr = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=lay.nx))])
    return kept, kept[rows], cols, indptr, lay.n_ineq - 2 * n
