"""THE recorded run: quantity registry, the dataset, one adapter per source, exports.

* :mod:`~dynarm_cli.runs.quantities` — the registry of quantities (name, unit, shape);
* :mod:`~dynarm_cli.runs.dataset` — :class:`~dynarm_cli.runs.dataset.Dataset`, a run on one grid;
* :mod:`~dynarm_cli.runs.sources` — the adapters: dynarm MCAP logs
  (:mod:`~dynarm_cli.runs.sources.dynarm`), ROS 1 and ROS 2 bags
  (:mod:`~dynarm_cli.runs.sources.bags`), and source detection;
* :mod:`~dynarm_cli.runs.load` — :func:`~dynarm_cli.runs.load.load_dataset` from any source;
* :mod:`~dynarm_cli.runs.export` — CSV / Parquet, written once.

Nothing is imported eagerly (``import dynarm_cli.runs`` does not load rosbags or pyarrow).
"""
