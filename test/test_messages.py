"""The interfaces in msg_defs/mav_replan_msgs: every field in SI with a name that says its unit,
the enumerations as constants that spell what the core spells, a header on every message of a
state at a time, and the conversions that fill them in SI."""

from __future__ import annotations

import ast
import math
import re
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
INTERFACES = ROOT / "msg_defs" / "mav_replan_msgs"
# unit suffixes outside SI (and unit words in a comment's [brackets]) that no field may carry
NON_SI_SUFFIXES = (
    "_km",
    "_kmps",
    "_kms",
    "_kmph",
    "_deg",
    "_degps",
    "_dps",
    "_mm",
    "_cm",
    "_ms",
    "_us",
    "_min",
    "_hr",
    "_ft",
    "_kft",
    "_lbf",
    "_lb",
    "_kn",
    "_kt",
    "_pct",
    "_percent",
    "_bar",
    "_atm",
    "_g0",
)
NON_SI_UNITS = re.compile(r"\[(km|km/s|deg|deg/s|mm|cm|ms|min|h|ft|lbf|lb|kn|%|bar|atm)\]")
# the messages that describe a state at a time; PlanPhase, a stretch of a plan, is none
STAMPED = ("VehicleState", "FaultEvent", "FaultInjection", "OrbitState", "Plan", "OrbitDecision", "Lockstep")


def interface_files() -> list[Path]:
    return sorted(INTERFACES.glob("msg/*.msg")) + sorted(INTERFACES.glob("action/*.action"))


def fields(path: Path) -> list[tuple[str, str, str]]:
    """(type, name, comment) of each field of ``path``, constants and section separators left out."""
    out = []
    for line in path.read_text().splitlines():
        body, _, comment = line.partition("#")
        parts = body.split()
        if len(parts) < 2 or "=" in body:
            continue
        out.append((parts[0], parts[1], comment))
    return out


def non_si(path: Path) -> list[str]:
    """One line per field of ``path`` whose name or comment gives a unit outside SI."""
    bad = []
    for type_, name, comment in fields(path):
        if name.lower().endswith(NON_SI_SUFFIXES):
            bad.append(f"{path.name}: {type_} {name}: a non-SI unit in the name")
        if NON_SI_UNITS.search(comment):
            bad.append(f"{path.name}: {type_} {name}: a non-SI unit in the comment ({comment.strip()})")
    return bad


def test_no_field_of_any_interface_is_named_or_documented_in_a_non_si_unit():
    files = interface_files()
    built = re.findall(r'"((?:msg|action)/\w+\.(?:msg|action))"', (INTERFACES / "CMakeLists.txt").read_text())
    assert sorted(str(p.relative_to(INTERFACES)) for p in files) == sorted(built)  # every interface the package builds
    assert [b for p in files for b in non_si(p)] == []


def test_the_scan_catches_a_field_in_km_or_deg(tmp_path):
    f = tmp_path / "X.msg"
    f.write_text('string A="a"\nfloat64 altitude_km  # [km]\nfloat64 inclination  # [deg]\nfloat64 altitude_m  # [m]\n')
    assert [b.split(":")[1].strip() for b in non_si(f)] == [
        "float64 altitude_km",
        "float64 altitude_km",
        "float64 inclination",
    ]


@pytest.fixture(scope="module")
def msgs():
    return pytest.importorskip("mav_replan_msgs.msg")


@pytest.mark.parametrize("name", STAMPED)
def test_every_message_of_a_state_at_a_time_has_a_header_first(msgs, name):
    types = getattr(msgs, name).get_fields_and_field_types()
    assert next(iter(types.items())) == ("header", "std_msgs/Header")


def test_the_orbit_type_constants_are_the_core_decision_rules_types(msgs, cfg):
    from mav_replan_ros.core.model.orbit import ORBIT_TYPE_NAMES, ORBIT_TYPES, classify
    from mav_replan_ros.ros import conversions as cv

    for kind in (msgs.OrbitDecision, msgs.Plan):
        assert (kind.ORBIT_ORIGINAL, kind.ORBIT_RESCUE_I, kind.ORBIT_RESCUE_II, kind.ORBIT_FAILURE) == ORBIT_TYPES
    assert cv.ORBIT_TYPES == ORBIT_TYPES == tuple(ORBIT_TYPE_NAMES) == tuple(cv.ORBIT_TYPE_COLOURS)
    d = msgs.OrbitDecision
    mid_km = (cfg.mission.target.radius - cfg.mars.radius + cfg.mission.safe_altitude) / 2e3
    assert classify(cfg, circular(cfg)) == d.ORBIT_ORIGINAL
    assert classify(cfg, circular(cfg, d_inclination=0.01)) == d.ORBIT_RESCUE_I
    assert classify(cfg, circular(cfg, altitude_km=mid_km)) == d.ORBIT_RESCUE_II
    assert classify(cfg, None) == d.ORBIT_FAILURE


def test_the_phase_constants_are_the_core_flight_phases(msgs):
    from mav_replan_ros.core.model.phases import FLIGHT_PHASES
    from mav_replan_ros.ros import conversions as cv

    p, v = msgs.PlanPhase, msgs.VehicleState
    assert (p.PHASE_ASCENT, p.PHASE_COAST, p.PHASE_ORBIT) == cv.REPLAN_PHASES == FLIGHT_PHASES
    assert (v.PHASE_ASCENT, v.PHASE_COAST, v.PHASE_ORBIT) == FLIGHT_PHASES
    assert {v.PHASE_DONE, v.PHASE_IMPACT} | set(FLIGHT_PHASES) == set(cv.VEHICLE_PHASES) == simulation_phases()


def test_the_fault_profile_constants_are_the_core_fault_kinds(msgs):
    from mav_replan_ros.core.flight.faults import KINDS
    from mav_replan_ros.ros import conversions as cv

    f = msgs.FaultInjection
    assert (f.PROFILE_STEP, f.PROFILE_PROGRESSIVE, f.PROFILE_DOUBLE) == cv.FAULT_PROFILES == KINDS
    m = f(profile=f.PROFILE_DOUBLE, stage=1, eta=0.5, at_time_s=10.0, t_second_s=12.0, eta_second=0.3)
    assert cv.profile_from_injection(m, 0.0).kind == "double"
    assert cv.profile_from_injection(f(eta=0.5, at_time_s=10.0), 0.0).kind == "step"  # empty: PROFILE_STEP


def test_an_orbit_state_is_stamped_in_the_inertial_frame_and_in_si(msgs, cfg):
    from mav_replan_ros.ros import conversions as cv

    o = circular(cfg, altitude_km=302.0, d_inclination=0.01, d_raan=-0.1)
    x = np.concatenate([*circular_rv(cfg, 302.0, 0.01, -0.1), [300.0]])
    m = cv.orbit_msg(512.25, x, o)
    assert cv.time_s(m.header.stamp) == 512.25 and m.header.frame_id == cv.INERTIAL_FRAME == "mci"
    assert m.altitude_m == pytest.approx(302e3) and m.delta_h_m == pytest.approx(2e3, abs=1e-6)
    assert m.delta_i_rad == pytest.approx(0.01) and m.delta_raan_rad == pytest.approx(-0.1)
    assert m.inclination_rad == pytest.approx(cfg.mission.target.inclination + 0.01) and 0.0 <= m.raan_rad < 2 * math.pi


def test_a_plan_message_stamps_its_terminal_states_with_the_plan_end_and_decides_in_metres(msgs, cfg):
    from mav_replan_ros.core.planning.nominal_file import launch_state, load_nominal_phases
    from mav_replan_ros.core.planning.plan import Plan, Verification
    from mav_replan_ros.ros import conversions as cv

    o = circular(cfg, altitude_km=290.0)
    x = np.concatenate([*circular_rv(cfg, 290.0), [300.0]])
    phases = load_nominal_phases(cfg.mars.g0)
    plan = Plan("sjtr", "C", True, True, 5, 0.1, launch_state(cfg), phases, x, o, None, "converged", cfg.mars.g0)
    m = cv.plan_msg(plan, 1, 3.0)
    assert (
        cv.time_s(m.predicted.header.stamp) == pytest.approx(phases[-1].tf, abs=1e-9)
        and m.predicted.header.frame_id == "mci"
    )
    assert m.predicted.altitude_m == pytest.approx(290e3) and m.verification.header.frame_id == ""  # no verification
    plan.verification = Verification(x, o, 0.0, 0.0, 0.0, 0.0, True, 0.0)
    assert cv.plan_msg(plan, 1, 3.0).verification.header.frame_id == "mci"
    assert cv.decision_msg("C", 1, 3.0, "why", plan).target_altitude_m == pytest.approx(290e3)
    assert cv.decision_msg("A", 0, 0.0, "nominal", target_altitude_m=300e3).target_altitude_m == 300e3


def circular_rv(cfg, altitude_km: float | None = None, d_inclination: float = 0.0, d_raan: float = 0.0):
    """Position and velocity [m, m/s] on a circular orbit: the target's, or at ``altitude_km``,
    its inclination and RAAN off the target's by the given angles [rad]."""
    tgt = cfg.mission.target
    a = tgt.radius if altitude_km is None else cfg.mars.radius + altitude_km * 1e3
    i, raan = tgt.inclination + d_inclination, tgt.raan + d_raan
    r_hat = np.array([math.cos(raan), math.sin(raan), 0.0])
    h_hat = np.array([math.sin(i) * math.sin(raan), -math.sin(i) * math.cos(raan), math.cos(i)])
    return a * r_hat, math.sqrt(cfg.mars.mu / a) * np.cross(h_hat, r_hat)


def circular(cfg, altitude_km: float | None = None, d_inclination: float = 0.0, d_raan: float = 0.0):
    """The core's orbit of :func:`circular_rv`'s state."""
    from mav_replan_ros.core.model.orbit import orbit_state

    return orbit_state(cfg, *circular_rv(cfg, altitude_km, d_inclination, d_raan))


def simulation_phases() -> set[str]:
    """Every phase core/flight/simulation.py gives its vehicle (each string assigned to a ``phase``)."""
    tree = ast.parse((ROOT / "mav_replan_ros" / "core" / "flight" / "simulation.py").read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign | ast.AnnAssign) and node.value is not None:
            for target in node.targets if isinstance(node, ast.Assign) else [node.target]:
                pairs = (
                    zip(target.elts, node.value.elts)
                    if isinstance(target, ast.Tuple) and isinstance(node.value, ast.Tuple)
                    else [(target, node.value)]
                )
                out |= {v.value for t, v in pairs if _names_phase(t) and isinstance(v, ast.Constant)}
    return out


def _names_phase(target) -> bool:
    return (isinstance(target, ast.Attribute) and target.attr == "phase") or (
        isinstance(target, ast.Name) and target.id == "phase"
    )
