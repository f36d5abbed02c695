"""Simulator node: integrates the vehicle (core.simulation), owns sim time, flies the active plan.

The vehicle is the truth model: ``dispersions`` ("none", "default": config/dispersions.yaml, or
a YAML file) are drawn once from ``seed`` (core/flight/dispersions.py) and flown (density,
thrust, Isp, masses). Each sample publishes /clock, /mav/state (the vehicle as flown: the
detector's and the recorder's), /mav/nav_state (the same with one draw of the navigation error:
what the replanner plans from) and /mav/imu (specific force, MCI, with the dispersion's IMU noise
and bias, or the ``imu_noise_mps2`` / ``imu_bias_mps2`` parameters where it draws none). The
random streams are the seed's: the IMU noise ``default_rng(seed)`` (as before dispersions), the
dispersion draw ``[seed, 2]``, the navigation error ``[seed, 1]`` (as the ROS-free closed loop).

It takes plans on /mav/plan (flown with their stage-2 cut-off energy) and fault injections on
/mav/inject_fault (only when ``enable_fault_injection`` is true; a profile of core/flight/faults.py,
with its times within the flight: not in the past, not after ``max_sim_time_s``), and at orbit
insertion or impact publishes the achieved orbit on /mav/achieved_orbit (latched).

Signed messages (:mod:`..intake`): it flies a plan and takes an injection only when signed with
the run's key, stamped within ``freshness_s`` of its own time and not an exact replay (no plan id
high-water mark: a forged plan with a high id locks out no later genuine plan); it signs every
state it publishes, each stream with a sequence of its own. It watches /mav/nav_state and refuses
(counts in ``nav_states_refused``, reports at most once a second) a state further than
``nav_bound_m`` from its own vehicle carried to the state's stamp.
``real_time_factor`` sets sim seconds per wall second. With ``lockstep`` it is not used: the
simulator flies as fast as the CPU allows, in chunks that end on a grid of ``lockstep_step_s``
(``lockstep_coast_step_s`` in the coast), but never past the replanner's pace
(:mod:`..lockstep_link`, :mod:`...runtime.lockstep`): it holds its clock
while a replan is in flight, then flies to the answer's time and on; after ``lockstep_timeout_s``
of wall time without leave it flies a chunk anyway (``lockstep_timeouts``). It flies on as soon as
the replanner's word (or the plan it waits for) comes in, and publishes /clock once a chunk, at the
chunk's end (every node of the graph wakes for a /clock; the states lead it by less than a chunk).

Time: the simulator makes sim time. Its pacing timer runs on the steady clock
(:func:`..sim_clock.steady_clock`), never on its own /clock, and every stamp it publishes is the
vehicle's time. It reports on /diagnostics every second of sim time, from its tick.

Frames (REP 105 in spirit): once a tick (of its last sample) it publishes /tf, the body frame ``mav_base_link``
(prefixed with the node's namespace: ``veh1/mav_base_link``) in the inertial frame ``mci``, the
truth position and the attitude of core/model/attitude.py (x along the thrust), and /mav/odom, a
``nav_msgs/Odometry`` of the same, so rviz and Foxglove show the vehicle without this package's
messages. (The PyPI ROS 2 has no tf2_ros: /tf is published as tf2_msgs/TFMessage directly.)
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace

import numpy as np
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu

from ...core.config.params import load_config
from ...core.errors import InputError
from ...core.flight.decision_rules import cutoff_energy
from ...core.flight.dispersions import Dispersion, dispersion_settings, draw_dispersion, nav_error
from ...core.flight.faults import FaultProfile
from ...core.flight.plan_acceptance import refusal
from ...core.flight.simulation import ActivePlan, VehicleSim
from ...core.model.attitude import body_axes
from ...core.planning.nominal_file import load_nominal_phases
from ...core.planning.stretched_plan import STRETCHED
from .. import conversions as cv
from .. import topics as T
from ..intake import Intake, Throttle
from ..lockstep_link import SimulatorGate
from ..managed import ManagedNode
from ..node_parameters import imu_params, parameter_reader
from ..provenance import Signer
from ..runner import spin_node
from ..sim_clock import DIAGNOSTICS_PERIOD_S

# wall seconds between the lockstep simulator's timer ticks: they start the flight and fly on past
# a lost peer; the flight itself goes on from each lockstep word (polling at 1 ms cost the
# simulator half its CPU in rclpy's executor)
LOCKSTEP_TICK_S = 0.02


class SimulatorNode(ManagedNode):
    """The simulator, a managed node (:mod:`..managed`): configure draws the dispersions and builds
    the vehicle at the pad; the clock runs only while active (deactivate holds it)."""

    which = "simulator"
    periodic_report = False  # it reports from its tick, every second of its own sim time

    def __init__(self, context=None, **overrides):
        super().__init__(
            "mav_simulator", context, overrides, extra_params=imu_params(overrides.get("config_dir") or None)
        )

    def setup(self) -> None:
        g = parameter_reader(self)
        self.cfg = load_config(g("config_dir") or None)
        self.rtf = float(g("real_time_factor"))
        self.imu_dt = 1.0 / float(g("imu_rate_hz"))
        self.injection_enabled = bool(g("enable_fault_injection"))
        self.max_t = float(g("max_sim_time_s"))
        seed = int(g("seed"))
        self.rng = np.random.default_rng(seed)  # the IMU noise
        self.nav_rng = np.random.default_rng([seed, 1])
        settings = dispersion_settings(self.cfg, str(g("dispersions")))
        self.dispersion = (
            Dispersion.none()
            if settings is None
            else draw_dispersion(self.cfg, np.random.default_rng([seed, 2]), settings)
        )
        d = self.dispersion
        noise = d.imu_noise_mps2 if d.imu_noise_mps2 > 0.0 else float(g("imu_noise_mps2"))
        bx, by, bz = (float(b) + float(g("imu_bias_mps2")) for b in d.imu_bias_mps2)
        self.imu = replace(d, imu_noise_mps2=noise, imu_bias_mps2=(bx, by, bz))
        nominal = ActivePlan(0, load_nominal_phases(self.cfg.mars.g0), cutoff_energy=cutoff_energy(self.cfg, None))
        self.sim = VehicleSim.at_launch(self.cfg, nominal, dispersion=d, drag_scale=float(g("drag_scale")))
        self.rejected = {"injection": 0, "plan": 0}
        self.plan_key = self.key  # read from the key_file at construction (managed.py)
        if not self.plan_key:
            self.get_logger().error("no plan key (parameter key_file): no replanned plan will be flown")
        window = float(g("freshness_s"))
        self.plan_intake, self.inject_intake = Intake(self.key, (), window), Intake(self.key, (), window)
        name = self.get_fully_qualified_name()
        self.sign_state, self.sign_nav = Signer(self.key, name), Signer(self.key, name)
        self.nav_bound = float(g("nav_bound_m"))
        self.nav_refused, self._nav_report = 0, Throttle(1.0)
        self.pub_clock = self.create_publisher(Clock, T.CLOCK, T.TOPICS[T.CLOCK][2])
        self.pub_state = self.create_publisher(T.TOPICS[T.STATE][1], T.STATE, T.TOPICS[T.STATE][2])
        self.pub_nav = self.create_publisher(T.TOPICS[T.NAV_STATE][1], T.NAV_STATE, T.TOPICS[T.NAV_STATE][2])
        self.pub_imu = self.create_publisher(Imu, T.IMU, T.TOPICS[T.IMU][2])
        self.pub_orbit = self.create_publisher(T.TOPICS[T.ACHIEVED][1], T.ACHIEVED, T.TOPICS[T.ACHIEVED][2])
        self.pub_tf = self.create_publisher(T.TOPICS[T.TF][1], T.TF, T.TOPICS[T.TF][2])
        self.pub_odom = self.create_publisher(T.TOPICS[T.ODOM][1], T.ODOM, T.TOPICS[T.ODOM][2])
        ns = self.get_namespace().strip("/")
        self.body_frame = f"{ns}/{cv.BODY_FRAME}" if ns else cv.BODY_FRAME
        self.next_report = 0.0  # sim time of the next periodic /diagnostics
        self.create_subscription(T.TOPICS[T.INJECT][1], T.INJECT, self.on_inject, T.TOPICS[T.INJECT][2])
        from ..qos import LATEST

        self.create_subscription(T.TOPICS[T.NAV_STATE][1], T.NAV_STATE, self.on_nav, LATEST)
        from rclpy.event_handler import SubscriptionEventCallbacks

        self.replanner_alive = None  # None: no replanner seen yet
        self.create_subscription(
            T.TOPICS[T.PLAN][1],
            T.PLAN,
            self.on_plan,
            T.TOPICS[T.PLAN][2],
            event_callbacks=SubscriptionEventCallbacks(liveliness=self.on_plan_liveliness),
        )
        # start-up handshake: hold the clock at t = 0 until the graph listens (and, in a fault
        # scenario, until the injection has arrived), at most start_timeout_s of wall time
        self.wait_subs = (int(g("wait_for_subscribers")), int(g("wait_for_nav_subscribers")))
        self.wait_inject = bool(g("wait_for_injection"))
        self.start_deadline = time.monotonic() + float(g("start_timeout_s"))
        self.started = self.wait_subs == (0, 0) and not self.wait_inject
        self.tick_s = 1.0 / float(g("tick_hz"))
        self.sim_per_tick = self.tick_s * self.rtf
        self.finished = False
        self.plan_seen = 0  # the highest id of a signed plan received, flown or refused
        chunks = (float(g("lockstep_step_s")), float(g("lockstep_coast_step_s")), float(g("lockstep_timeout_s")))
        self.gate = SimulatorGate(self, *chunks, self.on_leave) if bool(g("lockstep")) else None
        self.get_logger().info(
            f"simulator configured: rtf {self.rtf:g}, dispersions {g('dispersions')} (seed {seed}), "
            f"fault injection {'enabled' if self.injection_enabled else 'disabled'}"
        )

    def start(self) -> None:
        self.start_deadline = time.monotonic() + float(self.get_parameter("start_timeout_s").value)
        # steady: it makes /clock, a timer on it would never fire. On a lockstep graph the flight goes
        # on from the replanner's word and the plan it waits for (on_leave); the timer starts the
        # flight and flies a chunk when a peer is lost (lockstep_timeout_s)
        self.timer(LOCKSTEP_TICK_S if self.gate else self.tick_s, self.on_tick, steady=True)

    def on_leave(self) -> None:
        """A lockstep word or a plan came in: fly what it allows now (only while active)."""
        if self.active:
            self.on_tick()

    def on_inject(self, msg) -> None:
        try:
            profile = self._injection(msg)
        except InputError as exc:
            self.rejected["injection"] += 1
            self.get_logger().warning(f"fault injection rejected: {exc}")
            return
        self.sim.fault = profile  # the profile's times are absolute: an onset ahead takes force then
        self.wait_inject = False
        self.get_logger().info(f"fault injection accepted: {profile.as_dict()}")

    def _injection(self, msg) -> FaultProfile:
        """The fault profile an admissible injection asks for; InputError saying why it is not."""
        if not self.injection_enabled:
            raise InputError("disabled (parameter enable_fault_injection is false)")
        if (refused := self.inject_intake.take(msg, cv.time_s(msg.header.stamp), self.sim.t)) is not None:
            raise InputError(f"from {msg.publisher or 'an unnamed publisher'}: {refused[1]}")
        profile = cv.profile_from_injection(msg, self.sim.t)
        if profile.t_fail_s < self.sim.t - 1e-9:
            raise InputError(f"onset {profile.t_fail_s:g} s is in the past (now {self.sim.t:.2f} s)")
        if max(profile.corners) > self.max_t:
            raise InputError(
                f"the profile reaches {max(profile.corners):g} s, after the flight's end at {self.max_t:g} s"
            )
        return profile

    def on_plan_liveliness(self, ev) -> None:
        """The plan publishers' liveliness: a lost replanner is reported; the vehicle keeps its plan."""
        alive = ev.alive_count > 0
        if self.replanner_alive and not alive and not self.finished:  # after the flight: shutdown, no news
            self.get_logger().error(
                "replanner lost (no liveliness within the lease); flying plan "
                f"{self.sim.plan.plan_id if self.sim.plan else '-'}"
            )
        self.replanner_alive = alive

    def on_plan(self, msg) -> None:
        """A plan (:meth:`_take_plan`); on a lockstep graph the flight then goes on if the pace
        waited for it (flown or refused, a plan seen is what the pace asks)."""
        self._take_plan(msg)
        if self.gate is not None:
            self.on_leave()

    def _take_plan(self, msg) -> None:
        """Fly a plan only if the replanner of this run made it and it can be flown from here;
        otherwise count it, say why, and keep flying the plan in force."""
        reason = self._plan_refusal(msg)
        if reason is not None:
            self.rejected["plan"] += 1
            self.get_logger().warning(
                f"plan {msg.plan_id} from {msg.publisher or 'an unnamed publisher'} refused: {reason}"
            )
            return
        phases = cv.phases_from_msg(msg, self.cfg.mars.g0)
        plan = ActivePlan(int(msg.plan_id), phases, cutoff_energy=cv.cutoff_from_msg(msg))
        # a newer plan supersedes every older one from its start on, queued ones included
        self.sim.queued = [q for q in self.sim.queued if q.start < plan.start]
        self.sim.set_plan(plan)
        self.get_logger().info(f"plan {msg.plan_id} ({msg.orbit_type}) active from t = {phases[0].t0:.2f} s")

    def _plan_refusal(self, msg) -> str | None:
        if (refused := self.plan_intake.take(msg, cv.time_s(msg.header.stamp), self.sim.t)) is not None:
            return refused[1] if refused[0] != "replay" else "a replayed plan: " + refused[1]
        self.plan_seen = max(self.plan_seen, int(msg.plan_id))
        if not msg.verified and msg.status != STRETCHED:  # a stretched plan in force is flown unverified
            return "not verified"
        try:
            phases = cv.phases_from_msg(msg, self.cfg.mars.g0)
        except ValueError as exc:
            return str(exc)
        sim = self.sim
        initial = (
            msg.initial_time_s,
            np.asarray(msg.initial_position_m),
            np.asarray(msg.initial_velocity_mps),
            msg.initial_mass_kg,
        )
        return refusal(self.cfg, phases, initial, (sim.t, sim.r, sim.v, sim.m))

    def on_nav(self, msg) -> None:
        """A navigation state on the bus, the own ones included: refused (counted, reported) when
        further than ``nav_bound_m`` from the vehicle carried on a straight line to its stamp."""
        sim, dt = self.sim, cv.time_s(msg.header.stamp) - self.sim.t
        off = float(np.linalg.norm(np.asarray(msg.position_m, float) - (sim.r + sim.v * dt)))
        if off <= self.nav_bound:
            return
        self.nav_refused += 1
        if n := self._nav_report.due(time.monotonic()):
            self.get_logger().warning(
                f"navigation state refused ({msg.publisher or 'an unnamed publisher'}): {off:.0f} m from the vehicle "
                f"(bound {self.nav_bound:g} m); nav_states_refused {self.nav_refused} ({n} since the last report)"
            )

    def on_tick(self) -> None:
        if self.finished:
            return
        if not self.started:
            ready = (
                self.pub_state.get_subscription_count() >= self.wait_subs[0]
                and self.pub_nav.get_subscription_count() >= self.wait_subs[1]
                and not self.wait_inject
            )
            if not ready and time.monotonic() < self.start_deadline:
                return
            self.started = True
            self.get_logger().info(
                "flight starts" + ("" if ready else " (start-up wait timed out)") + (", lockstep" if self.gate else "")
            )
            if self.gate is not None:
                self._publish_sample()  # the first sample: the pace starts from it
                self.gate.flew(self.sim.t)
        if not self._fly():
            return
        sim = self.sim
        # once a tick (tick_hz of wall time), of the tick's last sample: for a view, not every sample
        self._publish_pose()
        if sim.t >= self.next_report:
            self.next_report = sim.t + DIAGNOSTICS_PERIOD_S
            self.report()
        if sim.phase in ("done", "impact") or sim.t >= self.max_t:
            self.finished = True
            o = sim.orbit() if sim.phase == "done" else None
            self.pub_orbit.publish(cv.orbit_msg(sim.t, np.concatenate([sim.r, sim.v, [sim.m]]), o))
            self.get_logger().info(
                f"flight ended ({sim.phase}) at t = {sim.t:.2f} s"
                + (f": altitude {o.altitude / 1e3:.3f} km, e {o.eccentricity:.5f}" if o else "")
                + f"; refused: {self.rejected['plan']} plans, {self.rejected['injection']} injections, "
                f"nav_states_refused {self.nav_refused}"
            )
            if self.replanner_alive is None:
                self.get_logger().error("no replanner was seen during the whole flight")
            self.report()

    def _fly(self) -> bool:
        """Fly this tick's samples: a tick's worth of sim time, or on a lockstep graph what the
        replanner's pace allows (False: nothing flown, it waits)."""
        sim = self.sim
        if self.gate is not None:
            coast_end = sim.plan.coast_end if sim.plan is not None and sim.phase == "coast" else None
            n = self.gate.samples(sim.t, self.plan_seen, self.imu_dt, sim.phase, coast_end)
            for _ in range(n):
                if sim.phase in ("done", "impact"):
                    break
                sim.step(self.imu_dt)
                self._publish_sample(clock=False)
            if n:  # /clock once a chunk, at its end: every node wakes for it (states lead it by < a chunk)
                self._publish_clock()
                self.gate.flew(sim.t)
            return n > 0
        t_end = sim.t + self.sim_per_tick
        while sim.t < t_end - 1e-9 and sim.phase not in ("done", "impact"):
            sim.step(min(self.imu_dt, t_end - sim.t))
            self._publish_sample()
        return True

    def report_stamp_s(self) -> float | None:
        return self.sim.t if self.configured else None

    def diagnostic_summary(self) -> tuple[int, str]:
        sim = self.sim
        return (
            1 if self.finished and sim.phase != "done" else 0
        ), f"{sim.phase} at t = {sim.t:.1f} s, plan {sim.plan.plan_id if sim.plan else '-'}"

    def diagnostic_values(self) -> dict:
        sim = self.sim
        return {
            "t_s": f"{sim.t:.3f}",
            "phase": sim.phase,
            "altitude_m": f"{float(np.linalg.norm(sim.r)) - self.cfg.mars.radius:.1f}",
            "plans_refused": self.rejected["plan"],
            "injections_refused": self.rejected["injection"],
            "nav_states_refused": self.nav_refused,
            "commands_refused": self.commands_refused,
            "lockstep_timeouts": self.gate.timeouts if self.gate else 0,
        }

    def _publish_clock(self) -> None:
        c = Clock()
        c.clock = cv.sim_time(self.sim.t)
        self.pub_clock.publish(c)

    def _publish_sample(self, clock: bool = True) -> None:
        """The sample now: /clock (unless ``clock`` is False), the state, the navigation state, the IMU."""
        sim = self.sim
        stamp = cv.sim_time(sim.t)
        if clock:
            self._publish_clock()
        self.pub_state.publish(self.sign_state(cv.state_msg(sim)))
        self.pub_nav.publish(self.sign_nav(cv.state_msg(sim, nav_error(self.dispersion, self.nav_rng))))
        f = self.imu.imu_measurement(sim.specific_force(), self.rng)
        imu = Imu()
        imu.header.stamp = stamp
        imu.header.frame_id = cv.INERTIAL_FRAME
        imu.linear_acceleration.x, imu.linear_acceleration.y, imu.linear_acceleration.z = (float(x) for x in f)
        imu.orientation_covariance[0] = -1.0  # no orientation estimate
        imu.angular_velocity_covariance[0] = -1.0
        var = self.imu.imu_noise_mps2**2
        imu.linear_acceleration_covariance = [var, 0.0, 0.0, 0.0, var, 0.0, 0.0, 0.0, var]
        self.pub_imu.publish(imu)

    def _publish_pose(self) -> None:
        """/tf and /mav/odom of the vehicle now (its latest sample)."""
        sim = self.sim
        axes = body_axes(sim.r, sim.v, sim.direction)
        self.pub_tf.publish(cv.tf_msg(sim.t, sim.r, axes, child=self.body_frame))
        self.pub_odom.publish(cv.odometry_msg(sim.t, sim.r, sim.v, axes, child=self.body_frame))


def main(args=None):
    return spin_node(SimulatorNode, args)


if __name__ == "__main__":
    sys.exit(main())
