"""The configuration's public names in one place: the declared parameter records
(:mod:`.declarations`), the loader (:mod:`.loader`) and the generic validator (:mod:`.schema`)."""

from __future__ import annotations

from .declarations import (
    AcceptanceParams,
    BaselineParams,
    Classification,
    Config,
    DetectorSettings,
    DispersionSettings,
    FaultCase,
    FaultMix,
    GuidanceParams,
    LookAheadParams,
    MarsParams,
    MissionParams,
    ReachedTolerances,
    SolverParams,
    StageDispersion,
    StageParams,
    TargetOrbit,
    Tolerances,
    TrustRegion,
    VehicleParams,
    VerificationParams,
)
from .loader import default_config_dir, load_config, load_dispersion_settings, read_yaml_mapping
from .schema import DEG, KM, validate_mapping

__all__ = [
    "DEG",
    "KM",
    "AcceptanceParams",
    "BaselineParams",
    "Classification",
    "Config",
    "DetectorSettings",
    "DispersionSettings",
    "FaultCase",
    "FaultMix",
    "GuidanceParams",
    "LookAheadParams",
    "MarsParams",
    "MissionParams",
    "ReachedTolerances",
    "SolverParams",
    "StageDispersion",
    "StageParams",
    "TargetOrbit",
    "Tolerances",
    "TrustRegion",
    "VehicleParams",
    "VerificationParams",
    "default_config_dir",
    "load_config",
    "load_dispersion_settings",
    "read_yaml_mapping",
    "validate_mapping",
]
