"""The launch's lifecycle manager: drives the managed nodes through ``lifecycle_msgs`` services
(``<node>/change_state``, ``<node>/get_state`` in its namespace), as nav2's lifecycle manager does.

Order: configure every node (the recorder first), then activate the recorder (so it records the
others' transitions), the detector, the replanner and, once the graph listens, the simulator;
after the flight, deactivate them in the reverse order. A node that does not reach its state
ends the launch with one line naming it. Every request carries, in its transition's label, a
token made with the run's key for that node and transition (``provenance.command_token``): a
node in flight refuses a transition without one (``managed.py``)."""

from __future__ import annotations

import time
from collections.abc import Callable

from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState

from ..provenance import command_token

# configure waits for the replanner's solver child and its warm-up solve (a few s; ~20 s loaded)
TRANSITION_TIMEOUT_S = 90.0
SERVICE_TIMEOUT_S = 60.0
SHUTDOWN_TIMEOUT_S = 20.0  # a deactivate after the flight (the node has nothing left to do)
ANSWER_WAIT_S = 10.0  # then ask the node's state (a lost request or answer)
# transition -> (goal state, start state, verb)
GOALS = {
    Transition.TRANSITION_CONFIGURE: ("inactive", "unconfigured", "configure"),
    Transition.TRANSITION_ACTIVATE: ("active", "inactive", "activate"),
    Transition.TRANSITION_DEACTIVATE: ("inactive", "active", "deactivate"),
    Transition.TRANSITION_CLEANUP: ("unconfigured", "inactive", "cleanup"),
}


class LifecycleDriver:
    """Lifecycle service clients on ``node`` for ``names``, spun with ``spin_once(timeout)``;
    ``abort()`` True ends any wait at once (a node process that died); ``key``: the run's, which
    signs every transition asked."""

    def __init__(
        self,
        node,
        spin_once: Callable[[float], None],
        names: tuple[str, ...],
        abort: Callable[[], bool] = lambda: False,
        key: bytes = b"",
    ):
        self.spin_once, self.abort, self.key = spin_once, abort, key
        # relative: the nodes of the driver's own namespace
        self.change = {n: node.create_client(ChangeState, f"{n}/change_state") for n in names}
        self.get = {n: node.create_client(GetState, f"{n}/get_state") for n in names}

    def _wait(self, done: Callable[[], bool], timeout_s: float) -> bool:
        deadline = time.perf_counter() + timeout_s
        while time.perf_counter() < deadline and not self.abort():
            if done():
                return True
            self.spin_once(0.02)
        return done()

    def ready(self, name: str) -> str:
        """'' once ``name``'s lifecycle services are there, else why not."""
        if self._wait(
            lambda: self.change[name].service_is_ready() and self.get[name].service_is_ready(), SERVICE_TIMEOUT_S
        ):
            return ""
        return f"{name}: no lifecycle services in {SERVICE_TIMEOUT_S:g} s"

    def state(self, name: str) -> str:
        fut = self.get[name].call_async(GetState.Request())
        self._wait(fut.done, 10.0)
        return fut.result().current_state.label if fut.done() and fut.result() is not None else "unknown"

    def transition(self, name: str, transition: int, timeout_s: float = TRANSITION_TIMEOUT_S) -> str:
        """'' once ``name`` has made ``transition`` and reached its goal state, else one line why not.

        A request or its answer can be lost while DDS still matches the service's two topics
        (seen on CI's loaded cores: a recorder's configure never answered in 90 s). So while no
        answer has come, the node's state is asked every ``ANSWER_WAIT_S``: the goal state is
        success; the start state means the request was lost, and it is sent again; anything else
        (an intermediate state, or no answer while the node is busy in its transition) is waited
        on, until ``TRANSITION_TIMEOUT_S``."""
        goal, start, verb = GOALS[transition]
        if why := self.ready(name):
            return why
        deadline = time.perf_counter() + timeout_s
        fut = None
        while time.perf_counter() < deadline and not self.abort():
            if fut is None:
                label = command_token(self.key, name, transition) if self.key else ""
                fut = self.change[name].call_async(
                    ChangeState.Request(transition=Transition(id=transition, label=label))
                )
            if self._wait(fut.done, ANSWER_WAIT_S):
                if fut.result() is not None and fut.result().success:
                    return ""
                return f"{name} did not reach {goal}: {verb} refused (now {self.state(name)}; its log says why)"
            now = self.state(name)
            if now == goal:
                return ""
            if now == start:
                fut = None  # lost: ask again
        return f"{name} did not reach {goal}: no answer to {verb} in {timeout_s:g} s"

    def bring_up(
        self,
        order: tuple[str, ...],
        before_last: Callable[[], str] = lambda: "",
        after_first: Callable[[], str] = lambda: "",
    ) -> str:
        """Configure all of ``order`` (calling ``after_first`` once the first one is configured),
        then activate them in order, calling ``before_last`` before the last one is activated; ''
        on success, else the first failure."""
        for k, name in enumerate(order):
            if why := self.transition(name, Transition.TRANSITION_CONFIGURE):
                return why
            if k == 0 and (why := after_first()):
                return why
        for k, name in enumerate(order):
            if k == len(order) - 1 and (why := before_last()):
                return why
            if why := self.transition(name, Transition.TRANSITION_ACTIVATE):
                return why
        return ""

    def bring_down(self, order: tuple[str, ...]) -> str:
        """Deactivate ``order`` in reverse (the simulator first), each within ``SHUTDOWN_TIMEOUT_S``;
        '' on success, else the first failure."""
        for name in reversed(order):
            if why := self.transition(name, Transition.TRANSITION_DEACTIVATE, SHUTDOWN_TIMEOUT_S):
                return why
        return ""
