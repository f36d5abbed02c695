"""What one launch saw: the run record the monitor fills, and its text summary."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from ...core.planning.stretched_plan import STRETCHED
from .scenario import GraphScenario


@dataclass
class RunResult:
    scenario: GraphScenario
    mcap: Path | None
    fault_events: list = field(default_factory=list)  # every declaration of the run's detector, in order
    refused_fault_events: list = field(default_factory=list)  # fault events not signed with the run's key (outsiders')
    fault_repeats: int = 0  # the detector's repeats of a declaration already kept
    refused_decisions: list = field(
        default_factory=list
    )  # decisions not the run's replanner's, signed with its key (outsiders')
    plans: list = field(default_factory=list)
    decisions: list = field(
        default_factory=list
    )  # every published decision, in order (the first: the nominal ascent's)
    achieved: dict | None = (
        None  # the achieved orbit's OrbitState as a dict: its fields, SI (altitude_m, delta_i_rad, ...)
    )
    reached: bool | None = None  # the achieved orbit reached the last decision's type (None: no orbit)
    final_phase: str = ""
    wall_s: float = 0.0
    fault_wall: float | None = None
    plan_walls: list = field(default_factory=list)
    diagnostics: list = field(default_factory=list)
    flown: list = field(default_factory=list)  # (t_s, thrust_direction) of every vehicle state seen
    plan_phases: dict = field(default_factory=dict)  # plan_id -> the plan's phases (core BurnPhase)
    plan_received_sim_s: list = field(default_factory=list)  # sim time of the latest state when each plan came
    exit_codes: dict = field(default_factory=dict)  # node name -> exit status (multi-process runs)
    node_failures: list = field(
        default_factory=list
    )  # "node X exited early with status N", a node that missed its state
    namespace: str = "/"  # the graph's namespace
    layout: Path | None = None  # the Foxglove layout written for a namespaced recording

    @property
    def fault_event(self) -> dict | None:
        """The first declaration."""
        return self.fault_events[0] if self.fault_events else None

    @property
    def decision(self) -> dict | None:
        """The decision in force: the last one published."""
        return self.decisions[-1] if self.decisions else None

    def first_fault_plan(self) -> int | None:
        """Index in ``plans`` of the first plan solved with a fault estimate (a thrust fraction below 1;
        the plan in force stretched to the estimate is not solved)."""
        return next(
            (k for k, p in enumerate(self.plans) if (p["eta"] < 1.0 or p["eta2"] < 1.0) and p["status"] != STRETCHED),
            None,
        )

    @property
    def ok(self) -> bool:
        """No node failed, the flight ended and the vehicle reached the decided orbit."""
        return not self.node_failures and self.achieved is not None and bool(self.reached)


def _fault_text(sc: GraphScenario) -> str:
    f = sc.fault
    if f is None:
        return "no fault injected"
    what = f"thrust drop to eta {f.eta:.4f} injected at {f.t_fail_s:.2f} s"
    if f.profile == "progressive":
        what = f"thrust decay to eta {f.eta:.4f} over {f.duration_s:g} s injected at {f.t_fail_s:.2f} s"
    elif f.profile == "double":
        what += f", then to {f.eta_second:.4f} at {f.t_second_s:.2f} s"
    return what + (" (stage 2)" if f.stage == 2 else "")


def _pacing(sc) -> str:
    """How the flight was paced: lockstep or the real-time factor, and the compute scale."""
    k = f", compute scale {sc.compute_scale:g}" if sc.compute_scale > 0.0 else ""
    return ("lockstep" + (k or ", compute scale 1")) if sc.lockstep else f"rtf {sc.real_time_factor:g}{k}"


def summary(r: RunResult) -> str:
    sc = r.scenario
    lines = [
        (
            f"scenario {sc.name}: {_fault_text(sc)}; dispersions {sc.dispersions}, seed {sc.seed} ({_pacing(sc)}, "
            f"{r.wall_s:.1f} s wall)"
        )
    ]
    for k, f in enumerate(r.fault_events):
        if k == 0:
            lat = f["detection_time_s"] - sc.t_fail_s if sc.t_fail_s is not None else float("nan")
            lines.append(
                f"detected:  at {f['detection_time_s']:.2f} s (latency {lat:.3f} s sim), stage {f['stage']}, onset "
                f"estimate {f['estimated_fault_time_s']:.2f} s, "
                f"eta estimate {f['estimated_eta']:.4f} (error {f['estimated_eta'] - sc.eta:+.5f})"
            )
        else:
            lines.append(
                f"again:     at {f['detection_time_s']:.2f} s, stage {f['stage']}, eta estimate "
                f"{f['estimated_eta']:.4f} (declaration {f['sequence']})"
            )
    if not r.fault_events:
        lines.append("detected:  no fault event")
    if r.refused_fault_events:
        lines.append(f"outsider:  {len(r.refused_fault_events)} fault events not signed with the run's key (refused)")
    if r.refused_decisions:
        lines.append(
            f"outsider:  {len(r.refused_decisions)} decisions not the run's replanner's (refused, not judged against)"
        )
    for p, w in zip(r.plans, r.plan_walls):
        wl = f", {w - r.fault_wall:.3f} s wall after the fault event" if r.fault_wall and w >= r.fault_wall else ""
        if p["status"] == STRETCHED:
            lines.append(
                f"plan {p['plan_id']}:    the plan in force stretched to eta {p['eta']:.4f}, eta2 {p['eta2']:.4f} "
                f"from {p['initial_time_s']:.2f} s (not solved: flown until the replan answers{wl})"
            )
            continue
        lines.append(
            f"plan {p['plan_id']}:    {p['orbit_type']} from the {p['initial_phase']} ({p['status']}, "
            f"{p['iterations']} iterations, solve {p['solve_time_s']:.3f} s{wl}), "
            f"starts at {p['initial_time_s']:.2f} s, predicted altitude {p['predicted']['altitude_m'] / 1e3:.3f} km"
        )
    for d in r.decisions:
        t = d["header"]["stamp"]["sec"] + d["header"]["stamp"]["nanosec"] * 1e-9
        lines.append(
            f"decision:  {d['orbit_type']} - {d['description']} (at {t:.2f} s, plan {d['plan_id']}: {d['reason']})"
        )
    a = r.achieved
    if a:
        lines.append(f"achieved:  {r.final_phase}: {_orbit_text(a)}")
        if r.decision is not None:
            lines.append(f"reached:   {'yes' if r.reached else 'NO'}: the decided orbit {r.decision['orbit_type']}")
    else:
        lines.append(f"achieved:  no orbit: {_no_orbit(r)}")
    lines += [f"FAILED:    {f}" for f in r.node_failures]
    if r.mcap:
        lines.append(f"recording: {r.mcap}" + (f" (topics under {r.namespace})" if r.namespace != "/" else ""))
    if r.layout:
        lines.append(f"layout:    {r.layout}")
    return "\n".join(lines)


def _orbit_text(a: dict) -> str:
    """An achieved orbit (the OrbitState message's fields, SI) for reading: km and deg."""
    return (
        f"altitude {a['altitude_m'] / 1e3:.3f} km, e {a['eccentricity']:.5f}, di {math.degrees(a['delta_i_rad']):+.4f} "
        f"deg, dRAAN {math.degrees(a['delta_raan_rad']):+.4f} deg, mass {a['mass_kg']:.2f} kg"
    )


def _no_orbit(r: RunResult) -> str:
    """Why the run has no achieved orbit."""
    if r.node_failures:
        return "the flight was cut short: " + "; ".join(r.node_failures)
    if r.scenario.stop_after_decision:
        return "a short scenario (it ends once the fault's plan has been flown 3 s)"
    return f"the flight did not end within the wall-time limit ({r.scenario.max_wall_s:g} s)"


def verdict(r: RunResult) -> str:
    """The run's outcome in one line (``mav-replan launch`` prints it last): ok, or what failed."""
    if r.node_failures:
        return f"result:    FAILED: {'; '.join(r.node_failures)}"
    if r.achieved is None:
        return f"result:    FAILED: no orbit: {_no_orbit(r)}"
    if r.decision is None:
        return "result:    FAILED: no decision was received, so the orbit reached is unknown"
    if not r.reached:
        return (
            f"result:    FAILED: the decided orbit {r.decision['orbit_type']} was not reached "
            f"({r.final_phase or 'no final phase'})"
        )
    return f"result:    ok: the decided orbit {r.decision['orbit_type']} was reached"
