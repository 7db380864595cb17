"""The multirotor baseline's compiled allocation (issue 15, "Speed") keeps its numbers to round-off.

:func:`rigid_allocation` (least squares, magnitude clip, projection) and :func:`rigid_bias` (the
rigid body's RNEA in closed form) against their numpy / Pinocchio forms, and a whole baseline run
against the former numpy step.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from dynarm_cli.pipeline import flight_sim
from dynarm_cli.pipeline.flight_loop_kernels import rigid_allocation, rigid_bias
from dynarm_cli.pipeline.flight_setup import flight_setup
from dynarm_cli.pipeline.flight_sim import MultirotorBaseline, run_flight_simulation
from dynarm_cli.scenario import load_scenario
from tests.test_flight_loop_body import REALISM, SCENARIOS, _swing


def _numpy_allocation(
    mass_base: np.ndarray,
    acc: np.ndarray,
    bias: np.ndarray,
    b_base: np.ndarray,
    axes: np.ndarray,
    lam_min: np.ndarray,
    lam_max: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The multirotor baseline's former numpy allocation (lstsq, clip)."""
    wrench = mass_base @ acc + bias
    f = np.linalg.lstsq(b_base, wrench, rcond=None)[0].reshape(-1, 3)
    mag = np.linalg.norm(f, axis=1)
    f = f * np.minimum(1.0, lam_max / np.maximum(mag, 1e-12))[:, None]
    return f, np.clip(np.einsum("ij,ij->i", f, axes), lam_min, lam_max)


@pytest.mark.parametrize("rank", [6, 5])
def test_rigid_allocation_equals_lstsq_and_clip(rank: int) -> None:
    rng = np.random.default_rng(40 + rank)
    nr = 4
    lam_min, lam_max = np.full(nr, 0.5), np.full(nr, 30.0)
    for trial in range(25):
        b_base = rng.normal(size=(6, 3 * nr))
        if rank < 6:  # rotors on one line through the base origin: no moment along it
            u, sv, vt = np.linalg.svd(b_base)
            sv[5] = 0.0
            b_base = np.ascontiguousarray((u[:, :6] * sv) @ vt[:6])
        root = rng.normal(size=(6, 6))
        mass_base = np.asfortranarray(root @ root.T + 6.0 * np.eye(6))[:6, :6]  # not contiguous
        acc, bias = rng.normal(0.0, 3.0 * (1 + trial % 4), 6), rng.normal(0.0, 20.0, 6)
        axes = rng.normal(size=(nr, 3))
        axes /= np.linalg.norm(axes, axis=1)[:, None]
        f, lam = np.empty((nr, 3)), np.empty(nr)
        rigid_allocation(mass_base, acc, bias, b_base, axes, lam_min, lam_max, f, lam)
        f_ref, lam_ref = _numpy_allocation(mass_base, acc, bias, b_base, axes, lam_min, lam_max)
        np.testing.assert_allclose(f, f_ref, rtol=0, atol=1e-10 * (1 + np.abs(f_ref).max()))
        np.testing.assert_allclose(lam, lam_ref, rtol=0, atol=1e-10 * (1 + np.abs(f_ref).max()))
        assert np.all(np.linalg.norm(f, axis=1) <= lam_max * (1 + 1e-12))
    assert np.any(lam == lam_max) or np.any(lam == lam_min)


class _NumpyBaseline(MultirotorBaseline):
    """The baseline's former step (numpy lstsq and clip, RNEA at the rigid twist)."""

    def step(self, q: Any, v: Any, terms: Any, q_ref: Any, qd_ref: Any) -> Any:
        fm, robot = self.setup.model, self.setup.robot
        pos, R = fm.base_pose(q)
        a = flight_sim.base_pid_target(
            pos, R, v[:6], self.setup.base_target, self.setup.base_gains, self.base_integrator
        )
        v_rigid = np.zeros_like(v)
        v_rigid[:6] = v[:6]
        h_b = fm.rnea(q, v_rigid, np.zeros(fm.nv))[:6]
        f, lam = _numpy_allocation(
            terms.mass_matrix[:6, :6], a, h_b, terms.thrust_map_vector[:6],
            terms.rotor_axis_world, robot.thrust_min, robot.thrust_max,
        )  # fmt: skip
        self.gimbal_cmd = self.gimbal_cmd.copy()
        self._steering.update(terms.nominal_axis_world, terms.roll_axis_world, f, self.gimbal_cmd)
        ref = np.array(q_ref, dtype=float)
        ref[list(robot.vectoring_idx)] = self.gimbal_cmd
        return ref, lam, f


@pytest.mark.parametrize("edits", [{}, REALISM], ids=["exact", "realism"])
def test_multirotor_run_equals_the_numpy_baseline_to_round_off(
    edits: dict[str, Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    s = _swing(**{"flight.controller": "multirotor", **edits})
    fast: list[Any] = []
    out_fast = run_flight_simulation(s, fast.append)
    monkeypatch.setattr(flight_sim, "MultirotorBaseline", _NumpyBaseline)
    slow: list[Any] = []
    out_slow = run_flight_simulation(s, slow.append)
    assert len(fast) == len(slow) == 351
    for a, b in zip(fast, slow, strict=True):
        for name in ("thrust", "thrust_vec", "q_des", "q_true", "qd_true", "base_pose", "tau"):
            np.testing.assert_allclose(
                getattr(a, name), getattr(b, name), rtol=0, atol=1e-10, err_msg=name
            )
    assert out_fast.max_ee_error == pytest.approx(out_slow.max_ee_error, abs=1e-12)
    assert out_fast.max_thrust_ratio == pytest.approx(out_slow.max_thrust_ratio, abs=1e-12)


@pytest.mark.parametrize("scenario", ["flight_hover.yaml", "flight_swing.yaml"])
def test_rigid_bias_is_the_rnea_at_the_base_twist(scenario: str) -> None:
    setup = flight_setup(load_scenario(SCENARIOS / scenario), "sim")
    fm = setup.model
    rng = np.random.default_rng(17)
    for _ in range(30):
        q = setup.q0.copy()
        q[3:7] = pin.Quaternion(pin.exp3(rng.normal(0.0, 1.0, 3))).coeffs()
        q[7:] += rng.normal(0.0, 0.5, q.size - 7)
        v = np.zeros(fm.nv)
        v[:6] = rng.normal(0.0, 2.0, 6)
        terms = fm.compute(q, rng.normal(size=fm.nv))  # M does not depend on v
        expected = fm.rnea(q, v, np.zeros(fm.nv))[:6]
        _, R = fm.base_pose(q)
        got = rigid_bias(terms.mass_matrix[:6, :6], R, v[:6], fm.gravity_world)
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12 * np.abs(expected).max())
