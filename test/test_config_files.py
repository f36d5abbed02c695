"""Every file of config/ against its declared schema: one line naming the file and the key."""

import dataclasses
import shutil
import typing

import pytest

from mav_replan_ros.cli.main import main
from mav_replan_ros.core.config.params import (
    DetectorSettings,
    DispersionSettings,
    GuidanceParams,
    SolverParams,
    default_config_dir,
    load_config,
)
from mav_replan_ros.core.errors import InputError


def _edited(tmp_path, file, old, new):
    d = tmp_path / "cfg"
    shutil.copytree(default_config_dir(), d)
    p = d / file
    text = p.read_text()
    assert old in text, f"{old!r} not in {file}"
    p.write_text(text.replace(old, new, 1))
    return d


def _error(d) -> str:
    with pytest.raises(InputError) as exc:
        load_config(d)
    msg = str(exc.value)
    assert len(msg.splitlines()) == 1, msg
    return msg


@pytest.mark.parametrize(
    "file, old, new, expected",
    [
        # unknown keys, at the top and nested (a dotted key and inside a section)
        (
            "solver.yaml",
            "max_iterations: 60",
            "max_iterations: 60\nweights_in_objective: true",
            "solver.yaml: unknown key 'weights_in_objective'",
        ),
        (
            "solver.yaml",
            "initial: {u: 0.5, t_s: 6.0}",
            "initial: {u: 0.5, t_s: 6.0, v: 1}",
            "solver.yaml: unknown key 'trust_region.initial.v'",
        ),
        (
            "vehicle.yaml",
            "isp_s: 293.0",
            "isp_s: 293.0\n  isp_vac_s: 300.0",
            "vehicle.yaml: unknown key 'stage1.isp_vac_s'",
        ),
        ("cases.yaml", "eta: 0.4684,", "eta: 0.4684, eta_pct: 46,", "cases.yaml: unknown key '1.eta_pct'"),
        (
            "detector.yaml",
            "persistence: 4",
            "persistence: 4\npersistance: 10",
            "detector.yaml: unknown key 'persistance'",
        ),
        (
            "dispersions.yaml",
            "truncate_sigma: 3.0",
            "truncate_sigma: 3.0\ntruncation: 2",
            "dispersions.yaml: unknown key 'truncation'",
        ),
        (
            "dispersions.yaml",
            "stage2: {thrust_sigma: 0.01,",
            "stage2: {thrust_sigma: 0.01, mdot_sigma: 0.01,",
            "dispersions.yaml: unknown key 'engines.stage2.mdot_sigma'",
        ),
        (
            "mission.yaml",
            "perigee_min_km: 250.0",
            "perigee_minimum_km: 250.0",
            "mission.yaml: unknown key 'reached.perigee_minimum_km'",
        ),
        # bad types: text, a bool as a number, a number as a bool, an integral float as a count
        ("vehicle.yaml", "isp_s: 293.0", "isp_s: fast", "vehicle.yaml: 'stage1.isp_s' must be a number, got 'fast'"),
        ("vehicle.yaml", "isp_s: 293.0", "isp_s: true", "vehicle.yaml: 'stage1.isp_s' must be a number, got True"),
        ("solver.yaml", "nodes: 30 ", "nodes: true", "solver.yaml: 'nodes' must be an integer, got True"),
        ("solver.yaml", "nodes: 30 ", "nodes: 100.0", "solver.yaml: 'nodes' must be an integer, got 100.0"),
        (
            "solver.yaml",
            "iterative_refinement: false",
            "iterative_refinement: 0",
            "solver.yaml: 'clarabel.iterative_refinement' must be true or false, got 0",
        ),
        (
            "vehicle.yaml",
            "stage1:\n  dry_mass_kg: 27.6\n  propellant_kg: 196.0\n  isp_s: 293.0\n  thrust_N: 9000.0\n",
            "stage1: 5\n",
            "vehicle.yaml: 'stage1' must be a mapping",
        ),
        (
            "mission.yaml",
            "r_km: [-303.103, -3374.249, 238.074]",
            "r_km: [-303.103, -3374.249]",
            "mission.yaml: 'launch.r_km' must be a list of 3 numbers",
        ),
        ("solver.yaml", "penalty_weights: [1.0e+7,", "penalty_weights: [1.0e7,", "write 1.0e+7"),
        ("mars.yaml", "g0_m_s2: 9.80665", "g0_m_s2: .nan", "mars.yaml: 'g0_m_s2' must be a finite number"),
        # bounds, in the file's unit
        ("solver.yaml", "nodes: 30 ", "nodes: 100000", "solver.yaml: 'nodes' must be <= 400, got 100000"),
        ("solver.yaml", "nodes: 30 ", "nodes: 3", "solver.yaml: 'nodes' must be >= 4, got 3"),
        ("mars.yaml", "radius_km: 3396.19", "radius_km: -1", "mars.yaml: 'radius_km' must be > 0 km, got -1.0"),
        ("detector.yaml", "persistence: 4", "persistence: 0", "detector.yaml: 'persistence' must be >= 1, got 0"),
        (
            "detector.yaml",
            "redeclare_delta: 0.03",
            "redeclare_delta: 0",
            "detector.yaml: 'redeclare_delta' must be > 0, got 0.0",
        ),
        ("solver.yaml", "eta_floor: 0.02", "eta_floor: 1.5", "solver.yaml: 'eta_floor' must be < 1, got 1.5"),
        (
            "dispersions.yaml",
            "stage1: {thrust_sigma: 0.01,",
            "stage1: {thrust_sigma: -0.01,",
            "dispersions.yaml: 'engines.stage1.thrust_sigma' must be >= 0, got -0.01",
        ),
        (
            "dispersions.yaml",
            "wavelengths_km: [10.0, 30.0]",
            "wavelengths_km: [10.0, 0.0]",
            "dispersions.yaml: 'atmosphere.perturbation.wavelengths_km' must be > 0 km, got 0.0",
        ),
        (
            "mission.yaml",
            "altitude_tol_km: 1.0 ",
            "altitude_tol_km: -1.0 ",
            "mission.yaml: 'reached.altitude_tol_km' must be > 0 km, got -1.0",
        ),
        ("cases.yaml", "eta: 0.4684,", "eta: 1.5,", "cases.yaml: '1.eta' must be <= 1, got 1.5"),
        (
            "cases.yaml",
            "expected_orbit_type: A}",
            "expected_orbit_type: E}",
            "cases.yaml: '1.expected_orbit_type' must be one of A, B, C, D, got 'E'",
        ),
        # missing keys
        ("cases.yaml", " t_fail_s: 30.06,", "", "cases.yaml: missing key '1.t_fail_s'"),
        (
            "solver.yaml",
            "  initial_warm: {u: 0.02, t_s: 0.5}\n",
            "",
            "solver.yaml: missing key 'trust_region.initial_warm.u'",
        ),
        ("vehicle.yaml", "payload_kg: 5.0\n", "", "vehicle.yaml: missing key 'payload_kg'"),
        (
            "dispersions.yaml",
            "  mass_sigma_kg: 0.2",
            "  mass_kg: 0.2",
            "dispersions.yaml: unknown key 'navigation.mass_kg'",
        ),
        (
            "dispersions.yaml",
            "  position_sigma_m: 100.0\n",
            "",
            "dispersions.yaml: missing key 'navigation.position_sigma_m'",
        ),
        ("cases.yaml", "1: {", "one: {", "cases.yaml: key 'one' must be an integer"),
    ],
)
def test_each_bad_file_is_one_line_naming_file_and_key(tmp_path, file, old, new, expected):
    msg = _error(_edited(tmp_path, file, old, new))
    assert str(tmp_path / "cfg" / file) in msg
    assert expected in msg


def test_a_missing_file_is_named(tmp_path):
    d = tmp_path / "cfg"
    shutil.copytree(default_config_dir(), d)
    (d / "detector.yaml").unlink()
    assert "configuration file not found" in _error(d) and "detector.yaml" in _error(d)


def test_cli_prints_the_line_and_exits_2(tmp_path, capsys):
    d = _edited(tmp_path, "vehicle.yaml", "isp_s: 293.0", "isp_s: true")
    rc = main(["--config", str(d), "solve", "--case", "1"])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.strip().splitlines() == [
        f"mav-replan: error: {d / 'vehicle.yaml'}: 'stage1.isp_s' must be a number, got True"
    ]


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
]


@pytest.mark.parametrize(
    "file, schema_cls, key, old, new, expected", TUNING_KEYS, ids=[f"{t[0]}:{t[2]}" for t in TUNING_KEYS]
)
def test_each_tuning_key_is_declared_and_bounded(tmp_path, file, schema_cls, key, old, new, expected):
    assert key in _declared_keys(schema_cls)
    msg = _error(_edited(tmp_path, file, old, new))
    assert str(tmp_path / "cfg" / file) in msg
    assert f"{file}: {expected}" in msg
