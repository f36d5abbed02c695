"""The jazzy ``main()`` of every node: init, spin, clean shutdown on Ctrl-C or SIGTERM."""

from __future__ import annotations

import sys

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

from ..core.errors import InputError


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
    except _rclpy.RCLError:  # SIGINT shut the context down while a thread built its wait set (seen at a launch's end)
        if rclpy.ok():
            raise
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
