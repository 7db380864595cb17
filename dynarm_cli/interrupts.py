"""SIGINT and SIGTERM as one orderly stop: :class:`Interrupted`, raised where it is safe.

Two building blocks, usable by any command (and by a sweep's processes):

* :func:`handle_signals` — while active, SIGINT and SIGTERM raise :class:`Interrupted` in the
  main thread (SIGTERM thus takes the same path as Ctrl-C: ``finally`` blocks and context
  managers run, temporary files are removed, a partial log is closed). The previous handlers are
  restored on exit. After the first signal further ones are ignored until the context ends, so a
  second Ctrl-C cannot break the clean-up that the first one started.
* :func:`deferred_signals` — a critical section (a log step, the close of a file, a rename):
  a signal that arrives inside it is held and delivered when the section ends, so a file is never
  left half-way through a record. It works with or without :func:`handle_signals`: without it the
  signal is re-delivered to whatever handler was installed (Python's default raises
  ``KeyboardInterrupt``).

:class:`Interrupted` derives from ``BaseException`` (not ``KeyboardInterrupt``): click and typer
turn a ``KeyboardInterrupt`` into a silent exit code, and ``except Exception`` must not swallow a
stop. Library code never prints; :func:`add_note` lets a layer say what it kept (e.g. the writer's
``partial log kept: DIR/sim.partial.mcap``) for the CLI's one line.
"""

from __future__ import annotations

import _signal
import contextlib
import os
import signal
import threading
from collections.abc import Iterator
from types import FrameType, TracebackType
from typing import Any

__all__ = [
    "HANDLED_SIGNALS",
    "Interrupted",
    "add_note",
    "deferred_signals",
    "exception_notes",
    "handle_signals",
    "interrupt_in_chain",
    "received_signal",
]

#: The signals that stop a command in order.
HANDLED_SIGNALS: tuple[signal.Signals, ...] = (signal.SIGINT, signal.SIGTERM)


class Interrupted(BaseException):
    """The process got SIGINT or SIGTERM; raised by the handler of :func:`handle_signals`.

    Attributes:
        signum: the signal number.
        at_time: time [s] of the last step of a run kept as a partial log (set by the log
            writer), else ``None``.
    """

    def __init__(self, signum: int) -> None:
        self.signum = int(signum)
        self.at_time: float | None = None
        super().__init__(self.signal_name)

    @property
    def signal_name(self) -> str:
        """``"SIGINT"``, ``"SIGTERM"``, …"""
        try:
            return signal.Signals(self.signum).name
        except ValueError:  # pragma: no cover - only the handled signals are raised
            return f"signal {self.signum}"

    @property
    def exit_code(self) -> int:
        """The shell's code of a process killed by the signal: 128 + signum (130, 143)."""
        return 128 + self.signum

    def __reduce__(self) -> tuple[Any, ...]:
        """Picklable (a sweep's worker may send it back)."""
        return (type(self), (self.signum,), {"at_time": self.at_time})


class _State:
    """Per-process signal state, touched only from the main thread."""

    def __init__(self) -> None:
        self.handling = 0  # depth of handle_signals()
        self.stopping = False  # an Interrupted has been raised; ignore further signals
        self.depth = 0  # depth of deferred_signals()
        self.pending: int | None = None  # a signal held by a critical section
        self.raised: int | None = None  # the signal of the Interrupted raised, if any
        self.held: int | None = None  # a signal held in a callback frame, delivered again
        self.alarm_saved: tuple[Any] | None = None  # SIGALRM's handler while re-delivering


_STATE = _State()


#: Frames where an exception raised by the handler would be lost: llvmlite calls back into
#: Python from C through ctypes while numba compiles, and ctypes prints and drops an exception
#: raised in a callback ("Exception ignored on calling ctypes callback function"), so the run
#: went on for seconds after a Ctrl-C. Inside them the signal is held and delivered again.
_CALLBACK_FRAME_MARKERS = (f"{os.sep}llvmlite{os.sep}",)
#: Period [s] of the re-delivery of a signal held in such a frame.
REDELIVERY_PERIOD = 0.02


def _in_callback_frame(frame: FrameType | None) -> bool:
    """Whether ``frame`` or one of its callers runs llvmlite's Python code."""
    depth = 0
    while frame is not None and depth < 64:
        filename = frame.f_code.co_filename
        if any(marker in filename for marker in _CALLBACK_FRAME_MARKERS):
            return True
        frame, depth = frame.f_back, depth + 1
    return False


def _arm_redelivery() -> None:
    """Deliver the held signal again in :data:`REDELIVERY_PERIOD` (SIGALRM, main thread)."""
    state = _STATE
    if state.alarm_saved is None:
        state.alarm_saved = (signal.getsignal(signal.SIGALRM),)
        signal.signal(signal.SIGALRM, _redeliver)
    signal.setitimer(signal.ITIMER_REAL, REDELIVERY_PERIOD)


def _disarm_redelivery() -> None:
    state = _STATE
    if state.alarm_saved is not None:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        (previous,) = state.alarm_saved
        signal.signal(signal.SIGALRM, previous if previous is not None else signal.SIG_DFL)
        state.alarm_saved = None


def _redeliver(_signum: int, frame: FrameType | None) -> None:
    """SIGALRM: raise the signal held in a callback frame, once out of it (or hold it on)."""
    state = _STATE
    held = state.held
    if held is None:
        _disarm_redelivery()
        return
    if _in_callback_frame(frame):
        signal.setitimer(signal.ITIMER_REAL, REDELIVERY_PERIOD)
        return
    state.held = None
    _disarm_redelivery()
    _on_signal(held, frame)


def _on_signal(signum: int, frame: FrameType | None) -> None:
    """Hold the signal inside a critical section, else raise :class:`Interrupted` once."""
    state = _STATE
    if state.depth > 0:
        if state.pending is None:
            state.pending = signum
        return
    if state.stopping:
        return
    if _in_callback_frame(frame):  # the exception would be dropped: deliver it again soon
        if state.held is None:
            state.held = signum
        _arm_redelivery()
        return
    state.stopping = True
    state.raised = signum
    raise Interrupted(signum)


def _in_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@contextlib.contextmanager
def handle_signals() -> Iterator[None]:
    """Turn SIGINT and SIGTERM into :class:`Interrupted` while the block runs (main thread).

    A signal ignored by the parent (``SIG_IGN``, as a non-interactive shell does for SIGINT of
    background jobs) is handled too: a stop that a user sends is obeyed. Outside the main thread
    this does nothing (Python delivers signals to the main thread only).
    """
    if not _in_main_thread():
        yield
        return
    state = _STATE
    previous = {s: signal.getsignal(s) for s in HANDLED_SIGNALS}
    for s in HANDLED_SIGNALS:
        signal.signal(s, _on_signal)
    state.handling += 1
    try:
        yield
    finally:
        state.handling -= 1
        if state.handling == 0:
            for s, handler in previous.items():
                signal.signal(s, handler if handler is not None else signal.SIG_DFL)
            _disarm_redelivery()
            state.stopping = False
            state.pending = None
            state.raised = None
            state.held = None


class _Deferred:
    """The context manager of :func:`deferred_signals` (a class: it runs once per log step)."""

    __slots__ = ("_saved",)

    def __init__(self) -> None:
        self._saved: dict[signal.Signals, Any] | None = None

    def __enter__(self) -> None:
        if not _in_main_thread():
            return
        state = _STATE
        if state.depth == 0 and state.handling == 0:
            # no handle_signals(): hold signals with our handler for the section's duration
            # _signal: the C functions behind signal.getsignal/signal, without the enum
            # conversions of their wrappers (this runs twice per log step)
            saved = {s: _signal.getsignal(s) for s in HANDLED_SIGNALS}
            self._saved = {s: h for s, h in saved.items() if h is not None}
            for s in self._saved:
                _signal.signal(s, _on_signal)
        state.depth += 1

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if not _in_main_thread():
            return
        state = _STATE
        state.depth -= 1
        if state.depth > 0:
            return
        pending, state.pending = state.pending, None
        saved, self._saved = self._saved, None
        if saved is not None:
            for s, handler in saved.items():
                _signal.signal(s, handler)
            if pending is not None:
                signal.raise_signal(pending)  # to the restored handler (default: KeyboardInterrupt)
            return
        if pending is not None and not state.stopping:
            state.stopping = True
            state.raised = pending
            raise Interrupted(pending)


def deferred_signals() -> _Deferred:
    """A critical section: SIGINT/SIGTERM arriving inside it take effect when it ends.

    Nestable and cheap under :func:`handle_signals` (a counter); without it each outermost
    section installs a holding handler and restores the previous one. Keep sections short (one
    log step, one close, one rename): the stop waits for them.
    """
    return _Deferred()


def received_signal() -> int | None:
    """The signal whose :class:`Interrupted` was raised in this :func:`handle_signals` block,
    else one still held for re-delivery (it arrived in a callback frame and the block's work
    ended within :data:`REDELIVERY_PERIOD`, before it could be raised).

    Lets the CLI notice an interrupt that library code swallowed (an exception raised inside a
    ``__del__`` or a weakref callback is only printed by Python) or that came too late to be
    raised, so a signalled run never exits 0.
    """
    state = _STATE
    return state.raised if state.raised is not None else state.held


def interrupt_in_chain(exc: BaseException) -> Interrupted | None:
    """The :class:`Interrupted` that ``exc`` is, or was raised while handling (its
    ``__context__`` / ``__cause__`` chain): e.g. a library's clean-up failing on the state the
    interrupt left (matplotlib's PDF writer closing a half-written page)."""
    seen: set[int] = set()
    current: BaseException | None = exc
    while current is not None and id(current) not in seen:
        if isinstance(current, Interrupted):
            return current
        seen.add(id(current))
        current = current.__cause__ or current.__context__
    return None


def add_note(exc: BaseException, note: str) -> None:
    """Attach a one-line ``note`` to ``exc`` (``BaseException.add_note`` of Python ≥ 3.11, the
    same ``__notes__`` list on 3.10); the CLI appends the notes to its one line."""
    adder = getattr(exc, "add_note", None)
    if callable(adder):
        adder(note)
    else:  # pragma: no cover - Python 3.10
        exc.__notes__ = [*exception_notes(exc), note]  # type: ignore[attr-defined]


def exception_notes(exc: BaseException) -> list[str]:
    """The notes attached to ``exc`` (:func:`add_note`)."""
    return [str(n) for n in getattr(exc, "__notes__", ()) or ()]
