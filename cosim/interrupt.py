"""Ctrl-C (SIGINT): noticed whatever it interrupts, held over the steps it must not cut."""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["Watch", "held", "watching"]


class Watch:
    """What :func:`watching` saw: ``pressed`` is True once Ctrl-C came."""

    def __init__(self) -> None:
        self.pressed = False


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@contextmanager
def watching() -> Iterator[Watch]:
    """Note every Ctrl-C and raise KeyboardInterrupt for it, as Python does.

    The note survives what a run may turn the KeyboardInterrupt into: an FMU whose Python
    code it hits reports an FMI error, and a callback from C drops it (Python's
    "Exception ignored" report of it is left out). Only in the main thread (where Python
    handles signals); elsewhere this yields a Watch that stays unpressed.
    """
    watch = Watch()
    if not _main_thread():
        yield watch
        return

    def interrupt(signum: int, frame: object) -> None:
        watch.pressed = True
        raise KeyboardInterrupt

    report = sys.unraisablehook

    def unraisable(info: sys.UnraisableHookArgs) -> None:
        if not (watch.pressed and isinstance(info.exc_value, KeyboardInterrupt)):
            report(info)

    previous = signal.signal(signal.SIGINT, interrupt)
    sys.unraisablehook = unraisable
    try:
        yield watch
    finally:
        signal.signal(signal.SIGINT, previous)
        sys.unraisablehook = report


@contextmanager
def held() -> Iterator[None]:
    """Hold Ctrl-C over a block that must not be cut; it takes effect when the block ends.

    During the block SIGINT is blocked in this thread, so the threads and processes the
    block starts inherit a blocked SIGINT (a local cluster's workers never get the
    terminal's Ctrl-C), and a Ctrl-C that reaches another thread is only noted. At the
    end the handler in place before gets it: by default a KeyboardInterrupt is raised.
    Outside the main thread the block just runs.
    """
    if not _main_thread():
        yield
        return
    noted: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: noted.append(signum))
    if previous is None:  # a handler not installed from Python: restore the default
        previous = signal.SIG_DFL
    block = hasattr(signal, "pthread_sigmask")  # POSIX
    if block:
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if block:  # a Ctrl-C pending meanwhile reaches `previous` now
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
        if noted and callable(previous):
            previous(signal.SIGINT, None)
        elif noted and previous == signal.SIG_DFL:
            raise KeyboardInterrupt
