#!/usr/bin/env python3
"""Fly a thrust-drop fault to orbit with a simulator of your own, asking the replanner for plans
through the Replan action (``mav_replan_msgs/action/Replan`` on ``/mav/replan``).

Run from the repository root::

    .venv/bin/python examples/external_sim_client.py [--case 1..4] [--replan-every S]

It starts the replanner node it needs (``python -m mav_replan_ros.ros.nodes.replanner --ros-args
-p autostart:=true``: a managed node that configures and activates itself), on
``ROS_DOMAIN_ID`` if set, else a domain of its own), then flies the vehicle from the paper case's
fault state (default: case 2, t_fail 36.78 s, eta 0.2412) with its own minimal simulator: point-mass
RK4 in the Mars-centred inertial frame, central gravity, the plan's thrust, and drag in an exponential atmosphere
rotating with Mars whose density is ``--density-scale`` times the planner's (default 1.3: a dusty
day the planner does not know of; the replans absorb it). The simulator pauses while a replan is solved, as a
hardware-in-the-loop rig would. It asks for a replan at the fault and then every ``--replan-every`` seconds of
flight (warm-started from the previous plan), stops asking 20 s before the planned burn end,
and ends stage 2 on the plan's energy cut-off. It prints each answer and the orbit reached.

Exit status: 0 when every replan came back verified and the decided orbit was reached (A, B:
|dh| <= 1 km, e <= 1e-3; C: e <= 1e-3, perigee >= 250 km); 1 otherwise; 2 when no replanner answered.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys

import numpy as np
import rclpy
from mav_replan_msgs.action import Replan
from mav_replan_msgs.msg import VehicleState
from rclpy.action import ActionClient
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from mav_replan_ros.core.config.params import load_config
from mav_replan_ros.ros.provenance import key_file, new_key

DT_S = 0.1  # the simulator's step in the burns [s]
FINAL_HOLD_S = 20.0  # no replan this close to the planned burn end [s]


class Vehicle:
    """The example's own simulator: x = [r (m), v (m/s), m (kg)] at time t [s], flying one plan
    message's phases (its thrust, Isp, directions by linear interpolation, stage drop)."""

    def __init__(self, t, r, v, m, cfg, density_scale):
        self.t, self.x = float(t), np.concatenate([r, v, [m]]).astype(float)
        mars = cfg.mars
        self.mu, self.g0, self.radius, self.omega = mars.mu, mars.g0, mars.radius, np.array([0.0, 0.0, mars.omega])
        self.rho0, self.h_scale, self.cd_area = density_scale * mars.rho0, mars.scale_height, mars.cd * mars.area
        self.plan = None
        self.dropped = False  # stage 1's dry mass gone

    def phase_at(self, t):
        """The plan's phase flown at time t (None past the plan's end)."""
        for p in self.plan.phases:
            if t < p.t_s[-1] or p.name == "orbit":
                return p if t <= p.t_s[-1] else None
        return None

    def rhs(self, t, x, p):
        r, v, m = x[:3], x[3:6], x[6]
        a = -self.mu * r / np.linalg.norm(r) ** 3
        v_air = v - np.cross(self.omega, r)  # relative to the rotating atmosphere
        rho = self.rho0 * np.exp(-(np.linalg.norm(r) - self.radius) / self.h_scale)
        a = a - 0.5 * rho * self.cd_area / m * np.linalg.norm(v_air) * v_air
        dm = 0.0
        if p is not None and p.name != "coast" and p.thrust_n > 0:
            u = np.asarray(p.u).reshape(-1, 3)
            d = np.array([np.interp(t, p.t_s, u[:, k]) for k in range(3)])
            a = a + p.thrust_n / m * d / np.linalg.norm(d)
            dm = -p.thrust_n / (p.isp_s * self.g0)
        return np.concatenate([v, a, [dm]])

    def energy(self):
        return 0.5 * self.x[3:6] @ self.x[3:6] - self.mu / np.linalg.norm(self.x[:3])

    def fly(self, until_s, cutoff):
        """Fly the plan to ``until_s``; True when stage 2 was cut off (or the plan ended)."""
        while self.t < until_s - 1e-9:
            p = self.phase_at(self.t)
            if p is None or (p.name == "orbit" and np.isfinite(cutoff) and self.energy() >= cutoff):
                return True
            if p.name == "orbit" and not self.dropped:
                self.x[6] -= p.drop_mass_kg
                self.dropped = True
            h = min(DT_S if p.name != "coast" else 1.0, until_s - self.t, max(p.t_s[-1] - self.t, 1e-3))
            t, x = self.t, self.x
            k1 = self.rhs(t, x, p)
            k2 = self.rhs(t + h / 2, x + h / 2 * k1, p)
            k3 = self.rhs(t + h / 2, x + h / 2 * k2, p)
            k4 = self.rhs(t + h, x + h * k3, p)
            self.x, self.t = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4), t + h
        return False

    def phase(self):
        p = self.phase_at(self.t)
        return VehicleState.PHASE_ORBIT if p is None else p.name


def goal(veh: Vehicle, t_fail, eta, warm_start) -> Replan.Goal:
    g = Replan.Goal()
    s = g.state
    s.t_s, s.phase = veh.t, veh.phase() if veh.plan is not None else VehicleState.PHASE_ASCENT
    s.header.stamp.sec, s.header.stamp.nanosec = int(veh.t), int((veh.t % 1) * 1e9)
    s.position_m, s.velocity_mps, s.mass_kg = veh.x[:3].tolist(), veh.x[3:6].tolist(), float(veh.x[6])
    g.t_fail_s, g.eta, g.eta2, g.warm_start = t_fail, eta, 1.0, warm_start
    return g


def orbit(x, mu, radius):
    r, v = x[:3], x[3:6]
    h = np.cross(r, v)
    e = np.cross(v, h) / mu - r / np.linalg.norm(r)
    a = -mu / (2 * (0.5 * v @ v - mu / np.linalg.norm(r)))
    return (np.linalg.norm(r) - radius) / 1e3, float(np.linalg.norm(e)), (a * (1 - np.linalg.norm(e)) - radius) / 1e3


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--case", type=int, default=2, choices=(1, 2, 3, 4), help="the paper case's fault state (default 2)"
    )
    ap.add_argument(
        "--density-scale",
        type=float,
        default=1.3,
        metavar="K",
        help="this simulator's air density / the planner's (default 1.3)",
    )
    ap.add_argument(
        "--replan-every", type=float, default=60.0, metavar="S", help="seconds of flight between replans (default 60)"
    )
    args = ap.parse_args()
    cfg = load_config(None)
    case = cfg.cases[args.case]
    domain = int(os.environ.get("ROS_DOMAIN_ID") or 150 + os.getpid() % 50)  # the caller's, else one of its own
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    with key_file(new_key()) as path:  # the replanner signs its plans with a key only it reads
        server = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "mav_replan_ros.ros.nodes.replanner",
                "--ros-args",
                "-p",
                "autostart:=true",
                "-p",
                f"key_file:={path}",
            ],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        return _serve(cfg, case, args, server, domain)


def _serve(cfg, case, args, server, domain: int) -> int:
    """Fly the case against the replanner process ``server`` on ``domain``, then end it."""
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("external_sim_client", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    client = ActionClient(node, Replan, "mav/replan")
    try:
        if not client.wait_for_server(timeout_sec=60.0):
            print("external_sim_client: error: no replanner answered on /mav/replan in 60 s", file=sys.stderr)
            return 2
        return fly(cfg, case, args.replan_every, args.density_scale, client, ex)
    finally:
        client.destroy()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        server.terminate()
        server.wait(timeout=20)


def ask(client, ex, g):
    """One replan: the result, or None when no answer came in 30 s."""
    sent = client.send_goal_async(g)
    ex.spin_until_future_complete(sent, timeout_sec=30.0)
    if not sent.done() or not sent.result().accepted:
        return None
    done = sent.result().get_result_async()
    ex.spin_until_future_complete(done, timeout_sec=30.0)
    return done.result().result if done.done() else None


def fly(cfg, case, every_s, density_scale, client, ex) -> int:
    veh = Vehicle(case.t_fail, case.r, case.v, case.m, cfg, density_scale)
    print(f"fault: t_fail {case.t_fail} s, eta {case.eta} (paper case {case.number}); flying from it")
    decided, cutoff, failures = "?", float("nan"), 0
    while True:
        res = ask(client, ex, goal(veh, case.t_fail, case.eta, "previous" if veh.plan is not None else ""))
        if res is None or not res.success:
            failures += 1
            print(f"  t {veh.t:7.2f} s: replan failed: {res.status + ': ' + res.reason if res else 'no answer'}")
            if veh.plan is None:
                return 1
        else:
            veh.plan, decided, cutoff = res.plan, res.decision.orbit_type, res.plan.cutoff_energy_j_kg
            print(
                f"  t {veh.t:7.2f} s ({res.plan.initial_phase}): {decided}, {res.plan.iterations} iterations, "
                f"{1e3 * res.latency_s:.0f} ms, burn end {veh.plan.phases[-1].t_s[-1]:.1f} s; {res.reason}"
            )
        burn_end = veh.plan.phases[-1].t_s[-1]
        next_t = veh.t + every_s
        if next_t > burn_end - FINAL_HOLD_S:
            veh.fly(np.inf, cutoff)
            break
        if veh.fly(next_t, cutoff):
            break
    h_km, e, hp_km = orbit(veh.x, cfg.mars.mu, cfg.mars.radius)
    target_km = (cfg.mission.target.radius - cfg.mars.radius) / 1e3
    ok = e <= 1e-3 and (abs(h_km - target_km) <= 1.0 if decided in ("A", "B") else decided == "C" and hp_km >= 250.0)
    print(
        f"cut-off at t {veh.t:.2f} s: altitude {h_km:.2f} km, e {e:.5f}, perigee {hp_km:.1f} km, mass {veh.x[6]:.2f} "
        f"kg; decided {decided}: {'reached' if ok else 'NOT reached'}; {failures} failed replans"
    )
    return 0 if ok and failures == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
