"""Detection as faults happen: step, progressive and double
drops, a stage-2 drop, re-declarations, and invalid input that is skipped and counted, never latched.

Most samples are synthesised from the force model itself: specific force f = (eta T / m) u plus
the modelled drag, with white noise, at a fixed state, so each rule is tested without a flight.
One test flies the simulator through a step fault to stage-1 burn-out."""

import math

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
