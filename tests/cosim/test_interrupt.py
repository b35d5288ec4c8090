"""Ctrl-C noticed whatever it hits (``watching``) and held over what it must not cut (``held``)."""

import ctypes
import signal
import threading

import pytest

from cosim.interrupt import held, watching


def _ctrl_c() -> None:
    """SIGINT to this thread: a process-directed one may land on another thread, late."""
    signal.pthread_kill(threading.get_ident(), signal.SIGINT)


def test_held_defers_ctrl_c_to_the_end_of_the_block():
    done = []
    with pytest.raises(KeyboardInterrupt), held():
        _ctrl_c()
        for _ in range(1000):  # bytecodes run: a handler would have raised by now
            done.append(len(done))
        done.append("end")
    assert done[-1] == "end" and len(done) == 1001


def test_held_blocks_ctrl_c_in_the_threads_the_block_starts():
    masks = []
    with held():
        mask = lambda: masks.append(signal.pthread_sigmask(signal.SIG_BLOCK, []))  # noqa: E731
        thread = threading.Thread(target=mask)
        thread.start()
        thread.join()
    assert signal.SIGINT in masks[0]
    assert signal.SIGINT not in signal.pthread_sigmask(signal.SIG_BLOCK, [])  # unblocked after


def test_held_without_ctrl_c_changes_nothing():
    before = signal.getsignal(signal.SIGINT)
    with held():
        pass
    assert signal.getsignal(signal.SIGINT) is before


def test_watching_notes_ctrl_c_also_inside_held():
    with watching() as ctrl_c:
        with pytest.raises(KeyboardInterrupt), held():
            _ctrl_c()
        assert ctrl_c.pressed


def test_watching_notes_a_ctrl_c_that_a_callback_from_c_drops(capsys):
    """ctypes reports an exception in a callback as unraisable and goes on: noted, not shown."""
    callback = ctypes.CFUNCTYPE(None)(_ctrl_c_here)
    with watching() as ctrl_c:
        callback()  # KeyboardInterrupt raised inside the callback, dropped by ctypes
        assert ctrl_c.pressed
    assert "KeyboardInterrupt" not in capsys.readouterr().err


def _ctrl_c_here() -> None:
    _ctrl_c()
    for _ in range(1000):  # the handler runs here, inside the callback
        pass
