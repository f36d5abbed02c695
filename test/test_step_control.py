"""The SCP's step control beyond the paper's trust region: the time radius shrinks on a step that
turns back (trust_region.TrustRegion.accepted) and the thrust-sphere curvature correction
(scp/curvature.py). Both were made for the P2 rescues' crawl; paper case 3 is one."""
from dataclasses import replace

import numpy as np
import pytest
from conftest import case_fault

from mav_replan_ros.core.planning.plan import replan
from mav_replan_ros.core.scp.curvature import CurvatureCorrection
from mav_replan_ros.core.scp.layout import Layout
from mav_replan_ros.core.scp.subproblem import Subproblem, SubproblemStructure
from mav_replan_ros.core.scp.terminal import sjtr_spec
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
    assert region.du == pytest.approx(min(du0 * cfg.solver.trust.grow, cfg.solver.trust.u_max))  # the u radius it reached still grows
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
    np.testing.assert_allclose(c._lam, [2.0, 4.0])  # its own correction added back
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


def _rescue(cfg, turn: bool, curvature: float):
    # at the rows' own stopping fraction for the altitude P2 maximises (stationary.objective coarser
    # stops each variant at its own few hundred metres below the optimum: test_stopping.py)
    c = cfg.with_solver(trust=replace(cfg.solver.trust, shrink_on_turn=turn), curvature_max=curvature,
                        objective_stationary=cfg.solver.physical_stationary)
    p = replan(c, case_fault(c, 3))
    assert p.orbit_type == "C" and p.verified
    return p.extra["circularise"]["iterations"], p.final_orbit.altitude


def test_case_3_rescue_takes_fewer_iterations_to_the_same_orbit(cfg):
    """Paper case 3's P2 rescue (measured: 25 iterations, then 17 with the turn rule, 13 with the
    curvature correction too), each ending within 0.1 km of the orbit without either."""
    base_it, base_alt = _rescue(cfg, turn=False, curvature=0.0)
    turn_it, turn_alt = _rescue(cfg, turn=True, curvature=0.0)
    both_it, both_alt = _rescue(cfg, turn=True, curvature=0.3)
    assert both_it < turn_it < base_it
    assert abs(turn_alt - base_alt) < 100.0 and abs(both_alt - base_alt) < 100.0
