"""The replanner's solves in a child process of its own, with a warm spare.

An rclpy node's callbacks share one interpreter, so one GIL: a 100-300 ms SJTR solve in a callback
thread competes with state intake, and in ``launch --single-process`` with the simulator and the
recorder as well (measured: solves of 5-6 s instead of 0.3 s, over the time budget). The solve is
CPU-bound numpy/Clarabel work with small inputs and outputs (a fault state in, a plan out), so it
runs in a child process: the node's callbacks submit a solve and poll for its answer, and neither
call ever waits (only the start-up wait and the blocking :meth:`SolverProcess.plan` of tools do).

Why a plain child process and not ``multiprocessing``: ``spawn`` and ``forkserver`` import the
caller's main module again in the child (``python -m ...ros.nodes.replanner`` would import rclpy
and the node into the solver), and ``fork`` of a process with DDS threads is unsafe; its
``Connection`` blocks on a half-written message (see :mod:`.frames`). So the child is ``python -c``
importing :mod:`.solver_worker`, the child side. It speaks length-prefixed pickles on two pipes of
its own, passed as extra file descriptors: its stdin is ``/dev/null`` and its stdout is the
parent's stderr, so whatever native code prints cannot reach the answers. Both ends are this
package, so nothing untrusted is unpickled; an answer that fails to pickle in the child or to
unpickle here is a failed solve, :class:`SolverUnavailable`.

- A child pins BLAS/OpenMP to one thread, builds its solver and warm start once, says it is
  ready, and exits when its request pipe closes; on Linux it also dies with its parent
  (``PR_SET_PDEATHSIG``), so a SIGKILLed node leaves no orphan solver.
- Two children: the active one solves, a *spare* is started and kept ready beside it. A child
  that died, a solve past ``wall_timeout`` and an :meth:`SolverProcess.abandon`-ed solve replace
  the active child by the spare (no start-up in the loop). The new spare is started once the new
  active child has answered, not beside the solve that follows the replacement (the retry): its
  start-up (about 1.5 s of CPU) was measured on two loaded cores to push that solve past its 5 s
  time budget (case 2, its solver child SIGKILLed or SIGSTOPped mid-solve: the retry failed, and
  the flight reached C instead of B). Until then, a second loss costs a start-up.
- ``wall_timeout`` counts from the submission or, if later, from the moment the child said it was
  ready: a hung child is noticed within the solve's own budget, never the budget plus a start-up.
  A child's start-up is bounded on its own (``start_timeout_s``).
- ``in_process=True`` runs the same code in the caller (tools, tests); results are identical.
- A request may carry options (:func:`solve_request`): ``progress`` asks the child to report each
  SCP iteration while it solves (a small frame per iteration, read by :attr:`SolverProcess.progress`:
  the Replan action's feedback), ``warm_start`` selects another warm start for this request only
  (built once per name in the child).
"""

from __future__ import annotations

import json
import os
import pickle
import select
import subprocess
import sys
import time
from typing import Any

from ..core.errors import InputError
from ..core.planning.warmstart import WARM_STARTS, make_warm_start
from .frames import FrameReader, FrameWriter
from .solver_worker import SolverUnavailable, build_replanner, solve_request

_CHILD = "import sys; from mav_replan_ros.runtime.solver_worker import _child; sys.exit(_child(sys.argv[1:]))"
# On top of the solver's time budget: the verification of a plan (0.2-0.3 s on the paper cases)
# and the hand-over of a solve that spent its whole budget.
SOLVE_MARGIN_S = 1.0


def solve_deadline(time_budget_s: float) -> float:
    """The wall limit on one solve [s]: the solver's own time budget plus ``SOLVE_MARGIN_S``."""
    return float(time_budget_s) + SOLVE_MARGIN_S


class SolverChild:
    """One solver child: its process, its two pipes, and when it said it was ready."""

    def __init__(self, args: dict):
        from .threads import SINGLE_THREAD_ENV

        env = dict(os.environ, **SINGLE_THREAD_ENV, MAV_SOLVER_PARENT=str(os.getpid()))
        req_r, req_w = os.pipe()
        ans_r, ans_w = os.pipe()
        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-c", _CHILD, json.dumps(args), str(req_r), str(ans_w)],
                stdin=subprocess.DEVNULL,
                stdout=2,
                pass_fds=(req_r, ans_w),
                env=env,
            )
        except BaseException:
            os.close(req_w)
            os.close(ans_r)
            raise
        finally:
            os.close(req_r)  # the child's ends: the child holds them now
            os.close(ans_w)
        self.requests, self.answers = FrameWriter(req_w), FrameReader(ans_r)
        self.started = time.monotonic()
        self.ready_at: float | None = None
        self.progress: tuple | None = None  # the last progress report of the solve in progress

    @property
    def alive(self) -> bool:
        return self.proc.poll() is None

    def receive(self) -> tuple[str, Any] | None:
        """The child's answer if it has come in full (its ready notice taken on the way), else
        None, without waiting; EOFError when the child has gone."""
        while (payload := self.answers.next()) is not None:
            try:
                kind, value = pickle.loads(payload)
            except Exception as exc:  # noqa: BLE001 - unpickling runs any class's code, which may raise anything
                return (
                    "error",
                    SolverUnavailable(f"the solver's answer could not be read ({type(exc).__name__}: {exc})"),
                )
            if kind == "ready":
                self.ready_at = time.monotonic()
                continue
            if kind == "progress":
                self.progress = value
                continue
            return (kind, value)
        return None

    def wait_readable(self, timeout: float) -> None:
        select.select([self.answers.fd], [], [], timeout)

    def wait_ready(self, timeout: float) -> bool:
        """Wait (nothing submitted) up to ``timeout`` for the ready notice."""
        deadline = time.monotonic() + timeout
        while self.ready_at is None and (left := deadline - time.monotonic()) > 0:
            self.wait_readable(left)
            try:
                self.receive()
            except EOFError:
                return False
        return self.ready_at is not None

    def stop(self, grace: float = 0.0) -> None:
        """End the child: close its requests (its signal to exit), wait ``grace``, then kill."""
        self.requests.close()
        if grace > 0:
            try:
                self.proc.wait(timeout=grace)
            except subprocess.TimeoutExpired:
                pass
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()
        self.answers.close()


class SolverProcess:
    """``plan(fault, previous)`` of :class:`~..core.flight.replanner.Replanner`, run in a child
    process, with a warm spare (``spare=True``) that replaces a lost, hung or abandoned child."""

    def __init__(
        self,
        config_dir: str | None,
        changes: dict,
        warm_start: str,
        wall_timeout: float,
        in_process: bool = False,
        wait_ready_s: float = 0.0,
        start_timeout_s: float = 60.0,
        spare: bool = True,
    ):
        self.args = {"config_dir": config_dir, "changes": dict(changes), "warm_start": warm_start}
        self.wall_timeout = float(wall_timeout)
        self.start_timeout = float(start_timeout_s)
        self.restarts = 0  # active children replaced (died, hung, abandoned)
        self.spare_restarts = 0  # idle spares that died and were started again
        self.startup_s = 0.0  # how long the last answered solve waited for its child to start [s]
        self._pending: tuple[float, tuple[str, Any] | None] | None = None  # (submitted at, answer or None)
        self._local = build_replanner(config_dir, changes, warm_start) if in_process else None
        self._local_progress: tuple | None = None
        self._active: SolverChild | None = None
        self._spare: SolverChild | None = None
        self._use_spare = spare and not in_process
        if not in_process:
            make_warm_start(warm_start)  # a bad name fails here, in the caller, not in the child
            self._active = SolverChild(self.args)
            if wait_ready_s > 0:
                self._active.wait_ready(wait_ready_s)  # first, alone: the spare does not slow it down
            self._spare = SolverChild(self.args) if self._use_spare else None

    # ------------------------------------------------------------------ children
    def _replace(self) -> None:
        """The active child goes; the spare (or a new child) takes its place. The new spare starts
        when the new active child answers (:meth:`_start_spare`)."""
        self.restarts += 1
        if self._active is not None:
            self._active.stop()
        spare, self._spare = self._spare, None
        self._active = spare if spare is not None and spare.alive else SolverChild(self.args)
        if spare is not None and spare is not self._active:
            spare.stop()

    def _start_spare(self) -> None:
        """A spare, if there is none (after a replacement): called when the active child has answered."""
        if self._use_spare and self._spare is None:
            self._spare = SolverChild(self.args)

    def _keep_spare(self) -> None:
        if self._spare is not None and not self._spare.alive:
            self.spare_restarts += 1
            self._spare.stop()
            self._spare = SolverChild(self.args)

    # ------------------------------------------------------------------ API
    @property
    def active(self) -> SolverChild | None:
        """The child that takes the next solve, or the one solving now (None in process or after :meth:`close`)."""
        return self._active

    @property
    def spare(self) -> SolverChild | None:
        """The warm spare beside the active child (None without one: ``spare=False``, in process,
        after :meth:`close`, or between a replacement and the new active child's first answer)."""
        return self._spare

    @property
    def progress(self) -> tuple | None:
        """(iteration, merit, radius_u, radius_t_s) of the solve in progress, when it was submitted
        with ``progress=True`` and has reported; else None."""
        if self._local is not None:
            return self._local_progress
        return self._active.progress if self._active is not None and self._pending is not None else None

    def submit(self, fault, previous=None, progress: bool = False, warm_start: str = "") -> None:
        """Start a solve and return at once; :meth:`poll` collects it (one solve at a time).
        ``progress``: report each iteration (:attr:`progress`); ``warm_start``: this request's
        warm start instead of the process's (a :func:`make_warm_start` name)."""
        if self._pending is not None:
            raise RuntimeError("a solve is already in progress")
        if warm_start and warm_start not in WARM_STARTS + ("cold",):
            raise InputError(
                f"unknown warm start {warm_start!r} (one of {', '.join(WARM_STARTS)})"
            )  # here, not in the child
        options = {"progress": bool(progress), "warm_start": warm_start}
        t0 = time.monotonic()
        if self._local is not None:
            self._local_progress = None
            self._pending = (
                t0,
                solve_request(self._local, fault, previous, options, lambda p: setattr(self, "_local_progress", p)),
            )
            return
        self._keep_spare()
        for attempt in range(2):  # a child found dead, here or on the write, is replaced once
            assert self._active is not None
            if not self._active.alive:
                self._replace()
                continue
            try:
                self._active.progress = None
                self._active.requests.send((fault, previous, options))  # queued for the child even while it starts
                self._pending = (t0, None)
                return
            except OSError as exc:
                if attempt:
                    self._pending = (t0, ("error", SolverUnavailable(f"{exc}; solver process replaced")))
                    return
                self._replace()
        self._pending = (t0, ("error", SolverUnavailable("solver process died at start-up")))

    @property
    def busy(self) -> bool:
        return self._pending is not None

    def abandon(self) -> None:
        """Drop the solve in progress (its answer would be stale): its child is replaced by the
        spare at once. Nothing to do when no solve is in progress."""
        if self._pending is None:
            return
        self._pending = None
        if self._local is None:
            self._replace()

    def poll(self):
        """None while the submitted solve runs; then its plan (raising what the solve raised, or
        :class:`SolverUnavailable` for a dead child, one past ``wall_timeout``, one that never
        started, or an answer that could not be passed back). Never waits."""
        if self._pending is None:
            raise RuntimeError("no solve submitted")
        t0, answer = self._pending
        if answer is None:
            answer = self._check(t0)
            if answer is None:
                return None
        self._pending = None
        kind, value = answer
        if kind == "error":
            raise value
        return value

    def _check(self, t0: float) -> tuple[str, Any] | None:
        child = self._active
        assert child is not None
        try:
            child.requests.flush()
            answer = child.receive()
        except (EOFError, OSError) as exc:
            self._replace()
            return ("error", SolverUnavailable(f"solver process died ({exc}); replaced by the spare"))
        if answer is not None:
            self.startup_s = max((child.ready_at or t0) - t0, 0.0)
            self._start_spare()  # the solve is over: a spare's start-up no longer competes with it
            return answer
        now = time.monotonic()
        if child.ready_at is None:
            if now - child.started > self.start_timeout:
                self._replace()
                return (
                    "error",
                    SolverUnavailable(f"solver process did not start in {self.start_timeout:g} s; replaced"),
                )
            return None
        if now - max(t0, child.ready_at) > self.wall_timeout:
            self._replace()
            return (
                "error",
                SolverUnavailable(f"solver process gave no answer in {self.wall_timeout:g} s; replaced by the spare"),
            )
        return None

    def plan(self, fault, previous=None):
        """The blocking form of :meth:`submit` + :meth:`poll` (tools, tests)."""
        self.submit(fault, previous)
        while (result := self.poll()) is None:
            assert self._active is not None
            self._active.wait_readable(0.05)  # wait for the answer without spinning
        return result

    def close(self) -> None:
        for child in (self._active, self._spare):
            if child is not None:
                child.stop(grace=2.0)
        self._active = self._spare = None
