"""Every tuning key a module reads is declared in its file's schema and bounded: a value out of
range is one line naming the file and the key."""

import dataclasses
import typing

import pytest
from test_config_files import edited_copy, one_line_error

from mav_replan_ros.core.config.params import DetectorSettings, DispersionSettings, GuidanceParams, SolverParams


def _declared_keys(schema_cls, prefix=()) -> set[str]:
    """The dotted YAML keys ``schema_cls`` declares, its sections' included."""
    out = set()
    for f in dataclasses.fields(schema_cls):
        path = prefix + f.metadata["config"].path
        hint = typing.get_type_hints(schema_cls)[f.name]
        out |= _declared_keys(hint, path) if dataclasses.is_dataclass(hint) else {".".join(path)}
    return out


# the tuning each module reads from its file: (file, schema, key, its line, the line out of range, the error)
TUNING_KEYS = [
    (
        "solver.yaml",
        SolverParams,
        "late_radial_reward",
        "late_radial_reward: 3.0e-3",
        "late_radial_reward: -1.0",
        "'late_radial_reward' must be >= 0, got -1.0",
    ),
    (
        "solver.yaml",
        SolverParams,
        "restart_iterations",
        "restart_iterations: 30",
        "restart_iterations: 0",
        "'restart_iterations' must be >= 1, got 0",
    ),
    (
        "solver.yaml",
        SolverParams,
        "trust_region.edge",
        "edge: 0.9",
        "edge: 1.5",
        "'trust_region.edge' must be <= 1, got 1.5",
    ),
    (
        "solver.yaml",
        SolverParams,
        "terminal.tie_break",
        "tie_break: 1.0e-3",
        "tie_break: 0.0",
        "'terminal.tie_break' must be > 0, got 0.0",
    ),
    (
        "solver.yaml",
        SolverParams,
        "terminal.p4_burn_share",
        "p4_burn_share: 0.9",
        "p4_burn_share: 1.0",
        "'terminal.p4_burn_share' must be < 1, got 1.0",
    ),
    (
        "solver.yaml",
        SolverParams,
        "time_curvature_shift",
        "time_curvature_shift: 0.5",
        "time_curvature_shift: 2.0",
        "'time_curvature_shift' must be <= 1, got 2.0",
    ),
    (
        "solver.yaml",
        SolverParams,
        "verification.max_steps",
        "max_steps: 10000",
        "max_steps: 0",
        "'verification.max_steps' must be >= 1, got 0",
    ),
    (
        "solver.yaml",
        SolverParams,
        "verification.wall_budget_s",
        "wall_budget_s: 5.0",
        "wall_budget_s: 0.0",
        "'verification.wall_budget_s' must be > 0 s, got 0.0",
    ),
    (
        "detector.yaml",
        DetectorSettings,
        "settle_s",
        "settle_s: 0.5",
        "settle_s: -0.5",
        "'settle_s' must be >= 0 s, got -0.5",
    ),
    (
        "detector.yaml",
        DetectorSettings,
        "burnout_margin_kg",
        "burnout_margin_kg: 0.05",
        "burnout_margin_kg: -1",
        "'burnout_margin_kg' must be >= 0 kg, got -1.0",
    ),
    (
        "dispersions.yaml",
        DispersionSettings,
        "faults.stage2_share",
        "stage2_share: 0.15",
        "stage2_share: 1.5",
        "'faults.stage2_share' must be <= 1, got 1.5",
    ),
    (
        "dispersions.yaml",
        DispersionSettings,
        "faults.kind_shares.step",
        "step: 0.60",
        "step: -0.6",
        "'faults.kind_shares.step' must be >= 0, got -0.6",
    ),
    (
        "dispersions.yaml",
        DispersionSettings,
        "faults.kind_shares.progressive",
        "progressive: 0.25",
        "progressive: 2",
        "'faults.kind_shares.progressive' must be <= 1, got 2.0",
    ),
    (
        "dispersions.yaml",
        DispersionSettings,
        "faults.kind_shares.double",
        "double: 0.15",
        "double: -1",
        "'faults.kind_shares.double' must be >= 0, got -1.0",
    ),
    (
        "dispersions.yaml",
        DispersionSettings,
        "faults.eta_range",
        "eta_range: [0.15, 0.5]",
        "eta_range: [0.15, 1.5]",
        "'faults.eta_range' must be <= 1, got 1.5",
    ),
    (
        "dispersions.yaml",
        DispersionSettings,
        "faults.decay_range_s",
        "decay_range_s: [1.0, 5.0]",
        "decay_range_s: [0.0, 5.0]",
        "'faults.decay_range_s' must be > 0 s, got 0.0",
    ),
    (
        "dispersions.yaml",
        DispersionSettings,
        "faults.second_delay_range_s",
        "second_delay_range_s: [2.0, 10.0]",
        "second_delay_range_s: [2.0]",
        "'faults.second_delay_range_s' must be a list of 2 numbers",
    ),
    (
        "dispersions.yaml",
        DispersionSettings,
        "faults.second_ratio_range",
        "second_ratio_range: [0.5, 0.9]",
        "second_ratio_range: [0.5, 1.9]",
        "'faults.second_ratio_range' must be <= 1, got 1.9",
    ),
    (
        "guidance.yaml",
        GuidanceParams,
        "acceptance.unit_tol",
        "unit_tol: 1.0e-3",
        "unit_tol: 0.0",
        "'acceptance.unit_tol' must be > 0, got 0.0",
    ),
    (
        "guidance.yaml",
        GuidanceParams,
        "acceptance.stage1_rel_tol",
        "stage1_rel_tol: 1.0e-6",
        "stage1_rel_tol: 1.0",
        "'acceptance.stage1_rel_tol' must be < 1, got 1.0",
    ),
    (
        "guidance.yaml",
        GuidanceParams,
        "acceptance.max_gap_s",
        "max_gap_s: 120.0",
        "max_gap_s: 0.0",
        "'acceptance.max_gap_s' must be > 0 s, got 0.0",
    ),
    (
        "guidance.yaml",
        GuidanceParams,
        "acceptance.position_tol_m",
        "position_tol_m: 2000.0",
        "position_tol_m: -1",
        "'acceptance.position_tol_m' must be > 0 m, got -1.0",
    ),
    (
        "guidance.yaml",
        GuidanceParams,
        "acceptance.position_growth_m_s2",
        "position_growth_m_s2: 30.0",
        "position_growth_m_s2: -30.0",
        "'acceptance.position_growth_m_s2' must be >= 0 m/s^2, got -30.0",
    ),
    (
        "guidance.yaml",
        GuidanceParams,
        "acceptance.velocity_tol_m_s",
        "velocity_tol_m_s: 50.0",
        "velocity_tol_m_s: 0",
        "'acceptance.velocity_tol_m_s' must be > 0 m/s, got 0.0",
    ),
    (
        "guidance.yaml",
        GuidanceParams,
        "acceptance.velocity_growth_m_s2",
        "velocity_growth_m_s2: 60.0",
        "velocity_growth_m_s2: -1",
        "'acceptance.velocity_growth_m_s2' must be >= 0 m/s^2, got -1.0",
    ),
    (
        "guidance.yaml",
        GuidanceParams,
        "acceptance.mass_tol_kg",
        "mass_tol_kg: 2.0",
        "mass_tol_kg: 0.0",
        "'acceptance.mass_tol_kg' must be > 0 kg, got 0.0",
    ),
    (
        "guidance.yaml",
        GuidanceParams,
        "acceptance.burn_margin_s",
        "burn_margin_s: 1.0",
        "burn_margin_s: -1.0",
        "'acceptance.burn_margin_s' must be >= 0 s, got -1.0",
    ),
    (
        "guidance.yaml",
        GuidanceParams,
        "vehicle_estimate.keep_a_reserve_sigma",
        "keep_a_reserve_sigma:",
        "keep_a_reserve_sigma: -1.0 #",
        "'vehicle_estimate.keep_a_reserve_sigma' must be >= 0, got -1.0",
    ),
]


@pytest.mark.parametrize(
    "file, schema_cls, key, old, new, expected", TUNING_KEYS, ids=[f"{t[0]}:{t[2]}" for t in TUNING_KEYS]
)
def test_each_tuning_key_is_declared_and_bounded(tmp_path, file, schema_cls, key, old, new, expected):
    assert key in _declared_keys(schema_cls)
    msg = one_line_error(edited_copy(tmp_path, file, old, new))
    assert str(tmp_path / "cfg" / file) in msg
    assert f"{file}: {expected}" in msg
