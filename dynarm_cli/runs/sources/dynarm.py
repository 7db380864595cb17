"""The dynarm MCAP adapter: a dynarm log into a :class:`~dynarm_cli.runs.dataset.Dataset`.

The log's fields become the quantities the authors' topics would carry (the mapping is
:data:`~dynarm_cli.runs.quantities.LOG_FIELD_QUANTITIES`), so a dynarm log and a robot bag are
analysed by the same code after this adapter.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dynarm_cli.log.records import LogData
from dynarm_cli.runs.align import Series
from dynarm_cli.runs.dataset import Dataset, Skipped, TopicUse
from dynarm_cli.runs.quantities import QUANTITIES, labels_of
from dynarm_cli.runs.sources.collect import Collected, assemble
from dynarm_cli.runs.sources.detect import FORMAT_DYNARM

_NS = 1_000_000_000


def collect_log(log: LogData) -> Collected:
    """Raw columns of a dynarm log, one per quantity of the registry that names a log field.

    ``q_id``/``qd_id``/``qdd`` are the state and acceleration the ID used, ``tau_ff`` the ID
    torque, ``thrust_requested`` the thrust command before saturation (the ID thrust when the log
    has no ``thrust_cmd``) and ``thrust`` that command clamped to the rotor limits;
    ``q_meas``/``qd_meas``, ``tau_meas`` (applied torque) and the ground truth
    ``ee_pos_gt``/``ee_vel_gt`` come from the simulator channels.
    """
    meta = log.meta
    t_ns = np.round(np.asarray(log.t, dtype=np.float64) * _NS).astype(np.int64)
    collected = Collected()
    requested = log.thrust_cmd if log.thrust_cmd is not None else log.thrust
    for qname, spec in QUANTITIES.items():
        if spec.log_field is None or spec.log_topic is None:
            continue
        values: np.ndarray | None = getattr(log, spec.log_field)
        if qname == "thrust_requested":
            values = requested
        elif qname == "thrust":
            values = np.clip(requested, meta.thrust_min, meta.thrust_max)
        if values is None:
            collected.skipped.append(Skipped(qname, "the dynarm log has no such channel"))
            continue
        topic = spec.log_topic
        arr = np.asarray(values, dtype=np.float64).reshape(t_ns.size, -1)
        for j, label in enumerate(labels_of(spec, meta.joint_names, meta.rotor_names)):
            collected.add(qname, label, topic, Series(t_ns, arr[:, j].copy()), spec.interp)
        collected.stamps[topic] = t_ns
        use = collected.uses.get(topic)
        quantities = (*use.quantities, qname) if use else (qname,)
        collected.uses[topic] = TopicUse(
            topic=topic,
            msgtype="dynarm log channel",
            count=int(t_ns.size),
            time_source="header",
            rate_hz=float(meta.rate_hz),
            quantities=quantities,
            type_source="dynarm",
        )
    return collected


def dataset_from_log(log: LogData, rate_hz: float | None = None) -> Dataset:
    """A :class:`Dataset` of a dynarm log (on its own steps unless ``rate_hz`` is given)."""
    name = Path(log.path).stem if log.path else log.meta.scenario_name
    ds = assemble(
        collect_log(log),
        name=name,
        files=[log.path] if log.path else [],
        source_format=FORMAT_DYNARM,
        topic_map="",
        grid_topic="/dynarm/joints",
        rate_hz=rate_hz,
    )
    ds.log = log if rate_hz is None else None
    ds.scenario_yaml = log.meta.scenario_yaml
    return ds
