"""Detection as faults happen: step, progressive and double
drops, a stage-2 drop, re-declarations, and invalid input that is skipped and counted, never latched.

Most samples are synthesised from the force model itself: specific force f = (eta T / m) u plus
the modelled drag, with white noise, at a fixed state, so each rule is tested without a flight.
One test flies the simulator through a step fault to stage-1 burn-out."""

import math
import time

import numpy as np
import pytest

from mav_replan_ros.core.flight.detection import DetectorParams, FaultDetector, FaultEstimate, sample_problem
from mav_replan_ros.core.model.dynamics import Model, accel

RATE_HZ = 10.0


class Synth:
    """IMU samples at a fixed state: stage 1 low in the atmosphere, stage 2 in the orbit burn."""

    def __init__(self, cfg, stage=1, noise=0.02, seed=0):
        self.cfg, self.stage, self.noise = cfg, stage, noise
        self.rng = np.random.default_rng(seed)
        R = cfg.mars.radius
        if stage == 1:
            self.r, self.v, self.m, self.thrust, self.phase = (
                np.array([R + 15e3, 0.0, 0.0]),
                np.array([400.0, 600.0, 0.0]),
                300.0,
                cfg.vehicle.stage1.thrust,
                "ascent",
            )
        else:
            self.r, self.v, self.m, self.thrust, self.phase = (
                np.array([R + 290e3, 0.0, 0.0]),
                np.array([0.0, 3400.0, 0.0]),
                110.0,
                cfg.vehicle.stage2.thrust,
                "orbit",
            )
        mod = Model.from_mars(cfg.mars)
        self.drag = (
            accel(mod, self.r[None], self.v[None], np.zeros((1, 3)), np.array([self.m]), 0.0)[0]
            + mod.mu * self.r / np.linalg.norm(self.r) ** 3
        )
        self.u = np.array([0.6, 0.8, 0.0])

    def force(self, eta):
        return (eta * self.thrust / self.m) * self.u + self.drag + self.rng.normal(0.0, self.noise, 3)

    def feed(self, det, eta_at, t0, t1, rate=RATE_HZ, corrupt=None):
        """Feed samples at t0 + k / rate up to t1; ``corrupt(t, f, r, v, m)`` may alter a sample."""
        out = []
        for k in range(round((t1 - t0) * rate) + 1):
            t = t0 + k / rate
            args = (t, self.force(eta_at(t)), self.r.copy(), self.v.copy(), self.m)
            if corrupt is not None:
                args = corrupt(*args)
            e = det.update(*args, self.phase)
            if e is not None:
                out.append(e)
        return out


def step(t_fail, eta):
    return lambda t: 1.0 if t < t_fail else eta


def test_step_declares_once_and_tracks_without_redeclaring(cfg):
    det = FaultDetector(cfg)
    out = Synth(cfg, noise=0.05).feed(det, step(20.0, 0.3), 0.0, 80.0)
    assert len(out) == 1 and det.declared is out[0]
    e = out[0]
    assert (e.stage, e.sequence, e.samples) == (1, 1, cfg.detector.persistence)
    assert abs(e.eta - 0.3) < 0.005 and abs(e.fault_time - 20.0) < 1e-9
    assert abs(e.detection_time - (20.0 + (cfg.detector.persistence - 1) / RATE_HZ)) < 1e-9
    assert det.counters["accepted"] == 801 and sum(det.counters.values()) == 801


@pytest.mark.parametrize("rate", [10.0, 50.0])
def test_progressive_decay_is_redeclared_at_its_end(cfg, rate):
    """A 4 s decay from 1 to 0.3: declared when it crosses the threshold, then once more when the
    estimate has settled at the end, at either IMU rate (the settle span is in seconds)."""
    det = FaultDetector(cfg)
    out = Synth(cfg).feed(
        det, lambda t: 1.0 if t < 20.0 else max(0.3, 1.0 - 0.7 * (t - 20.0) / 4.0), 0.0, 40.0, rate=rate
    )
    assert [e.sequence for e in out] == [1, 2]
    first, second = out
    assert first.eta < cfg.detector.threshold and 20.0 < first.fault_time < 21.0
    assert abs(second.eta - 0.3) < 0.01 and second.stage == 1
    settle = cfg.detector.settle_s
    assert 24.0 + settle <= second.detection_time <= 24.0 + settle + 0.5
    assert det.declarations == out and det.declared is second


def test_double_drop_gives_a_second_event(cfg):
    det = FaultDetector(cfg)
    out = Synth(cfg, noise=0.05).feed(det, lambda t: 1.0 if t < 20.0 else (0.45 if t < 27.0 else 0.30), 0.0, 60.0)
    assert [e.sequence for e in out] == [1, 2]
    assert abs(out[0].eta - 0.45) < 0.005 and abs(out[1].eta - 0.30) < 0.005
    assert abs(out[1].fault_time - 27.0) < 1e-9
    assert 27.0 + cfg.detector.settle_s <= out[1].detection_time <= 28.0


def test_a_move_within_the_threshold_is_not_redeclared(cfg):
    d = cfg.detector.redeclare_delta
    det = FaultDetector(cfg)
    out = Synth(cfg).feed(det, lambda t: 1.0 if t < 20.0 else (0.40 if t < 27.0 else 0.40 - 0.6 * d), 0.0, 40.0)
    assert len(out) == 1
    out = Synth(cfg).feed(
        FaultDetector(cfg, DetectorParams(redeclare_delta=0.3 * d)),
        lambda t: 1.0 if t < 20.0 else (0.40 if t < 27.0 else 0.40 - 0.6 * d),
        0.0,
        40.0,
    )
    assert len(out) == 2


def test_stage2_drop_in_the_orbit_burn(cfg):
    det = FaultDetector(cfg)
    out = Synth(cfg, stage=2, noise=0.05).feed(
        det, lambda t: 1.0 if t < 610.0 else (0.5 if t < 616.0 else 0.35), 600.0, 640.0
    )
    assert [(e.stage, e.sequence) for e in out] == [(2, 1), (2, 2)]
    assert abs(out[0].eta - 0.5) < 0.02 and abs(out[0].fault_time - 610.0) < 1e-9
    assert abs(out[1].eta - 0.35) < 0.01


def test_stage2_nominal_burn_and_coast_are_quiet(cfg):
    det = FaultDetector(cfg)
    assert Synth(cfg, stage=2, noise=0.1, seed=7).feed(det, lambda t: 1.0, 600.0, 700.0) == []
    s = Synth(cfg, stage=2)
    s.phase = "coast"  # no thrust expected, none measured: not watched
    assert s.feed(det, lambda t: 0.0, 701.0, 720.0) == []


def test_nan_burst_then_a_real_fault(cfg):
    """NaN states for 1 s at t = 10 s are skipped and counted, never declared a NaN fault and latched."""
    det = FaultDetector(cfg)

    def nan_state(t, f, r, v, m):
        return (t, f, r * math.nan, v, m) if 10.0 <= t < 11.0 else (t, f, r, v, m)

    out = Synth(cfg).feed(det, step(20.0, 0.25), 0.0, 40.0, corrupt=nan_state)
    assert len(out) == 1
    assert abs(out[0].eta - 0.25) < 0.005 and abs(out[0].fault_time - 20.0) < 1e-9 and np.isfinite(out[0].confidence)
    assert det.counters["non_finite"] == 10


def test_invalid_samples_are_skipped_counted_and_do_not_break_a_run(cfg):
    det = FaultDetector(cfg)

    def corrupt(t, f, r, v, m):
        k = round(t * RATE_HZ)
        if k == 201:  # inside the fault's run: a sample with its force non-finite
            return t, f * math.inf, r, v, m
        if k == 202:  # a stamp from the past
            return t - 5.0, f, r, v, m
        if k == 203:  # an unphysical mass
            return t, f, r, v, -1.0
        return t, f, r, v, m

    out = Synth(cfg).feed(det, step(20.0, 0.3), 0.0, 25.0, corrupt=corrupt)
    assert len(out) == 1 and out[0].fault_time == 20.0 and abs(out[0].detection_time - 20.6) < 1e-9
    assert (det.counters["non_finite"], det.counters["stamp_not_forward"], det.counters["out_of_range"]) == (1, 1, 1)


def test_sample_ranges(cfg):
    R = cfg.mars.radius
    ok = {
        "t": 10.0,
        "f_meas": np.array([0.0, 20.0, 0.0]),
        "r": np.array([R + 1e3, 0.0, 0.0]),
        "v": np.array([0.0, 100.0, 0.0]),
        "m": 300.0,
    }
    assert sample_problem(cfg, **ok) is None
    for change in [
        {"t": -1.0},
        {"t": 1e9},
        {"m": 0.0},
        {"m": 1e6},
        {"r": np.array([1e3, 0.0, 0.0])},
        {"v": np.array([0.0, 1e5, 0.0])},
        {"f_meas": np.array([1e4, 0.0, 0.0])},
    ]:
        assert sample_problem(cfg, **(ok | change)) == "out_of_range", change
    assert sample_problem(cfg, **(ok | {"t": math.nan})) == "non_finite"


def test_declared_eta_stays_a_thrust_fraction(cfg):
    """A stage that recovers above its nominal thrust (dispersed 3 % high) is re-declared at eta 1."""
    det = FaultDetector(cfg)
    out = Synth(cfg).feed(det, lambda t: 1.0 if t < 20.0 else (0.5 if t < 27.0 else 1.03), 0.0, 40.0)
    assert [e.eta for e in out][-1] == 1.0 and len(out) == 2


def test_fault_estimate_defaults_keep_old_calls(cfg):
    e = FaultEstimate(21.0, 20.0, 0.3, 1.0, 4)
    assert (e.stage, e.sequence) == (1, 1)


def test_simulated_step_fault_through_burnout(cfg):
    """The truth simulator (dispersed drag, noisy IMU) through a step fault to stage-1 burn-out:
    one declaration, no re-declaration from the drag model's error as the flight goes on."""
    from mav_replan_ros.core.flight.simulation import VehicleSim

    sim = VehicleSim.at_launch(cfg, drag_scale=1.3)
    sim.inject_fault(0.3, 20.0)
    det = FaultDetector(cfg)
    rng = np.random.default_rng(3)
    while sim.phase == "ascent":
        sim.step(1.0 / RATE_HZ)
        det.update(sim.t, sim.specific_force() + rng.normal(0.0, 0.05, 3), sim.r, sim.v, sim.m, sim.phase)
    assert len(det.declarations) == 1
    assert abs(det.declared.eta - 0.3) < 0.01 and abs(det.declared.fault_time - 20.0) < 0.15


# -- the detector node: pairing by stamp, a backlog, counters on /diagnostics


@pytest.fixture
def ros_ctx():
    rclpy = pytest.importorskip("rclpy")
    pytest.importorskip("mav_replan_msgs")
    from rclpy.context import Context
    from test_reliability import fresh_domain

    c = Context()  # on a domain of its own: one per test, shared with the reliability tests' counter
    rclpy.init(context=c, domain_id=fresh_domain())
    yield c
    rclpy.try_shutdown(context=c)


class NodeRig:
    """The detector node and a driver node that streams states and IMU samples and collects events."""

    def __init__(self, ctx, cfg, driver_ctx=None, qos=None):
        """``driver_ctx``: the driver's own context (another participant, as another process's
        node is; default: the detector's); ``qos``: what the driver publishes with (default: the
        graph's reliable STREAM)."""
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        from mav_replan_ros.ros import topics as T
        from mav_replan_ros.ros.nodes.detector import DetectorNode

        self.T, self.cfg = T, cfg
        self.det = DetectorNode(context=ctx, autostart=True)
        self.node = rclpy.create_node("test_detector_driver", context=driver_ctx or ctx)
        self.pub_state = self.node.create_publisher(T.TOPICS[T.STATE][1], T.STATE, qos or T.TOPICS[T.STATE][2])
        self.pub_imu = self.node.create_publisher(T.TOPICS[T.IMU][1], T.IMU, qos or T.TOPICS[T.IMU][2])
        self.events, self.diags = [], []
        self.node.create_subscription(T.TOPICS[T.FAULT][1], T.FAULT, self.events.append, T.TOPICS[T.FAULT][2])
        self.node.create_subscription(
            T.TOPICS[T.DIAGNOSTICS][1], T.DIAGNOSTICS, self.diags.append, T.TOPICS[T.DIAGNOSTICS][2]
        )
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.det)
        self.executors = [self.ex]
        if driver_ctx is None:
            self.ex.add_node(self.node)
        else:
            self.executors.append(SingleThreadedExecutor(context=driver_ctx))
            self.executors[1].add_node(self.node)
        assert self.spin_until(
            lambda: (
                self.pub_imu.get_subscription_count() >= 1
                and self.pub_state.get_subscription_count() >= 1
                and self.det.pub.get_subscription_count() >= 1
            )
        )

    def spin_until(self, cond, timeout=20.0):
        end = time.perf_counter() + timeout
        while time.perf_counter() < end:
            for ex in self.executors:
                ex.spin_once(timeout_sec=0.02 / len(self.executors))
            if cond():
                return True
        return False

    def state(self, t, r, v, m):
        from mav_replan_ros.ros import conversions as cv

        s = self.T.TOPICS[self.T.STATE][1]()
        s.header.stamp, s.t_s = cv.sim_time(t), float(t)
        s.position_m, s.velocity_mps, s.mass_kg, s.phase, s.stage = (
            [float(x) for x in r],
            [float(x) for x in v],
            float(m),
            "ascent",
            1,
        )
        self.pub_state.publish(s)

    def imu(self, t, f):
        from mav_replan_ros.ros import conversions as cv

        i = self.T.TOPICS[self.T.IMU][1]()
        i.header.stamp = cv.sim_time(t)
        i.linear_acceleration.x, i.linear_acceleration.y, i.linear_acceleration.z = (float(x) for x in f)
        self.pub_imu.publish(i)


def _mass(t):
    return 350.0 - 3.0 * t  # kg: stage 1 burns ~3 kg/s, so a state 5 s newer is 15 kg lighter


def test_node_pairs_a_backlog_with_the_states_of_its_stamps(ros_ctx, cfg):
    """A stalled detector that paired its backlog with the newest state estimated eta 0.255 for 0.241.
    Here every state of 25 s comes before any IMU sample; each sample must meet its own state."""
    rig = NodeRig(ros_ctx, cfg)
    s = Synth(cfg)
    ts = [k / RATE_HZ for k in range(251)]
    for t in ts:
        rig.state(t, s.r, s.v, _mass(t))
    for t in ts:
        s.m = _mass(t)
        rig.imu(t, s.force(1.0 if t < 20.0 else 0.3))
    assert rig.spin_until(lambda: rig.det.counters["paired"] == len(ts) and rig.events)
    e = rig.events[
        0
    ]  # the declaration; later events are its repeats (the same sequence, stamped with the newest sample)
    assert abs(e.estimated_eta - 0.3) < 0.005 and abs(e.estimated_fault_time_s - 20.0) < 1e-9
    assert (e.stage, e.sequence, e.header.stamp.sec, e.header.stamp.nanosec) == (1, 1, 20, 300_000_000)
    assert {m.sequence for m in rig.events} == {1}
    assert len(rig.det.det.declarations) == 1


def test_node_skips_nan_and_backwards_states_and_publishes_each_declaration(ros_ctx, cfg):
    """NaN states for 1 s, a state from the past and an IMU sample without its state: skipped and
    counted on /diagnostics (WARN); the real double drop after them gives two events."""
    rig = NodeRig(ros_ctx, cfg)
    s = Synth(cfg)
    eta = lambda t: 1.0 if t < 20.0 else (0.45 if t < 27.0 else 0.30)

    def stream(k0, k1):
        for k in range(k0, k1):
            t = k / RATE_HZ
            if k != 150:  # the state of t = 15.0 s is lost
                rig.state(t, s.r * (math.nan if 100 <= k < 110 else 1.0), s.v, s.m)
            if k == 160:
                rig.state(12.0, s.r, s.v, s.m)  # an old state streamed late
            rig.imu(t, s.force(eta(t)))

    def declarations() -> list:  # the first event of each declaration (the detector repeats the one in force)
        first: dict = {}
        for e in rig.events:
            first.setdefault(e.sequence, e)
        return list(first.values())

    stream(0, 260)
    assert rig.spin_until(lambda: rig.det.counters["paired"] >= 258 and len(declarations()) == 1), (
        rig.det.counters,
        len(rig.events),
        len(rig.det.states),
        len(rig.det.imus),
    )
    stream(260, 400)
    assert rig.spin_until(lambda: len(declarations()) == 2)
    first, second = declarations()
    assert (first.sequence, second.sequence) == (1, 2) and first.stage == second.stage == 1
    assert (
        abs(first.estimated_eta - 0.45) < 0.005
        and abs(second.estimated_eta - 0.30) < 0.005
        and second.estimated_fault_time_s == 27.0
    )
    c = rig.det.counters
    assert (c["imu_without_state"], c["state_stamp_not_forward"], rig.det.det.counters["non_finite"]) == (1, 1, 10)
    assert rig.spin_until(
        lambda: any(
            s.level[0] == 1
            and {"sample_non_finite": "10", "imu_without_state": "1"}.items()
            <= {kv.key: kv.value for kv in s.values}.items()
            for d in rig.diags
            for s in d.status
        ),
        timeout=5.0,
    )


def test_node_declares_a_fault_from_a_best_effort_imu_driver_of_its_own(ros_ctx, cfg):
    """An IMU driver as ROS drivers publish it (SensorDataQoS: best effort, depth 5), from a node
    of another context (another participant): the detector's best-effort subscriptions match it,
    where reliable ones would not, and the thrust drop is declared. Each sample is sent once the
    one before has been paired (a lost sample would fail this wait, not pass unseen)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.qos import qos_profile_sensor_data

    driver_ctx = Context()
    rclpy.init(context=driver_ctx, domain_id=ros_ctx.get_domain_id())
    try:
        rig = NodeRig(ros_ctx, cfg, driver_ctx=driver_ctx, qos=qos_profile_sensor_data)
        s = Synth(cfg)
        for k in range(251):
            t = k / RATE_HZ
            s.m = _mass(t)
            rig.state(t, s.r, s.v, s.m)
            rig.imu(t, s.force(1.0 if t < 20.0 else 0.3))
            assert rig.spin_until(lambda k=k: rig.det.counters["paired"] == k + 1, timeout=10.0), (
                f"sample {k} never paired: {rig.det.counters}"
            )
        assert rig.spin_until(lambda: rig.events, timeout=10.0), "no fault event"
        e = rig.events[0]
        assert abs(e.estimated_eta - 0.3) < 0.005 and abs(e.estimated_fault_time_s - 20.0) < 1e-9 and e.stage == 1
        assert rig.det.counters["states_lost"] == 0
        rig.node.destroy_node()
        rig.det.destroy_node()
    finally:
        rclpy.try_shutdown(context=driver_ctx)
