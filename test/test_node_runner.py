"""A node's main (``ros/runner.py``): a callback's crash in flight ends the process with its
traceback; an exception a callback raises while the context shuts down is one line of the node's,
status 0 (the EventsExecutor logs the exception and where it was raised before it)."""

import os
import subprocess
import sys

import pytest

pytest.importorskip("rclpy")

from graph_rig import fresh_domain

CHILD = """
import rclpy
from rclpy.node import Node
from mav_replan_ros.ros.runner import spin_node

class Failing(Node):
    def __init__(self):
        super().__init__("failing")
        self.create_timer(0.01, self.tick)

    def tick(self):
        if {shut_down_first}:
            rclpy.try_shutdown()
        raise RuntimeError("boom")

raise SystemExit(spin_node(Failing))
"""


def _run(shut_down_first: bool) -> subprocess.CompletedProcess:
    env = dict(os.environ, ROS_DOMAIN_ID=str(fresh_domain()))
    code = CHILD.format(shut_down_first=shut_down_first)
    argv = [sys.executable, "-c", code]
    return subprocess.run(argv, check=False, env=env, capture_output=True, text=True, timeout=60)


def test_a_callbacks_crash_in_flight_ends_the_node_with_its_traceback():
    p = _run(shut_down_first=False)
    assert p.returncode == 1 and "Traceback" in p.stderr, p.stderr
    assert p.stderr.strip().splitlines()[-1] == "RuntimeError: boom", p.stderr


def test_a_callbacks_exception_in_the_shutdowns_race_is_one_line_and_status_0():
    p = _run(shut_down_first=True)
    assert p.returncode == 0, p.stderr
    lines = p.stderr.strip().splitlines()
    assert lines[-1] == "Failing: at shutdown: RuntimeError: boom" and "Traceback" not in p.stderr, p.stderr
    assert "Exception in 'timers' callback: boom" in lines[0], p.stderr  # the executor's log line
