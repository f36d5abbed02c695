"""The resolution study's verdict on one variant (``summarise``) and its table (``render``):
each node count N against the reference (N = 100) on the faults both solved
(``benchmarks/resolution_study.py``)."""

from __future__ import annotations

import math

import numpy as np


def summarise(d: dict, ref: dict, tol) -> dict:
    """``d`` against the reference ``ref`` on the faults both solved."""
    common = np.intersect1d(d["index"], ref["index"])
    d = {k: v[np.isin(d["index"], common)] for k, v in d.items()}
    ref = {k: v[np.isin(ref["index"], common)] for k, v in ref.items()}
    n = len(d["index"])
    same = d["orbit_type"] == ref["orbit_type"]
    ok = d["converged"] & d["verified"]
    pos, vel, ang = d["pos_err_m"], d["vel_err_mps"], d["plane_err_deg"]
    fin = np.isfinite(pos)
    dr = np.linalg.norm(np.stack([d[f"pred_r{a}_m"] - ref[f"pred_r{a}_m"] for a in "xyz"]), axis=0)
    dv = np.linalg.norm(np.stack([d[f"pred_v{a}_mps"] - ref[f"pred_v{a}_mps"] for a in "xyz"]), axis=0)
    dm = np.abs(d["final_mass_kg"] - ref["final_mass_kg"])
    both = same & ok & ref["converged"] & ref["verified"]

    def q(x, f):
        x = x[np.isfinite(x)]
        return float(f(x)) if x.size else None

    s = {
        "faults": n,
        "types_match_reference": int(same.sum()),
        "type_mismatches": [
            {
                "index": int(d["index"][i]),
                "t_fail_s": float(d["t_fail_s"][i]),
                "eta": float(d["eta"][i]),
                "type": str(d["orbit_type"][i]),
                "reference_type": str(ref["orbit_type"][i]),
                "status": str(d["status"][i]),
            }
            for i in np.flatnonzero(~same)
        ],
        "converged": int(d["converged"].sum()),
        "verified": int(ok.sum()),
        "not_verified": [
            {"index": int(d["index"][i]), "status": str(d["status"][i]), "reason": str(d["verify_reason"][i])}
            for i in np.flatnonzero(~ok)
        ],
        "types": {k: int(np.sum(d["orbit_type"] == k)) for k in "ABCD"},
        "reintegration_error": {
            "position_m": {
                "max": q(pos, np.max),
                "median": q(pos, np.median),
                "p99": q(pos, lambda x: np.percentile(x, 99)),
            },
            "velocity_mps": {
                "max": q(vel, np.max),
                "median": q(vel, np.median),
                "p99": q(vel, lambda x: np.percentile(x, 99)),
            },
            "plane_deg": {"max": q(ang, np.max), "median": q(ang, np.median)},
            "max_fraction_of_tolerance": max(
                q(pos, np.max) / tol.position_tol,
                q(vel, np.max) / tol.velocity_tol,
                math.radians(q(ang, np.max)) / tol.angle_tol,
            )
            if fin.any()
            else None,
        },
        # the predicted terminal state / final mass against the reference's, on faults both verified with the same type
        "vs_reference": {
            "faults": int(both.sum()),
            "terminal_position_m": {"max": q(dr[both], np.max), "median": q(dr[both], np.median)},
            "terminal_velocity_mps": {"max": q(dv[both], np.max), "median": q(dv[both], np.median)},
            "final_mass_kg": {"max": q(dm[both], np.max), "median": q(dm[both], np.median)},
        },
        "mean_iterations": float(np.mean(d["iterations"])),
        "median_iterations": float(np.median(d["iterations"])),
        "mean_solve_ms": float(1e3 * np.mean(d["solve_s"])),
        "median_solve_ms": float(1e3 * np.median(d["solve_s"])),
        "p99_solve_ms": float(1e3 * np.percentile(d["solve_s"], 99)),
        "mean_verify_ms": q(1e3 * d["verify_s"], np.mean),
        "max_u_norm_err": q(d["max_u_norm_err"], np.max),
        "solved_again_after_a_wall_time_bound": int(np.sum(d["attempts"] > 1)),
    }
    # every fault the reference verifies is verified too: a fault no N can solve (the cold guess
    # that does not propagate, measured the same 13 of 1 000 at N = 30 and 100) says nothing about N
    ref_ok = ref["converged"] & ref["verified"]
    s["verified_where_reference_verified"] = int((ok & ref_ok).sum())
    s["reference_verified"] = int(ref_ok.sum())
    s["passes"] = bool(s["types_match_reference"] == n and bool(np.all(ok | ~ref_ok)))
    return s


def render(variants: dict) -> str:
    hdr = (
        f"{'variant':>14} {'types=ref':>10} {'verified':>9} {'pos max/med m':>15} {'vel max/med m/s':>17} "
        f"{'plane max deg':>13} {'dm max kg':>9} {'mean it':>7} {'mean ms':>8} {'med ms':>7} {'pass':>5}"
    )
    rows = [hdr]
    for name, s in variants.items():
        e = s["reintegration_error"]
        n = s["faults"]
        rows.append(
            f"{name:>14} {s['types_match_reference']:>5}/{n:<4} {s['verified']:>4}/{n:<4} "
            f"{e['position_m']['max']:>7.2f}/{e['position_m']['median']:<7.2f} "
            f"{e['velocity_mps']['max']:>8.4f}/{e['velocity_mps']['median']:<8.4f} {e['plane_deg']['max']:>13.2e} "
            f"{s['vs_reference']['final_mass_kg']['max'] or 0.0:>9.3f} {s['mean_iterations']:>7.2f} "
            f"{s['mean_solve_ms']:>8.1f} {s['median_solve_ms']:>7.1f} {'yes' if s['passes'] else 'NO':>5}"
        )
    return "\n".join(rows)
