"""A launch scenario: the fault to inject and how to fly the graph (``config/scenarios/*.yaml``).

One declaration, :class:`GraphScenario`, is both the scenario the launcher flies and the schema of
its file: the generic validator (:func:`~mav_replan_ros.core.config.schema.validate_mapping`)
derives types, bounds and the refusal of unknown keys from it, and its defaults are the defaults
of an absent key. ``fault: null`` (or no ``fault`` key at all) is a fault-free flight; a fault is
a profile of core/flight/faults.py (a step by default). ``dispersions`` is the simulator's truth
model: ``none`` (the planner's own model, the default), ``default`` (config/dispersions.yaml) or
a YAML file of that schema, drawn from ``seed``. ``mav-replan launch`` without ``--scenario``
flies :data:`DEFAULT_SCENARIO`.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
from pathlib import Path

from ...core.config.params import default_config_dir, load_dispersion_settings, read_yaml_mapping
from ...core.config.schema import key, schema, validate_mapping
from ...core.errors import InputError
from ...core.flight.dispersions import IMU_RATE_HZ
from ...core.flight.faults import KINDS, FaultProfile
from ...core.planning.warmstart import WARM_STARTS

SCENARIO_DIR = default_config_dir() / "scenarios"
DEFAULT_SCENARIO = "case2_dispersed"  # paper case 2 on the nominal ascent, default dispersions, a fixed seed
# a scenario name becomes part of output file names: letters, digits, '_', '-', '.', not leading '.'
PLAIN_NAME = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9_.-]{0,63}")


@schema
class FaultSpec:
    """A thrust drop of one stage to ``eta`` of rated thrust at ``t_fail_s`` (paper eq. 1 for a
    stage-1 step), as a :class:`~...core.flight.faults.FaultProfile`: a ``step``, a
    ``progressive`` decay over ``duration_s`` or a ``double`` drop (``eta_second`` at ``t_second_s``)."""

    t_fail_s: float = key("t_fail_s", "s", ge=0.0, le=1.0e4)
    eta: float = key("eta", ge=0.0, le=1.0)
    profile: str = key("profile", choices=KINDS, default="step")
    stage: int = key("stage", ge=1, le=2, default=1)
    duration_s: float | None = key("duration_s", "s", gt=0.0, le=1.0e3, default=None)
    t_second_s: float | None = key("t_second_s", "s", ge=0.0, le=1.0e4, default=None)
    eta_second: float | None = key("eta_second", ge=0.0, le=1.0, default=None)

    def __post_init__(self) -> None:
        self.as_profile()  # the profile's own consistency rules (InputError)

    def as_profile(self) -> FaultProfile:
        return FaultProfile(
            self.profile, self.stage, self.t_fail_s, self.eta, self.duration_s, self.t_second_s, self.eta_second
        )


@schema
class GraphScenario:
    name: str = key("name", default="case2")
    fault: FaultSpec | None = key("fault", default=FaultSpec(36.78, 0.2412))
    real_time_factor: float = key("real_time_factor", gt=0.0, le=1000.0, default=20.0)
    sample_rate_hz: float = key(
        "sample_rate_hz", ge=1.0, le=1000.0, default=IMU_RATE_HZ
    )  # state/IMU/clock samples per sim second
    seed: int = key("seed", ge=0, default=0)
    imu_noise_mps2: float | None = key(
        "imu_noise_mps2", "m/s^2", ge=0.0, le=10.0, default=None
    )  # None: dispersions.yaml's imu.noise_m_s2
    imu_bias_mps2: float = key("imu_bias_mps2", "m/s^2", ge=-10.0, le=10.0, default=0.0)
    drag_scale: float = key("drag_scale", ge=0.0, le=10.0, default=1.0)
    dispersions: str = key("dispersions", default="none")  # none | default | a dispersions YAML file
    lead_s: float = key("lead_s", "s", ge=0.0, le=60.0, default=2.0)
    cadence_s: float = key(
        "cadence_s", "s", ge=0.0, le=1000.0, default=0.0
    )  # the guidance cycle's replans in the burns (0: guidance.yaml's)
    warm_start: str = key("warm_start", choices=WARM_STARTS, default="neighbour")
    # a replan takes effect K x its compute time after its state (the replanner holds it): a flight
    # computer K x slower; 0: off. K may not be below the real-time factor, whose own delay is R x compute
    compute_scale: float = key("compute_scale", ge=0.0, le=1000.0, default=0.0)
    # the simulator flies as fast as the CPU allows but never past a replan in flight (runtime/lockstep.py);
    # the real-time factor is then unused and the compute scale 1 unless set
    lockstep: bool = key("lockstep", default=False)
    max_wall_s: float = key("max_wall_s", "s", gt=0.0, le=86400.0, default=180.0)
    # a short scenario: end once the decision is out and flown ~2 s
    stop_after_decision: bool = key("stop_after_decision", default=False)

    def __post_init__(self) -> None:
        if not PLAIN_NAME.fullmatch(self.name) or ".." in self.name:
            raise InputError(f"scenario name {self.name!r} must be a plain name (letters, digits, '_', '-', '.')")
        k, rtf = self.compute_scale, self.real_time_factor
        if not (math.isfinite(k) and 0.0 <= k <= 1000.0):
            raise InputError(f"compute scale must be a number in [0, 1000] (0: off), got {k!r}")
        if 0.0 < k < rtf and not self.lockstep:
            raise InputError(
                f"compute scale {k:g} is below the real-time factor {rtf:g}: at rtf {rtf:g} a replan already takes "
                f"{rtf:g} x its compute time in sim seconds (use a real-time factor of at most {k:g})"
            )
        if self.dispersions not in ("none", "default"):
            load_dispersion_settings(
                self.dispersions
            )  # a file that does not hold dispersions fails here, before any node starts

    @property
    def t_fail_s(self) -> float | None:
        return None if self.fault is None else self.fault.t_fail_s

    @property
    def eta(self) -> float:
        return 1.0 if self.fault is None else self.fault.eta

    def fault_profile(self) -> FaultProfile | None:
        return None if self.fault is None else self.fault.as_profile()

    def with_changes(self, **changes) -> GraphScenario:
        return dataclasses.replace(self, **changes)

    @classmethod
    def load(cls, path: str | os.PathLike | None) -> GraphScenario:
        """The scenario of a YAML file or of a name in ``config/scenarios``; None: :data:`DEFAULT_SCENARIO`."""
        path = DEFAULT_SCENARIO if path is None else path
        p = Path(path)
        if not p.exists() and (SCENARIO_DIR / f"{path}.yaml").exists():
            p = SCENARIO_DIR / f"{path}.yaml"
        d = read_yaml_mapping(
            p, f"scenario {p}", f"scenario {path} not found (files or names in {SCENARIO_DIR})", empty_ok=True
        )
        d.setdefault("fault", None)  # no fault key: no fault
        label = f"scenario {p}"
        try:
            return validate_mapping(cls, d, label)
        except InputError as exc:  # the name check of __post_init__ does not know the file
            raise exc if str(exc).startswith(label) else InputError(f"{label}: {exc}") from None
