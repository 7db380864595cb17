"""The compiled kernels of the flight log's open chunk (:mod:`dynarm_cli.log.chunk_store`).

* :func:`put_step` — one templated step's message records into a
  :class:`~dynarm_cli.log.chunk_store.ChunkStore`'s buffer, counted in its state;
* :func:`group_messages` — a finished chunk's message indices from its message table.

A module of its own so that importing the log writer (``dynarm --help``) does not import numba.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic
from numpy.typing import NDArray

_TAIL = 11  # sequence, log and publish time start after opcode (1), length (8), channel (2)
_TAIL_SIZE = 20


def _copy_bytes_intrinsic(
    typingctx: Any, dst: Any, dst_at: Any, src: Any, src_at: Any, size: Any
) -> tuple[Any, Callable[..., Any]]:
    """``dst[dst_at : dst_at + size] = src[src_at : src_at + size]`` as one ``memcpy`` (1-D
    ``uint8`` arrays, not overlapping; no bounds check: the caller's). numba's slice assignment
    copies element by element, ~0.5 ns a byte; a step is ~9 kB."""
    sig = types.void(dst, types.intp, src, types.intp, types.intp)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        d = context.make_array(signature.args[0])(context, builder, args[0])
        s = context.make_array(signature.args[2])(context, builder, args[2])
        to = builder.gep(d.data, [args[1]])
        frm = builder.gep(s.data, [args[3]])
        cgutils.raw_memcpy(builder, to, frm, args[4], 1)
        return context.get_dummy_value()

    return sig, codegen


_copy_bytes: Any = intrinsic(_copy_bytes_intrinsic)


@njit(cache=True, nogil=True)
def put_step(
    buf: NDArray[np.uint8],
    state: NDArray[np.int64],
    template: NDArray[np.uint8],
    plan: NDArray[np.int64],
    runs: NDArray[np.int64],
    source: NDArray[np.uint8],
    dynamic: NDArray[np.uint8],
    table: NDArray[np.int64],
    time_ns: int,
) -> int:
    """Write one step's message records at ``buf[fill:]`` and their rows at ``table[count:]``,
    then count the step: ``state`` = (fill, count, steps, last time [ns], chunk size) of a
    :class:`~dynarm_cli.log.chunk_store.ChunkStore`, updated here at the end, so that the step is in the store whole or not
    at all (a signal's Python handler runs between bytecodes, never inside this call).

    Returns 1 when the open chunk now ends past the chunk size (a chunk to finish), 0 when not,
    −1 when the step does not fit the buffer or the table (nothing written:
    :meth:`~dynarm_cli.log.chunk_store.ChunkStore.reserve`, then again).

    ``plan`` rows (one per record, in order): (0, start, end, channel) for ``template[start:
    end]``, (1, start, end, channel) for ``dynamic[start:end]`` (its header's step fields are
    set from the source); ``runs`` rows (record, offset in it, source offset, length), by record:
    the bytes of the step's ``source`` (values, stamp, step fields) each record takes.
    """
    fill, count = state[0], state[1]
    if (
        fill + (template.shape[0] + dynamic.shape[0]) > buf.shape[0]
        or count + plan.shape[0] > table.shape[0]
    ):
        return -1
    tail = source.shape[0] - _TAIL_SIZE
    r = 0
    for j in range(plan.shape[0]):
        start, end = plan[j, 1], plan[j, 2]
        n = end - start
        if plan[j, 0] == 0:
            _copy_bytes(buf, fill, template, start, n)
        else:
            _copy_bytes(buf, fill, dynamic, start, n)
            _copy_bytes(buf, fill + _TAIL, source, tail, _TAIL_SIZE)
        while r < runs.shape[0] and runs[r, 0] == j:
            _copy_bytes(buf, fill + runs[r, 1], source, runs[r, 2], runs[r, 3])
            r += 1
        table[count, 0] = plan[j, 3]
        table[count, 1] = time_ns
        table[count, 2] = fill
        table[count, 3] = fill + n
        count += 1
        fill += n
    state[0] = fill
    state[1] = count
    state[2] += 1
    state[3] = time_ns
    return 1 if fill > state[4] else 0


@njit(cache=True, nogil=True)
def group_messages(
    rows: NDArray[np.int64],
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.uint64]]:
    """A chunk's message indices from its table ``rows`` (channel, time, offset, end): the
    channels in the order they first appear, their message counts, and every (time, offset)
    entry grouped by channel in that order (each channel's in file order)."""
    n = rows.shape[0]
    top = 0
    for i in range(n):
        top = max(top, rows[i, 0])
    rank = np.full(top + 1, -1, dtype=np.int64)
    order = np.empty(n, dtype=np.int64)
    k = 0
    for i in range(n):
        c = rows[i, 0]
        if rank[c] < 0:
            rank[c] = k
            order[k] = c
            k += 1
    counts = np.zeros(k, dtype=np.int64)
    for i in range(n):
        counts[rank[rows[i, 0]]] += 1
    at = np.zeros(k, dtype=np.int64)
    for j in range(1, k):
        at[j] = at[j - 1] + counts[j - 1]
    entries = np.empty((n, 2), dtype=np.uint64)
    for i in range(n):
        j = rank[rows[i, 0]]
        entries[at[j], 0] = rows[i, 1]
        entries[at[j], 1] = rows[i, 2]
        at[j] += 1
    return order[:k].copy(), counts, entries
