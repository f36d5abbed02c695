"""Thrust faults as they happen: a step drop, a progressive decay, a double drop.

A :class:`FaultProfile` is the thrust fraction of one stage's engine against time (s since
launch): 1 before ``t_fail_s``; then

- ``step``: ``eta``;
- ``progressive``: linear from 1 to ``eta`` over ``duration_s``, then ``eta``;
- ``double``: ``eta``, and ``eta_second`` from ``t_second_s`` on.

Stage 1 is the paper's eta (eq. 1); a stage-2 profile acts in the orbit burn. The simulator lands
its steps on the profile's corners (:attr:`FaultProfile.corners`) and flies each step at the
fraction of its midpoint, which is exact for the linear decay.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..config.params import Config
from ..errors import InputError
from ..planning.nominal_file import load_nominal_phases, stage1_burnout_time

KINDS = ("step", "progressive", "double")


@dataclass(frozen=True)
class FaultProfile:
    kind: str  # one of KINDS
    stage: int  # 1 or 2
    t_fail_s: float  # onset [s since launch]
    eta: float  # thrust fraction after the (first) drop
    duration_s: float | None = None  # progressive: the decay from 1 to eta [s]
    t_second_s: float | None = None  # double: the second drop [s since launch]
    eta_second: float | None = None  # double: the thrust fraction after it

    def __post_init__(self) -> None:
        problems = []
        if self.kind not in KINDS:
            problems.append(f"kind must be one of {', '.join(KINDS)}, got {self.kind!r}")
        if self.stage not in (1, 2):
            problems.append(f"stage must be 1 or 2, got {self.stage!r}")
        if not (np.isfinite(self.t_fail_s) and self.t_fail_s >= 0.0):
            problems.append(f"t_fail_s must be a finite time >= 0, got {self.t_fail_s!r}")
        if not 0.0 <= self.eta <= 1.0:
            problems.append(f"eta must be in [0, 1], got {self.eta!r}")
        if (self.kind == "progressive") != (self.duration_s is not None):
            problems.append("duration_s is given for a progressive fault, and only for one")
        elif self.duration_s is not None and not (np.isfinite(self.duration_s) and self.duration_s > 0.0):
            problems.append(f"duration_s must be > 0, got {self.duration_s!r}")
        if (self.kind == "double") != (self.t_second_s is not None and self.eta_second is not None):
            problems.append("t_second_s and eta_second are given for a double fault, and only for one")
        elif self.t_second_s is not None and self.eta_second is not None:
            if not (np.isfinite(self.t_second_s) and self.t_second_s > self.t_fail_s):
                problems.append(f"t_second_s must be after t_fail_s, got {self.t_second_s!r}")
            if not 0.0 <= self.eta_second <= 1.0:
                problems.append(f"eta_second must be in [0, 1], got {self.eta_second!r}")
        if problems:
            raise InputError("fault profile: " + "; ".join(problems))

    @classmethod
    def step(cls, t_fail_s: float, eta: float, stage: int = 1) -> FaultProfile:
        """A drop to ``eta`` at ``t_fail_s`` (paper eq. 1 for stage 1)."""
        return cls("step", stage, float(t_fail_s), float(eta))

    @property
    def corners(self) -> tuple[float, ...]:
        """The times [s] where the fraction is not smooth."""
        if self.duration_s is not None:  # progressive
            return (self.t_fail_s, self.t_fail_s + self.duration_s)
        if self.t_second_s is not None:  # double
            return (self.t_fail_s, self.t_second_s)
        return (self.t_fail_s,)

    def eta_at(self, t: float) -> float:
        """The stage's thrust fraction at time t [s since launch]."""
        if t < self.t_fail_s:
            return 1.0
        if self.duration_s is not None:  # progressive
            frac = min((t - self.t_fail_s) / self.duration_s, 1.0)
            return 1.0 + (self.eta - 1.0) * frac
        if self.t_second_s is not None and self.eta_second is not None and t >= self.t_second_s:  # double
            return self.eta_second
        return self.eta

    def as_dict(self) -> dict:
        """For a record: ``{t_fail_s, eta, profile, stage, duration_s, t_second_s, eta_second}``."""
        d = asdict(self)
        d["profile"] = d.pop("kind")
        return d


def random_fault(cfg: Config, rng: np.random.Generator) -> FaultProfile:
    """One fault drawn from ``rng`` (six uniforms, always, in a fixed order), by the mix of
    dispersions.yaml's ``faults`` (``cfg.dispersions.faults``).

    Stage 2 with probability ``stage2_share``; the kind by ``kind_shares``. Stage 1: t_fail uniform
    over the nominal stage-1 burn and eta uniform over ``eta_range``, the ranges of
    studies/sampling.py; stage 2: t_fail uniform over the nominal orbit burn, the same eta range.
    A progressive decay lasts ``decay_range_s``; a double drop's second comes
    ``second_delay_range_s`` after the first, to ``second_ratio_range`` times eta.
    """
    mix = cfg.dispersions.faults
    x = rng.random(6)
    stage = 2 if x[0] < mix.stage2_share else 1
    kind = _kind(mix.kind_shares, float(x[1]))
    if stage == 1:
        lo, hi = 0.0, stage1_burnout_time(cfg)
    else:
        burn = next(p for p in load_nominal_phases(cfg.mars.g0) if p.name == "orbit")
        lo, hi = burn.t0, burn.tf
    t = float(lo + x[2] * (hi - lo))
    eta = float(_within(mix.eta_range, x[3]))
    if kind == "progressive":
        return FaultProfile(kind, stage, t, eta, duration_s=float(_within(mix.decay_range, x[4])))
    if kind == "double":
        return FaultProfile(
            kind,
            stage,
            t,
            eta,
            t_second_s=float(t + _within(mix.second_delay_range, x[4])),
            eta_second=float(eta * _within(mix.second_ratio_range, x[5])),
        )
    return FaultProfile(kind, stage, t, eta)


def _kind(shares: tuple[float, ...], u: float) -> str:
    """The kind of :data:`KINDS` whose share (``shares``, in that order) holds u in [0, 1)."""
    edge = 0.0
    for kind, share in zip(KINDS, shares, strict=True):
        edge += share
        if u < edge:
            break
    return kind  # the last kind also takes what rounding leaves above the sum of the shares


def _within(bounds: tuple[float, ...], u: float) -> float:
    return bounds[0] + u * (bounds[1] - bounds[0])
