"""Replanning from any flight phase: the case-2 flight, flown with DOP853 on its three-phase plan
to a state in the coast and one in the stage-2 burn, replanned from there with two phases and one."""

import dataclasses
import math

import numpy as np
import pytest
from conftest import case_fault

from mav_replan_ros.core.errors import InputError
from mav_replan_ros.core.model.dynamics import Model
from mav_replan_ros.core.planning.previous_plan import guess_from_plan
from mav_replan_ros.core.planning.reintegration import flight_bounds, fly
from mav_replan_ros.core.planning.replan import replan
from mav_replan_ros.core.scp.guess import cold_guess
from mav_replan_ros.core.scp.problem import FaultState, PhaseSetup

STRUCTURES = {"coast": ("coast", "orbit"), "orbit": ("orbit",)}


def _state_on(cfg, plan, phase: str, t: float) -> FaultState:
    """The state the vehicle reaches at t flying ``plan`` (DOP853, the physical density)."""
    f = plan.fault
    x = fly(
        Model.from_mars(cfg.mars),
        np.concatenate([f.r, f.v, [f.m]]),
        plan.phases,
        rtol=1e-11,
        t_end=t,
        **flight_bounds(cfg),
    )[-1]
    return FaultState(t, x[:3], x[3:6], float(x[6]), f.eta, f.t_fail, phase=phase)


@pytest.fixture(scope="module")
def flight(cfg, case_plans):
    """Case 2's three-phase plan and two states on it: mid-coast, and 30 % into the stage-2 burn."""
    plan = case_plans[2]
    _, coast, orb = plan.phases
    return {
        "plan": plan,
        "coast": _state_on(cfg, plan, "coast", 0.5 * (coast.t0 + coast.tf)),
        "orbit": _state_on(cfg, plan, "orbit", orb.t0 + 0.3 * (orb.tf - orb.t0)),
    }


@pytest.fixture(scope="module")
def replans(cfg, solver, flight):
    """Cold and warm (the three-phase plan in force) replans from both states."""
    out = {}
    for phase in STRUCTURES:
        fs = flight[phase]
        out[phase, "cold"] = replan(cfg, fs, solver=solver)
        out[phase, "warm"] = replan(
            cfg, fs, solver=solver, guess=guess_from_plan(flight["plan"], PhaseSetup.build(cfg, fs), solver.ops)
        )
    return out


@pytest.mark.parametrize("start", ["cold", "warm"])
@pytest.mark.parametrize("phase", ["coast", "orbit"])
def test_later_replans_verify_and_match_the_three_phase_solve(cfg, flight, replans, phase, start):
    plan, ref = replans[phase, start], flight["plan"]
    assert plan.converged and plan.verified, plan.message + plan.verification.reason
    assert plan.orbit_type == ref.orbit_type == "B"
    assert plan.final_mass == pytest.approx(ref.final_mass, abs=0.05)
    o, o_ref, c = plan.verification.orbit, ref.verification.orbit, cfg.mission.classification
    assert abs(o.altitude - o_ref.altitude) <= c.altitude_tol
    assert abs(o.eccentricity - o_ref.eccentricity) <= c.eccentricity_tol
    assert (
        max(abs(o.inclination - o_ref.inclination), abs(math.remainder(o.raan - o_ref.raan, 2 * math.pi)))
        <= c.plane_tol
    )


def test_a_warm_replan_from_the_plan_in_force_takes_few_iterations(replans):
    for phase in STRUCTURES:
        warm, cold = replans[phase, "warm"], replans[phase, "cold"]
        assert warm.iterations <= 3 and warm.iterations < cold.iterations


@pytest.mark.parametrize("phase", ["coast", "orbit"])
def test_the_plan_holds_the_phases_still_to_fly(cfg, flight, replans, phase):
    plan, fs = replans[phase, "warm"], flight[phase]
    assert tuple(p.name for p in plan.phases) == STRUCTURES[phase]
    assert plan.phases[0].t0 == pytest.approx(fs.t)
    orbit = plan.phases[-1]
    # stage 1 is dropped at ignition from the coast; in the burn it is long gone
    assert orbit.drop_mass == (cfg.vehicle.stage1.dry_mass if phase == "coast" else 0.0)
    d = plan.to_dict()
    assert [p["name"] for p in d["phases"]] == list(STRUCTURES[phase])
    assert d["initial_state"]["phase"] == phase and d["fault"]["eta2"] == 1.0


@pytest.mark.parametrize("phase", ["coast", "orbit"])
def test_terminal_sensitivities_of_the_shorter_structures(cfg, solver, flight, phase):
    """d phi / d(u3, t2f, t3f) (t2f with a coast only) vs central differences at the cold guess."""
    ps = PhaseSetup.build(cfg, flight[phase])
    lay = solver.layout_for(ps.phases)
    g = cold_guess(ps, solver.ops)
    z = lay.pack(g.u1, g.u3, g.t2, g.t3)
    D = solver.terminal_jacobian(ps, solver.propagate(ps, *lay.unpack(z)))
    assert D.shape == (5, lay.nc) and lay.u1 is None
    eps = 1e-6
    n = cfg.solver.nodes
    columns = [3 * (n // 2) + 2, 3 * n + 1, lay.t3] + ([lay.t2] if lay.t2 is not None else [])
    for c in columns:
        zp, zm = z.copy(), z.copy()
        zp[c] += eps
        zm[c] -= eps
        fd = (solver.propagate(ps, *lay.unpack(zp)).phi - solver.propagate(ps, *lay.unpack(zm)).phi) / (2 * eps)
        np.testing.assert_allclose(D[:, c], fd, rtol=1e-4, atol=1e-9)


def test_a_state_in_the_burn_plans_from_its_own_mass_and_stage2_fraction(cfg, flight):
    fs = dataclasses.replace(flight["orbit"], eta2=0.5)
    ps = PhaseSetup.build(cfg, fs)
    s2, sc = cfg.vehicle.stage2, ps.scale
    assert ps.phases == ("orbit",) and ps.t1 == 0.0 and ps.t2_min == 0.0
    assert ps.m30 * sc.mass == pytest.approx(fs.m)
    assert ps.thrust3_n == 0.5 * s2.thrust
    assert ps.burn_max * sc.time == pytest.approx((fs.m - cfg.vehicle.final_mass_floor) / ps.mdot3_kg_s)
    coast = PhaseSetup.build(cfg, flight["coast"])
    assert coast.m30 * sc.mass == pytest.approx(flight["coast"].m - cfg.vehicle.stage1.dry_mass)


@pytest.mark.parametrize(
    ("phase", "field", "value"), [("ascent", "eta", 0.0), ("ascent", "eta", 0.01), ("orbit", "eta2", 0.001)]
)
def test_no_thrust_is_a_type_d_plan_without_a_solve(cfg, flight, phase, field, value):
    fs = case_fault(cfg, 2) if phase == "ascent" else flight["orbit"]
    plan = replan(cfg, dataclasses.replace(fs, **{field: value}))
    assert (plan.orbit_type, plan.status, plan.iterations, plan.phases) == ("D", "no_thrust", 0, [])
    assert "below the floor" in plan.message and not plan.verified
    with pytest.raises(InputError, match="no thrust"):
        PhaseSetup.build(cfg, dataclasses.replace(fs, **{field: value}))


def test_unusable_later_states_are_input_errors(cfg, flight):
    with pytest.raises(InputError, match="phase must be one of"):
        PhaseSetup.build(cfg, dataclasses.replace(flight["coast"], phase="descent"))
    with pytest.raises(InputError, match="no stage-2 propellant"):
        PhaseSetup.build(cfg, dataclasses.replace(flight["orbit"], m=cfg.vehicle.final_mass_floor))
    with pytest.raises(InputError, match="in the coast phase"):
        PhaseSetup.build(cfg, dataclasses.replace(flight["coast"], phase="ascent"))


def test_table_warm_starts_apply_to_stage1_states_only(cfg, solver, flight):
    class Table:
        name = "neighbour"

        def guess(self, ps, ops):
            raise AssertionError("the tables hold stage-1 states")

    plan = replan(cfg, flight["orbit"], solver=solver, warm_start=Table())
    info = plan.extra["warm_start"]
    assert not info["used"] and "stage-1" in info["reason"] and plan.verified


def test_the_previous_plan_must_hold_the_phases_to_fly(cfg, solver, flight, replans):
    later = replans["orbit", "warm"]  # holds the stage-2 burn only
    with pytest.raises(ValueError, match="no coast phase"):
        guess_from_plan(later, PhaseSetup.build(cfg, flight["coast"]), solver.ops)


def test_a_burn_replan_that_stops_throttled_is_restarted_at_full_thrust(cfg, case_plans):
    """Case 1 (A: the burn's end free), 60 % into the stage-2 burn, from the plan in force with
    its directions throttled to |u| = 0.8, as a stop of the paper's small-step test can leave it
    (|u| down to 0.82 in the cycle's orbit-burn replans; whether a given solve stops so depends
    on the last bits of its arithmetic: this one did on one machine and not on another). That
    iterate, which the engine cannot fly, fails verification; restarted at |u| = 1 (the burn
    shortened by the lost speed) it converges at full thrust and verifies."""
    import time

    from mav_replan_ros.core.planning.plan import result_to_plan
    from mav_replan_ros.core.scp.iteration import full_thrust
    from mav_replan_ros.core.scp.solver import SJTRSolver

    plan = case_plans[1]
    orb = plan.phases[-1]
    fs = _state_on(cfg, plan, "orbit", orb.t0 + 0.6 * (orb.tf - orb.t0))
    solver = SJTRSolver(cfg)
    ps = PhaseSetup.build(cfg, fs)
    lay = solver.layout_for(ps.phases)
    g = guess_from_plan(plan, ps, solver.ops)
    z = lay.pack(g.u1, 0.8 * g.u3, g.t2, g.t3)
    traj = solver.propagate(ps, *lay.unpack(z))
    assert not full_thrust(cfg.solver, solver.ops, traj, ps.scale)
    t0 = time.perf_counter()
    assert not result_to_plan(cfg, solver.make_result(ps, t0, z, traj, [], "converged", "")).verified
    history: list = []
    zr, trr, status, _ = solver.restart_at_full_thrust(ps, z, traj, history, t0, (z, traj, "converged", ""))
    assert status == "converged" and 0 < len(history) <= cfg.solver.restart_iterations
    assert full_thrust(cfg.solver, solver.ops, trr, ps.scale)
    res = solver.make_result(ps, t0, zr, trr, history, status, "")
    assert np.linalg.norm(res.u3, axis=1).min() > 0.9999
    assert result_to_plan(cfg, res).verified
