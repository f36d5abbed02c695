"""``mav-replan montecarlo``: flight records with their keys, the summary, the figures, the
per-flight seeds, and a tiny run on Dask that resumes without re-flying."""

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from mav_replan_ros.cli.main import main
from mav_replan_ros.cli.report import montecarlo_table
from mav_replan_ros.core.flight.dispersions import Dispersion
from mav_replan_ros.core.flight.faults import FaultProfile
from mav_replan_ros.core.model.orbit import ORBIT_TYPES
from mav_replan_ros.studies.dataset import shard_path
from mav_replan_ros.studies.montecarlo import flight_draws, flight_record, montecarlo, run_name, summarise
from mav_replan_ros.studies.montecarlo_figures import (
    insertion_error_figure,
    orbit_type_map,
    reached_limits,
    write_figures,
)

FLIGHT_KEYS = {
    "index",
    "fault",
    "dispersion",
    "decisions",
    "orbit_type",
    "replans",
    "failed_replans",
    "failures",
    "latency_ms",
    "final",
    "reached",
    "truth_at_detection",
    "switch_deg",
    "compute_s",
    "latencies_ms",
    "late",
    "stretched",
}
FINAL_KEYS = {
    "r_m",
    "v_mps",
    "m_kg",
    "altitude_km",
    "perigee_altitude_km",
    "eccentricity",
    "inclination_deg",
    "raan_deg",
    "delta_h_km",
    "delta_i_deg",
    "delta_raan_deg",
}


def circular_state(cfg, dh_m=0.0):
    """A circular orbit in the target plane, dh_m above the target radius."""
    tgt = cfg.mission.target
    i, raan = tgt.inclination, tgt.raan
    h = np.array([math.sin(i) * math.sin(raan), -math.sin(i) * math.cos(raan), math.cos(i)])
    a = tgt.radius + dh_m
    r_hat = np.cross(h, [0.0, 0.0, 1.0])
    r_hat /= np.linalg.norm(r_hat)
    return a * r_hat, math.sqrt(cfg.mars.mu / a) * np.cross(h, r_hat)


def _result(cfg, dh_m, decisions, fault=True):
    r, v = circular_state(cfg, dh_m)
    return SimpleNamespace(
        final_state=(r, v, 75.4),
        decisions=decisions,
        replans=12,
        failed_replans=1,
        latencies_s=[0.2, 0.4, 0.3],
        fault=FaultProfile.step(20.0, 0.3) if fault else None,
        dispersion=Dispersion.none(),
        counters={"failures": [(31.5, "plan not verified (max_iterations: )")], "switch_deg": [0.4, 1.2]},
        truth_at_detection=None,
    )


def test_flight_record_holds_its_keys_and_reached(cfg):
    rec = flight_record(cfg, 3, _result(cfg, 0.0, [{"t_s": 21.0, "orbit_type": "B", "reason": "plane out of reach"}]))
    assert set(rec) == FLIGHT_KEYS and set(rec["final"]) == FINAL_KEYS
    assert rec["orbit_type"] == "B" and rec["reached"] is True
    assert {k: rec["fault"][k] for k in ("t_fail_s", "eta", "profile", "stage")} == {
        "t_fail_s": 20.0,
        "eta": 0.3,
        "profile": "step",
        "stage": 1,
    }
    assert rec["dispersion"] == Dispersion.none().as_dict()
    assert rec["latency_ms"] == pytest.approx({"p50": 300.0, "max": 400.0})
    assert rec["failures"] == [[31.5, "plan not verified (max_iterations: )"]]
    assert rec["switch_deg"] == [0.4, 1.2] and rec["compute_s"] == pytest.approx(0.9)
    assert abs(rec["final"]["delta_h_km"]) < 1e-6 and rec["final"]["eccentricity"] < 1e-9
    json.dumps(rec, allow_nan=False)
    # no decision published: the nominal plan's type A is in force; 5 km high does not reach it
    high = flight_record(cfg, 4, _result(cfg, 5e3, [], fault=False))
    assert high["orbit_type"] == "A" and high["reached"] is False and high["fault"] is None


def _flight(t, reached, fault=True, stage=1, kind="step", dh=0.1):
    return {
        "index": 0,
        "orbit_type": t,
        "reached": reached,
        "replans": 3,
        "failed_replans": 0,
        "latency_ms": {"p50": 250.0, "max": 600.0},
        "fault": {"t_fail_s": 20.0, "eta": 0.3, "profile": kind, "stage": stage} if fault else None,
        "final": {
            "delta_h_km": dh,
            "perigee_altitude_km": 280.0,
            "eccentricity": 2e-4,
            "delta_i_deg": 0.01,
            "delta_raan_deg": -0.02,
        },
    }


def test_summary_counts_per_decision_and_the_no_fault_flights():
    flights = [
        _flight("A", True, fault=False),
        _flight("A", False, fault=False),
        _flight("B", True),
        _flight("C", True, stage=2, kind="double"),
        _flight("D", False),
    ]
    s = summarise(flights)
    assert s["types"]["A"] == {"flights": 2, "reached": 1, "reached_pct": 50.0}
    assert s["types"]["D"]["reached_pct"] == 0.0
    assert s["abc"] == {"flights": 4, "reached": 3, "reached_pct": 75.0}
    assert s["no_fault"] == {"flights": 2, "reached_a": 1, "reached_a_pct": 50.0}
    s |= {
        "run": {"guidance": "closed", "faults": "random", "dispersions": "default", "seed": 0, "dir": "x"},
        "wall": {"wall_s": 1.0, "flights_flown": 5, "workers": 1, "flight_s_total": 2.0},
    }
    text = montecarlo_table(s)
    assert "A-C" in text and "75.0" in text and "reached A: 1 (50.0 %)" in text


def test_figures_are_drawn(cfg, tmp_path):
    closed = [
        _flight("A", True),
        _flight("B", True, kind="progressive"),
        _flight("C", True, stage=2),
        _flight("A", True, fault=False),
    ]
    open_ = [_flight("A", False, dh=3.0), _flight("C", False, stage=2)]
    insertion_error_figure({"closed": closed, "open": open_}, reached_limits(cfg), tmp_path / "e.png", "errors")
    orbit_type_map(closed, tmp_path / "m.png", "map")
    assert (tmp_path / "e.png").stat().st_size > 5000 and (tmp_path / "m.png").stat().st_size > 5000


def test_runs_at_several_compute_scales_in_one_out_keep_their_own_figures(tmp_path):
    flights = [_flight("A", True), _flight("B", True, kind="progressive")]
    paths = []
    for k in (1.0, 30.0):
        run = {"guidance": "closed", "faults": "random", "dispersions": "default", "seed": 1, "compute_scale": k}
        paths.append(write_figures(tmp_path, {"run": run}, flights))
    names = [p.name for ps in paths for p in ps]
    assert names == [
        "insertion_errors-random-default.png",
        "orbit_type_map-closed-random-default.png",
        "insertion_errors-random-default-k30.png",
        "orbit_type_map-closed-random-default-k30.png",
    ]
    assert all(p.stat().st_size > 5000 for ps in paths for p in ps)


def test_a_flight_is_the_same_in_every_run(cfg):
    d1, f1, s1 = flight_draws(cfg, [7, 3], "random", cfg.dispersions)
    d2, f2, s2 = flight_draws(cfg, [7, 3], "none", cfg.dispersions)
    d3, f3, s3 = flight_draws(cfg, [7, 3], "random", None)
    assert d1 == d2 and f1 == f3 and s1 == s2 == s3
    assert f2 is None and d3 == Dispersion.none() != d1
    assert flight_draws(cfg, [7, 4], "random", cfg.dispersions)[1] != f1


def test_the_compute_scale_names_its_run_and_scales_the_sim_latency():
    assert run_name("closed", "random", "default", 30.0) == "closed-random-default-k30"
    assert run_name("closed", "random", "default", 1.0) == "closed-random-default"
    flights = [
        _flight("A", True) | {"latencies_ms": [20.0, 40.0], "late": 1, "peak_rss_mb": 120.0},
        _flight("B", True) | {"latencies_ms": [30.0], "late": 0},
    ]
    s1, s30 = summarise(flights), summarise(flights, compute_scale=30.0)
    assert s1["sim_latency_s"]["p50"] == pytest.approx(0.03) and s30["sim_latency_s"]["p50"] == pytest.approx(0.9)
    assert s30["late_plans"] == {"total": 1, "flights": 1} and s30["peak_rss_mb"] == 120.0
    s30 |= {
        "run": {
            "guidance": "closed",
            "faults": "random",
            "dispersions": "default",
            "seed": 0,
            "dir": "x",
            "compute_scale": 30.0,
        },
        "wall": {"wall_s": 1.0, "flights_flown": 2, "workers": 1, "flight_s_total": 2.0},
    }
    assert "compute scale 30: sim latency p50 0.90 s" in montecarlo_table(s30)


def test_usage_mistakes_exit_2(tmp_path, capsys):
    for k in ("0", "-3", "nan", "1e6"):
        assert main(["montecarlo", "--n", "2", "--compute-scale", k, "--out", str(tmp_path)]) == 2
    assert "--compute-scale must be a number in (0, 1000]" in capsys.readouterr().err
    assert main(["montecarlo", "--n", "0", "--out", str(tmp_path)]) == 2
    assert main(["montecarlo", "--n", "2", "--dispersions", str(tmp_path / "no.yaml"), "--out", str(tmp_path)]) == 2
    assert "dispersion file not found" in capsys.readouterr().err


@pytest.mark.slow  # two short flights and three Dask clusters, about a minute
def test_tiny_run_has_every_key_and_resumes_without_refying(tmp_path, capsys):
    argv = [
        "montecarlo",
        "--n",
        "2",
        "--seed",
        "5",
        "--dispersions",
        "none",
        "--workers",
        "1",
        "--shard-size",
        "1",
        "--out",
        str(tmp_path),
        "--json",
    ]
    assert main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc) == {"summary", "flights"} and doc["summary"]["flights"] == 2
    assert [f["index"] for f in doc["flights"]] == [0, 1]
    for f in doc["flights"]:
        assert set(f) == FLIGHT_KEYS | {"peak_rss_mb"} and set(f["final"]) == FINAL_KEYS
        assert f["orbit_type"] in ORBIT_TYPES and isinstance(f["reached"], bool)
    assert all(p.endswith(".png") and (tmp_path / p.split("/")[-1]).exists() for p in doc["summary"]["figures"])
    run_dir = tmp_path / run_name("closed", "random", "none")
    kept = shard_path(run_dir, 0).read_bytes()
    shard_path(run_dir, 1).unlink()  # "killed" while flight 1 was in flight
    summary, flights = montecarlo(2, 5, tmp_path, dispersions="none", workers=1, shard_size=1, progress=False)
    assert summary["wall"]["flights_flown"] == 1 and shard_path(run_dir, 0).read_bytes() == kept
    assert flights[0] == doc["flights"][0]  # flight 1 was flown again (its measured latencies differ)
    again, _ = montecarlo(2, 5, tmp_path, dispersions="none", workers=1, shard_size=1, progress=False)
    assert again["wall"]["flights_flown"] == 0
