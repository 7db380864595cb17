"""Data contract of a dynarm log: run metadata and one record per control step.

Planners and simulators fill :class:`LogMeta` once per run and one :class:`StepRecord` per control
step; :class:`~dynarm_cli.log.mcap_writer.McapLogWriter` writes them and
:func:`~dynarm_cli.log.mcap_reader.read_log` returns them as arrays (:class:`LogData`).

Every joint vector uses the order of :attr:`LogMeta.joint_names` (the model's order, ``Nq``
entries); every rotor vector uses :attr:`LogMeta.rotor_names` (the robot file's order, ``Nr``
entries). All quantities are SI: rad, rad/s, rad/s², N·m, N, m, m/s, m/s², s.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dynarm_cli.runs.quantities import LOG_VECTOR_FIELDS

#: Run kinds a log can hold.
LOG_KINDS: tuple[str, ...] = ("plan", "sim")

#: Names of the per-joint limit arrays of :class:`LogMeta` (each ``(Nq,)``).
JOINT_LIMIT_FIELDS: tuple[str, ...] = (
    "torque_min",
    "torque_max",
    "torque_rated",
    "torque_peak",
    "velocity_max",
)
#: Names of the per-rotor limit arrays of :class:`LogMeta` (each ``(Nr,)``).
ROTOR_LIMIT_FIELDS: tuple[str, ...] = ("thrust_min", "thrust_max")


def _as_vector(name: str, value: object, size: int) -> np.ndarray:
    """Return ``value`` as a float64 vector of ``size`` entries or raise ``ValueError``."""
    arr = np.array(value, dtype=np.float64)
    if arr.shape != (size,):
        raise ValueError(f"LogMeta.{name} has shape {arr.shape}, expected ({size},)")
    return arr


@dataclass(frozen=True, eq=False)
class LogMeta:
    """Run-level description of a log (one per file).

    ``eq=False``: instances hold numpy arrays, so they compare (and hash) by identity.

    Attributes:
        kind: ``"plan"`` (inverse-dynamics plan) or ``"sim"`` (closed-loop simulation).
        robot_name: robot model name.
        joint_names: all ``Nq`` joints in the model's order; every joint vector uses this order.
        skeleton_joints: joints moved by the skeleton motors (subset of ``joint_names``).
        vectoring_joints: gimbal joints that vector the thrusters (subset of ``joint_names``).
        rotor_names: the ``Nr`` rotors in the robot file's order; every rotor vector uses it.
        torque_min: ``(Nq,)`` [N·m] lower joint torque limit the inverse dynamics used.
        torque_max: ``(Nq,)`` [N·m] upper joint torque limit the inverse dynamics used.
        torque_rated: ``(Nq,)`` [N·m] rated (continuous) torque magnitude per joint.
        torque_peak: ``(Nq,)`` [N·m] peak (short-time) torque magnitude per joint.
        velocity_max: ``(Nq,)`` [rad/s] joint speed limit magnitude.
        thrust_min: ``(Nr,)`` [N] lower thrust limit per rotor.
        thrust_max: ``(Nr,)`` [N] upper thrust limit per rotor.
        rate_hz: control rate [Hz].
        scenario_name: scenario name.
        scenario_yaml: full scenario text (stored as the ``scenario.yaml`` attachment).
        scenario_hash: hash of the scenario text (e.g. ``sha256:...``).
        versions: package versions (dynarm, pinocchio, qpsolvers, solver backend, python, ...).
        settings: free-form run settings (solver, form, case, torque_limits, ...).
        sim_realism: the realism settings the simulated robot really had, exact (metadata key
            ``sim_realism``): ``mass_scale``, ``inertia_scale`` (of every simulated body),
            ``sensor_noise_q`` [rad], ``sensor_noise_qd`` [rad/s], ``thrust_noise`` [N],
            ``rotor_time_constant`` [s], ``step_hz`` [Hz] and ``seed``; empty for plans and logs
            written before it existed.
    """

    kind: str
    robot_name: str
    joint_names: tuple[str, ...]
    skeleton_joints: tuple[str, ...]
    vectoring_joints: tuple[str, ...]
    rotor_names: tuple[str, ...]
    torque_min: np.ndarray
    torque_max: np.ndarray
    torque_rated: np.ndarray
    torque_peak: np.ndarray
    velocity_max: np.ndarray
    thrust_min: np.ndarray
    thrust_max: np.ndarray
    rate_hz: float
    scenario_name: str
    scenario_yaml: str
    scenario_hash: str
    versions: dict[str, str] = field(default_factory=dict)
    settings: dict[str, str] = field(default_factory=dict)
    sim_realism: dict[str, float | int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        """Normalise names to tuples and limits to float64 vectors; check sizes.

        Raises:
            ValueError: unknown kind, duplicate names, a limit of the wrong length, or a
                non-positive rate.
        """
        if self.kind not in LOG_KINDS:
            raise ValueError(f"LogMeta.kind must be one of {LOG_KINDS}, got {self.kind!r}")
        for name in ("joint_names", "skeleton_joints", "vectoring_joints", "rotor_names"):
            names = tuple(str(n) for n in getattr(self, name))
            object.__setattr__(self, name, names)
        if len(set(self.joint_names)) != len(self.joint_names):
            raise ValueError("LogMeta.joint_names has duplicates")
        if len(set(self.rotor_names)) != len(self.rotor_names):
            raise ValueError("LogMeta.rotor_names has duplicates")
        known = set(self.joint_names)
        for name in ("skeleton_joints", "vectoring_joints"):
            unknown = [n for n in getattr(self, name) if n not in known]
            if unknown:
                raise ValueError(f"LogMeta.{name} names unknown joints {unknown}")
        for name in JOINT_LIMIT_FIELDS:
            object.__setattr__(self, name, _as_vector(name, getattr(self, name), self.nq))
        for name in ROTOR_LIMIT_FIELDS:
            object.__setattr__(self, name, _as_vector(name, getattr(self, name), self.nr))
        rate = float(self.rate_hz)
        if not rate > 0.0:
            raise ValueError(f"LogMeta.rate_hz must be > 0, got {self.rate_hz!r}")
        object.__setattr__(self, "rate_hz", rate)
        object.__setattr__(self, "versions", {str(k): str(v) for k, v in self.versions.items()})
        object.__setattr__(self, "settings", {str(k): str(v) for k, v in self.settings.items()})

    @property
    def nq(self) -> int:
        """Number of joints ``Nq``."""
        return len(self.joint_names)

    @property
    def nr(self) -> int:
        """Number of rotors ``Nr``."""
        return len(self.rotor_names)


@dataclass(kw_only=True)
class StepVectors:
    """The vector quantities of a control step: joint vectors ``(Nq,)``, rotor vectors ``(Nr,)``,
    ee vectors ``(3,)`` in a :class:`StepRecord`; the same quantities stacked one row per step
    (``(N, Nq)``, ``(N, Nr)``, ``(N, 3)``) in a :class:`LogData`.

    Attributes:
        q, qd: joint position [rad] and velocity [rad/s] the inverse dynamics used.
        qdd: joint acceleration the inverse dynamics realised [rad/s²].
        q_des, qd_des: joint targets [rad], [rad/s].
        tau: inverse-dynamics joint torque [N·m].
        tau_by_thrust: ``B(q) λ``, moment of the thrust on each joint [N·m].
        rnea: ``M(q) q̈ + h(q, q̇)`` [N·m].
        thrust: rotor thrust ``λ`` [N].
        ee_pos, ee_vel: actual end-effector position [m] and velocity [m/s] in the world frame
            (simulator: the forward kinematics of the true joint state ``q_true``, ``qd_true``).
        ee_pos_target, ee_vel_target, ee_acc_target: end-effector targets [m], [m/s], [m/s²].
        q_meas, qd_meas: measured joint state [rad], [rad/s], with the simulator's sensor noise:
            the state the controller saw (simulator only, else ``None``).
        q_true, qd_true: the simulator's true joint state [rad], [rad/s] (simulator only).
        ee_pos_meas, ee_vel_meas: end-effector position [m] and velocity [m/s] of the measured
            joint state (forward kinematics; simulator only).
        tau_cmd, thrust_cmd: commands before saturation [N·m], [N] (simulator only).
        tau_applied: joint torque the simulator applied [N·m] (``None`` when not written).
        thrust_applied: thrust the simulator applied [N] (``None`` when not written).
    """

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    q_des: np.ndarray
    qd_des: np.ndarray
    tau: np.ndarray
    tau_by_thrust: np.ndarray
    rnea: np.ndarray
    thrust: np.ndarray
    ee_pos: np.ndarray
    ee_vel: np.ndarray
    ee_pos_target: np.ndarray
    ee_vel_target: np.ndarray
    ee_acc_target: np.ndarray
    q_meas: np.ndarray | None = None
    qd_meas: np.ndarray | None = None
    q_true: np.ndarray | None = None
    qd_true: np.ndarray | None = None
    ee_pos_meas: np.ndarray | None = None
    ee_vel_meas: np.ndarray | None = None
    tau_cmd: np.ndarray | None = None
    thrust_cmd: np.ndarray | None = None
    tau_applied: np.ndarray | None = None
    thrust_applied: np.ndarray | None = None


@dataclass
class StepRecord(StepVectors):
    """One control step: its time, its vector quantities (:class:`StepVectors`, built by
    keyword) and the inverse dynamics' outcome.

    Attributes:
        t: time since the start of the run [s] (sim time, ≥ 0).
        status: inverse-dynamics status (``"optimal"``, ``"unconstrained"``,
            ``"least_violation"``, ...).
        solve_time: wall time of the inverse-dynamics solve [s].
        residual: equality residual ``‖τ + Bλ − rnea‖∞`` [N·m].
        active_limits: limits at their bound, e.g. ``("thrust.thrust2:max",)``.
        flagged: ``True`` for a least-violation step (not every limit could be met).
    """

    t: float
    status: str
    solve_time: float
    residual: float
    active_limits: tuple[str, ...]
    flagged: bool


#: Size class of each vector field of :class:`StepRecord`: ``"joints"`` (Nq), ``"rotors"`` (Nr)
#: or ``"xyz"`` (3) — from the one quantity registry (each field is the ``log_field`` of a run
#: quantity, :data:`dynarm_cli.runs.quantities.QUANTITIES`).
VECTOR_FIELDS: dict[str, str] = dict(LOG_VECTOR_FIELDS)
#: Vector fields that may be ``None`` (written by the simulator only).
OPTIONAL_FIELDS: tuple[str, ...] = (
    "q_meas",
    "qd_meas",
    "q_true",
    "qd_true",
    "ee_pos_meas",
    "ee_vel_meas",
    "tau_cmd",
    "thrust_cmd",
    "tau_applied",
    "thrust_applied",
)


@dataclass
class LogData(StepVectors):
    """A whole log as arrays, one row per control step (``N`` steps).

    Joint arrays are ``(N, Nq)`` in :attr:`LogMeta.joint_names` order, rotor arrays ``(N, Nr)``
    in :attr:`LogMeta.rotor_names` order, end-effector arrays ``(N, 3)`` (world frame). Units are
    those of :class:`StepVectors` and :class:`StepRecord`. Optional simulator channels are
    ``None`` when the log has none.

    Attributes:
        path: file the log was read from (``None`` when built in memory).
        complete: ``False`` when the run stopped early (e.g. a diverged simulation) and the
            writer kept what was written so far.
        error: error text recorded with an incomplete log ("" otherwise).
        format_version: log format version of the file.
        partial_note: what the reader left out of an incomplete log to keep it consistent,
            e.g. the half-written last step of a run that was stopped ("" when nothing).
    """

    meta: LogMeta
    t: np.ndarray
    status: list[str]
    solve_time: np.ndarray
    residual: np.ndarray
    active_limits: list[tuple[str, ...]]
    flagged: np.ndarray
    complete: bool = True
    error: str = ""
    format_version: int = 1
    path: str | None = None
    partial_note: str = ""

    @property
    def n_steps(self) -> int:
        """Number of control steps ``N``."""
        return int(self.t.shape[0])

    @classmethod
    def from_records(
        cls, meta: LogMeta, records: list[StepRecord], *, complete: bool = True, error: str = ""
    ) -> LogData:
        """Stack in-memory step records into a :class:`LogData` (no file involved).

        An optional channel is present when every record has it; it is ``None`` when no record
        has it.

        Raises:
            ValueError: an optional field is set on some records only.
        """
        n = len(records)
        size = {"joints": meta.nq, "rotors": meta.nr, "xyz": 3}
        arrays: dict[str, np.ndarray | None] = {}
        for name, cls_size in VECTOR_FIELDS.items():
            values = [getattr(r, name) for r in records]
            if name in OPTIONAL_FIELDS:
                have = sum(v is not None for v in values)
                if have == 0:
                    arrays[name] = None
                    continue
                if have != n:
                    raise ValueError(f"StepRecord.{name} is set on {have} of {n} records")
            arr = np.array(values, dtype=np.float64).reshape(n, size[cls_size])
            arrays[name] = arr
        return cls(
            meta=meta,
            t=np.array([r.t for r in records], dtype=np.float64),
            status=[r.status for r in records],
            solve_time=np.array([r.solve_time for r in records], dtype=np.float64),
            residual=np.array([r.residual for r in records], dtype=np.float64),
            active_limits=[tuple(r.active_limits) for r in records],
            flagged=np.array([bool(r.flagged) for r in records], dtype=bool),
            complete=complete,
            error=error,
            **arrays,  # type: ignore[arg-type]
        )
