"""Side-by-side comparison of the general (downgrade) method and SJTR, in the paper's Table 3-6
layout; text, Markdown and CSV renderings."""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass

from ..core.config.params import Config
from ..core.planning.baseline import GeneralReplanner
from ..core.planning.inputs import fault_from_case, fault_from_nominal
from ..core.planning.plan import Plan
from ..core.planning.replan import replan
from ..core.scp.problem import FaultState
from ..core.scp.solver import SJTRSolver
from .sampling import sample_faults


@dataclass
class Comparison:
    label: str
    fault: FaultState
    general: Plan
    sjtr: Plan

    @property
    def ratio(self) -> float:
        return self.general.solve_time / self.sjtr.solve_time if self.sjtr.solve_time > 0 else math.inf

    @property
    def same_type(self) -> bool:
        return self.general.orbit_type == self.sjtr.orbit_type


def case_faults(cfg: Config) -> list[tuple[str, FaultState]]:
    """The paper's reference cases, labelled "Case k"."""
    return [(f"Case {k}", fault_from_case(cfg, k)) for k in sorted(cfg.cases)]


def sampled_faults(cfg: Config, n: int, seed: int) -> list[tuple[str, FaultState]]:
    """``n`` random faults on the nominal ascent, labelled "fault k", drawn by
    :func:`.sampling.sample_faults`: a seed gives the same faults here as in the dataset and the
    evaluation."""
    return [
        (f"fault {k + 1}", fault_from_nominal(cfg, float(t), float(e)))
        for k, (t, e) in enumerate(sample_faults(cfg, n, seed))
    ]


def run_comparisons(cfg, labelled_faults) -> list[Comparison]:
    """Both methods on the same faults, in one process, solvers built once."""
    sj = SJTRSolver(cfg)
    gen = GeneralReplanner(cfg)
    out = []
    for label, fault in labelled_faults:
        g = gen.replan(fault)
        s = replan(cfg, fault, solver=sj)
        out.append(Comparison(label, fault, g, s))
    return out


def _orbit_vals(plan: Plan):
    v = plan.verification
    o = v.orbit if v is not None else plan.final_orbit
    if o is None:
        return plan.final_mass, float("nan"), float("nan"), float("nan")
    d = o.as_dict()
    return plan.final_mass, d["delta_h_km"], d["delta_i_deg"], d["delta_raan_deg"]


def case_rows(c: Comparison) -> list[list[str]]:
    """The rows of one case table: a header, one row per quantity; columns Step 1-3 and SJTR."""
    steps = {s["name"]: s for s in c.general.extra["steps"]}
    cols = ["P4", "P3", "P2"]

    def cell(name, key, fmt):
        s = steps.get(name)
        if s is None:
            return "-"
        if s["status"] == "infeasible":
            return "Infeasible"
        return fmt.format(s[key])

    m, dh, di, dw = _orbit_vals(c.sjtr)
    rows = [["", "Step 1 (P4)", "Step 2 (P3)", "Step 3 (P2)", "SJTR"]]
    rows.append(["m_3f (kg)"] + [cell(n, "final_mass_kg", "{:.3f}") for n in cols] + [f"{m:.3f}"])
    rows.append(["dh_f (km)"] + [cell(n, "delta_h_km", "{:.3f}") for n in cols] + [f"{dh:.3f}"])
    rows.append(["di_f (deg)"] + [cell(n, "delta_i_deg", "{:.4f}") for n in cols] + [f"{di:.4f}"])
    rows.append(["dRAAN_f (deg)"] + [cell(n, "delta_raan_deg", "{:.4f}") for n in cols] + [f"{dw:.4f}"])
    rows.append(
        ["iterations"] + [str(steps[n]["iterations"]) if n in steps else "-" for n in cols] + [str(c.sjtr.iterations)]
    )
    rows.append(
        ["step time (s)"]
        + [f"{steps[n]['time_s']:.3f}" if n in steps else "-" for n in cols]
        + [f"{c.sjtr.solve_time:.3f}"]
    )
    rows.append(
        [
            "runtime (s)",
            f"{c.general.solve_time:.3f}" + ("+" if any(s["status"] == "infeasible" for s in steps.values()) else ""),
            "",
            "",
            f"{c.sjtr.solve_time:.3f}",
        ]
    )
    rows.append(["orbit type", c.general.orbit_type, "", "", c.sjtr.orbit_type])
    return rows


def render_text(comps: list[Comparison]) -> str:
    out = []
    for c in comps:
        rows = case_rows(c)
        widths = [max(len(r[i]) for r in rows) for i in range(5)]
        out.append(f"{c.label}: t_fail = {c.fault.t_fail:.2f} s, eta = {c.fault.eta:.4f}")
        for r in rows:
            out.append("  " + "  ".join(x.rjust(w) if i else x.ljust(w) for i, (x, w) in enumerate(zip(r, widths))))
        out.append(f"  runtime ratio general/SJTR: {c.ratio:.2f}; same orbit type: {'yes' if c.same_type else 'NO'}")
        out.append("")
    out.append(summary_line(comps))
    return "\n".join(out)


def summary_line(comps: list[Comparison]) -> str:
    agree = sum(c.same_type for c in comps)
    ratios = sorted(c.ratio for c in comps)
    med = ratios[len(ratios) // 2] if ratios else math.nan
    return (
        f"{len(comps)} fault(s): orbit types agree on {agree}/{len(comps)}; median runtime ratio general/SJTR {med:.2f}"
    )


def render_markdown(comps: list[Comparison]) -> str:
    out = []
    for c in comps:
        rows = case_rows(c)
        out.append(f"### {c.label} (t_fail = {c.fault.t_fail:.2f} s, eta = {c.fault.eta:.4f})\n")
        out.append("| " + " | ".join(rows[0]) + " |")
        out.append("|" + "---|" * 5)
        out += ["| " + " | ".join(r) + " |" for r in rows[1:]]
        out.append(f"\nRuntime ratio general/SJTR: {c.ratio:.2f}; same orbit type: {'yes' if c.same_type else 'no'}.\n")
    out.append(summary_line(comps) + "\n")
    return "\n".join(out)


def render_csv(comps: list[Comparison]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(
        [
            "label",
            "t_fail_s",
            "eta",
            "general_type",
            "general_steps",
            "general_time_s",
            "general_m3f_kg",
            "general_dh_km",
            "general_di_deg",
            "general_draan_deg",
            "sjtr_type",
            "sjtr_time_s",
            "sjtr_iterations",
            "sjtr_m3f_kg",
            "sjtr_dh_km",
            "sjtr_di_deg",
            "sjtr_draan_deg",
            "ratio",
            "same_type",
        ]
    )
    for c in comps:
        g, s = _orbit_vals(c.general), _orbit_vals(c.sjtr)
        steps = ";".join(f"{x['name']}:{x['status']}" for x in c.general.extra["steps"])
        w.writerow(
            [
                c.label,
                c.fault.t_fail,
                c.fault.eta,
                c.general.orbit_type,
                steps,
                c.general.solve_time,
                *g,
                c.sjtr.orbit_type,
                c.sjtr.solve_time,
                c.sjtr.iterations,
                *s,
                c.ratio,
                c.same_type,
            ]
        )
    return buf.getvalue()
