"""Dataset generation on Dask (resumable shards), training, numpy inference; the network and
neighbour warm starts in use."""

import logging

import numpy as np
import pytest
from conftest import case_fault

from mav_replan_ros.core.config.params import default_config_dir, load_config
from mav_replan_ros.core.errors import InputError
from mav_replan_ros.core.model.orbit import ORBIT_TYPES
from mav_replan_ros.core.planning.replan import replan
from mav_replan_ros.core.planning.warmstart import MLP, NeighbourWarmStart, NetworkWarmStart
from mav_replan_ros.studies.dataset import generate, read_dataset, shard_path


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("ds")
    stats = generate(6, 11, out, workers=1, shard_size=2, progress=False)
    return out, stats


def test_dataset_end_to_end(tiny):
    out, stats = tiny
    assert stats["solved"] == 6 and stats["shards"] == 3
    t = read_dataset(out)
    assert t.num_rows == 6
    assert sorted(t["index"].to_pylist()) == list(range(6))
    for col in (
        "t2f_s",
        "t3f_s",
        "orbit_type",
        "converged",
        "verified",
        "iterations",
        "runtime_s",
        "final_mass_kg",
        "dh_km",
        "di_deg",
        "draan_deg",
        "u1",
        "u3",
    ):
        assert col in t.column_names
    row = t.slice(0, 1).to_pylist()[0]
    assert (
        len(row["u1"]) == 3 * (load_config(default_config_dir()).solver.nodes + 1) and row["orbit_type"] in ORBIT_TYPES
    )
    assert row["t3f_s"] > row["t2f_s"] >= row["t1f_s"]


def test_resume_after_interruption_loses_nothing(tiny):
    out, _ = tiny
    before = {k: shard_path(out, k).read_bytes() for k in (0, 2)}
    # the run was "killed" while shard 1 was in flight: its file never got renamed into place
    shard_path(out, 1).unlink()
    (out / "shard-00001.parquet.tmp").write_bytes(b"partial")
    stats = generate(6, 11, out, workers=1, shard_size=2, progress=False)
    assert stats["already_done"] == 2 and stats["solved"] == 2
    assert {k: shard_path(out, k).read_bytes() for k in (0, 2)} == before
    assert read_dataset(out).num_rows == 6
    again = generate(6, 11, out, workers=1, shard_size=2, progress=False)
    assert again["solved"] == 0


def test_other_arguments_refuse_the_directory(tiny):
    out, _ = tiny
    with pytest.raises(InputError, match="other settings"):
        generate(6, 12, out, workers=1, shard_size=2, progress=False)
    with pytest.raises(InputError, match="state_dispersion"):  # undispersed shards never mix with dispersed ones
        generate(6, 11, out, workers=1, shard_size=2, progress=False, state_dispersion=(300.0, 3.0, 0.5))


def test_a_dataset_from_before_state_dispersion_still_resumes_and_reads(tiny):
    """A manifest written before ``--state-dispersion`` existed has no such key: it means none.
    Undispersed shards carry no deviation columns, so old and new shards read as one table."""
    import json

    out, _ = tiny
    m = out / "manifest.json"
    have = json.loads(m.read_text())
    try:
        m.write_text(json.dumps({k: v for k, v in have.items() if k != "state_dispersion"}))
        assert generate(6, 11, out, workers=1, shard_size=2, progress=False)["solved"] == 0
    finally:
        m.write_text(json.dumps(have))
    assert not any(c.startswith("dev_") for c in read_dataset(out).column_names)


@pytest.fixture(scope="module")
def trained(tiny, tmp_path_factory):
    from mav_replan_ros.studies.training import train

    d = tmp_path_factory.mktemp("model")
    model, nb, fig = d / "m.npz", d / "nb.npz", d / "h.png"
    rep = train(tiny[0], model, neighbours_out=nb, figure=fig, epochs=3, progress=False)
    return model, nb, fig, rep


def test_training_outputs(trained):
    model, nb, fig, rep = trained
    assert model.exists() and nb.exists() and fig.stat().st_size > 1000
    assert rep["train"] + rep["test"] == rep["usable"]


def test_reloaded_model_predicts_identically_and_matches_torch(trained, rng):
    import torch
    from torch import nn

    model_path = trained[0]
    m1, m2 = MLP.load(model_path), MLP.load(model_path)
    x = m1.x_mean + m1.x_std * rng.standard_normal((50, 9))
    np.testing.assert_array_equal(m1.predict(x), m2.predict(x))
    # the same weights in torch (the training framework) give the same outputs
    net = nn.Sequential(nn.Linear(9, 64), nn.Sigmoid(), nn.Linear(64, 64), nn.Sigmoid(), nn.Linear(64, 2)).double()
    with torch.no_grad():
        for lin, W, b in zip([l for l in net if isinstance(l, nn.Linear)], m1.weights, m1.biases):
            lin.weight.copy_(torch.from_numpy(W.T))
            lin.bias.copy_(torch.from_numpy(b))
        yt = net(torch.from_numpy((x - m1.x_mean) / m1.x_std)).numpy() * m1.y_std + m1.y_mean
    np.testing.assert_allclose(m1.predict(x), yt, rtol=0, atol=1e-9)
    assert m1.meta["hidden"] == [64, 64] and m1.meta["activation"] == "sigmoid"


def test_network_warm_start_is_used(cfg, solver, trained, tiny):
    from mav_replan_ros.core.planning.inputs import fault_from_nominal

    rows = read_dataset(tiny[0]).to_pylist()
    row = max(rows, key=lambda r: r["eta"])  # the mildest fault of the six: the network's times propagate
    fault = fault_from_nominal(cfg, row["t_fail_s"], row["eta"])
    plan = replan(cfg, fault, solver=solver, warm_start=NetworkWarmStart(trained[0]))
    assert plan.extra["warm_start"] == {"method": "network", "used": True, "reason": ""}
    assert plan.converged and plan.verified, (plan.status, plan.message, row["t_fail_s"], row["eta"])


def test_a_warm_guess_that_does_not_propagate_falls_back_to_the_cold_start(cfg, solver):
    """A guess whose coast and burn times cannot be flown (Picard diverges at iteration 0) is
    replaced by the cold start, with the reason, instead of ending the replan without a plan."""
    from mav_replan_ros.core.planning.inputs import fault_from_nominal
    from mav_replan_ros.core.scp.guess import cold_guess
    from mav_replan_ros.core.scp.problem import PhaseSetup

    fault = fault_from_nominal(cfg, 8.0, 0.175)
    ps = PhaseSetup.build(cfg, fault)
    g = cold_guess(ps, solver.ops)
    bad = type(g)(u1=g.u1, u3=g.u3, t2=g.t2 * 40.0, t3=g.t3 * 40.0)
    plan = replan(cfg, fault, solver=solver, guess=bad)
    ws = plan.extra["warm_start"]
    assert not ws["used"] and "did not propagate" in ws["reason"]
    assert plan.converged and plan.verified


def test_neighbour_warm_start_is_used_and_reproduces_a_solved_fault(cfg, solver, trained, tiny):
    from mav_replan_ros.core.planning.inputs import fault_from_nominal

    rows = read_dataset(tiny[0]).to_pylist()
    ws = NeighbourWarmStart(trained[1])
    row = next(r for r in rows if any(np.allclose([r["t_fail_s"], r["eta"]], x[7:9]) for x in ws.x))
    fault = fault_from_nominal(cfg, row["t_fail_s"], row["eta"])
    plan = replan(cfg, fault, solver=solver, warm_start=ws)
    assert plan.extra["warm_start"]["used"]
    assert plan.orbit_type == row["orbit_type"]
    # starting from (nearly) its own solution, the solve is short
    assert plan.iterations <= row["iterations"]


def test_missing_model_falls_back_with_a_logged_reason(cfg, solver, caplog, tmp_path):
    with caplog.at_level(logging.WARNING, logger="mav_replan_ros.warmstart"):
        plan = replan(cfg, case_fault(cfg, 2), solver=solver, warm_start=NetworkWarmStart(tmp_path / "none.npz"))
    assert plan.extra["warm_start"]["used"] is False
    assert "not found" in plan.extra["warm_start"]["reason"]
    assert any("falling back to the cold start" in r.message for r in caplog.records)
    assert plan.orbit_type == "B" and plan.converged


def test_out_of_range_input_falls_back(cfg, solver, trained, caplog, tmp_path):
    m = MLP.load(trained[0])
    m.x_min = m.x_max = m.x_mean.copy()  # a model trained on one point: everything else is outside
    m.save(tmp_path / "narrow.npz")
    ws = NetworkWarmStart(tmp_path / "narrow.npz")
    with caplog.at_level(logging.WARNING, logger="mav_replan_ros.warmstart"):
        plan = replan(cfg, case_fault(cfg, 4), solver=solver, warm_start=ws)
    info = plan.extra["warm_start"]
    assert info["used"] is False and "outside the training range" in info["reason"]
    assert plan.orbit_type == "D"


def test_corrupt_model_file_falls_back(cfg, tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not an npz")
    ws = NetworkWarmStart(bad)
    assert ws.model is None and "unusable" in ws.error


def test_neighbour_rejects_bad_k_and_out_of_range_faults(cfg, solver, trained, caplog):
    with pytest.raises(ValueError):
        NeighbourWarmStart(trained[1], k=0)
    ws = NeighbourWarmStart(trained[1])
    from mav_replan_ros.core.planning.inputs import fault_from_nominal

    with caplog.at_level(logging.WARNING, logger="mav_replan_ros.warmstart"):
        plan = replan(cfg, fault_from_nominal(cfg, 20.0, 0.8), solver=solver, warm_start=ws)  # eta outside [0.15, 0.5]
    info = plan.extra["warm_start"]
    assert info["used"] is False and "outside the range of the neighbour table" in info["reason"]
    assert plan.converged


def test_a_dataset_of_older_records_is_refused_for_new_ones(tiny):
    """Records before the SJTR plan columns (format 1: a manifest without ``records``) do not
    mix with new ones in one directory: one line says why."""
    import json

    out, _ = tiny
    m = out / "manifest.json"
    have = json.loads(m.read_text())
    try:
        m.write_text(json.dumps({k: v for k, v in have.items() if k != "records"}))
        with pytest.raises(InputError, match="records: 1 != 2"):
            generate(6, 11, out, workers=1, shard_size=2, progress=False)
    finally:
        m.write_text(json.dumps(have))
