"""Commands to a node in flight: lifecycle transitions and parameter changes, authenticated.

A node with a ``key_file`` parameter (the replanner, the simulator, the detector) is *guarded*:
once it has been activated (the flight started), it refuses

- every lifecycle transition asked through ``change_state`` whose transition ``label`` does not
  carry a token made with the run's key for that node and transition, fresh and unused
  (:func:`.provenance.command_token`; the launcher signs its own, :mod:`.launch.lifecycle`);
- every ``set_parameters`` and ``set_parameters_atomically`` request: in flight its parameters are
  read-only, for anyone (nothing in the graph retunes a node in flight).

A token is checked whenever one comes, and taken out of the label before rclpy sees the request.
Calls in the node's own process (``trigger_*``) are not commands. Each refusal is counted
(``commands_refused``); the first one, and then at most one per ``REPORT_PERIOD_S`` of wall time,
is logged and published on /diagnostics (WARN) with the count, so that a flood of refused
commands costs a counter, not a log line each.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from rcl_interfaces.msg import SetParametersResult

from .provenance import TOKEN_PREFIX, command_refusal

REPORT_PERIOD_S = 1.0  # wall seconds between two reports of refused commands
IN_FLIGHT = "the node is in flight: its parameters are read-only"


class CommandGuard:
    """Wraps ``node``'s change_state and parameter-setting services; ``report(message, count)``
    logs and publishes a refusal (rate-limited here)."""

    def __init__(self, node, key: bytes, guarded: bool, report: Callable[[str, int], None]):
        self.node, self.key, self.guarded, self.report = node, key, guarded, report
        self.in_flight = False  # activated at least once
        self.refused = 0
        self._tokens: set[str] = set()  # the nonces of the tokens taken
        self._reported_at = -float("inf")
        self._reported = 0
        self._change_state = node._service_change_state.callback
        node._service_change_state.callback = self.on_change_state
        for srv in node.services:
            if srv.srv_name.endswith("/set_parameters"):
                srv.callback = self._wrap(srv.callback, atomically=False)
            elif srv.srv_name.endswith("/set_parameters_atomically"):
                srv.callback = self._wrap(srv.callback, atomically=True)

    def on_change_state(self, req, resp):
        """The change_state service: a token in the label is checked and taken out; in flight, a
        transition without a valid one is refused."""
        t = req.transition
        token = t.label.startswith(TOKEN_PREFIX)
        checked = self.guarded and (token or self.in_flight)
        if checked and (why := command_refusal(self.key, t.label, self.node.get_name(), t.id, self._tokens)):
            self.refuse(f"lifecycle transition {t.id} refused: {why}")
            resp.success = False
            return resp
        if token:
            t.label = ""
        return self._change_state(req, resp)

    def _wrap(self, callback, atomically: bool):
        def guarded(req, resp):
            if not (self.guarded and self.in_flight):
                return callback(req, resp)
            names = ", ".join(p.name for p in req.parameters)
            self.refuse(f"parameter change refused ({names}): {IN_FLIGHT}")
            if atomically:
                resp.result = SetParametersResult(successful=False, reason=IN_FLIGHT)
            else:
                resp.results = [SetParametersResult(successful=False, reason=IN_FLIGHT) for _ in req.parameters]
            return resp

        return guarded

    def refuse(self, why: str) -> None:
        """Count a refused command; report it when the last report is ``REPORT_PERIOD_S`` old."""
        self.refused += 1
        now = time.monotonic()
        if now - self._reported_at >= REPORT_PERIOD_S:
            since = self.refused - self._reported
            self._reported_at, self._reported = now, self.refused
            self.report(why if since == 1 else f"{why} ({since} commands refused since the last report)", self.refused)
