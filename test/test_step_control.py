"""The SCP's step control beyond the paper's trust region: the time radius shrinks on a step that
turns back (trust_region.TrustRegion.accepted), the thrust-sphere curvature correction
(scp/curvature.py) and the secant curvature along the burn's shift (scp/time_curvature.py). The
first two were made for the P2 rescues' crawl (paper case 3 is one), the third for the warm
starts' coasts too."""

from dataclasses import replace

import numpy as np
import pytest
from conftest import case_fault

from mav_replan_ros.core.planning.replan import replan
from mav_replan_ros.core.scp.curvature import CurvatureCorrection
from mav_replan_ros.core.scp.layout import Layout
from mav_replan_ros.core.scp.subproblem import Subproblem, SubproblemStructure
from mav_replan_ros.core.scp.terminal import sjtr_spec
from mav_replan_ros.core.scp.time_curvature import SHIFT, TimeCurvature
from mav_replan_ros.core.scp.trust_region import TrustRegion


def _region(cfg, turn: bool):
    lay = Layout(4, 5)
    return TrustRegion(replace(cfg.solver.trust, shrink_on_turn=turn), 1000.0, close=False), lay


def _step(lay, region, sign: float, u_frac: float = 0.0):
    s = np.zeros(lay.nc)
    s[lay.times] = sign * region.dt  # the time part at the radius
    s[lay.u] = u_frac * region.du
    return s


def test_a_time_step_turning_back_at_the_radius_shrinks_the_time_radius(cfg):
    region, lay = _region(cfg, turn=True)
    dt0, du0 = region.dt, region.du
    region.accepted(_step(lay, region, +1.0), lay, very_good=True)  # the first step: grows
    assert region.dt == pytest.approx(dt0 * cfg.solver.trust.grow)
    region.accepted(_step(lay, region, +1.0), lay, very_good=True)  # the same way again: grows
    assert region.dt == pytest.approx(dt0 * cfg.solver.trust.grow**2)
    grown = region.dt
    region.accepted(_step(lay, region, -1.0, u_frac=1.0), lay, very_good=True)  # turned back: shrinks, never grows
    assert region.dt == pytest.approx(grown * cfg.solver.trust.shrink)
    assert region.du == pytest.approx(
        min(du0 * cfg.solver.trust.grow, cfg.solver.trust.u_max)
    )  # the u radius it reached still grows
    inside = _step(lay, region, +0.5)  # turned again but inside the radius: left alone
    before = region.dt
    region.accepted(inside, lay, very_good=False)
    assert region.dt == before


def test_without_the_rule_a_turned_step_grows_the_radius_as_before(cfg):
    region, lay = _region(cfg, turn=False)
    dt0 = region.dt
    region.accepted(_step(lay, region, +1.0), lay, very_good=True)
    region.accepted(_step(lay, region, -1.0), lay, very_good=True)
    assert region.dt == pytest.approx(dt0 * cfg.solver.trust.grow**2)


def test_curvature_alpha_follows_the_ratio_within_its_cap():
    c = CurvatureCorrection(alpha_max=0.3)
    assert c.weights() is None  # no multipliers yet
    c.observe(np.array([2.0, 4.0]))
    c.adapt(1.1, accepted=True, u_inside=True)  # 1 - (1 - 0) (2 - 1.1)
    assert c.alpha == pytest.approx(0.1)
    np.testing.assert_allclose(c.weights(), [0.2, 0.4])
    c.observe(np.array([1.8, 3.6]))  # the corrected subproblem's multipliers: lambda - c
    np.testing.assert_allclose(c.multipliers, [2.0, 4.0])  # its own correction added back
    c.adapt(1.9, accepted=True, u_inside=True)
    assert c.alpha == pytest.approx(0.3)  # capped (uncapped: 1 - 0.9 * 0.1 = 0.91)
    c.adapt(1.9, accepted=True, u_inside=False)  # cut by the radius: says nothing
    assert c.alpha == pytest.approx(0.3)
    c.adapt(0.5, accepted=True, u_inside=True)  # the model over-predicted: less correction
    assert c.alpha == 0.0
    c.alpha = 0.2
    c.adapt(-1.0, accepted=False, u_inside=True)
    assert c.alpha == pytest.approx(0.1)
    assert CurvatureCorrection(alpha_max=0.0).alpha == 0.0


def test_the_correction_lowers_the_model_merit_along_the_sphere_only(cfg, solver):
    """c_j (uhat . u - 1): zero at the iterate and for more thrust along it, -c_j (1 - cos theta)
    for a turn by theta on the sphere."""
    lay = solver.layout_for(("ascent", "coast", "orbit"))
    st = SubproblemStructure(lay, sjtr_spec(cfg.solver.weights), cfg.solver, solver.model.smoothing_matrix(lay))
    sub = Subproblem(st)
    n = lay.nb * lay.n1
    z = np.zeros(lay.nc)
    z[lay.u] = np.tile([1.0, 0.0, 0.0], n)
    z[lay.t3] = 0.1
    D, phi = np.zeros((5, lay.nc)), np.zeros(5)
    c = np.full(n, 0.5)
    x = np.concatenate([z, np.zeros(lay.npen)])
    turned = x.copy()
    theta = 0.2
    turned[lay.u] = np.tile([np.cos(theta), np.sin(theta), 0.0], n)
    merits = {}
    for label, curvature in (("plain", None), ("corrected", c)):
        sub.refresh(D, phi, z, np.ones(lay.nc), 0.0, 1.0, 0.0, 0.0, curvature)
        merits[label] = (sub.model_merit(x, phi), sub.model_merit(turned, phi))
    assert merits["corrected"][0] == pytest.approx(merits["plain"][0])
    assert merits["corrected"][1] == pytest.approx(merits["plain"][1] - c.sum() * (1.0 - np.cos(theta)))


def _rescue(cfg, turn: bool, curvature: float, times: bool):
    # at the rows' own stopping fraction for the altitude P2 maximises (stationary.objective coarser
    # stops each variant at its own few hundred metres below the optimum: test_stopping.py)
    c = cfg.with_solver(
        trust=replace(cfg.solver.trust, shrink_on_turn=turn),
        curvature_max=curvature,
        objective_stationary=cfg.solver.physical_stationary,
        time_curvature=times,
    )
    p = replan(c, case_fault(c, 3))
    assert p.orbit_type == "C" and p.verified
    return p.extra["circularise"]["iterations"], p.final_orbit.altitude


def test_case_3_rescue_takes_fewer_iterations_to_the_same_orbit(cfg):
    """Paper case 3's P2 rescue (measured: 25 iterations, then 17 with the turn rule, 13 with the
    curvature correction too; 17 with the time curvature alone, 13 with all three), each ending
    within 0.1 km of the orbit without any."""
    base_it, base_alt = _rescue(cfg, turn=False, curvature=0.0, times=False)
    turn_it, turn_alt = _rescue(cfg, turn=True, curvature=0.0, times=False)
    both_it, both_alt = _rescue(cfg, turn=True, curvature=0.3, times=False)
    times_it, times_alt = _rescue(cfg, turn=False, curvature=0.0, times=True)
    all_it, all_alt = _rescue(cfg, turn=True, curvature=0.3, times=True)
    assert both_it < turn_it < base_it
    assert times_it < base_it and all_it <= both_it
    assert all(abs(alt - base_alt) < 100.0 for alt in (turn_alt, both_alt, times_alt, all_alt))


def test_the_time_curvature_is_the_secant_along_the_burns_shift(cfg):
    """b = (change of the time gradient along v) / (step along v) over the last accepted step,
    with the multipliers of the subproblem that proposed it; a rejection (no new iterate), a move
    of the burn below the time tolerance and a step that is mostly a change of the burn's length
    leave it; a negative curvature or no coast make or leave the model linear."""
    mostly = cfg.solver.time_curvature_shift
    tc = TimeCurvature(True, min_shift=1e-4, mostly_shift=mostly)
    lam = np.array([2.0, -1.0, 0.0])
    D0 = np.array([[1.0, 2.0], [0.5, 0.0], [9.0, 9.0]])
    t0 = np.array([0.40, 0.60])
    assert tc.hessian() is None  # no curvature seen yet
    step = np.array([0.01, 0.01])  # the burn moved whole by 0.01
    dD = np.array([[0.3, 0.1], [0.2, -0.4], [5.0, 5.0]])  # the third row's multiplier is 0
    tc.step_accepted(t0, D0, lam)
    tc.observe(t0 + step, D0 + dD)
    # lam @ dD = (0.4, 0.6); along v: 1.0 / sqrt(2), over the step along v, 0.01 sqrt(2): 50
    assert tc.b == pytest.approx(50.0)
    np.testing.assert_allclose(tc.hessian(), 50.0 * np.outer(SHIFT, SHIFT))
    tc.observe(t0 + 2 * step, D0)  # no accepted step since: no pair
    assert tc.b == pytest.approx(50.0)
    for small in (np.array([5e-5, 5e-5]), np.array([-0.01, 0.012])):  # below min_shift; mostly the burn's length
        tc.step_accepted(t0, D0, lam)
        tc.observe(t0 + small, D0 + 100 * dD)  # would give 100 * 50 (or another sign) if it counted
        assert tc.b == pytest.approx(50.0)
    tc.step_accepted(t0, D0, lam)
    tc.observe(t0 + step, D0 - dD)  # negative curvature: linear again
    assert tc.b == 0.0 and tc.hessian() is None
    late = TimeCurvature(False, min_shift=1e-4, mostly_shift=mostly)  # no coast: t3f alone, no shift to model
    late.step_accepted(np.array([0.5]), np.ones((3, 1)), lam)
    late.observe(np.array([0.6]), 2 * np.ones((3, 1)))
    assert late.hessian() is None
    off = TimeCurvature(True, min_shift=1e-4, mostly_shift=mostly, enabled=False)
    off.step_accepted(t0, D0, lam)
    off.observe(t0 + step, D0 + dD)
    assert off.hessian() is None


def test_the_subproblem_carries_the_time_curvature_centred_on_the_iterate(cfg):
    """Clarabel's objective 1/2 x^T P x + q^T x gains exactly 1/2 (t - t^k)^T B (t - t^k) (less its
    constant 1/2 t^kT B t^k) with the time curvature B, and the model merit gains the same term."""
    from mav_replan_ros.core.scp.solver import SJTRSolver

    solver = SJTRSolver(cfg)
    lay = solver.layout
    sub = Subproblem(
        SubproblemStructure(lay, sjtr_spec(cfg.solver.weights), cfg.solver, solver.model.smoothing_matrix(lay))
    )
    rng = np.random.default_rng(3)
    z = rng.normal(size=lay.nc)
    D, phi = rng.normal(size=(5, lay.nc)), rng.normal(size=5) * 1e-3
    B = 7.0 * np.outer(SHIFT, SHIFT)

    def objective(x, hessian):
        sub.refresh(D, phi, z, np.ones(lay.nc), 0.0, 1.0, 1e-3, 0.0, None, hessian)
        P = sub.P.toarray()
        P = P + np.triu(P, 1).T  # the upper triangle Clarabel is given, as the symmetric matrix
        return 0.5 * x @ P @ x + sub.q_it @ x, sub.model_merit(x, phi)

    for _ in range(3):
        x = rng.normal(size=lay.nx)
        (plain, m_plain), (curved, m_curved) = objective(x, None), objective(x, B)
        dt, tk = x[lay.times] - z[lay.times], z[lay.times]
        assert curved - plain == pytest.approx(0.5 * dt @ B @ dt - 0.5 * tk @ B @ tk, rel=1e-10)
        assert m_curved - m_plain == pytest.approx(0.5 * dt @ B @ dt, rel=1e-10)
    # without it, the times' block of P is the proximal diagonal alone (the placeholders of the
    # block's pattern are taken back out), with a coast and without
    for phases in (lay.phases, ("orbit",)):
        late = solver.layout_for(phases)
        s = Subproblem(
            SubproblemStructure(late, sjtr_spec(cfg.solver.weights), cfg.solver, solver.model.smoothing_matrix(late))
        )
        s.refresh(
            rng.normal(size=(5, late.nc)),
            phi,
            rng.normal(size=late.nc),
            np.ones(late.nc),
            0.0,
            1.0,
            1e-3,
            0.25,
            None,
            None,
        )
        P = s.P.toarray()
        np.testing.assert_array_equal(P[late.times, late.times], 0.25 * np.eye(late.nt))
        np.testing.assert_array_equal(P[: late.nb * late.nu, late.times], 0.0)


def test_the_row_multipliers_are_the_merit_gradients_of_the_rows(cfg):
    """A terminal row the step cannot meet (a trust region too small for it) costs w_i |psi_i| at
    the optimum, so its multiplier is +w_i where psi_i > 0 and -w_i where psi_i < 0; a row met
    inside the region has one in between (ConicAnswer.row_multipliers: the linear cost plus
    w_i (z+ - z-) of its slack rows, what the time curvature's secant uses)."""
    from mav_replan_ros.core.scp.solver import SJTRSolver

    solver = SJTRSolver(cfg)
    lay = solver.layout
    spec = sjtr_spec(cfg.solver.weights)
    sub = Subproblem(SubproblemStructure(lay, spec, cfg.solver, solver.model.smoothing_matrix(lay)))
    z = np.zeros(lay.nc)
    z[lay.u] = np.tile([1.0, 0.0, 0.0], lay.nb * lay.n1)
    z[lay.t2], z[lay.t3] = 0.3, 0.5
    D = np.zeros((5, lay.nc))
    D[np.arange(5), lay.t3] = 1.0  # each row moves with the burn's end only
    phi = np.array([1e-3, -1e-3, 0.0, 0.0, 0.0])  # two rows 1e-3 off; the radius 1e-6 cannot fix them
    sub.refresh(D, phi, z, np.full(lay.nc, 1e-6), 0.0, 1.0, 0.0, 0.0)
    ans = sub.solve(10.0)
    assert ans.usable
    w = spec.weights
    np.testing.assert_allclose(ans.row_multipliers[:2], [w[0], -w[1]], rtol=1e-3)
    assert np.all(np.abs(ans.row_multipliers[2:]) <= w[2:] * (1 + 1e-6))


def _dispersed_fault(cfg, index: int):
    from mav_replan_ros.core.planning.inputs import fault_from_nominal
    from mav_replan_ros.studies.sampling import sample_faults
    from mav_replan_ros.studies.workers import disperse_state

    t, e = sample_faults(cfg, 1000, 2)[index]
    return disperse_state(cfg, fault_from_nominal(cfg, float(t), float(e)), index, (300.0, 3.0, 0.5))


def test_the_time_curvature_takes_a_warm_start_to_a_far_coast_in_fewer_iterations(cfg):
    """Fault 715 of ``evaluate --seed 2`` (300 m, 3 m/s, 0.5 kg): its state is dispersed across
    the A/B boundary, and the B plan's coast is 23 s later than the neighbour fit's (measured:
    9 iterations without the time curvature, 6 with it), to the same plan."""
    from mav_replan_ros.core.planning.warmstart import make_warm_start

    fault, ws = _dispersed_fault(cfg, 715), make_warm_start("neighbour")
    plans = [replan(c, fault, warm_start=ws) for c in (cfg.with_solver(time_curvature=False), cfg)]
    assert all(p.orbit_type == "B" and p.verified and p.converged for p in plans)
    assert plans[1].iterations < plans[0].iterations
    assert plans[1].final_mass == pytest.approx(plans[0].final_mass, abs=0.01)
    assert plans[1].final_orbit.altitude == pytest.approx(plans[0].final_orbit.altitude, abs=20.0)


def test_a_rescue_with_interior_time_steps_still_climbs_to_its_orbit(cfg):
    """Fault 117 of ``evaluate --seed 2``, cold: with the time curvature P2's steps are interior in
    the times too, and the early exit (an interior, well-predicted step) had stopped its rescue
    after 5 of 17 iterations, 3.9 km low; P2 takes none (iteration.Search.early_exit)."""
    plans = [replan(c, _dispersed_fault(c, 117)) for c in (cfg.with_solver(time_curvature=False), cfg)]
    assert all(p.orbit_type == "C" and p.verified for p in plans)
    p2 = [p.extra["circularise"]["iterations"] for p in plans]
    assert p2[0] != p2[1]  # the time curvature took the rescue another way
    assert plans[1].final_orbit.altitude == pytest.approx(plans[0].final_orbit.altitude, abs=100.0)
