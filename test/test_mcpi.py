"""One MCPI phase: the Picard fixed point matches an ODE integrator, and its sensitivities
(implicit-function theorem, eq. 24-26) match finite differences."""

import numpy as np
import pytest

from mav_replan_ros.core.mcpi.chebyshev import cheb_ops
from mav_replan_ros.core.mcpi.picard import PicardDivergence, phase_sensitivity, propagate_phase
from mav_replan_ros.core.model.dynamics import Model, Scaling
from mav_replan_ros.core.model.propulsion import mass_flow
from mav_replan_ros.core.planning.burn_phase import BurnPhase
from mav_replan_ros.core.planning.reintegration import flight_bounds, fly


@pytest.fixture
def setup(cfg, rng):
    sc = Scaling.from_config(cfg)
    mod = Model.from_mars(cfg.mars, continuous_cutoff=True).scaled(sc)
    c = cfg.cases[1]
    s1 = cfg.vehicle.stage1
    thrust = c.eta * s1.thrust / sc.force
    mdot = mass_flow(c.eta * s1.thrust, s1.isp, cfg.mars.g0) / sc.mass_flow
    u = np.tile(np.array([0.5, -0.3, 0.6]), (101, 1)) + 0.05 * rng.standard_normal((101, 3))
    return {
        "sc": sc,
        "mod": mod,
        "r0": c.r / sc.length,
        "v0": c.v / sc.speed,
        "m0": c.m / sc.mass,
        "thrust": thrust,
        "mdot": mdot,
        "u": u,
        "h": 35.0 / sc.time,
    }


def _final(ops, s, **over):
    a = {**s, **over}
    return propagate_phase(ops, a["mod"], a["r0"], a["v0"], a["m0"], a["u"], a["h"], a["thrust"], a["mdot"]).final[:6]


def test_phase_matches_dop853(cfg, setup):
    s = setup
    ops = cheb_ops(100)
    ph = propagate_phase(ops, s["mod"], s["r0"], s["v0"], s["m0"], s["u"], s["h"], s["thrust"], s["mdot"])
    sc = s["sc"]
    si = Model.from_mars(cfg.mars, continuous_cutoff=True)
    t0, tf = 30.0, 30.0 + 2 * s["h"] * sc.time
    bp = BurnPhase("ascent", t0, tf, s["thrust"] * sc.force, s["mdot"] * sc.mass_flow, s["u"])
    x0 = np.concatenate([s["r0"] * sc.length, s["v0"] * sc.speed, [s["m0"] * sc.mass]])
    # a smooth unit steering profile (plans are smooth; DOP853 flies the normalised interpolant)
    ang = 0.4 * (ops.tau + 1.0)
    u_smooth = np.stack([np.cos(ang) * 0.6, -0.3 + 0.1 * ang, np.sin(ang) + 0.5], axis=1)
    u_smooth /= np.linalg.norm(u_smooth, axis=1, keepdims=True)
    bp = BurnPhase("ascent", t0, tf, s["thrust"] * sc.force, s["mdot"] * sc.mass_flow, u_smooth)
    ph_unit = propagate_phase(ops, s["mod"], s["r0"], s["v0"], s["m0"], u_smooth, s["h"], s["thrust"], s["mdot"])
    xf = fly(si, x0, [bp], rtol=1e-12, **flight_bounds(cfg))[-1]
    assert np.linalg.norm(ph_unit.r[-1] * sc.length - xf[:3]) < 0.05  # m
    assert np.linalg.norm(ph_unit.v[-1] * sc.speed - xf[3:6]) < 1e-4  # m/s
    assert ph.m[-1] * sc.mass == pytest.approx(xf[6], rel=1e-12)


@pytest.mark.parametrize("which", ["r0", "v0", "m0", "h"])
def test_sensitivities_match_finite_differences(setup, which):
    s = setup
    ops = cheb_ops(100)
    ph = propagate_phase(ops, s["mod"], s["r0"], s["v0"], s["m0"], s["u"], s["h"], s["thrust"], s["mdot"])
    sens = phase_sensitivity(ops, s["mod"], ph)
    eps = 1e-7
    if which in ("r0", "v0"):
        want = sens.dx0[:, :3] if which == "r0" else sens.dx0[:, 3:]
        fd = np.array(
            [
                (_final(ops, s, **{which: s[which] + eps * e}) - _final(ops, s, **{which: s[which] - eps * e}))
                / (2 * eps)
                for e in np.eye(3)
            ]
        ).T
    else:
        want = sens.dm0 if which == "m0" else sens.dh
        fd = (_final(ops, s, **{which: s[which] + eps}) - _final(ops, s, **{which: s[which] - eps})) / (2 * eps)
    np.testing.assert_allclose(want, fd, atol=1e-7 * max(1.0, np.abs(fd).max()))


def test_control_sensitivities_match_and_frozen_differs(setup):
    s = setup
    ops = cheb_ops(100)
    ph = propagate_phase(ops, s["mod"], s["r0"], s["v0"], s["m0"], s["u"], s["h"], s["thrust"], s["mdot"])
    exact = phase_sensitivity(ops, s["mod"], ph)
    frozen = phase_sensitivity(ops, s["mod"], ph, frozen=True)
    eps = 1e-5
    for j, b in [(0, 0), (37, 1), (100, 2)]:
        du = np.zeros_like(s["u"])
        du[j, b] = eps
        fd = (_final(ops, s, u=s["u"] + du) - _final(ops, s, u=s["u"] - du)) / (2 * eps)
        np.testing.assert_allclose(exact.du[:, j, b], fd, atol=1e-9)
    # dG/dX matters: ignoring it gives visibly different (wrong) sensitivities
    assert np.max(np.abs(frozen.du - exact.du)) > 1e-2 * np.max(np.abs(exact.du))


def test_picard_reports_divergence(setup):
    s = setup
    ops = cheb_ops(100)
    with pytest.raises(PicardDivergence):
        # a 3-hour "ascent" from this state: the Picard map is no contraction any more
        propagate_phase(ops, s["mod"], s["r0"], s["v0"], s["m0"], s["u"], 5.0, 0.0, 0.0, max_iter=50)
