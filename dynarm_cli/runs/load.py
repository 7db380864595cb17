"""Load one recorded run from any source into a :class:`~dynarm_cli.runs.dataset.Dataset`.

The source is detected from the content (:func:`~dynarm_cli.runs.sources.detect.detect_format`);
each source has one adapter: :mod:`~dynarm_cli.runs.sources.dynarm` (dynarm MCAP logs) and
:mod:`~dynarm_cli.runs.sources.bags` (ROS 1 and ROS 2 bags).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from dynarm_cli.ingest.errors import BagReadError
from dynarm_cli.runs.dataset import Dataset
from dynarm_cli.runs.sources.detect import (
    _ALLOWED_INPUTS,
    FORMAT_DYNARM,
    FORMAT_ROS1,
    detect_format,
)


def load_dataset(
    paths: Sequence[Path],
    topic_map: Path | None = None,
    msg_dirs: Sequence[Path] = (),
    rate_hz: float | None = None,
    *,
    namespace: str | None = None,
    skip_unknown_types: bool = False,
) -> Dataset:
    """Load one run from a dynarm log or from one or more bags of one ROS version.

    Args:
        paths: a dynarm ``.mcap`` log, or bag inputs (ROS 2 bag directories, bare ``.mcap`` /
            ``.db3`` files, ROS 1 ``.bag`` files); several bags are merged in time order.
        topic_map: topic-map YAML (default: the shipped ``jsk_dynarm`` map); unused for dynarm
            logs.
        msg_dirs: directories with ``.msg`` files for custom types the bag does not define.
        rate_hz: resample onto a uniform grid at this rate [Hz] instead of the reference
            topic's stamps.
        namespace: robot namespace replacing ``{ns}`` in the map (default: the map's own).
        skip_unknown_types: skip topics whose type cannot be resolved (listed in
            ``Dataset.skipped``) instead of raising.

    Returns:
        The :class:`Dataset`; ``skipped`` lists every mapped topic or field that is absent or
        unusable, with the reason.

    Raises:
        BagReadError: missing, unknown, truncated or corrupt input; mixed inputs.
        MissingTopicsError: the bag has none of the map's topics.
        UnknownMessageTypeError: a mapped topic's type has no definition anywhere.
        TopicMapError: a bad topic-map file.
    """
    paths = [Path(p) for p in paths]
    if not paths:
        raise BagReadError("no input given (allowed: " + _ALLOWED_INPUTS + ")")
    if rate_hz is not None and not (rate_hz > 0.0 and np.isfinite(rate_hz)):
        raise BagReadError(f"rate: must be a positive number of Hz, got {rate_hz!r}")
    formats = [detect_format(p) for p in paths]
    if FORMAT_DYNARM in formats:
        if len(paths) != 1:
            raise BagReadError(
                f"{', '.join(map(str, paths))}: a dynarm log is one whole run: pass it alone"
            )
        from dynarm_cli.runs.sources.dynarm import load_log

        return load_log(paths[0], rate_hz)
    if len(set(formats)) > 1:
        raise BagReadError(
            f"{', '.join(map(str, paths))}: ROS 1 and ROS 2 bags cannot be one run; pass one kind"
        )
    from dynarm_cli.runs.sources.bags import load_bags

    return load_bags(
        paths,
        1 if formats[0] == FORMAT_ROS1 else 2,
        topic_map=topic_map,
        namespace=namespace,
        msg_dirs=msg_dirs,
        rate_hz=rate_hz,
        skip_unknown_types=skip_unknown_types,
    )
