"""The launcher activates no node before the recorder subscribes to every managed node's
lifecycle transitions (volatile: one published before the recorder's reader matched is lost)."""

import pytest

pytest.importorskip("rclpy")

from lifecycle_msgs.msg import Transition

from mav_replan_ros.ros import topics as T
from mav_replan_ros.ros.launch import launchers
from mav_replan_ros.ros.launch.lifecycle import LifecycleDriver


class _Graph:
    """A monitor node's view of the graph in which the transition topics come up one per spin."""

    def __init__(self, topics):
        self.pending = list(topics)
        self.seen: set[str] = set()
        self.spins = 0

    def spin_once(self, timeout_sec):
        self.spins += 1
        if self.pending:
            self.seen.add(self.pending.pop())

    def count_subscribers(self, topic):
        return int(topic in self.seen)

    def count_publishers(self, topic):
        return int(topic in self.seen)

    def get_logger(self):
        return self

    def warning(self, text):
        self.warned = text


def test_the_activations_wait_until_every_transition_topic_is_subscribed_to():
    g = _Graph(T.TRANSITION_EVENTS)
    assert launchers._recorder_listens(g, True, g) == ""
    assert g.seen == set(T.TRANSITION_EVENTS) and g.spins == len(T.TRANSITION_EVENTS)


def test_without_a_recording_nothing_is_waited_for():
    g = _Graph(T.TRANSITION_EVENTS)
    assert launchers._recorder_listens(g, False, g) == "" and g.spins == 0


def test_a_node_that_died_ends_the_wait_as_a_failure():
    g = _Graph(())  # nothing ever comes up
    assert launchers._recorder_listens(g, True, g, abort=lambda: g.spins >= 3) == "a node process ended"
    assert g.spins == 3


def test_the_recorder_is_listened_for_once_it_is_configured_before_any_other_node_is(monkeypatch):
    done = []
    driver = LifecycleDriver.__new__(LifecycleDriver)  # (its service clients are not needed here)
    monkeypatch.setattr(driver, "transition", lambda name, t, *a: done.append((name, t)) or "", raising=False)
    order = ("mav_recorder", "mav_fault_detector", "mav_simulator")
    assert driver.bring_up(order, after_first=lambda: done.append("listened") or "") == ""
    configure, activate = Transition.TRANSITION_CONFIGURE, Transition.TRANSITION_ACTIVATE
    assert done == [
        ("mav_recorder", configure),
        "listened",
        ("mav_fault_detector", configure),
        ("mav_simulator", configure),
        *[(n, activate) for n in order],
    ]
    assert driver.bring_up(order, after_first=lambda: "a node process ended") == "a node process ended"
