"""The launcher activates no node before the recorder subscribes to every managed node's
lifecycle transitions (volatile: one published before the recorder's reader matched is lost)."""

import pytest

pytest.importorskip("rclpy")

from mav_replan_ros.ros import topics as T
from mav_replan_ros.ros.launch import launchers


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


def test_the_activations_wait_until_every_transition_topic_is_subscribed_to():
    g = _Graph(T.TRANSITION_EVENTS)
    assert launchers._recorder_listens(g, True, g) == ""
    assert g.seen == set(T.TRANSITION_EVENTS) and g.spins == len(T.TRANSITION_EVENTS)


def test_without_a_recording_nothing_is_waited_for():
    g = _Graph(T.TRANSITION_EVENTS)
    assert launchers._recorder_listens(g, False, g) == "" and g.spins == 0


def test_a_node_that_died_ends_the_wait():
    g = _Graph(())  # nothing ever comes up
    assert launchers._recorder_listens(g, True, g, abort=lambda: g.spins >= 3) == "" and g.spins == 3
