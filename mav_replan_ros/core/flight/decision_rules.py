"""The rules a decision and a cut-off follow, and how a plan is described in a decision's reason."""

from __future__ import annotations

import math

from ..config.params import Config
from ..model.orbit import specific_energy
from ..planning.plan import Plan
from ..planning.rescue import decided_orbit


def cutoff_energy(cfg: Config, plan: Plan | None) -> float | None:
    """The stage-2 cut-off rule: the burn ends at this specific energy [J/kg], not on the clock.

    The target orbit's -mu / (2 a*) for a plan of type A or B (and for the nominal, ``plan`` None);
    the plan's own predicted final energy for C and D; None when that is not finite.
    """
    mu = cfg.mars.mu
    if plan is None or plan.orbit_type in ("A", "B"):
        return -mu / (2.0 * cfg.mission.target.radius)
    e = specific_energy(mu, plan.final[:3], plan.final[3:6])
    return e if math.isfinite(e) else None


def upgrade_type(cfg: Config, plan: Plan) -> str:
    """The type ``plan`` counts as for moving a decision up: its own, but B for an A plan whose
    plane is off by more than guidance.yaml's ``upgrade_plane_share`` of the tolerance (the
    hysteresis that keeps a marginal plane from moving the decision up and the next plan from
    moving it down: with no share, 2 of 31 decisions moved up to A on 1 000 faulted flights
    missed A's plane by 0.002-0.004 deg)."""
    if plan.orbit_type != "A":
        return plan.orbit_type
    o = decided_orbit(plan)
    tol = cfg.guidance.upgrade_plane_share * cfg.mission.classification.plane_tol  # rad
    return "A" if o is not None and max(abs(o.delta_i), abs(o.delta_raan)) <= tol else "B"


def unverified_text(plan: Plan) -> str:
    """Why ``plan`` is not flown: the solver's status and message, and the re-integration's
    disagreement when there is one (a converged plan that does not verify says nothing else)."""
    v = plan.verification
    why = f"; re-integration: {v.reason}" if v is not None and v.reason else ""
    return f"plan not verified ({plan.status}: {plan.message}{why})"


def orbit_text(plan: Plan) -> str:
    """The plan's orbit in a few words: altitude, eccentricity and plane error."""
    o = plan.verification.orbit if plan.verification is not None else plan.final_orbit
    if o is None:
        return "no terminal orbit"
    return (
        f"{o.altitude / 1e3:.2f} km, e {o.eccentricity:.2g}, plane off "
        f"{math.degrees(max(abs(o.delta_i), abs(o.delta_raan))):.3f} deg"
    )
