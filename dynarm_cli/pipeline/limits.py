"""The size of a run, estimated from the scenario and checked before anything is allocated.

A plan or a simulation holds every control step in memory (the trajectory samples, the joint
references, the inverse-dynamics batch, then the log read back for the summary) and writes one
message per channel and step to the log. :func:`run_size` estimates both from the number of
steps (``duration * rate_hz + 1``) and the values logged per step (joints x joint channels +
rotors x rotor channels + 3 per end-effector vector + the scalars, all channels of
:data:`~dynarm_cli.log.channels.CHANNELS` counted, the simulator's optional ones too), with the
robot's joint and rotor counts read from its robot file (no URDF parsed, nothing allocated).
:func:`check_run_size` rejects a run whose memory estimate exceeds the scenario's
``limits.max_memory_mib``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from dynarm_cli.errors import RunTooLargeError
from dynarm_cli.log.channels import CHANNELS, JOINT_STATE
from dynarm_cli.log.records import VECTOR_FIELDS
from dynarm_cli.model.robot_spec import load_robot_spec
from dynarm_cli.scenario import Scenario

__all__ = ["BYTES_PER_VALUE_IN_MEMORY", "RunSize", "check_run_size", "run_size"]

#: Peak memory per logged value and step [bytes]. Measured: the peak RSS of a dynarm3 run
#: (174 values a step) grew by 8.8 kB per step for ``plan`` (10 001 → 40 001 steps: +257 MiB)
#: and by 12.7 kB per step for ``simulate`` (5 001 → 20 001 steps: +186 MiB), i.e. 51 B and
#: 73 B per value (Python objects per step, the batch arrays, the log read back); rounded up.
BYTES_PER_VALUE_IN_MEMORY = 80

#: MCAP message record (opcode, length, channel id, sequence, two times: 31 B) + CDR
#: encapsulation and header stamp (12 B) + the frame id string (about 8 B) [bytes].
_MESSAGE_OVERHEAD = 51

_MIB = 1024.0 * 1024.0

#: ``/tf`` bytes per movable joint besides its two frame names (stamp, the string lengths and
#: padding, the 7 floats) and ``/dynarm/thrust_markers`` bytes per rotor (one ARROW marker) [bytes].
_TF_BYTES_PER_JOINT = 80
_MARKER_BYTES_PER_ROTOR = 290


@dataclass(frozen=True)
class RunSize:
    """Estimated size of a run.

    Attributes:
        steps: control steps (``ceil(duration * rate_hz) + 1``).
        values_per_step: numbers (and status fields) logged per step.
        memory_bytes: estimated peak memory of the run's arrays and objects [bytes].
        log_bytes: estimated log size before compression [bytes] (the zstd-compressed file is about 6 x smaller), ``/tf`` and the thrust markers at ``log.tf_rate_hz`` included.
    """

    steps: int
    values_per_step: int
    memory_bytes: float
    log_bytes: float


def run_size(s: Scenario) -> RunSize:
    """Estimate the steps, memory and log size of planning or simulating ``s``.

    Raises:
        RobotModelError: the scenario's robot file cannot be read.
    """
    spec = load_robot_spec(s.robot_file)
    joint_names = [j.name for j in spec.skeleton_joints]
    joint_names += [j.name for r in spec.rotors for j in r.vectoring_joints]
    rotor_names = [r.name for r in spec.rotors]
    sizes = {"joints": len(joint_names), "rotors": len(rotor_names), "xyz": 3}
    values = 1  # the time stamp
    message_bytes = 0
    for channel in CHANNELS:
        for field in channel.record_fields:
            size_class = VECTOR_FIELDS.get(field)
            values += sizes[size_class] if size_class is not None else 1
        message_bytes += _MESSAGE_OVERHEAD
        if channel.msgtype == JOINT_STATE:
            names = joint_names if channel.names == "joints" else rotor_names
            message_bytes += sum(4 * math.ceil((len(n) + 5) / 4) for n in names)
    steps = math.ceil(s.duration * s.rate_hz - 1e-9) + 1
    # /tf and the thrust markers at log.tf_rate_hz (frame names estimated by the joint names)
    tf_rate = min(s.log.tf_rate_hz, s.rate_hz)
    tf_steps = math.ceil(s.duration * tf_rate - 1e-9) + 1 if tf_rate > 0 else 0
    tf_bytes = 2 * _MESSAGE_OVERHEAD
    tf_bytes += sum(_TF_BYTES_PER_JOINT + 2 * len(n) for n in joint_names)
    tf_bytes += _MARKER_BYTES_PER_ROTOR * len(rotor_names)
    return RunSize(
        steps=steps,
        values_per_step=values,
        memory_bytes=float(steps) * values * BYTES_PER_VALUE_IN_MEMORY,
        log_bytes=float(steps) * (8 * values + message_bytes) + float(tf_steps) * tf_bytes,
    )


def _mib(nbytes: float) -> str:
    """A size in MiB or GiB, e.g. ``7.45 GiB``."""
    mib = nbytes / _MIB
    return f"{mib / 1024.0:.3g} GiB" if mib >= 1024.0 else f"{mib:.3g} MiB"


def check_run_size(s: Scenario) -> RunSize:
    """The estimate of :func:`run_size`, after checking it against ``limits.max_memory_mib``.

    Raises:
        RunTooLargeError: the estimated memory exceeds the bound; the message gives the steps,
            the values per step, both estimates and what to change.
    """
    size = run_size(s)
    bound = s.limits.max_memory_mib
    if size.memory_bytes > bound * _MIB:
        raise RunTooLargeError(
            f"{s.source}: run too large: {size.steps} steps ({s.duration:.6g} s at "
            f"{s.rate_hz:g} Hz) x {size.values_per_step} values need about "
            f"{_mib(size.memory_bytes)} of memory and a log of about {_mib(size.log_bytes)} "
            f"before compression (allowed: at most limits.max_memory_mib = {bound} MiB; raise "
            "it, shorten the task or lower rate_hz)"
        )
    return size
