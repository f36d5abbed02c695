"""What signing costs (a benchmark, not a test): microseconds per sign and per verify of each
signed message type (``ros/provenance.py``: HMAC-SHA256 over a canonical encoding), the cost of
refusing an unsigned message (``ros/intake.py``, no HMAC), and the message rate one core allows.

    .venv/bin/python benchmarks/signing_cost.py [--n 2000]

The messages are filled as the graph fills them: a Plan of the nominal ascent's size (three
phases, 80 nodes each), a fault event, a decision, an injection and a vehicle state.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mav_replan_msgs.msg import FaultEvent, FaultInjection, OrbitDecision, Plan, PlanPhase, VehicleState

from mav_replan_ros.ros.intake import Intake
from mav_replan_ros.ros.provenance import authentic, new_key, sign


def plan(nodes: int = 80) -> Plan:
    m = Plan()
    for name in ("ascent", "coast", "orbit"):
        p = PlanPhase()
        p.name, p.t_s = name, [float(k) for k in range(nodes)]
        p.u = [0.5] * (3 * nodes) if name != "coast" else []
        m.phases.append(p)
    return m


def state() -> VehicleState:
    m = VehicleState()
    m.position_m, m.velocity_mps, m.mass_kg, m.phase = [3.4e6, 1.0, 2.0], [1.0, 2.0, 3.0], 2900.0, "ascent"
    return m


def per_call_us(fn, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return 1e6 * (time.perf_counter() - t0) / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000, help="calls timed per figure")
    n = ap.parse_args().n
    key = new_key().encode()
    print(f"{'message':<16}{'sign µs':>10}{'verify µs':>11}{'verifies/s':>12}")
    for kind, make in (
        ("Plan (3x80)", plan),
        ("FaultEvent", FaultEvent),
        ("OrbitDecision", OrbitDecision),
        ("FaultInjection", FaultInjection),
        ("VehicleState", state),
    ):
        m = make()
        s_us = per_call_us(lambda m=m: sign(m, key, "/mav_x"), n)
        v_us = per_call_us(lambda m=m: authentic(m, key), n)
        print(f"{kind:<16}{s_us:>10.1f}{v_us:>11.1f}{1e6 / v_us:>12.0f}")
    intake, junk = Intake(key, ("/mav_fault_detector",)), FaultEvent()
    r_us = per_call_us(lambda: intake.take(junk, 0.0, 0.0), n)
    print(f"unsigned FaultEvent refused by the intake: {r_us:.2f} µs ({1e6 / r_us:.0f} a second)")


if __name__ == "__main__":
    main()
