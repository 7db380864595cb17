"""Export a :class:`Dataset` as one table: one row per grid time, one column per quantity.

Columns: ``t`` [s] from the first grid point, then ``<quantity>.<label>`` in the order of
:data:`~dynarm_cli.ingest.topic_map.QUANTITIES` (``q_meas.<joint>``, ``tau.<joint>``,
``thrust.<rotor>``, ``ee_pos_target.x``, ...), scalar quantities as ``<quantity>``
(``solve_time`` [s], ``is_transforming`` 0/1). Missing values are empty cells (CSV) or nulls
(Parquet), so ``pandas.read_csv`` / ``pandas.read_parquet`` give NaN. The Parquet file carries the
provenance (files, grid, alignment, units) as JSON under the schema metadata key ``dynarm``.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Literal

import numpy as np

from dynarm_cli.ingest.dataset import Dataset
from dynarm_cli.ingest.errors import BagWriteError
from dynarm_cli.log.atomic import atomic_write

ExportFormat = Literal["csv", "parquet"]


def column_units(dataset: Dataset) -> dict[str, str]:
    """Column → SI unit."""
    out = {"t": "s"}
    for q in dataset.ordered():
        out.update(dict.fromkeys(q.columns(), q.unit))
    return out


def _cell(value: float) -> str:
    return repr(value) if math.isfinite(value) else ""


def export_dataset(dataset: Dataset, out: Path, fmt: ExportFormat) -> Path:
    """Write the aligned data of ``dataset`` to ``out`` atomically.

    Args:
        dataset: the run.
        out: target file.
        fmt: ``csv`` (values as shortest exact float text, empty cell for NaN) or ``parquet``
            (float64 columns, nulls for NaN, provenance in the schema metadata).

    Returns:
        ``out``.

    Raises:
        BagWriteError: unknown format.
    """
    out = Path(out)
    columns = dataset.columns()
    matrix = dataset.matrix()
    if fmt == "csv":
        with atomic_write(out) as tmp, open(tmp, "w", newline="", encoding="utf-8") as f:
            writer = csv.writer(f, lineterminator="\n")
            writer.writerow(columns)
            writer.writerows([_cell(v) for v in row] for row in matrix.tolist())
        return out
    if fmt == "parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        arrays = [
            pa.array(matrix[:, i], type=pa.float64(), mask=~np.isfinite(matrix[:, i]))
            for i in range(len(columns))
        ]
        meta = {
            "provenance": dataset.provenance(),
            "units": column_units(dataset),
            "skipped": [s.as_dict() for s in dataset.skipped],
        }
        table = pa.Table.from_arrays(arrays, names=columns).replace_schema_metadata(
            {"dynarm": json.dumps(meta, allow_nan=False, default=str)}
        )
        with atomic_write(out) as tmp:
            pq.write_table(table, tmp)
        return out
    raise BagWriteError(f"export format {fmt!r} unknown (allowed: csv, parquet)")
