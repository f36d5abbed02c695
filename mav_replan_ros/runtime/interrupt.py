"""SIGTERM as Ctrl-C for a command: a handler that raises KeyboardInterrupt and also remembers the
request. A loop whose every step is a call into an executor calls :func:`check` between steps, so
it stops even where the KeyboardInterrupt was raised inside a callback and handled there (rclpy's
Python executors log a callback's exception; the EventsExecutor was seen to raise it on)."""

from __future__ import annotations

import contextlib
import signal
import threading

_requested = threading.Event()


def _terminated(signum, frame):
    _requested.set()
    raise KeyboardInterrupt


def check() -> None:
    """Raise KeyboardInterrupt once SIGTERM has come (while :func:`sigterm_as_interrupt` holds)."""
    if _requested.is_set():
        raise KeyboardInterrupt


@contextlib.contextmanager
def sigterm_as_interrupt():
    """SIGTERM raises KeyboardInterrupt while the block runs (its default ends the process at once,
    without its clean-up). The main thread only (another cannot set handlers); the handler before
    it is put back after."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _requested.clear()
    before = signal.signal(signal.SIGTERM, _terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, before)
        _requested.clear()
