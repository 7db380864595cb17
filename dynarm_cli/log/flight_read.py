"""The flight channels of a dynarm log as arrays, decoded with numpy in one go (the report).

:func:`~dynarm_cli.log.flight_channels.read_flight_series` decodes each message through rosbags
(~0.6 s for a 1.5 s swing at 1 kHz, 10 messages per step). Every message of one flight channel
has the same byte layout (a ``Header`` with a constant ``frame_id``, then 7, 6 or 3 float64 —
``geometry_msgs`` ``PoseStamped``, ``TwistStamped``, ``Vector3Stamped``; docs/log-format.md,
"Flight channels"), so the values are the last ``8 · count`` bytes of each message and the
stamp its bytes 4–12 (after the CDR encapsulation header). :func:`read_flight_arrays` reads the
raw messages from the indexed chunks (:func:`~dynarm_cli.log.mcap_reader.read_topics`), checks
the first message of each channel against rosbags' decoder and that the constant bytes do not
change, and falls back to :func:`read_flight_series` when anything differs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dynarm_cli.log.flight_channels import (
    POSE_STAMPED,
    PREFIX,
    TWIST_STAMPED,
    VECTOR3_STAMPED,
    FlightSeries,
    flight_channels,
    read_flight_series,
)
from dynarm_cli.log.mcap_reader import read_topics

__all__ = ["read_flight_arrays"]


def _bulk(raws: list[bytes], count: int) -> tuple[np.ndarray, np.ndarray] | None:
    """(stamps [s] (N,), values (N, count)) of one channel's messages, or ``None`` when their
    lengths or constant bytes differ (the per-message decoder takes over)."""
    size = len(raws[0])
    if size < 12 + 8 * count or any(len(r) != size for r in raws):
        return None
    rows = np.frombuffer(b"".join(raws), dtype=np.uint8).reshape(len(raws), size)
    constant = np.ones(size, dtype=bool)
    constant[4:12] = False  # header.stamp
    constant[size - 8 * count :] = False  # the float64 values
    if not (rows[:, constant] == rows[0, constant]).all():
        return None
    values = np.ascontiguousarray(rows[:, size - 8 * count :]).view("<f8").reshape(-1, count)
    sec = np.ascontiguousarray(rows[:, 4:8]).view("<i4")[:, 0].astype(np.float64)
    nsec = np.ascontiguousarray(rows[:, 8:12]).view("<u4")[:, 0].astype(np.float64)
    return sec + nsec * 1e-9, values


def _first_values(raw: bytes, msgtype: str) -> np.ndarray:
    """The values of one message through rosbags' decoder (the check of the byte layout)."""
    from dynarm_cli.log.mcap_decode import typestore

    msg = typestore().deserialize_cdr(raw, msgtype)
    if msgtype == POSE_STAMPED:
        p, o = msg.pose.position, msg.pose.orientation
        return np.array([p.x, p.y, p.z, o.x, o.y, o.z, o.w])
    if msgtype == TWIST_STAMPED:
        lin, ang = msg.twist.linear, msg.twist.angular
        return np.array([lin.x, lin.y, lin.z, ang.x, ang.y, ang.z])
    vec = msg.vector
    return np.array([vec.x, vec.y, vec.z])


def read_flight_arrays(path: Path, rotor_names: tuple[str, ...]) -> FlightSeries:
    """The flight channels of the log at ``path``, as :func:`read_flight_series` gives them
    (no fields for a log without flight channels).

    Raises:
        LogFormatError: missing, not MCAP, truncated or corrupt file.
    """
    channels = flight_channels(rotor_names, sim=True)
    by_topic = {c.topic: c for c in channels}
    raw: dict[str, list[bytes]] = {}
    for topic, _t, data in read_topics(Path(path), list(by_topic)):
        raw.setdefault(topic, []).append(data)
    if not raw:  # not a flight log
        return FlightSeries(np.empty(0), {})
    fields: dict[str, np.ndarray] = {}
    thrust: list[np.ndarray] = []
    stamps: np.ndarray | None = None
    for ch in channels:
        msgs = raw.get(ch.topic)
        if not msgs:
            if ch.rotor is None and ch.topic.endswith("_meas"):
                continue  # a plan: no measured state
            return read_flight_series(Path(path), rotor_names)
        decoded = _bulk(msgs, ch.size)
        if decoded is None or not np.array_equal(
            decoded[1][0], _first_values(msgs[0], ch.msgtype), equal_nan=True
        ):
            return read_flight_series(Path(path), rotor_names)
        t, values = decoded
        if ch.rotor is not None:
            assert ch.msgtype == VECTOR3_STAMPED
            thrust.append(values)
            continue
        name = ch.topic[len(PREFIX) + 1 :]
        fields[name] = values
        if name == "base_pose":
            stamps = t
    assert stamps is not None
    fields["thrust_vec"] = np.stack(thrust, axis=1)
    return FlightSeries(stamps, fields)
