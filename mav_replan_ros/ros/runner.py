"""The jazzy ``main()`` of every node: init, spin, clean shutdown on Ctrl-C or SIGTERM."""

from __future__ import annotations

import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor

from ..core.errors import InputError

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


def spin_node(factory, args=None, threads: int = 1) -> int:
    """Create the node with ``factory()`` and spin it until shutdown (threads > 1: multi-threaded).

    A bad parameter or configuration (InputError, ValueError from the node's set-up) ends the
    process with one line on stderr and exit status 2, not a traceback."""
    rclpy.init(args=args)
    try:
        node = factory()
    except (InputError, ValueError) as exc:
        print(f"{getattr(factory, '__name__', 'node')}: error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    try:
        if threads > 1:
            ex = MultiThreadedExecutor(num_threads=threads)
            ex.add_node(node)
            ex.spin()
        else:
            rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:  # a crash in flight is re-raised; one in the shutdown's race is said in a line
        if not _shutting_down():
            raise
        print(f"{getattr(factory, '__name__', 'node')}: at shutdown: {type(exc).__name__}: {exc}", file=sys.stderr)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
