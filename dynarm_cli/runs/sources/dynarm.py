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
from dynarm_cli.runs.dataset import Dataset, Quantity, Skipped, TopicUse
from dynarm_cli.runs.quantities import QUANTITIES, labels_of
from dynarm_cli.runs.sources.collect import Collected, assemble
from dynarm_cli.runs.sources.detect import FORMAT_DYNARM
from dynarm_cli.runs.sources.tf import TfEdges, add_link_frames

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


def _empty_dataset(log: LogData, name: str) -> Dataset:
    """The dataset of a log without steps (a simulation that failed at its first step): every
    quantity of the log with zero rows, so its summary and report say "no steps" as the log's
    would."""
    meta = log.meta
    quantities = {}
    for qname, spec in QUANTITIES.items():
        if spec.log_field is None or spec.log_topic is None:
            continue
        labels = labels_of(spec, meta.joint_names, meta.rotor_names)
        quantities[qname] = Quantity(
            name=qname,
            group=spec.group,
            labels=labels,
            values=np.empty((0, len(labels))),
            unit=spec.unit,
            method="exact",
            topics=(spec.log_topic,),
        )
    return Dataset(
        name=name,
        t=np.empty(0),
        t0_ns=0,
        quantities=quantities,
        joint_names=meta.joint_names,
        rotor_names=meta.rotor_names,
        files=(log.path,) if log.path else (),
        source_format=FORMAT_DYNARM,
        grid="none: the log has no steps",
        skipped=[Skipped("every quantity", "the dynarm log has no steps")],
        t_ns=np.empty(0, dtype=np.int64),
    )


def dataset_from_log(
    log: LogData, rate_hz: float | None = None, tf: TfEdges | None = None
) -> Dataset:
    """A :class:`Dataset` of a dynarm log (on its own steps unless ``rate_hz`` is given).

    On its own steps the dataset keeps the log (:attr:`Dataset.log`): the report and the summary
    of the run are then those of the log itself. A log without steps gives a dataset without
    rows. ``tf``: the log's ``/tf`` and ``/tf_static`` transforms (:func:`read_log_tf`), which
    become the ``link_pos`` / ``link_quat`` quantities.
    """
    name = Path(log.path).stem if log.path else log.meta.scenario_name
    if log.n_steps == 0:
        ds = _empty_dataset(log, name)
    else:
        collected = collect_log(log)
        if tf is not None:
            add_link_frames(collected, tf)
        ds = assemble(
            collected,
            name=name,
            files=[log.path] if log.path else [],
            source_format=FORMAT_DYNARM,
            topic_map="",
            grid_topic="/dynarm/joints",
            rate_hz=rate_hz,
        )
    ds.log = log if rate_hz is None or log.n_steps == 0 else None
    ds.log_meta = log.meta
    ds.scenario_yaml = log.meta.scenario_yaml
    return ds


def load_log(path: Path, rate_hz: float | None = None) -> Dataset:
    """Read the dynarm MCAP log at ``path`` into a :class:`Dataset` (see
    :func:`dataset_from_log`).

    Raises:
        LogFormatError: a missing, truncated or corrupt log (from
            :func:`~dynarm_cli.log.mcap_reader.read_log`).
    """
    from dynarm_cli.log.mcap_reader import read_log

    log = read_log(Path(path))
    return dataset_from_log(log, rate_hz, read_log_tf(Path(path)))


def read_log_tf(path: Path) -> TfEdges:
    """The ``/tf`` and ``/tf_static`` transforms of a dynarm log (none in logs written before
    dynarm drew the robot).

    Raises:
        LogFormatError: a TF message that does not decode.
    """
    from dynarm_cli.log.channels import TF_MESSAGE, TF_STATIC_TOPIC, TF_TOPIC
    from dynarm_cli.log.mcap_decode import format_error, typestore
    from dynarm_cli.log.mcap_reader import read_topics

    store = typestore()
    tf = TfEdges()
    for topic, log_time, data in read_topics(Path(path), [TF_TOPIC, TF_STATIC_TOPIC]):
        try:
            msg = store.deserialize_cdr(data, TF_MESSAGE)
        except Exception as exc:
            raise format_error(
                path,
                f"is corrupt: a {topic} message at {log_time / _NS:.6f} s "
                f"does not decode ({type(exc).__name__}: {exc})",
            ) from exc
        tf.add_message(topic, msg, log_time, static=topic == TF_STATIC_TOPIC)
    return tf
