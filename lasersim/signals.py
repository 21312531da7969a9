"""Termination signals as an exception, so that staged output is cleaned up before the process ends.

Inside :func:`signals_as_exceptions` (the ``lasersim`` command runs in one), SIGTERM, SIGHUP and
SIGINT raise :class:`Interrupted` in the main thread instead of killing the process (SIGTERM,
SIGHUP) or raising ``KeyboardInterrupt`` (SIGINT). ``finally`` blocks and context managers then
run as for any error: a staged output folder is deleted and the previous output left as it was.
The conventional exit status is ``128 + signal number``: 143 (SIGTERM), 129 (SIGHUP), 130 (SIGINT).

Only the first signal raises; later ones are ignored until the block ends, so that the clean-up
itself cannot be interrupted. :func:`deferred_signals` holds a signal back over a short critical
section (the swap of an output folder) and raises it at the end of the section.

A handler's exception can be lost: raised while C code runs a Python callback (numba's compiler,
through llvmlite, for one), it is printed and dropped there, and the run goes on. So the points
that publish output (:func:`~lasersim.output_folder.staged_output_folder`'s swap,
:func:`~lasersim.output_folder.staged_file`'s rename, a JSON Lines append, the end of a command)
call :func:`raise_if_interrupted`, which raises the signal's :class:`Interrupted` again: a run that
received a signal publishes nothing and ends with its exit status. A handler's exception can also
come out wrapped: raised while ctypes converts a call's arguments (an EGL call of the offscreen
renderer, for one), it becomes a ``ctypes.ArgumentError`` that keeps only its message.
:func:`received_signal` says whether a signal has been received, so that the command ends with its
status whatever error follows (:func:`lasersim.cli.run_guarded`).
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

SIGNALS = (signal.SIGTERM, signal.SIGHUP, signal.SIGINT)
"""The signals turned into :class:`Interrupted`."""


class Interrupted(BaseException):
    """The process received a termination signal (a ``BaseException``, like ``KeyboardInterrupt``).

    Attributes:
        signum: The signal number.
        exit_code: ``128 + signum``, the shell's convention.
    """

    def __init__(self, signum: int) -> None:
        self.signum = int(signum)
        self.exit_code = 128 + self.signum
        super().__init__(f"interrupted by {signal.Signals(self.signum).name}")


class _State:
    active = False  # inside signals_as_exceptions
    deferring = 0  # depth of deferred_signals blocks
    pending: int | None = None
    received: int | None = None  # the signal that raised (the rest are ignored; raise_if_interrupted raises it again)


def _handler(signum: int, frame) -> None:
    if _State.received is not None:
        return
    if _State.deferring:
        _State.pending = _State.pending or signum
        return
    _State.received = signum
    raise Interrupted(signum)


def received_signal() -> int | None:
    """The signal that raised :class:`Interrupted` in the current :func:`signals_as_exceptions` block, or None
    (also outside the main thread, where the block's handlers do not act)."""
    if not _State.active or threading.current_thread() is not threading.main_thread():
        return None
    return _State.received


def raise_if_interrupted() -> None:
    """Raise :class:`Interrupted` once more if a signal has raised it inside :func:`signals_as_exceptions`.

    Called where output is published (module docstring): the signal's exception propagating, the
    call is never reached; reached, the exception was lost and the run must not publish.
    """
    if _State.active and _State.received is not None:  # in any thread: no thread publishes after a signal
        raise Interrupted(_State.received)


@contextmanager
def signals_as_exceptions() -> Iterator[None]:
    """Raise :class:`Interrupted` on SIGTERM, SIGHUP and SIGINT inside the block (main thread only).

    Outside the main thread (where Python cannot install handlers) the block runs unchanged.
    """
    if threading.current_thread() is not threading.main_thread() or _State.active:
        yield
        return
    previous = {signum: signal.signal(signum, _handler) for signum in SIGNALS}
    _State.active, _State.pending, _State.received = True, None, None
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        _State.active, _State.pending, _State.received = False, None, None


@contextmanager
def deferred_signals() -> Iterator[None]:
    """Hold back a signal received inside the block; raise it as :class:`Interrupted` when the block ends."""
    _State.deferring += 1
    try:
        yield
    finally:
        _State.deferring -= 1
        if not _State.deferring and _State.pending is not None and _State.received is None:
            signum, _State.pending = _State.pending, None
            _State.received = signum
            raise Interrupted(signum)
