"""Each flight's ceiling (``studies/ceiling.py``, ``montecarlo --ceiling``) on hand-made records:
the undispersed pad, paper case 2, a hopeless fault; the summary's counts; the CLI's refusals."""

import numpy as np
import pytest
from conftest import case_fault
from test_montecarlo import circular_state

from mav_replan_ros.cli.main import main
from mav_replan_ros.cli.report import ceiling_lines
from mav_replan_ros.core.config.params import default_config_dir
from mav_replan_ros.core.flight.dispersions import Dispersion
from mav_replan_ros.core.flight.faults import FaultProfile
from mav_replan_ros.core.flight.replanner import RANK
from mav_replan_ros.core.planning.nominal import fault_on_nominal, solve_nominal
from mav_replan_ros.core.planning.replan import replan
from mav_replan_ros.core.planning.warmstart import ONBOARD_WARM_START, make_warm_start
from mav_replan_ros.studies.ceiling import CeilingContext, ceiling_summary, flight_ceiling, true_fault_state
from mav_replan_ros.studies.dataset import ensure_manifest
from mav_replan_ros.studies.montecarlo import manifest_extra, run_name, summarise


@pytest.fixture(scope="module")
def ctx(cfg):
    """The nominal and the onboard warm start; drag weights of one point (the records here have
    no density perturbation, so any weights fold the same scale: the real ones take seconds)."""
    return CeilingContext(cfg, solve_nominal(cfg), np.zeros(1), np.ones(1), make_warm_start(ONBOARD_WARM_START))


def _record(fault: FaultProfile | None = None, truth: dict | None = None) -> dict:
    return {
        "index": 0,
        "fault": None if fault is None else fault.as_dict(),
        "dispersion": Dispersion.none().as_dict(),
        "truth_at_detection": truth,
    }


def _truth(fs) -> dict:
    return {
        "t_s": fs.t,
        "r_m": list(map(float, fs.r)),
        "v_mps": list(map(float, fs.v)),
        "m_kg": fs.m,
        "phase": fs.phase,
    }


def test_undispersed_pad_is_a_with_the_nominal_margin(cfg, ctx):
    c = flight_ceiling(ctx, _record())
    assert c["ceiling_type"] == "A" and c["ceiling_start"] == "nominal-warm"
    assert c["ceiling_margin_kg"] == pytest.approx(
        ctx.base.verification.final[6] - cfg.vehicle.final_mass_floor, abs=0.01
    )
    assert c["ceiling_margin_kg"] > 0.9  # the nominal's ~1.0 kg


def test_case_2_is_b_or_better_and_never_below_sjtr(cfg, ctx):
    case = cfg.cases[2]
    fault = FaultProfile.step(case.t_fail, case.eta)
    fs = true_fault_state(fault.as_dict(), _truth(case_fault(cfg, 2)))
    assert (fs.eta, fs.eta2, fs.t_fail, fs.phase) == (case.eta, 1.0, case.t_fail, "ascent")
    c = flight_ceiling(ctx, _record(fault, _truth(fs)))
    sjtr = replan(cfg, fs, warm_start=ctx.warm_start)
    assert RANK[c["ceiling_type"]] <= RANK["B"] and RANK[c["ceiling_type"]] <= RANK[sjtr.orbit_type]
    assert c["ceiling_margin_kg"] >= -1e-6


def test_hopeless_fault_is_c_or_d(cfg, ctx):
    fault = FaultProfile.step(10.0, 0.15)
    c = flight_ceiling(ctx, _record(fault, _truth(fault_on_nominal(cfg, 10.0, 0.15))))
    assert c["ceiling_type"] in ("C", "D")
    assert (c["ceiling_margin_kg"] is None) == (c["ceiling_type"] == "D")


def test_settled_fraction_and_stage():
    double = FaultProfile("double", 2, 600.0, 0.4, t_second_s=605.0, eta_second=0.3)
    fs = true_fault_state(
        double.as_dict(),
        {"t_s": 601.0, "r_m": [3.7e6, 0.0, 0.0], "v_mps": [0.0, 3.4e3, 0.0], "m_kg": 70.0, "phase": "orbit"},
    )
    assert (fs.eta, fs.eta2, fs.t_fail, fs.phase) == (1.0, 0.3, 600.0, "orbit")


def test_undetected_fault_has_no_ceiling(ctx):
    c = flight_ceiling(ctx, _record(FaultProfile.step(20.0, 0.3)))
    assert c == {"ceiling_type": None, "ceiling_margin_kg": None, "ceiling_start": "undetected"}


def _final(cfg, dh_m: float = 0.0, suborbital: bool = False) -> dict:
    """A final state: circular in the target plane ``dh_m`` above the target radius, or at a fifth
    of that speed (falling)."""
    r, v = circular_state(cfg, dh_m)
    return {"r_m": r.tolist(), "v_mps": ((0.2 if suborbital else 1.0) * v).tolist(), "m_kg": 75.4}


def _flown(cfg, ceiling, decided, reached, fault=True, **final) -> dict:
    return {
        "index": 0,
        "fault": {"t_fail_s": 20.0, "eta": 0.3, "profile": "step", "stage": 1} if fault else None,
        "orbit_type": decided,
        "reached": reached,
        "replans": 1,
        "failed_replans": 0,
        "latency_ms": {"p50": 100.0, "max": 200.0},
        "final": _final(cfg, **final),
        "ceiling_type": ceiling,
        "ceiling_margin_kg": None,
        "ceiling_start": "P5",
    }


def test_summary_counts_the_ceiling_against_what_was_achieved(cfg):
    flights = [
        _flown(cfg, "A", "A", True, fault=False),  # attained
        _flown(cfg, "A", "B", True, fault=False),  # B reached, A was in reach
        _flown(cfg, "B", "A", False, dh_m=5e3),  # A decided, missed: flown to C (5 km high, circular)
        _flown(cfg, "C", "C", True),  # attained
        _flown(cfg, "D", "D", False, suborbital=True),  # attained: no orbit
        _flown(cfg, None, "B", True),  # undetected: no ceiling
    ]
    c = summarise(flights, cfg)["ceiling"]
    assert (c["flights"], c["without"], c["attained"], c["attained_pct"]) == (5, 1, 3, 60.0)
    nonzero = {(ct, a): k for ct, row in c["confusion"].items() for a, k in row.items() if k}
    assert nonzero == {("A", "A"): 1, ("A", "B"): 1, ("B", "C"): 1, ("C", "C"): 1, ("D", "D"): 1}
    assert c["no_fault_ceiling_a"] == {"flights": 2, "reached_a": 1, "reached_a_pct": 50.0}
    assert c == ceiling_summary(cfg, flights)
    assert "ceiling" not in summarise(flights) and "ceiling" not in summarise([], cfg)
    text = "\n".join(ceiling_lines(c))
    assert "ceiling attained: 3 of 5 flights (60.0 %); 1 without a ceiling" in text and "reached A: 1 (50.0 %)" in text


@pytest.mark.parametrize("have, want", [(False, ["--ceiling"]), (True, [])])
def test_a_run_folder_never_mixes_records_with_and_without_the_ceiling(tmp_path, capsys, have, want):
    ensure_manifest(
        tmp_path / run_name("closed", "random", "default"),
        2,
        0,
        10,
        default_config_dir(),
        manifest_extra("random", "closed", "default", have),
    )
    assert main(["montecarlo", "--n", "2", "--shard-size", "10", "--out", str(tmp_path), *want]) == 2
    err = capsys.readouterr().err
    assert f"ceiling: {have} != {not have}" in err and len(err.strip().splitlines()) == 1


def test_a_manifest_from_before_the_flag_is_a_run_without_it(tmp_path, capsys):
    extra = {k: v for k, v in manifest_extra("none", "closed", "none", False).items() if k != "ceiling"}
    ensure_manifest(tmp_path / run_name("closed", "none", "none"), 1, 0, 10, default_config_dir(), extra)
    assert (
        main(
            ["montecarlo", "--n", "1", "--faults", "none", "--dispersions", "none", "--out", str(tmp_path), "--ceiling"]
        )
        == 2
    )
    assert "ceiling: False != True" in capsys.readouterr().err


def test_ceiling_takes_no_value(capsys):
    with pytest.raises(SystemExit) as exc_info:
        main(["montecarlo", "--n", "2", "--ceiling", "yes"])
    err = capsys.readouterr().err
    assert exc_info.value.code == 2 and "unrecognized arguments: yes" in err and len(err.strip().splitlines()) == 1
