"""The managed (lifecycle) node every node of the graph is.

A :class:`ManagedNode` declares its parameters when constructed and does nothing else until it is
driven through the ROS 2 lifecycle (``lifecycle_msgs`` services, by ``mav-replan launch`` or any
lifecycle manager), with its state published on ``~/transition_event``:

- ``configure`` -> :meth:`ManagedNode.setup`: configuration, publishers, subscriptions, solver;
  a one-line InputError fails the transition (the node stays unconfigured and says why);
- ``activate`` -> :meth:`ManagedNode.start`: the timers that make the node work, and the periodic
  /diagnostics (:meth:`ManagedNode.report`, every ``DIAGNOSTICS_PERIOD_S`` of sim time);
- ``deactivate`` -> :meth:`ManagedNode.stop`: those timers cancelled (a deactivated replanner
  leaves the vehicle flying its last plan);
- ``cleanup`` and ``shutdown`` -> :meth:`ManagedNode.release`: everything ``setup`` made;
- ``error`` (an exception in a transition): reported on ``/diagnostics`` at level ERROR.

Sim time (:mod:`.sim_clock`): a node's ROS clock is ``/clock`` (``use_sim_time``); :meth:`timer`
makes a sim-time timer, or with ``steady=True`` one on the steady clock that no ``/clock`` stops.
Its /diagnostics are stamped in sim time and carry its clock's jumps (``time_jumps_*``).

``autostart`` (a parameter) runs configure and activate in the constructor, for a node used on its
own (tests, ``examples/external_sim_client.py``).

Commands are authenticated (:mod:`.commands`): once in flight, a node with a ``key_file``
parameter refuses every parameter change and every lifecycle transition that does not carry a
token made with the run's key; each refusal is counted (``commands_refused``, on /diagnostics).
"""

from __future__ import annotations

import traceback
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from ..core.errors import InputError
from . import state_conversions as cv  # only the stamps and diagnostics: not the plans, which pull in scipy
from . import topics as T
from .commands import CommandGuard
from .node_parameters import declare
from .provenance import run_key
from .sim_clock import DIAGNOSTICS_PERIOD_S, JumpCounter, steady_clock

OK, FAIL, ERROR = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE, TransitionCallbackReturn.ERROR


class ManagedNode(LifecycleNode):
    """A lifecycle node of the graph: ``which`` names its params file (config/nodes/<which>.yaml)."""

    which = ""
    periodic_report = (
        True  # report() every DIAGNOSTICS_PERIOD_S of sim time while active (the simulator reports from its own tick)
    )

    def __init__(self, name: str, context=None, overrides: dict | None = None, extra_params: dict | None = None):
        super().__init__(name, context=context)
        declare(self, self.which, dict(overrides or {}), extra=extra_params)
        # the run's key, read once from the file its key_file parameter names (b"": none)
        self.key = run_key(self.get_parameter("key_file").value) if self.has_parameter("key_file") else b""
        self.jumps = JumpCounter(self)
        self.commands = CommandGuard(self, self.key, self.has_parameter("key_file"), self._report_refusal)
        self.active = False
        self.configured = False
        self._timers: list = []
        self._error_pub: Any = None  # /diagnostics, made when first needed (pub_diag)
        self.last_error = ""
        if self.get_parameter("autostart").value:
            self.bring_up()

    # -- what each node provides
    def setup(self) -> None:
        """Configure: build what the node needs (InputError: refused, with its one-line reason)."""

    def start(self) -> None:
        """Activate: create the timers (:meth:`timer`)."""

    def stop(self) -> None:
        """Deactivate: the node's own work beyond cancelling its timers."""

    def release(self) -> None:
        """Clean up: close what ``setup`` opened (the node's publishers and subscriptions stay)."""

    # -- helpers
    def timer(self, period_s: float, callback, steady: bool = False, **kwargs):
        """A timer of the active state, cancelled and destroyed on deactivate: on sim time, or
        with ``steady`` on the steady clock (it runs whatever /clock does)."""
        if steady:
            kwargs["clock"] = steady_clock()
        t = self.create_timer(period_s, callback, **kwargs)
        self._timers.append(t)
        return t

    def bring_up(self) -> None:
        """Configure and activate from here (``autostart``); InputError if either fails."""
        for name, trigger in (("configure", self.trigger_configure), ("activate", self.trigger_activate)):
            trigger()
            if not (self.configured if name == "configure" else self.active):
                raise InputError(f"{self.get_name()}: {name} failed: {self.last_error or 'see the log'}")

    def diagnostic_values(self) -> dict:
        """The node's counters as published on /diagnostics (once configured)."""
        return {}

    def diagnostic_summary(self) -> tuple[int, str]:
        """The periodic report's level (0 OK, 1 WARN, 2 ERROR) and message."""
        return 0, "active"

    def report(self) -> None:
        """The periodic /diagnostics: :meth:`diagnostic_summary` with :meth:`diagnostic_values`."""
        level, message = self.diagnostic_summary()
        self._diagnostics(level, message, self.diagnostic_values())

    def report_stamp_s(self) -> float | None:
        """The sim time a report is stamped with (None: the node's ROS clock, i.e. /clock)."""
        return None

    @property
    def commands_refused(self) -> int:
        return self.commands.refused

    def _report_refusal(self, why: str, count: int) -> None:
        """A refused command (rate-limited by the guard): logged, and on /diagnostics (WARN)."""
        self.get_logger().warning(why)
        self._diagnostics(1, why, {**(self.diagnostic_values() if self.configured else {}), "commands_refused": count})

    @property
    def pub_diag(self):
        """The node's /diagnostics publisher (made at the first report)."""
        if self._error_pub is None:
            self._error_pub = self.create_publisher(DiagnosticArray, T.DIAGNOSTICS, T.TOPICS[T.DIAGNOSTICS][2])
        return self._error_pub

    def _diagnostics(self, level: int, message: str, values: dict) -> None:
        """One status on /diagnostics, stamped in sim time, with the clock's jump counters."""
        pub = self.pub_diag
        arr = DiagnosticArray()
        t = self.report_stamp_s()
        arr.header.stamp = self.get_clock().now().to_msg() if t is None else cv.sim_time(t)
        arr.status = [cv.diag(T.diag_name(self), level, message, {**values, **self.jumps.counters})]
        pub.publish(arr)

    # -- the lifecycle callbacks
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.pub_diag  # noqa: B018 - made now, so that its subscribers have matched by the first report
        try:
            self.setup()
        except InputError as exc:
            self.last_error = str(exc)
            self.get_logger().error(f"configure refused: {exc}")
            return FAIL
        except Exception as exc:  # noqa: BLE001 - a defect: the error transition reports it (on_error)
            self.last_error = f"configure raised {type(exc).__name__}: {exc}"
            return ERROR
        self.configured = True
        return OK

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = self.commands.in_flight = True
        self.start()
        if self.periodic_report:  # on the node's working callback group, where it has one (the replanner's cycle)
            self.timer(DIAGNOSTICS_PERIOD_S, self.report, callback_group=getattr(self, "group", None))
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        self._drop_timers()
        self.stop()
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return OK

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        self._drop_timers()
        self._release()
        return OK

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        why = self.last_error or "an exception in a lifecycle transition"
        self.get_logger().error(f"lifecycle error: {why}")
        self._diagnostics(2, f"lifecycle error: {why}", {"state": state.label})
        self._drop_timers()
        self._release()
        return OK  # back to unconfigured: it may be configured again

    def _drop_timers(self) -> None:
        for t in self._timers:
            t.cancel()
            self.destroy_timer(t)
        self._timers.clear()

    def _release(self) -> None:
        if self.configured:
            self.configured = False
            try:
                self.release()
            except Exception:  # noqa: BLE001 - a cleanup that raised is reported, not fatal
                self.last_error = traceback.format_exc(limit=1).strip().splitlines()[-1]
                self.get_logger().error(f"release failed: {self.last_error}")

    def destroy_node(self):
        self._release()
        self.jumps.close()
        return super().destroy_node()
