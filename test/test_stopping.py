"""When an SCP solve stops: a step that changes nothing the plan's accuracy can tell apart
(iteration.Search.negligible) ends it, so that a met plan does not iterate on millimetres."""

import math

import numpy as np
import pytest
from conftest import case_fault

from mav_replan_ros.core.planning.replan import replan
from mav_replan_ros.core.scp.guess import cold_guess
from mav_replan_ros.core.scp.iteration import Search, row_tolerances
from mav_replan_ros.core.scp.problem import PhaseSetup
from mav_replan_ros.core.scp.solver import SJTRSolver
from mav_replan_ros.core.scp.terminal import p2_spec, p2_spec_for, sjtr_spec
from mav_replan_ros.core.scp.trust_region import TrustRegion


def test_row_tolerances_are_the_verification_tolerances_of_each_kind(cfg):
    ps = PhaseSetup.build(cfg, case_fault(cfg, 1))
    ver, sc = cfg.solver.verification, ps.scale
    tol = row_tolerances(sjtr_spec(cfg.solver.weights), ver, sc)
    assert tol[0] * sc.length == pytest.approx(ver.position_tol)  # |r| - a*
    assert tol[1] * sc.speed == pytest.approx(ver.velocity_tol)  # |v| - v*
    np.testing.assert_allclose(tol[2:], ver.angle_tol)  # flight-path angle and the plane's tilt
    p2 = row_tolerances(
        p2_spec(1e6, 1.0, cfg.solver.tie_break), ver, sc
    )  # circular speed, r.v, the radius it maximises
    np.testing.assert_allclose(p2 * [sc.speed, 1.0, sc.length], [ver.velocity_tol, ver.angle_tol, ver.position_tol])


def _search_at_cold_guess(cfg, solver, k: int):
    """A Search of ``solver`` at the cold guess of case k: (search, iterate, trajectory, setup)."""
    ps = PhaseSetup.build(cfg, case_fault(cfg, k))
    lay = solver.layout_for(ps.phases)
    g = cold_guess(ps, solver.ops)
    z = lay.pack(g.u1, g.u3, g.t2, g.t3)
    traj = solver.propagate(ps, *lay.unpack(z))
    return (
        Search(
            solver.model,
            solver.structure_for(ps.phases),
            ps,
            TrustRegion(cfg.solver.trust, ps.scale.time, True),
            math.inf,
        ),
        z,
        traj,
        ps,
    )


@pytest.fixture(scope="module")
def search(cfg):
    """A Search at the cold guess of case 1, with its iterate and trajectory."""
    solver = SJTRSolver(cfg)
    s, z, traj, _ = _search_at_cold_guess(cfg, solver, 1)
    return s, z, traj, solver


def test_a_step_is_negligible_only_below_every_tolerance(search, cfg):
    s, z, traj, _ = search
    sc, frac = s.ps.scale, cfg.solver.physical_stationary
    assert frac > 0  # on by default (solver.yaml)
    assert s.negligible(z, z, traj, traj.phi, (False, False), 0.0)  # no step at all, at full thrust
    # P5 has no objective row: its penalised rows' negligible changes outweigh any correction gain
    assert s.gain_allowance(traj.phi) == math.inf
    later = z.copy()
    later[s.lay.t3] += 1.5 * cfg.solver.tol.time / sc.time  # the burn 0.15 s longer
    assert not s.negligible(z, later, traj, traj.phi, (False, False), 0.0)
    for row in range(5):
        for factor, negligible in ((0.9, True), (1.1, False)):
            moved = traj.phi.copy()
            moved[row] += factor * frac * s.row_tol[row]
            assert s.negligible(z, z, traj, moved, (False, False), 0.0) is negligible, (row, factor)


def test_a_collapsed_region_or_a_throttled_iterate_shows_nothing(search, cfg):
    s, z, traj, solver = search
    for edge in ((True, False), (False, True), (True, True)):
        assert s.negligible(z, z, traj, traj.phi, edge, 0.0)  # cut short by a region of its warm size
    du, dt = s.region.du, s.region.dt
    try:
        s.region.du = 0.5 * cfg.solver.tol.control  # shrunk below the paper's control tolerance
        assert not s.negligible(z, z, traj, traj.phi, (True, False), 0.0)
        assert s.negligible(z, z, traj, traj.phi, (False, True), 0.0)  # the u part was not cut
        s.region.du = du
        s.region.dt = 0.5 * cfg.solver.tol.time / s.ps.scale.time  # below the time tolerance
        assert not s.negligible(z, z, traj, traj.phi, (False, True), 0.0)
        assert s.negligible(z, z, traj, traj.phi, (False, False), 0.0)  # an interior step still counts
    finally:
        s.region.du, s.region.dt = du, dt
    longer = z.copy()
    longer[s.lay.t3] += 0.5 * cfg.solver.tol.time / s.ps.scale.time  # the burn 0.05 s longer
    assert s.negligible(z, longer, traj, traj.phi, (False, False), 0.0)
    assert not s.negligible(z, longer, traj, traj.phi, (False, True), 0.0)  # still lengthening at the time edge
    throttled = z.copy()
    throttled[s.lay.u] *= 0.999  # |u| = 0.999 everywhere: ~1 m/s short of full thrust
    traj_t = solver.propagate(s.ps, *s.lay.unpack(throttled))
    assert not s.negligible(throttled, throttled, traj_t, traj_t.phi, (False, False), 0.0)


@pytest.mark.parametrize("k", [1, 2])
def test_stopping_on_a_negligible_step_saves_iterations_and_changes_nothing_that_matters(cfg, k):
    """Paper cases 1 (A) and 2 (B), cold: fewer iterations, the same type, both verified, and the
    plan within the tolerances the test names (final mass 0.1 kg, altitude 20 m, plane 0.002 deg)."""
    fault = case_fault(cfg, k)
    off = cfg.with_solver(physical_stationary=0.0)
    before = replan(off, fault, solver=SJTRSolver(off))
    after = replan(cfg, fault, solver=SJTRSolver(cfg))
    assert (
        before.verified and after.verified and after.orbit_type == before.orbit_type == cfg.cases[k].expected_orbit_type
    )
    assert after.iterations < before.iterations
    assert after.final_mass == pytest.approx(before.final_mass, abs=0.1)
    ob, oa = before.final_orbit, after.final_orbit
    assert abs(oa.altitude - ob.altitude) < 20.0
    assert abs(math.degrees(abs(oa.delta_i) - abs(ob.delta_i))) < 2e-3


def test_p2_knows_the_altitudes_where_a_circular_orbit_changes_type(cfg):
    """P2's decision values sit on its radius row at the safe altitude and at the target band's edges."""
    spec, a, R = p2_spec_for(cfg), cfg.mission.target.radius, cfg.mars.radius
    tol = cfg.mission.classification.altitude_tol

    def row(h):  # circular speed and r.v met, the radius at altitude h
        return np.array([0.0, 0.0, (R + h) / a - 1.0])

    for h in (cfg.mission.safe_altitude, 300e3 - tol, 300e3 + tol):
        assert spec.decision_distance(row(h)) * a == pytest.approx(0.0, abs=1e-6)
    assert spec.decision_distance(row(270e3)) * a == pytest.approx(20e3)
    assert spec.decision_distance(row(240e3)) * a == pytest.approx(10e3)
    assert sjtr_spec(cfg.solver.weights).decision_distance(np.zeros(5)) == math.inf  # P5: no objective row


def test_an_objective_row_is_resolved_coarsely_only_far_from_where_the_type_changes(cfg):
    """The negligible test's fraction for P2's radius row: stationary.objective at least
    stationary.decision_margin_km from every decision altitude, the rows' own fraction within it;
    the constraint rows (circular speed, r.v) always their own."""
    sol = cfg.solver
    assert sol.objective_stationary > sol.physical_stationary > 0 and sol.decision_margin > 0
    solver = SJTRSolver(cfg, p2_spec_for(cfg))
    ps = PhaseSetup.build(cfg, case_fault(cfg, 3))
    s = Search(solver.model, solver.structure_for(ps.phases), ps, TrustRegion(sol.trust, ps.scale.time, True), math.inf)
    a, R = cfg.mission.target.radius, cfg.mars.radius
    m = sol.decision_margin
    for h, coarse in (
        (270e3, True),
        (240e3, True),
        (250e3 + 1.1 * m, True),
        (250e3 + 0.9 * m, False),
        (250e3 - 0.9 * m, False),
        (299.5e3 - 0.9 * m, False),
        (299.5e3 - 1.1 * m, True),
        (305e3, True),
    ):
        frac = s.row_fractions(np.array([0.0, 0.0, (R + h) / a - 1.0]))
        np.testing.assert_allclose(frac[:2], sol.physical_stationary)
        assert frac[2] == (sol.objective_stationary if coarse else sol.physical_stationary), h
    bare = SJTRSolver(
        cfg, p2_spec(cfg.baseline.hard_p2, cfg.baseline.altitude_gain, cfg.solver.tie_break)
    )  # P2 without decision values
    s = Search(bare.model, bare.structure_for(ps.phases), ps, TrustRegion(sol.trust, ps.scale.time, True), math.inf)
    np.testing.assert_allclose(s.row_fractions(np.array([0.0, 0.0, (R + 270e3) / a - 1.0])), sol.physical_stationary)


def test_case3_rescue_resolves_its_altitude_to_the_objective_fraction(cfg, solver):
    """Case 3's P2 rescue (284.0 km circular at the rows' own fraction, as the general method
    finds it) ends within 0.3 km of that at the default stationary.objective, in fewer P2
    iterations, and C either way: 284 km is 34 km above the safe altitude."""
    from mav_replan_ros.core.planning.plan import result_to_plan
    from mav_replan_ros.core.planning.rescue import circularise
    from mav_replan_ros.core.planning.step_solvers import step_solver

    tight = cfg.with_solver(objective_stationary=cfg.solver.physical_stationary)
    sjtr = result_to_plan(cfg, solver.solve(case_fault(cfg, 3)))
    plans = {name: circularise(c, sjtr, step_solver(c, "P2")) for name, c in (("tight", tight), ("default", cfg))}
    h = {k: p.verification.orbit.altitude for k, p in plans.items()}
    assert all(p.orbit_type == "C" and p.verified for p in plans.values())
    assert h["tight"] == pytest.approx(284.0e3, abs=0.1e3)
    assert 0.0 <= h["tight"] - h["default"] <= 0.3e3
    it = {k: p.extra["circularise"]["iterations"] for k, p in plans.items()}
    assert it["default"] < it["tight"], it


def test_a_p2_step_whose_curvature_correction_gains_more_than_its_objective_is_worth_is_not_negligible(cfg):
    """P2 (its radius a linear objective): the correction's gain may be at most the objective
    row's fraction of its tolerance at its cost, plus 0.1 s of burn at the time cost (merit
    units), else the step is not negligible (at a cap of 0.5 a rescue stopped so 2.4 km low); and
    no early exit there (an interior u step in P2 is the ball's doing)."""
    from mav_replan_ros.core.planning.step_solvers import step_solver

    solver = step_solver(cfg, "P2")
    s, z, traj, ps = _search_at_cold_guess(cfg, solver, 3)
    spec, obj = solver.spec, solver.spec.objective_rows
    assert obj.sum() == 1
    expected = (
        float(np.abs(spec.linear[obj]) @ (s.row_fractions(traj.phi)[obj] * s.row_tol[obj]))
        + spec.time_cost * cfg.solver.tol.time / ps.scale.time
    )
    allowance = s.gain_allowance(traj.phi)
    assert allowance == pytest.approx(expected) and 0 < allowance < 0.1
    assert s.negligible(z, z, traj, traj.phi, (False, False), 0.9 * allowance)  # no step, at full thrust
    assert not s.negligible(z, z, traj, traj.phi, (False, False), 1.1 * allowance)
    assert not s.early_exit(traj.merit, 1.0, 1e-9, False)  # P2: never
    p5 = SJTRSolver(cfg)
    s5 = Search(p5.model, p5.structure_for(ps.phases), ps, TrustRegion(cfg.solver.trust, ps.scale.time, True), math.inf)
    assert s5.early_exit(traj.merit, 1.0, 1e-9, False)  # P5: an interior, exactly predicted step
