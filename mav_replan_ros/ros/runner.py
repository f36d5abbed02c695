"""The jazzy ``main()`` of every node: init, spin, clean shutdown on Ctrl-C or SIGTERM.

Every node process spins on rclpy's EventsExecutor, one thread whose dispatch is C++. Measured
on case 2 in lockstep (``mav-replan launch --scenario case2 --lockstep``, 2 cores): the graph's
node processes took 76 s of CPU on the Python executors (the replanner's three-thread
MultiThreadedExecutor 33 s, most of it rebuilding its wait set; its own callbacks under 2 s) and
26-29 s on the EventsExecutor; the flight 54.5 s of wall time against 21-27 s.

A callback's exception is logged by the EventsExecutor (a line and where it was raised) and then
raised here: in flight it ends the process with its traceback, in the shutdown's race it is one
line of the node's after the executor's."""

from __future__ import annotations

import os
import signal
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor

from ..core.errors import InputError
from ..runtime.parent_death import die_with_parent

LAUNCHER_ENV = "MAV_LAUNCHER_PID"  # set by the launcher in its node processes' environment: its pid
SPIN_S = 0.1  # how often the spin looks whether the context was shut down
SHUTDOWN_GRACE_S = 1.0  # how long a signal's shutdown may trail the exception it caused in a callback


def _shutting_down() -> bool:
    """True once the context is shut down, or is within ``SHUTDOWN_GRACE_S``: rclpy shuts it down on
    SIGINT/SIGTERM from a thread of its own, so a callback the signal interrupted may raise first
    (an RCLError from a wait set being built, or whatever the interrupted library makes of it)."""
    deadline = time.monotonic() + SHUTDOWN_GRACE_S
    while rclpy.ok():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)
    return True


def events_executor(context=None):
    """rclpy's EventsExecutor on ``context`` (None: the default). It enables faulthandler on
    ``sys.stderr``, which needs a file: where ``sys.stderr`` is none (a caller's tee, a notebook),
    on the process's own stderr."""
    saved = sys.stderr
    try:
        saved.fileno()
    except (AttributeError, OSError, ValueError):  # (io.UnsupportedOperation is both of the last two)
        sys.stderr = sys.__stderr__
    try:
        return EventsExecutor(context=context)
    finally:
        sys.stderr = saved


def spin_node(factory, args=None) -> int:
    """Create the node with ``factory()`` and spin it on an EventsExecutor until shutdown.

    A bad parameter or configuration (InputError, ValueError from the node's set-up) ends the
    process with one line on stderr and exit status 2, not a traceback. Started by the launcher
    (``LAUNCHER_ENV``), the node is sent SIGTERM when the launcher ends, however it ended, and one
    whose launcher has ended already exits at once with status 1."""
    launcher = int(os.environ.get(LAUNCHER_ENV, "0") or 0)
    if launcher and not die_with_parent(launcher, signal.SIGTERM):
        print(f"{getattr(factory, '__name__', 'node')}: its launcher {launcher} has ended", file=sys.stderr)
        return 1
    rclpy.init(args=args)
    try:
        node = factory()
    except (InputError, ValueError) as exc:
        print(f"{getattr(factory, '__name__', 'node')}: error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    try:
        ex = events_executor()
        ex.add_node(node)
        try:
            while rclpy.ok():  # (its spin() was seen not to return at a shutdown: spun in steps)
                ex.spin_once(timeout_sec=SPIN_S)
        finally:
            ex.shutdown(timeout_sec=SHUTDOWN_GRACE_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:  # a crash in flight is re-raised; one in the shutdown's race is said in a line
        if not _shutting_down():
            raise
        print(f"{getattr(factory, '__name__', 'node')}: at shutdown: {type(exc).__name__}: {exc}", file=sys.stderr)
    finally:
        # a second SIGINT (a terminal's Ctrl-C reaches every process of the launch, then the
        # launcher's own) would interrupt the clean-up with a traceback; SIGTERM still ends it
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
