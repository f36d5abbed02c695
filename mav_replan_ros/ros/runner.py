"""The jazzy ``main()`` of every node: init, spin, clean shutdown on Ctrl-C or SIGTERM."""
from __future__ import annotations

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor


def spin_node(factory, args=None, threads: int = 1) -> int:
    """Create the node with ``factory()`` and spin it until shutdown (threads > 1: multi-threaded)."""
    rclpy.init(args=args)
    node = factory()
    try:
        if threads > 1:
            ex = MultiThreadedExecutor(num_threads=threads)
            ex.add_node(node)
            ex.spin()
        else:
            rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
