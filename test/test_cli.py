"""The command line: the plan contract, and one clear line (never a traceback) for bad input."""

import itertools
import json
import subprocess
import sys

import numpy as np
import pytest

from mav_replan_ros.cli.main import main


def _run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_solve_case_json_contract(capsys, cfg):
    rc, out, _ = _run(capsys, "solve", "--case", "2", "--json")
    assert rc == 0
    d = json.loads(out)
    for key in (
        "method",
        "orbit_type",
        "converged",
        "verified",
        "iterations",
        "solve_time_s",
        "fault",
        "initial_state",
        "phases",
        "final",
        "verification",
    ):
        assert key in d
    assert d["method"] == "sjtr" and d["orbit_type"] == "B"
    assert d["fault"] == {"t_fail_s": 36.78, "eta": 0.2412, "eta2": 1.0}
    assert [p["name"] for p in d["phases"]] == ["ascent", "coast", "orbit"]
    asc, coast, orb = d["phases"]
    assert asc["thrust_N"] == pytest.approx(0.2412 * 9000) and coast["thrust_N"] == 0.0 and orb["thrust_N"] == 800.0
    assert len(asc["u"]) == len(asc["t_s"]) == cfg.solver.nodes + 1 and "u" not in coast
    assert orb["drop_mass_kg"] == pytest.approx(27.6)
    times = asc["t_s"] + coast["t_s"] + orb["t_s"]
    assert all(b >= a for a, b in itertools.pairwise(times))
    assert asc["isp_s"] == pytest.approx(293.0) and orb["isp_s"] == pytest.approx(315.0)
    for k in (
        "r_m",
        "v_mps",
        "m_kg",
        "altitude_km",
        "eccentricity",
        "inclination_deg",
        "raan_deg",
        "delta_h_km",
        "delta_i_deg",
        "delta_raan_deg",
    ):
        assert k in d["final"] and k in d["verification"]
    # latency: the request to the verified plan, the verification included
    assert d["latency_s"] >= d["solve_time_s"] + d["verification"]["time_s"]
    assert d["timing"]["verification_s"] == d["verification"]["time_s"]


def test_latency_is_the_whole_request_and_its_split(case_plans):
    """latency >= solve time, and guess + build + conic + verification + other = latency, each part
    >= 0; a rescued plan (case 3 on an idle machine: SJTR, then P2) counts both solves and the one
    verification it had: the SJTR plan it replaced is not re-integrated (rescue.circularise)."""
    from mav_replan_ros.core.planning.plan import TIMING_SPLIT

    for k, plan in case_plans.items():
        t = plan.to_dict()["timing"]
        assert plan.latency >= plan.solve_time > 0, k
        assert all(t[p] >= 0 for p in TIMING_SPLIT), (k, t)
        parts = sum(t[p] for p in TIMING_SPLIT if p != "other_s")
        assert parts <= plan.latency + 1e-6, (k, t, plan.latency)
        assert sum(t[p] for p in TIMING_SPLIT) == pytest.approx(plan.latency, abs=1e-9)
        assert t["other_s"] <= 0.25 * plan.latency + 0.01, (k, t)  # the four named parts are nearly all of it
        assert t["verification_s"] == plan.verification.time
        if "circularise" in plan.extra:
            assert plan.rescued_from is not None and plan.rescued_from.verification is None


def test_solve_readable_summary(capsys):
    rc, out, _ = _run(capsys, "solve", "--case", "4")
    assert rc == 0
    assert "decision:  D" in out and "verified:  yes" in out


def test_state_file_round_trip(capsys, tmp_path, cfg):
    c = cfg.cases[3]
    f = tmp_path / "state.json"
    f.write_text(json.dumps({"t_s": c.t_fail, "r_m": (c.r).tolist(), "v_mps": c.v.tolist(), "m_kg": c.m, "eta": c.eta}))
    rc, out, _ = _run(capsys, "solve", "--state-file", str(f), "--json")
    assert rc == 0 and json.loads(out)["orbit_type"] == "C"


def test_fault_on_nominal(capsys):
    rc, out, _ = _run(capsys, "solve", "--t-fail", "20", "--eta", "0.3", "--json")
    d = json.loads(out)
    assert rc == 0 and d["converged"] and d["verified"]
    assert d["initial_state"]["t_s"] == 20.0


def test_iteration_cap_exit_status(capsys):
    rc, out, _ = _run(capsys, "solve", "--case", "1", "--max-iterations", "1")
    assert rc == 1
    assert "max_iterations" in out and "verified:  NO" in out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["solve", "--t-fail", "20", "--eta", "1.5"], "eta must be in [0, 1]"),
        (["solve", "--t-fail", "20", "--eta", "-0.1"], "eta must be in [0, 1]"),
        (["solve", "--t-fail", "20", "--eta", "nan"], "must be finite"),
        (["solve", "--t-fail", "20", "--eta", "inf"], "must be finite"),
        (["solve", "--t-fail", "70", "--eta", "0.3"], "no fault: stage 1 already burnt out"),
        (["solve", "--t-fail", "-1", "--eta", "0.3"], "at or after launch"),
        (["solve", "--case", "7"], "unknown case 7"),
        (["solve"], "exactly one of"),
        (["solve", "--case", "1", "--eta", "0.3"], "exactly one of"),
        (["solve", "--t-fail", "20"], "go together"),
        (["bench", "--repeat", "0"], "--repeat must be at least 1"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_bad_arguments_one_line(capsys, argv, message):
    with pytest.raises(SystemExit) as exc_info:
        rc = main(argv)
        raise SystemExit(rc)
    _, err = capsys.readouterr()
    assert exc_info.value.code == 2
    assert message in err
    assert len(err.strip().splitlines()) == 1
    assert "Traceback" not in err


def _state(cfg, **over):
    c = cfg.cases[1]
    d = {"t_s": c.t_fail, "r_m": c.r.tolist(), "v_mps": c.v.tolist(), "m_kg": c.m, "eta": c.eta}
    d.update(over)
    return d


@pytest.mark.parametrize(
    "content, message",
    [
        ("{not json", "not valid JSON"),
        ("[1, 2]", "must hold a JSON object"),
        (lambda cfg: {"t_s": 1.0}, "lacks"),
        (lambda cfg: _state(cfg, r_m=[1.0, 2.0]), "list of 3 numbers"),
        (lambda cfg: _state(cfg, m_kg="heavy"), "must be a number"),
        (lambda cfg: _state(cfg, r_m=[0.0, 0.0, 3.0e6]), "below the surface"),
        (lambda cfg: _state(cfg, v_mps=[float("nan"), 0.0, 0.0]), "non-finite"),
        (lambda cfg: _state(cfg, m_kg=-5.0), "mass must be positive"),
        (lambda cfg: _state(cfg, m_kg=120.0), "below the stage-1 burn-out mass"),
        (lambda cfg: _state(cfg, m_kg=154.0), "stage 1 already burnt out"),
        (lambda cfg: _state(cfg, m_kg=400.0), "exceeds the lift-off mass"),
        (lambda cfg: _state(cfg, eta=2.0), "eta must be in [0, 1]"),
        (lambda cfg: _state(cfg, t_fail_s=99.0), "after the state time"),
    ],
)
def test_bad_state_files_one_line(capsys, tmp_path, cfg, content, message):
    f = tmp_path / "s.json"
    text = content if isinstance(content, str) else json.dumps(content(cfg)).replace("NaN", "NaN")
    f.write_text(text)
    rc, _, err = _run(capsys, "solve", "--state-file", str(f))
    assert rc == 2
    assert message in err, err
    assert len(err.strip().splitlines()) == 1


def test_missing_state_file(capsys, tmp_path):
    rc, _, err = _run(capsys, "solve", "--state-file", str(tmp_path / "nope.json"))
    assert rc == 2 and "state file not found" in err


def test_bad_config_directory(capsys, tmp_path):
    (tmp_path / "mars.yaml").write_text("mu_km3_s2: [oops\n")
    rc, _, err = _run(capsys, "--config", str(tmp_path), "solve", "--case", "1")
    assert rc == 2 and "not valid YAML" in err


def test_console_script_prints_no_traceback():
    """The installed entry point, as a user runs it."""
    exe = [sys.executable, "-m", "mav_replan_ros.cli.main", "solve", "--t-fail", "20", "--eta", "1.5"]
    r = subprocess.run(exe, capture_output=True, text=True, timeout=60, check=False)
    assert r.returncode == 2
    assert r.stderr.strip() == "mav-replan: error: eta must be in [0, 1], got 1.5"


def test_compare_sample_is_the_studies_sample(capsys, cfg):
    """`compare --n N --seed S` draws the faults `dataset`/`evaluate --seed S` draw, in order
    (two faults: the second one tells the samplers' draw orders apart)."""
    from mav_replan_ros.studies.sampling import sample_faults

    rc, out, _ = _run(capsys, "compare", "--n", "2", "--seed", "3")
    assert rc == 0
    headers = [line for line in out.splitlines() if line.startswith("fault ")]
    assert headers == [
        f"fault {k + 1}: t_fail = {t:.2f} s, eta = {e:.4f}" for k, (t, e) in enumerate(sample_faults(cfg, 2, 3))
    ]
    assert "2 fault(s): orbit types agree" in out


def test_solve_warm_start_onboard_is_the_nodes(capsys):
    from mav_replan_ros.core.planning.warmstart import ONBOARD_WARM_START

    rc, out, _ = _run(capsys, "solve", "--case", "2", "--warm-start", "onboard", "--json")
    d = json.loads(out)
    assert rc == 0 and d["warm_start"]["method"] == ONBOARD_WARM_START and d["warm_start"]["used"]


@pytest.mark.parametrize("value", ["300,3", "300,3,x", "300,-3,0.5", "nan,3,0.5", "300,3,0.5,1"])
def test_bad_state_dispersion_is_one_line(capsys, tmp_path, value):
    rc, _, err = _run(capsys, "evaluate", "--n", "2", "--out", str(tmp_path), "--state-dispersion", value)
    assert rc == 2 and "--state-dispersion" in err and len(err.strip().splitlines()) == 1, err


def test_state_dispersion_perturbs_each_fault_the_same_way_every_time(cfg):
    from mav_replan_ros.core.planning.inputs import fault_from_nominal
    from mav_replan_ros.studies.workers import disperse_state

    f = fault_from_nominal(cfg, 20.0, 0.3)
    a, b = disperse_state(cfg, f, 7, (300.0, 3.0, 0.5)), disperse_state(cfg, f, 7, (300.0, 3.0, 0.5))
    np.testing.assert_array_equal(a.r, b.r)
    assert a.m == b.m and a.t == f.t and a.eta == f.eta
    dr, dv = np.linalg.norm(a.r - f.r), np.linalg.norm(a.v - f.v)
    assert 10.0 < dr < 2000.0 and 0.1 < dv < 20.0 and a.m != f.m
    assert not np.array_equal(disperse_state(cfg, f, 8, (300.0, 3.0, 0.5)).r, a.r)  # another fault, another draw
    assert disperse_state(cfg, f, 7, (0.0, 0.0, 0.0)) is f


@pytest.mark.parametrize("t_fail,what", [(0.2, "altitude"), (62.5, "mass")])
def test_state_dispersion_never_makes_an_impossible_state(cfg, t_fail, what):
    """A fault on the pad or in the last tenth of a second of the burn: its draws stay above the
    surface and above stage 1's burn-out mass (mirrored), and validate."""
    from mav_replan_ros.core.planning.inputs import fault_from_nominal
    from mav_replan_ros.core.scp.problem import validate_fault
    from mav_replan_ros.studies.workers import disperse_state

    f = fault_from_nominal(cfg, t_fail, 0.3)
    draws = [disperse_state(cfg, f, i, (300.0, 3.0, 0.5)) for i in range(200)]
    alt = np.array([np.linalg.norm(d.r) - cfg.mars.radius for d in draws])
    m = np.array([d.m for d in draws])
    assert alt.min() >= 0.0 and m.min() >= cfg.vehicle.stage1_burnout_mass
    for d in draws:
        validate_fault(cfg, d)
    spread = alt - (np.linalg.norm(f.r) - cfg.mars.radius) if what == "altitude" else m - f.m
    assert spread.std() > (100.0 if what == "altitude" else 0.2)  # still dispersed


def test_evaluate_on_dispersed_states_reports_latency_and_agreement_with_cold(capsys, tmp_path):
    rc, out, err = _run(
        capsys,
        "evaluate",
        "--n",
        "3",
        "--seed",
        "2",
        "--out",
        str(tmp_path),
        "--variants",
        "cold,neighbour",
        "--workers",
        "1",
        "--state-dispersion",
        "300,3,0.5",
    )
    assert rc == 0, err
    s = json.loads((tmp_path / "summary.json").read_text())
    for v in ("cold", "neighbour"):
        assert s[v]["faults"] == 3 and s[v]["latency_p50_s"] > 0 and s[v]["latency_p99_s"] >= s[v]["latency_p50_s"]
    assert s["cold"]["cold_agreement"] is None and s["neighbour"]["cold_agreement"] in (0.0, 1 / 3, 2 / 3, 1.0)
    assert "orbit types equal the cold start's on" in out and (tmp_path / "orbit_type_map.png").exists()


def test_evaluate_compares_orbit_types_with_a_reference_run_of_the_same_faults(capsys, tmp_path):
    """``--reference DIR``: each variant's types against the cold start of another run on the
    same faults (such as the cold start at N = 100); a run of other faults is refused."""
    from mav_replan_ros.studies.dataset import read_dataset

    ref, run = tmp_path / "ref", tmp_path / "run"
    common = ["--n", "2", "--seed", "2", "--workers", "1", "--state-dispersion", "300,3,0.5"]
    assert _run(capsys, "evaluate", *common, "--out", str(ref), "--variants", "cold")[0] == 0
    rc, out, err = _run(
        capsys, "evaluate", *common, "--out", str(run), "--variants", "neighbour", "--reference", str(ref)
    )
    assert rc == 0, err
    s = json.loads((run / "summary.json").read_text())["neighbour"]
    want = {i: k for i, k in zip(*(read_dataset(ref).to_pydict()[c] for c in ("index", "orbit_type")))}
    got = read_dataset(run).to_pydict()
    assert s["reference_faults"] == 2
    assert s["reference_agreement"] == np.mean([want[i] == k for i, k in zip(got["index"], got["orbit_type"])])
    assert "the reference cold start's on" in out
    for bad, why in (
        (["--seed", "3"], "other faults"),
        (["--n", "3"], "other faults"),
        (["--reference", str(tmp_path)], "no evaluate run"),
    ):
        args = [
            "evaluate",
            "--n",
            "2",
            "--seed",
            "2",
            "--workers",
            "1",
            "--state-dispersion",
            "300,3,0.5",
            "--out",
            str(tmp_path / "x"),
            "--variants",
            "neighbour",
            "--reference",
            str(ref),
        ] + bad
        rc, _, err = _run(capsys, *args)
        assert rc == 2 and why in err and len(err.strip().splitlines()) == 1, err
