"""The neighbour warm start: the local fit, its state-aware table, the nominal track, the rescued plans it guesses."""

import numpy as np
import pytest
from conftest import case_fault

from mav_replan_ros.core.errors import InputError
from mav_replan_ros.core.mcpi.chebyshev import cgl_nodes
from mav_replan_ros.core.planning.replan import replan
from mav_replan_ros.core.planning.warmstart import NeighbourWarmStart
from mav_replan_ros.studies.dataset import generate, read_dataset


def _synthetic_table(path, rng, n=400, degree=3):
    """A neighbour table whose solution is linear in (t_fail, eta): the local fit must be exact."""
    t = rng.uniform(0, 62, n)
    e = rng.uniform(0.15, 0.5, n)
    x = np.column_stack([rng.normal(size=(n, 7)), t, e])
    coast = 100.0 + 2.0 * t - 50.0 * e
    burn = 150.0 - 0.5 * t + 80.0 * e
    tau = cgl_nodes(10)
    base = np.column_stack([np.ones_like(tau), tau, tau**2])
    u1 = [base * (1.0 + 0.01 * ti) + ei for ti, ei in zip(t, e, strict=True)]
    u3 = [base[:, ::-1] * (1.0 - 0.2 * ei) for ei in e]
    NeighbourWarmStart.save(path, x, coast, burn, u1, u3, degree, {"source": "synthetic"})
    return lambda tq, eq: (100.0 + 2.0 * tq - 50.0 * eq, 150.0 - 0.5 * tq + 80.0 * eq)


def test_neighbour_fit_is_exact_on_linear_data_and_better_than_nearest(tmp_path, rng):
    truth = _synthetic_table(tmp_path / "lin.npz", rng)
    fit8 = NeighbourWarmStart(tmp_path / "lin.npz", k=8)
    nearest = NeighbourWarmStart(tmp_path / "lin.npz", k=1)
    for tq, eq in [(12.3, 0.21), (40.0, 0.44), (55.5, 0.3)]:
        coast, burn, c1, _ = fit8.fit(np.array([tq, eq]))
        assert coast == pytest.approx(truth(tq, eq)[0], abs=1e-3)  # float32 coefficients, float64 times
        assert burn == pytest.approx(truth(tq, eq)[1], abs=1e-3)
        n_coast = nearest.fit(np.array([tq, eq]))[0]
        assert abs(n_coast - truth(tq, eq)[0]) > abs(coast - truth(tq, eq)[0])
        assert c1.shape == fit8.c1[0].shape


def test_neighbour_guess_for_a_later_state_takes_the_tail_of_the_ascent(cfg, solver, tmp_path, rng):
    """A replan from a state flown on after the fault: the ascent guess is the table profile on
    the remaining part of the ascent, not the whole profile squeezed into it."""
    from mav_replan_ros.core.flight.prediction import predict_state
    from mav_replan_ros.core.planning.inputs import fault_from_nominal
    from mav_replan_ros.core.planning.nominal_file import load_nominal_phases
    from mav_replan_ros.core.planning.warmstart_neighbours import chebyshev_expand
    from mav_replan_ros.core.scp.problem import PhaseSetup

    _synthetic_table(tmp_path / "lin.npz", rng)
    ws = NeighbourWarmStart(tmp_path / "lin.npz")
    f = fault_from_nominal(cfg, 30.0, 0.3)
    later = predict_state(cfg, f.t, f.r, f.v, f.m, 0.3, 30.0, load_nominal_phases(cfg.mars.g0)[0], 10.0)
    g0, _ = ws.guess(PhaseSetup.build(cfg, f), solver.ops)
    ps1 = PhaseSetup.build(cfg, later)
    g1, _ = ws.guess(ps1, solver.ops)
    assert g0.close and g1.close
    a = (later.t - 30.0) / (later.t - 30.0 + ps1.t1 * ps1.scale.time)
    c1 = ws.fit(np.array([30.0, 0.3]))[2]
    want = chebyshev_expand(c1, np.array([-1.0 + 2.0 * a]))[0]
    assert np.allclose(g1.u1[0], want / np.linalg.norm(want), atol=1e-9)
    assert np.allclose(g1.u1[-1], g0.u1[-1], atol=1e-9)  # both end at burn-out
    assert not np.allclose(g1.u1[0], g0.u1[0], atol=1e-3)


def _state_table(path, rng, n=3000, degree=3):
    """A table solved on dispersed states whose solution is linear in (t_fail, eta) and in the
    state's deviation from the nominal: the state fit must be exact, the (t_fail, eta) fit not."""
    from mav_replan_ros.core.planning.nominal_track import NominalTrack

    t, e = rng.uniform(0, 62, n), rng.uniform(0.15, 0.5, n)
    dev = rng.normal(size=(n, 7)) * np.array([300.0] * 3 + [3.0] * 3 + [0.5])
    x = np.column_stack([rng.normal(size=(n, 7)), t, e])
    k = np.array([0.01, -0.02, 0.005, 1.0, -2.0, 0.5, 10.0])  # s of coast per m, m/s, kg of deviation
    coast = 100.0 + 2.0 * t - 50.0 * e + dev @ k
    burn = 150.0 - 0.5 * t + 80.0 * e - 0.5 * dev @ k
    tau = cgl_nodes(10)
    u = np.column_stack([np.ones_like(tau), tau, tau**2])
    track = NominalTrack(np.linspace(0.0, 62.6, 50), np.zeros((50, 7)), np.zeros((50, 3)), 1.0)
    NeighbourWarmStart.save(
        path, x, coast, burn, [u] * n, [u] * n, degree, {"source": "synthetic"}, dev=dev, track=track
    )
    return lambda tq, eq, d: (100.0 + 2.0 * tq - 50.0 * eq + d @ k, 150.0 - 0.5 * tq + 80.0 * eq - 0.5 * d @ k)


def test_neighbour_fit_on_a_dispersed_table_is_linear_in_the_state_deviation(tmp_path, rng):
    truth = _state_table(tmp_path / "dev.npz", rng)
    ws = NeighbourWarmStart(tmp_path / "dev.npz")
    assert ws.dev is not None and ws.k_state == 32
    for tq, eq in [(12.3, 0.21), (40.0, 0.44)]:
        d = np.array([250.0, -100.0, 40.0, 2.0, -3.0, 1.0, -0.4])
        coast, burn, _, _ = ws.fit(np.array([tq, eq]), d)
        assert coast == pytest.approx(truth(tq, eq, d)[0], abs=1e-6) and burn == pytest.approx(
            truth(tq, eq, d)[1], abs=1e-6
        )
        blind = ws.fit(np.array([tq, eq]))[0]  # the (t_fail, eta) fit cannot see the deviation
        assert abs(blind - truth(tq, eq, d)[0]) > 1.0


def test_a_table_dispersed_in_some_components_fits_those(tmp_path, rng):
    """A dataset made with a zero sigma (here the mass) has a constant deviation column: the
    fit is linear in the others, not dropped."""
    from mav_replan_ros.core.planning.nominal_track import NominalTrack

    n, degree = 2000, 3
    t, e = rng.uniform(0, 62, n), rng.uniform(0.15, 0.5, n)
    dev = rng.normal(size=(n, 7)) * np.array([300.0] * 3 + [3.0] * 3 + [0.0])
    coast = 100.0 + 2.0 * t + dev[:, 3]
    tau = cgl_nodes(10)
    u = np.column_stack([np.ones_like(tau), tau, tau**2])
    track = NominalTrack(np.linspace(0.0, 62.6, 50), np.zeros((50, 7)), np.zeros((50, 3)), 1.0)
    NeighbourWarmStart.save(
        tmp_path / "dev6.npz",
        np.column_stack([rng.normal(size=(n, 7)), t, e]),
        coast,
        coast,
        [u] * n,
        [u] * n,
        degree,
        {},
        dev=dev,
        track=track,
    )
    ws = NeighbourWarmStart(tmp_path / "dev6.npz")
    assert ws.dev is not None and list(ws.dev_cols) == [0, 1, 2, 3, 4, 5]
    d = np.array([10.0, -20.0, 30.0, 2.5, 0.0, -1.0])
    assert ws.fit(np.array([30.0, 0.3]), d)[0] == pytest.approx(100.0 + 60.0 + 2.5, abs=1e-6)


def test_nominal_track_measures_a_state_against_the_nominal_flown_with_the_fault(cfg):
    from dataclasses import replace

    from mav_replan_ros.core.flight.prediction import predict_state
    from mav_replan_ros.core.planning.inputs import fault_from_nominal
    from mav_replan_ros.core.planning.nominal import nominal_track
    from mav_replan_ros.core.planning.nominal_file import load_nominal_phases

    track = nominal_track(cfg)
    f = fault_from_nominal(cfg, 30.2, 0.3)
    dev = track.deviation(f)
    assert (
        np.max(np.abs(dev[0:3])) < 1.0 and np.max(np.abs(dev[3:6])) < 0.02 and abs(dev[6]) < 1e-6
    )  # between grid points
    off = replace(f, r=f.r + np.array([100.0, 0.0, 0.0]), m=f.m - 0.3)
    assert np.allclose(track.deviation(off) - dev, [100.0, 0, 0, 0, 0, 0, -0.3], atol=1e-9)
    # flown on for 3 s after the fault on the nominal's direction: still (nearly) on the faulted nominal
    later = predict_state(cfg, f.t, f.r, f.v, f.m, 0.3, 30.2, load_nominal_phases(cfg.mars.g0)[0], 3.0)
    dl = track.deviation(later)
    assert np.max(np.abs(dl[0:3])) < 5.0 and np.max(np.abs(dl[3:6])) < 0.5 and abs(dl[6]) < 1e-6
    blind = np.concatenate([later.r, later.v, [later.m]]) - np.concatenate(
        [f.r, f.v, [f.m]]
    )  # vs the unfaulted nominal
    assert np.max(np.abs(blind[3:6])) > 10.0
    assert track.deviation(replace(later, t=70.0)) is None  # after the tabulated ascent


def test_a_dataset_on_dispersed_states_trains_a_state_aware_table(cfg, tmp_path):
    from mav_replan_ros.studies.records import DEVIATION_COLUMNS
    from mav_replan_ros.studies.training import train

    out = tmp_path / "ds"
    generate(4, 3, out, workers=1, shard_size=4, progress=False, state_dispersion=(300.0, 3.0, 0.5))
    t = read_dataset(out)
    dev = np.stack([t[c].to_numpy() for c in DEVIATION_COLUMNS], axis=1)
    assert np.all(np.abs(dev[:, :3]) > 0) and 50.0 < np.sqrt(np.mean(dev[:, :3] ** 2)) < 1500.0
    nb = tmp_path / "nb.npz"
    train(out, tmp_path / "m.npz", neighbours_out=nb, epochs=1, progress=False)
    ws = NeighbourWarmStart(nb)
    assert ws.dev is not None and ws.track is not None and len(ws.dev) == 3  # the training split
    with pytest.raises(InputError, match="other settings"):  # the same directory, another dispersion
        generate(4, 3, out, workers=1, shard_size=4, progress=False, state_dispersion=(100.0, 3.0, 0.5))


def test_the_shipped_state_aware_warm_start_beats_cold_and_the_blind_fit_on_dispersed_faults(cfg, solver):
    """Fault states dispersed by 300 m, 3 m/s and 0.5 kg (1 sigma, fixed draws): the shipped
    table's fit, linear in the state's deviation, takes fewer iterations than the cold start on
    each, and fewer in all than the same table's (t_fail, eta) fit."""
    from mav_replan_ros.core.planning.inputs import fault_from_nominal
    from mav_replan_ros.studies.workers import disperse_state

    ws = NeighbourWarmStart()
    blind = NeighbourWarmStart()
    assert ws.dev is not None
    blind.dev = None  # the same table, keyed on (t_fail, eta) alone
    totals = {"cold": 0, "state": 0, "blind": 0}
    for t, eta, draw in [(20.0, 0.3, 3), (45.0, 0.35, 5), (25.0, 0.45, 1)]:
        f = disperse_state(cfg, fault_from_nominal(cfg, t, eta), draw, (300.0, 3.0, 0.5))
        cold, warm, fit2 = (replan(cfg, f, solver=solver, warm_start=w) for w in (None, ws, blind))
        assert warm.extra["warm_start"]["used"] and warm.verified and warm.orbit_type == cold.orbit_type
        assert warm.iterations < cold.iterations, (t, eta, warm.iterations, cold.iterations)
        totals["cold"] += cold.iterations
        totals["state"] += warm.iterations
        totals["blind"] += fit2.iterations
    assert totals["state"] < totals["blind"] < totals["cold"], totals


def test_a_rescued_plan_keeps_its_sjtr_plan_in_the_record(cfg, case_plans):
    """Case 3: SJTR decides C on an eccentric orbit and P2 circularises it. Its dataset record
    holds both plans: the final (circular) one and the SJTR one (the SJTR solve's warm start)."""
    from mav_replan_ros.studies.records import plan_record

    plan = case_plans[3]
    assert plan.orbit_type == "C" and plan.rescued_from is not None
    rec = plan_record(plan, 0)
    sjtr_orbit = plan.rescued_from.phases[2]
    np.testing.assert_array_equal(rec["sjtr_u3"], np.asarray(sjtr_orbit.u, np.float32).ravel())
    assert rec["sjtr_t3f_s"] == sjtr_orbit.tf and rec["t3f_s"] == plan.phases[2].tf
    assert not np.array_equal(rec["sjtr_u3"], rec["u3"])
    plain = plan_record(case_plans[1], 1)  # no rescue: the two are the same plan
    assert case_plans[1].rescued_from is None
    np.testing.assert_array_equal(plain["sjtr_u3"], plain["u3"])
    assert plain["sjtr_t2f_s"] == plain["t2f_s"]
    assert "rescued_from" not in plan.to_dict()


def _two_plan_table(path, rng, n=400, degree=3):
    """A synthetic table whose entries with eta < 0.3 were rescued: their final plans differ."""
    t, e = rng.uniform(0, 62, n), rng.uniform(0.15, 0.5, n)
    tau = cgl_nodes(10)
    u = np.column_stack([np.ones_like(tau), tau, tau**2])
    v = np.column_stack([tau, np.ones_like(tau), tau**2])
    coast, burn = 100.0 + 2.0 * t, 150.0 + 0.0 * t
    rescued = e < 0.3
    final = (coast + 10.0 * rescued, burn - 5.0 * rescued, [u] * n, [v if r else u for r in rescued])
    NeighbourWarmStart.save(
        path, np.column_stack([rng.normal(size=(n, 7)), t, e]), coast, burn, [u] * n, [u] * n, degree, {}, rescue=final
    )
    return rescued


def test_a_table_with_rescued_plans_guesses_sjtr_and_p2_apart(cfg, tmp_path, rng):
    rescued = _two_plan_table(tmp_path / "two.npz", rng)
    ws = NeighbourWarmStart(tmp_path / "two.npz")
    with np.load(tmp_path / "two.npz") as z:
        np.testing.assert_array_equal(
            z["rescue_index"], np.flatnonzero(rescued)
        )  # only the rescued entries are stored twice
    fits = ws.fit(np.array([30.0, 0.2]), with_rescue=True)
    assert len(fits) == 8
    assert fits[0] == pytest.approx(160.0, abs=1e-6) and fits[4] == pytest.approx(170.0, abs=1e-6)  # SJTR's coast, P2's
    assert fits[1] == pytest.approx(150.0, abs=1e-6) and fits[5] == pytest.approx(145.0, abs=1e-6)
    assert len(ws.fit(np.array([30.0, 0.4]))) == 4
    from mav_replan_ros.core.planning.inputs import fault_from_nominal
    from mav_replan_ros.core.scp.problem import PhaseSetup
    from mav_replan_ros.core.scp.solver import SJTRSolver

    ps = PhaseSetup.build(cfg, fault_from_nominal(cfg, 30.0, 0.2))
    g, why = ws.guess(ps, SJTRSolver(cfg).ops)
    assert why == "" and g is not None and g.rescue is not None and g.rescue.close
    assert g.rescue.t2 > g.t2  # the circularised plans coast 10 s longer
    _two_plan_table(tmp_path / "old.npz", rng)
    with np.load(tmp_path / "old.npz") as z:  # a table without the rescue arrays: one guess for both
        NeighbourWarmStart.save(
            tmp_path / "one.npz",
            z["x"],
            z["coast_s"],
            z["burn_s"],
            [chebyshev_nodes_of(c) for c in z["u1_cheb"]],
            [chebyshev_nodes_of(c) for c in z["u3_cheb"]],
            3,
            {},
        )
    g1, _ = NeighbourWarmStart(tmp_path / "one.npz").guess(ps, SJTRSolver(cfg).ops)
    assert g1 is not None and g1.rescue is None


def chebyshev_nodes_of(coeffs):
    from mav_replan_ros.core.planning.warmstart_neighbours import chebyshev_expand

    return chebyshev_expand(coeffs.astype(float), cgl_nodes(10))


def test_replan_hands_the_p2_rescue_the_warm_starts_rescue_guess(cfg, solver, monkeypatch):
    """SJTR starts from the warm start's guess; the P2 rescue, should SJTR decide C, from the
    rescue guess the warm start attached to it (a table's circularised plans)."""
    from dataclasses import replace

    from mav_replan_ros.core.planning import replan as replan_module
    from mav_replan_ros.core.scp.guess import cold_guess
    from mav_replan_ros.core.scp.problem import PhaseSetup

    fault = case_fault(cfg, 3)
    base = cold_guess(PhaseSetup.build(cfg, fault), solver.ops)
    marker = replace(base, close=True)
    given = replace(base, close=True, rescue=marker)

    class Stub:
        name = "stub"

        def guess(self, ps, ops):
            return given, ""

    seen = {}
    real = replan_module.circularise

    def spy(cfg_, plan, p2=None, guess=None):
        seen["guess"] = guess
        return real(cfg_, plan, p2, guess)

    monkeypatch.setattr(replan_module, "circularise", spy)
    plan = replan(cfg, fault, solver=solver, warm_start=Stub())
    assert plan.orbit_type == "C" and seen["guess"] is marker
