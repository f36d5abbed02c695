"""Every file of config/ against its declared schema: one line naming the file and the key."""

import shutil

import pytest

from mav_replan_ros.cli.main import main
from mav_replan_ros.core.config.params import default_config_dir, load_config
from mav_replan_ros.core.errors import InputError


def edited_copy(tmp_path, file, old, new):
    """A copy of config/ in tmp_path with the first ``old`` of ``file`` replaced by ``new``."""
    d = tmp_path / "cfg"
    shutil.copytree(default_config_dir(), d)
    p = d / file
    text = p.read_text()
    assert old in text, f"{old!r} not in {file}"
    p.write_text(text.replace(old, new, 1))
    return d


def one_line_error(d) -> str:
    """The one-line error loading config dir ``d`` raises."""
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
    msg = one_line_error(edited_copy(tmp_path, file, old, new))
    assert str(tmp_path / "cfg" / file) in msg
    assert expected in msg


def test_a_missing_file_is_named(tmp_path):
    d = tmp_path / "cfg"
    shutil.copytree(default_config_dir(), d)
    (d / "detector.yaml").unlink()
    assert "configuration file not found" in one_line_error(d) and "detector.yaml" in one_line_error(d)


def test_cli_prints_the_line_and_exits_2(tmp_path, capsys):
    d = edited_copy(tmp_path, "vehicle.yaml", "isp_s: 293.0", "isp_s: true")
    rc = main(["--config", str(d), "solve", "--case", "1"])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.strip().splitlines() == [
        f"mav-replan: error: {d / 'vehicle.yaml'}: 'stage1.isp_s' must be a number, got True"
    ]
