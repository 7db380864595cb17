"""``qpsolvers``, imported with SIGINT and SIGTERM held (:func:`~dynarm_cli.interrupts.deferred_signals`).

Importing qpsolvers loads its backends' extensions; proxsuite's is a nanobind module that builds
Python enums while it loads, and an exception raised inside that (an :class:`Interrupted` from a
Ctrl-C or SIGTERM landing there) makes nanobind abort the process ("Critical nanobind error:
enum_append…", SIGABRT, no partial file closed). Every dynarm module takes ``qpsolvers`` from
here, so the first import of it, whichever command makes it, runs as a critical section: a signal
that arrives meanwhile takes effect a moment later, after the import.
"""

from __future__ import annotations

from dynarm_cli.interrupts import deferred_signals

with deferred_signals():
    import qpsolvers

__all__ = ["qpsolvers"]
