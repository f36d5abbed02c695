"""Replanner node: the guidance cycle (core/flight/cycle.py) on the graph.

It plans from mav/nav_state (the navigation state), takes fault estimates from mav/fault, and
publishes every plan it flies on mav/plan (signed, with its stage-2 cut-off energy), every
decision change on mav/decision (latched; the first is the nominal ascent's A) with its reason,
and counters on /diagnostics. Every rule of the cycle (cadence in every phase, look-ahead, final
hold, decisions, retries, the cold-start fallback, D after no verified plan) is the cycle's, the
same the ROS-free closed loop flies; :mod:`...runtime.replan_loop` carries its requests to the
solver process. mav/imu (subscribed best effort) feeds the cycle's vehicle estimate
(core/flight/vehicle_estimate.py) with the latest navigation state.

The solve runs in a child process (:mod:`...runtime.solver_process`): a 50 Hz timer collects the
answer and submits the next replan, and no callback ever waits for a solve. That timer, and the
liveliness heartbeat, run on the steady clock (:func:`..sim_clock.steady_clock`), not on the node's
sim time: with ``use_sim_time`` a /clock that freezes, stops or is forged back or ahead would
otherwise stop or stall the guidance cycle. /diagnostics go out every second of sim time (and on
each event), stamped with the flight time.

Its inputs (fault events, navigation states, IMU samples, /clock) are taken and checked by
:class:`..replanner_inputs.ReplannerInputs`, whose module gives the rules. Every decision is
signed, with a sequence of its own.

Time: the flight logic's time is the vehicle's, from the navigation states accepted
(:class:`...runtime.flight_clock.FlightClock`), never /clock, which any process on the bus can
publish. No replan starts from a state older than :meth:`ReplannerNode.stale_limit` (``stale_after_s``
of wall time at the measured sim rate: the states' delivery jitter through the executors, measured
at rtf 20 on 2 cores, is up to 0.4 s, 8 s of sim); answers and plan stamps take the flight time
(the newest stamp plus its age). /clock is watched only: an implausible jump is counted
(``clock_jumps``, reported at most once per ``REPORT_PERIOD_S``), and a state stamped further than
the limit ahead of the newest /clock is refused (a forged /clock ahead only loosens that check;
on a lockstep graph, whose /clock comes at a chunk's end, ahead of the newer of /clock and the
newest state taken).

Look-ahead: the cycle's (core/flight/latency.py) at the measured sim rate, at least ``lead_s``,
``expected_solve_s`` the prior solve time. ``compute_scale`` K holds each answer until K x its
compute time after its state; ``lockstep``: the simulator waits for this node's pace
(:mod:`..lockstep_link`), the flight time is the newest state's and K is 1 unless set.
"""

from __future__ import annotations

import sys
from collections import deque
from dataclasses import replace

import numpy as np
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup

from ...core.config.params import load_config
from ...core.flight.cycle import GuidanceCycle, Outcome
from ...core.flight.detection import FaultEstimate
from ...core.flight.latency import expected_compute, warm_up
from ...core.planning.nominal_file import load_nominal_phases
from ...core.planning.plan import Plan
from ...runtime.flight_clock import ClockWatch, FlightClock
from ...runtime.replan_loop import NavState, ReplanLoop
from ...runtime.solver_process import SolverProcess, solve_deadline
from .. import conversions as cv
from .. import names
from .. import topics as T
from ..intake import Intake, Throttle
from ..lockstep_link import ReplannerPace
from ..managed import ManagedNode
from ..node_parameters import parameter_reader
from ..provenance import Signer
from ..qos import FAULT_INTAKE, LATEST, LIVELINESS_ASSERT_S, PLAN_QOS_HEARTBEAT
from ..replan_action import ReplanAction
from ..replanner_inputs import ReplannerInputs
from ..replanner_outputs import ReplannerOutputs
from ..replanner_report import replanner_values
from ..runner import spin_node

SPLIT_WINDOW = 50  # the recent plans whose latency split /diagnostics summarises
TICK_S = 0.02  # the cycle's tick [s of wall time]
PAIRING_DEPTH = 2000  # states or IMU samples held for the pairing: twice the deepest lockstep chunk (10 s at 100 Hz)
SOLVE_POLL_S = 0.005  # the tick while the solver is in use: its answer is taken, its compute time measured, to this [s]


class ReplannerNode(ReplannerInputs, ReplannerOutputs, ManagedNode):
    """The replanner, a managed node (:mod:`..managed`): configure builds the solver process and
    runs the warm-up solve; activate starts the cycle's timer; deactivate stops it (the vehicle
    flies its last plan); cleanup closes the solver process."""

    which = "replanner"

    def __init__(self, context=None, **overrides):
        super().__init__("mav_replanner", context, overrides)

    def setup(self) -> None:
        g = parameter_reader(self)
        self._setup_intake(g)
        self._setup_loop(g)
        self._setup_state()
        self._setup_topics(g)
        if bool(g("warm_up")):
            self._warm_up()

    def _setup_intake(self, g) -> None:
        """The run's key, and what the node takes fault events and navigation states from."""
        self.plan_key = self.key  # read from the key_file at construction (managed.py)
        if not self.plan_key:
            self.get_logger().error(
                "no run key (parameter key_file): plans go out unsigned (no simulator of a launch flies them) "
                "and no fault event is acted on"
            )
        # relative: the detector in this namespace
        self.detector_name = names.resolve(str(g("detector_name")), self.get_namespace())
        window = float(g("freshness_s"))
        self.fault_intake, self.nav_intake = (
            Intake(self.key, (self.detector_name,), window, "the detector"),
            Intake(self.key, (), window),
        )
        self.sign_decision = Signer(self.key, self.get_fully_qualified_name())
        self._throttles: dict[str, Throttle] = {}
        self._acted: set[tuple[int, float]] = set()  # (sequence, detection time) of the declarations acted on

    def _setup_loop(self, g) -> None:
        """The solver process and the guidance cycle, and the replan loop that carries one to the other."""
        cfg = load_config(g("config_dir") or None)
        changes: dict[str, float] = {}
        if int(g("max_iterations")) > 0:
            changes["max_iterations"] = int(g("max_iterations"))
        if float(g("time_budget_s")) > 0:
            changes["time_budget"] = float(g("time_budget_s"))
        self.cfg = cfg.with_solver(**changes) if changes else cfg
        start = float(g("solver_start_s"))
        solver = SolverProcess(
            g("config_dir") or None,
            changes,
            str(g("warm_start")),
            solve_deadline(self.cfg.solver.time_budget),
            in_process=not bool(g("solver_process")),
            wait_ready_s=start,
            start_timeout_s=start,
        )  # ready before this node subscribes
        self.stale_after = float(g("stale_after_s"))
        cycle = GuidanceCycle(
            self.cfg,
            list(load_nominal_phases(self.cfg.mars.g0)),
            self._guidance(float(g("lead_s")), float(g("expected_solve_s")), float(g("cadence_s"))),
        )
        self.solver = solver
        self.lockstep = bool(g("lockstep"))  # the simulator waits for this node (runtime/lockstep.py); K = 1 unless set
        self.loop = ReplanLoop(
            cycle,
            solver,
            compute_scale=float(g("compute_scale")) or (1.0 if self.lockstep else None),
            lockstep=self.lockstep,
        )
        self.flight = FlightClock(extrapolate=not self.lockstep)  # the flight time, from the accepted states

    def _setup_state(self) -> None:
        """What the node holds of the flight, and its counters."""
        self.clock_watch = ClockWatch(lambda: self.sim_rate or 1.0, self.stale_limit)
        self._jump_reported = -np.inf  # compute-clock time of the last clock-jump report
        self.clock_s: float | None = None  # the newest /clock [s] (only the bound of a state's stamp)
        self.latest: NavState | None = None
        self._ticking, self._tick_again = False, False  # a tick in progress; another asked for meanwhile
        # the IMU pairing (ReplannerInputs.pair_imu); bounded, should one stream stop
        self._navs, self._imus = deque(maxlen=PAIRING_DEPTH), deque(maxlen=PAIRING_DEPTH)
        self._nav_at: NavState | None = None
        self.imu_through_s = -np.inf
        self._refused: float | None = None  # stamp of the last state refused as stale
        self._last_fault_t = -np.inf
        self.plan: Plan | None = None
        self.plan_from_t = float("nan")
        self.plan_id = 0
        self.counters = {
            "published": 0,
            "decisions": 0,
            "fault_events": 0,
            "fault_events_refused": 0,
            "rejected_inputs": 0,
            "stale_state": 0,
            "clock_jumps": 0,
            "fault_repeats": 0,
            "nav_states_refused": 0,
        }
        # the answered plans' latency split (plan contract ``timing``), the warm-up's too
        self.splits: deque[dict] = deque(maxlen=SPLIT_WINDOW)

    def _setup_topics(self, g) -> None:
        """Publishers, subscriptions (each in its callback group), the Replan action and the lockstep pace."""
        # the cycle's group: its timer (which takes the fault estimates) and the IMU
        self.group = MutuallyExclusiveCallbackGroup()
        inputs = MutuallyExclusiveCallbackGroup()  # the states (their own thread on a multi-threaded executor)
        self.heartbeat = bool(g("liveliness_heartbeat"))  # the graph sets it in one process (see qos.py)
        self.pub_plan = self.create_publisher(
            T.TOPICS[T.PLAN][1], T.PLAN, PLAN_QOS_HEARTBEAT if self.heartbeat else T.TOPICS[T.PLAN][2]
        )
        self.pub_dec = self.create_publisher(T.TOPICS[T.DECISION][1], T.DECISION, T.TOPICS[T.DECISION][2])
        # newest only (a reliable queue of the 100 Hz streams was measured to fall seconds behind
        # on 2 cores), each in its own callback group; on a lockstep graph every state
        # and IMU sample, reliably (the simulator waits), so each sample goes with its own state
        self.create_subscription(
            T.TOPICS[T.CLOCK][1], T.CLOCK, self.on_clock, LATEST, callback_group=MutuallyExclusiveCallbackGroup()
        )
        self.create_subscription(
            T.TOPICS[T.NAV_STATE][1],
            T.NAV_STATE,
            self.on_state,
            T.TOPICS[T.NAV_STATE][2] if self.lockstep else LATEST,
            callback_group=inputs,
        )
        # fault events in a group of their own (a flood of them is checked, and refused, in their
        # arrival order, between the cycle's ticks); an accepted estimate waits in ``_estimates``
        # for the cycle's tick
        self._estimates: deque[FaultEstimate] = deque()
        self.create_subscription(
            T.TOPICS[T.FAULT][1], T.FAULT, self.on_fault, FAULT_INTAKE, callback_group=MutuallyExclusiveCallbackGroup()
        )
        self.create_subscription(
            T.TOPICS[T.IMU][1],
            T.IMU,
            self.on_imu,
            T.TOPICS[T.IMU][2] if self.lockstep else T.subscription_qos(T.IMU),
            callback_group=self.group,
        )
        self.action = ReplanAction(self)  # mav/replan, on the cycle's group and solver
        self.pace = ReplannerPace(self) if self.lockstep else None

    def _warm_up(self) -> None:
        """The cycle's warm-up (:func:`...core.flight.latency.warm_up`) at configure: it warms the
        solver child, and its times size the first look-aheads on this machine as it is now."""
        solved = warm_up(self.cfg, self.solver.plan)
        for plan, latency, urgent in solved:
            self.loop.cycle.prime(plan, latency, urgent)
            self.splits.append(plan.extra.get("timing", {}))
        said = ", ".join(f"{p.iterations} iterations in {s:.3f} s ({p.status})" for p, s, _ in solved)
        expected = expected_compute(self.loop.cycle.params.look_ahead, self.loop.cycle.solved, True)
        log = self.get_logger().info if len(solved) == 2 else self.get_logger().warning
        log(f"warm-up solves: {said or 'none'}; a fault replan is now expected to take {expected:.3f} s")

    def start(self) -> None:
        """Activate: the nominal decision (once), the cycle's timer, the liveliness heartbeat."""
        if self.counters["decisions"] == 0:
            first = self.loop.cycle.decisions[0]
            target_m = self.cfg.mission.target.radius - self.cfg.mars.radius
            self.pub_dec.publish(
                self.sign_decision(
                    cv.decision_msg(first["orbit_type"], 0, first["t_s"], first["reason"], target_altitude_m=target_m)
                )
            )
            self.counters["decisions"] += 1
        # steady, not sim time: no /clock (frozen, jumped, forged) can stop the cycle (sim_clock.py);
        # lockstep: also at each input (kick); every SOLVE_POLL_S only while a solve runs (tick)
        self.ticker, self._tick_s = self.timer(TICK_S, self.tick, steady=True, callback_group=self.group), TICK_S
        if self.heartbeat:
            self.timer(LIVELINESS_ASSERT_S, self.pub_plan.assert_liveliness, steady=True)

    def release(self) -> None:
        self.solver.close()

    def _guidance(self, lead_s: float, expected_solve_s: float, cadence_s: float):
        """guidance.yaml's settings with this node's: the shortest look-ahead, the prior solve time,
        the cadence in the burns (0: the file's), and the longest look-ahead at most half the
        simulator's plan-start window (it refuses a plan that starts further ahead)."""
        g = self.cfg.guidance
        la = replace(
            g.look_ahead,
            min_s=lead_s,
            prior_s=expected_solve_s,
            max_s=min(g.look_ahead.max_s, 0.5 * g.acceptance.max_gap),
        )
        return replace(g, look_ahead=la, cadence=replace(g.cadence, burn_s=cadence_s) if cadence_s > 0.0 else g.cadence)

    # -- inputs (the callbacks: :class:`ReplannerInputs`)
    @property
    def sim_rate(self) -> float | None:
        """The measured sim seconds per wall second (None before it was measured)."""
        return self.flight.rate

    # -- the cycle
    def stale_limit(self) -> float:
        """The staleness limit [s of sim time]: ``stale_after_s`` x the sim rate (at least 1)."""
        return self.stale_after * max(self.sim_rate or 1.0, 1.0)

    def state_age(self) -> float:
        """Sim seconds since the latest navigation state came (inf before the first)."""
        return self.flight.age()

    def now_s(self) -> float:
        """The flight time: the latest navigation state's stamp and its age, else 0."""
        return self.flight.now()

    def tick(self) -> None:
        """One step of the cycle (:meth:`_step`), then, on a lockstep graph, the pace. A tick asked
        for while one runs (an IMU sample the step hands over kicks the pace) runs after it, not
        inside it."""
        if self._ticking:
            self._tick_again = True
            return
        self._ticking, self._tick_again = True, True
        try:
            while self._tick_again:
                self._tick_again = False
                self._step()
                if self.pace is not None:
                    self.pace.after_tick()
        finally:
            self._ticking = False
        period = SOLVE_POLL_S if self.loop.solving or self.action.goal_pending else TICK_S
        if period != self._tick_s:  # (the period set and the timer reset, not a new timer)
            self.ticker.timer_period_ns, self._tick_s = int(period * 1e9), period
            self.ticker.reset()

    def _step(self) -> None:
        """Collect the solve in progress; drive the Replan action's goal; submit the next replan the
        cycle wants when no goal holds or waits for the solver."""
        self._take_estimates()
        self.pair_imu()
        out = self.loop.collect(self.now_s())
        if out is not None:
            self._publish(out)
        self.action.step()
        if self.action.goal_pending:
            return  # the Replan action holds (or waits for) the solver
        if (
            not self.loop.busy
            and self.latest is not None
            and self._fresh(self.latest)
            and (self.pace is None or self.pace.ready())
        ):
            step = self.loop.submit(self.latest, self.loop.rate(max(self.sim_rate or 1.0, 1e-3)))
            if isinstance(step, Outcome):
                self._publish(step)

    def _fresh(self, nav: NavState) -> bool:
        """Whether a replan may start from ``nav``; a refusal is reported once per state."""
        if abs(self.state_age()) <= self.stale_limit():
            if self._refused is not None:
                self._refused = None
                self._diag(0, "navigation state fresh again")
            return True
        if self._refused != nav.t:
            self._refused = nav.t
            self.counters["stale_state"] += 1
            what = f"it came {self.state_age():.2f} s of sim time ago (limit {self.stale_limit():.2f} s)"
            self._diag(2, f"no replan from the navigation state of {nav.t:.2f} s: {what}")
        return False

    def diagnostic_values(self) -> dict:
        return replanner_values(self)

    def diagnostic_summary(self) -> tuple[int, str]:
        """The periodic report: ERROR while no replan may start from a stale state, else the decision."""
        if self._refused is not None:
            return 2, f"no replan: the navigation state of {self._refused:.2f} s is stale"
        return 0, f"decided {self.loop.cycle.decided}, plan {self.plan_id} in force, {self.loop.cycle.replans} replans"

    def report_stamp_s(self) -> float | None:
        """Reports are stamped with the flight time (the vehicle's), before the first state the node's /clock."""
        return self.now_s() if getattr(self, "latest", None) is not None else None

    def _diag(self, level: int, message: str) -> None:
        self._diagnostics(level, message, self.diagnostic_values())
        if level:
            self.get_logger().warning(message)


def main(args=None):
    return spin_node(ReplannerNode, args)


if __name__ == "__main__":
    sys.exit(main())
