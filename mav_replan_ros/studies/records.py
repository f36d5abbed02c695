"""One solved fault as a flat record (dataset row): inputs, decision, timing, controls."""

from __future__ import annotations

import numpy as np

from ..core.planning.plan import Plan
from ..core.scp.problem import FaultState

INPUT_COLUMNS = ("rx_m", "ry_m", "rz_m", "vx_mps", "vy_mps", "vz_mps", "m_kg", "t_fail_s", "eta")
"""The network's input alpha = [x_fail (7), t_fail, eta] (paper eq. 32), in this column order."""
DEVIATION_COLUMNS = ("dev_rx_m", "dev_ry_m", "dev_rz_m", "dev_vx_mps", "dev_vy_mps", "dev_vz_mps", "dev_m_kg")
"""x_fail less the nominal ascent's state at t_fail (only in datasets that disperse states)."""


def plan_record(plan: Plan, index: int, nominal: FaultState | None = None) -> dict:
    """One dataset row; ``nominal``: the nominal fault state the plan's was perturbed from, whose
    deviation (:data:`DEVIATION_COLUMNS`) the row then carries."""
    f = plan.fault
    dev = (
        {}
        if nominal is None
        else dict(
            zip(DEVIATION_COLUMNS, np.concatenate([f.r - nominal.r, f.v - nominal.v, [f.m - nominal.m]]).tolist())
        )
    )
    ascent, coast, orbit = plan.phases
    v = plan.verification
    o = v.orbit if v is not None else plan.final_orbit
    od = o.as_dict() if o is not None else {}
    return {
        "index": int(index),
        "rx_m": float(f.r[0]),
        "ry_m": float(f.r[1]),
        "rz_m": float(f.r[2]),
        "vx_mps": float(f.v[0]),
        "vy_mps": float(f.v[1]),
        "vz_mps": float(f.v[2]),
        "m_kg": float(f.m),
        "t_fail_s": float(f.t_fail),
        "eta": float(f.eta),
        **dev,
        "t1f_s": float(ascent.tf),
        "t2f_s": float(coast.tf),
        "t3f_s": float(orbit.tf),
        "orbit_type": plan.orbit_type,
        "status": plan.status,
        "converged": bool(plan.converged),
        "verified": bool(plan.verified),
        "iterations": int(plan.iterations),
        "runtime_s": float(plan.solve_time),
        "final_mass_kg": float(plan.final_mass),
        "altitude_km": float(od.get("altitude_km", np.nan)),
        "dh_km": float(od.get("delta_h_km", np.nan)),
        "di_deg": float(od.get("delta_i_deg", np.nan)),
        "draan_deg": float(od.get("delta_raan_deg", np.nan)),
        # controls at the CGL nodes of each burn, float32, flattened [N+1, 3] -> [3 (N+1)]
        "u1": np.asarray(ascent.u, np.float32).ravel(),
        "u3": np.asarray(orbit.u, np.float32).ravel(),
        # the SJTR solve's own plan: the same as above unless P2 rescued it (a C decision)
        **sjtr_columns(plan.rescued_from or plan),
    }


SJTR_COLUMNS = ("sjtr_t2f_s", "sjtr_t3f_s", "sjtr_u1", "sjtr_u3")
"""The SJTR plan of a fault whose final plan is a P2 rescue (else the final plan's own values);
records of format 2 (:data:`RECORDS_FORMAT`) have them."""
RECORDS_FORMAT = 2  # 1: before SJTR_COLUMNS


def sjtr_columns(plan: Plan) -> dict:
    _, coast, orbit = plan.phases
    return {
        "sjtr_t2f_s": float(coast.tf),
        "sjtr_t3f_s": float(orbit.tf),
        "sjtr_u1": np.asarray(plan.phases[0].u, np.float32).ravel(),
        "sjtr_u3": np.asarray(orbit.u, np.float32).ravel(),
    }
