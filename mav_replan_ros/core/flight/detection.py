"""Thrust-drop detection from the accelerometer (no peeking at the injected fault).

The IMU measures specific force f = (eta T_k / m) u + a_drag, the non-gravitational part of the
acceleration of eq. 4. With the state's mass and the modelled drag, each sample gives a thrust
estimate T_hat = m |f - a_drag_model| and eta_hat = T_hat / T_k, against the nominal thrust of the
stage that burns: T1 in the stage-1 ascent, T2 in the orbit burn (the paper's faults are stage-1
faults; a stage-2 drop is detected by the same rules). Each stage is watched on its own.

**First declaration** (per stage): a sample is anomalous when eta_hat < ``threshold``;
``persistence`` anomalous samples in a row declare the fault. The onset estimate is the first
sample of that run, the eta estimate the median of its samples, and the confidence the share of
the run within 2 % of that median.

**Re-declaration** (a progressive decay, a second drop): after a stage's declaration the detector
keeps a running estimate, the median of the last 2 x ``persistence`` samples, and declares again
when both hold:

- the running estimate has differed from the stage's last declared estimate by more than
  ``redeclare_delta`` on every sample for at least ``persistence`` samples and ``settle_s``;
- it has settled: over the last ``settle_s`` (and at least ``persistence`` samples) it moved by
  at most ``redeclare_delta`` / 2. A fast decay is declared at its end, not on the way (an
  estimate still falling would be stale before the replan lands); a slow one each time it has
  moved by ``redeclare_delta``. ``settle_s`` is in seconds, so the number of declarations does
  not depend on the IMU rate (the graph's 10 Hz, the closed loop's 50 Hz).

The new declaration's eta is the running estimate, its onset the first sample of the window that
differed from the last declared estimate by more than ``redeclare_delta``. A declared eta is at
most 1 (an engine dispersed high that recovers is declared at 1); moves are measured from the
estimate itself.

**Inputs** are checked before use: a sample whose time, specific force or state is not finite, is
outside the physical ranges below, or whose time does not move forward is skipped and counted in
``FaultDetector.counters``; it neither joins nor breaks a run, so the estimate never latches on it.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field, replace

import numpy as np

from ..config.params import Config, DetectorSettings
from ..model.dynamics import Model, accel

# Physical ranges of a valid sample (SI). Wide on purpose: they reject corrupted values, not
# dispersed flights (the vehicle's specific force stays below 40 m/s^2, its speed below 4 km/s).
MAX_TIME_S = 10_000.0  # s since launch; a flight ends within 2 000 s
MIN_ALTITUDE_M = -10e3  # |r| - R_Mars
MAX_ALTITUDE_M = 10_000e3
MAX_SPEED_MPS = 10e3  # Mars escape speed is 5 km/s
MAX_SPECIFIC_FORCE_MPS2 = 1000.0
MAX_MASS_FACTOR = 2.0  # mass in (0, 2 x lift-off mass]

# counters of FaultDetector: samples used, and samples skipped by reason
COUNTERS = ("accepted", "non_finite", "out_of_range", "stamp_not_forward")


@dataclass(frozen=True)
class DetectorParams:
    """Changes to the configured detector (``cfg.detector``, config/detector.yaml) for one
    detector; a field left None keeps the configured value, so ``DetectorParams()`` is the
    configured detector, the same in the ROS graph and the ROS-free closed loop."""

    threshold: float | None = None  # eta_hat below this is anomalous
    persistence: int | None = None  # consecutive anomalous samples to declare
    min_time_s: float | None = None  # ignore the first instants after lift-off
    redeclare_delta: float | None = None  # a move of the running estimate that declares again
    settle_s: float | None = None  # a re-declaration's estimate stays moved and settled this long
    burnout_margin_kg: float | None = None  # a stage this close to its burn-out mass is not watched

    def applied_to(self, configured: DetectorSettings) -> DetectorSettings:
        changes = {k: v for k, v in vars(self).items() if v is not None}
        return replace(configured, **changes)


@dataclass(frozen=True)
class FaultEstimate:
    detection_time: float  # s since launch
    fault_time: float  # estimated onset, s since launch
    eta: float  # thrust fraction of the stage, in [0, 1]
    confidence: float
    samples: int
    stage: int = 1  # 1: stage-1 ascent, 2: orbit burn
    sequence: int = 1  # 1 for the detector's first declaration, then 2, 3, ...


def sample_problem(cfg: Config, t: float, f_meas: np.ndarray, r: np.ndarray, v: np.ndarray, m: float) -> str | None:
    """The counter a sample is skipped under ("non_finite", "out_of_range"), or None if it is valid."""
    if not (
        np.isfinite(t)
        and np.isfinite(m)
        and np.all(np.isfinite(f_meas))
        and np.all(np.isfinite(r))
        and np.all(np.isfinite(v))
    ):
        return "non_finite"
    altitude = float(np.linalg.norm(r)) - cfg.mars.radius
    valid = (
        0.0 <= t <= MAX_TIME_S
        and MIN_ALTITUDE_M <= altitude <= MAX_ALTITUDE_M
        and float(np.linalg.norm(v)) <= MAX_SPEED_MPS
        and 0.0 < m <= MAX_MASS_FACTOR * cfg.vehicle.liftoff_mass
        and float(np.linalg.norm(f_meas)) <= MAX_SPECIFIC_FORCE_MPS2
    )
    return None if valid else "out_of_range"


def _confidence(etas: np.ndarray, med: float) -> float:
    """The share of the samples within 2 % of the estimate."""
    return float(np.mean(np.abs(etas - med) <= 0.02 * max(med, 1e-3)))


@dataclass
class StageWatch:
    """The detector's state for one stage's burn: its runs, its declaration, its running window."""

    stage: int
    thrust: float  # N, the stage's nominal thrust
    burnout_mass: float  # kg, the vehicle's mass when this stage's propellant is gone
    declared: FaultEstimate | None = None
    reference: float = 1.0  # the declared estimate before its clip to 1: what moves are measured from
    run: list[tuple[float, float]] = field(default_factory=list)  # (t, eta_hat) anomalous, before the declaration
    window: deque = field(default_factory=deque)  # (t, eta_hat), the running estimate's samples
    streak: deque = field(default_factory=deque)  # (t, running estimate) off the declared eta, in a row, last settle_s
    streak_start: float | None = None  # time of the streak's first sample (None: no streak)
    onset: float = 0.0  # the streak's onset estimate

    def interrupt(self) -> None:
        """The stage is not burning (or not watched) now: runs and streaks end."""
        self.run.clear()
        self._end_streak()

    def _end_streak(self) -> None:
        self.streak.clear()
        self.streak_start = None

    def first(self, t: float, e: float, s: DetectorSettings) -> FaultEstimate | None:
        """The first-declaration rule (module docstring)."""
        if e >= s.threshold:
            self.run.clear()
            return None
        self.run.append((t, e))
        if len(self.run) < s.persistence:
            return None
        etas = np.array([x[1] for x in self.run])
        med = float(np.median(etas))
        self.window = deque(self.run, maxlen=2 * s.persistence)
        self.reference = med
        return FaultEstimate(t, self.run[0][0], min(med, 1.0), _confidence(etas, med), len(self.run), self.stage)

    def track(self, t: float, e: float, s: DetectorSettings) -> FaultEstimate | None:
        """The re-declaration rule (module docstring), once the stage has a declaration."""
        self.window.append((t, e))
        etas = np.array([x[1] for x in self.window])
        est = float(np.median(etas))
        if abs(est - self.reference) <= s.redeclare_delta:
            self._end_streak()
            return None
        if self.streak_start is None:
            self.streak_start = t
            self.onset = self.window[int(np.argmax(np.abs(etas - self.reference) > s.redeclare_delta))][0]
        self.streak.append((t, est))
        while len(self.streak) > s.persistence and self.streak[0][0] < t - s.settle_s:
            self.streak.popleft()
        recent = [x[1] for x in self.streak]
        if (
            len(recent) < s.persistence
            or t - self.streak_start < s.settle_s
            or max(recent) - min(recent) > 0.5 * s.redeclare_delta
        ):
            return None
        self._end_streak()
        self.reference = est
        return FaultEstimate(t, self.onset, min(est, 1.0), _confidence(etas, est), len(etas), self.stage)


@dataclass
class FaultDetector:
    """Feeds IMU samples, each with the state of the same time, through the rules of the module
    docstring; ``declarations`` lists every declaration made, in order."""

    cfg: Config
    params: DetectorParams = DetectorParams()
    declarations: list[FaultEstimate] = field(default_factory=list)
    counters: dict[str, int] = field(default_factory=lambda: dict.fromkeys(COUNTERS, 0))

    def __post_init__(self):
        self.model = Model.from_mars(self.cfg.mars)
        self.settings = self.params.applied_to(self.cfg.detector)
        veh = self.cfg.vehicle
        self.watches = {
            "ascent": StageWatch(1, veh.stage1.thrust, veh.stage1_burnout_mass),
            "orbit": StageWatch(2, veh.stage2.thrust, veh.final_mass_floor),
        }
        self._last_t = -np.inf

    @property
    def declared(self) -> FaultEstimate | None:
        """The latest declaration (None before the first)."""
        return self.declarations[-1] if self.declarations else None

    def eta_hat(self, f_meas, r, v, m, thrust: float) -> float:
        """m |f - a_drag| / thrust: the thrust fraction of a stage of nominal ``thrust`` [N]."""
        drag = (
            accel(self.model, r[None], v[None], np.zeros((1, 3)), np.array([m]), 0.0)[0]
            + self.model.mu * r / np.linalg.norm(r) ** 3
        )
        return float(m * np.linalg.norm(np.asarray(f_meas) - drag) / thrust)

    def update(self, t: float, f_meas, r, v, m: float, phase: str) -> FaultEstimate | None:
        """Feed one IMU sample with the state at the same time; returns a new declaration, else None."""
        f_meas, r, v = np.asarray(f_meas, float), np.asarray(r, float), np.asarray(v, float)
        problem = sample_problem(self.cfg, t, f_meas, r, v, m)
        if problem is None and not t > self._last_t:
            problem = "stamp_not_forward"
        if problem is not None:
            self.counters[problem] += 1
            return None
        self.counters["accepted"] += 1
        self._last_t = t
        watch = self._watched(t, m, phase)
        for w in self.watches.values():
            if w is not watch:
                w.interrupt()
        if watch is None:
            return None
        e = self.eta_hat(f_meas, r, v, m, watch.thrust)
        est = watch.first(t, e, self.settings) if watch.declared is None else watch.track(t, e, self.settings)
        if est is None:
            return None
        watch.declared = replace(est, sequence=len(self.declarations) + 1)
        self.declarations.append(watch.declared)
        return watch.declared

    def _watched(self, t: float, m: float, phase: str) -> StageWatch | None:
        """The watch of the stage burning now, or None (coast, before min_time_s, propellant gone)."""
        watch = self.watches.get(phase)
        if watch is None or m <= watch.burnout_mass + self.settings.burnout_margin_kg:
            return None
        if watch.stage == 1 and t < self.settings.min_time_s:
            return None
        return watch
