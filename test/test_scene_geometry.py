"""The flight view's geometry, without ROS: the target and osculating rings, a plan sampled by
flying it, the decimated track; and the path and scene messages built from them (ROS messages)."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from mav_replan_ros.core.model.dynamics import Model
from mav_replan_ros.core.planning.burn_phase import BurnPhase
from mav_replan_ros.core.planning.nominal_file import launch_state, load_nominal_phases
from mav_replan_ros.core.planning.reintegration import flight_bounds, fly
from mav_replan_ros.core.planning.scene_geometry import Track, circular_ring, conic_ring, decimate, sample_flight


def test_target_ring_is_the_target_orbit(cfg):
    tgt = cfg.mission.target
    ring = circular_ring(tgt.radius, tgt.inclination, tgt.raan, 181)
    assert ring.shape == (181, 3)
    assert np.allclose(np.linalg.norm(ring, axis=1), tgt.radius)
    assert np.max(np.abs(ring @ tgt.normal)) < 1e-6 * tgt.radius  # in the target plane
    assert np.allclose(ring[0], ring[-1])  # closed
    assert abs(ring[0][2]) < 1e-6 and ring[1][2] > 0  # from the ascending node, going north
    assert math.isclose(math.atan2(ring[0][1], ring[0][0]) % (2 * math.pi), tgt.raan, abs_tol=1e-12)


def test_conic_ring_is_the_osculating_orbit(cfg):
    mu, a = cfg.mars.mu, cfg.mission.target.radius
    r = np.array([a, 0.0, 0.0])
    circ = conic_ring(mu, r, np.array([0.0, math.sqrt(mu / a), 0.0]))
    assert circ is not None and np.allclose(np.linalg.norm(circ, axis=1), a, rtol=1e-12)
    v = 1.05 * math.sqrt(mu / a)  # at perigee, faster than circular
    ell = conic_ring(mu, r, np.array([0.0, 0.0, v]), 721)
    e = a * v * v / mu - 1.0
    radii = np.linalg.norm(ell, axis=1)
    assert math.isclose(radii.min(), a, rel_tol=1e-9) and math.isclose(radii.max(), a * (1 + e) / (1 - e), rel_tol=1e-4)
    assert np.max(np.abs(ell[:, 1])) < 1e-6 * a  # the plane of r and v: x-z
    assert conic_ring(mu, r, np.array([0.0, 1.5 * math.sqrt(mu / a), 0.0])) is None  # escape: no ring
    assert conic_ring(mu, r, np.array([100.0, 0.0, 0.0])) is None  # radial: no plane


def test_a_plan_is_sampled_by_flying_it(cfg):
    """The nominal ascent, flown by the sampler, ends where the verification's flight ends."""
    model = Model.from_mars(cfg.mars)
    phases = load_nominal_phases(cfg.mars.g0)
    fs = launch_state(cfg)
    x0 = np.concatenate([fs.r, fs.v, [fs.m]])
    t0 = time.perf_counter()
    s = sample_flight(model, x0, phases, 200)
    took = time.perf_counter() - t0
    ref = fly(model, x0, phases, rtol=1e-9, method="RK45", **flight_bounds(cfg))[-1]
    assert s.complete and 190 <= len(s.t) <= 215
    assert np.all(np.diff(s.t) >= 0) and s.t[0] == phases[0].t0 and s.t[-1] == phases[-1].tf
    assert np.linalg.norm(s.x[-1, :3] - ref[:3]) < 100.0 and np.linalg.norm(s.x[-1, 3:6] - ref[3:6]) < 0.1
    assert np.all(np.linalg.norm(s.x[:, :3], axis=1) >= cfg.mars.radius - 1.0)
    assert took < 2.0, took  # cheap: a few tens of steps (measured 0.04 s on the loaded 2-core machine)


def test_a_plan_into_the_ground_stops_at_the_surface(cfg):
    model = Model.from_mars(cfg.mars)
    r = np.array([cfg.mars.radius + 5e3, 0.0, 0.0])
    s = sample_flight(model, np.concatenate([r, [-500.0, 0.0, 0.0], [200.0]]), [BurnPhase.coast(0.0, 100.0)], 50)
    assert not s.complete and np.linalg.norm(s.x[-1, :3]) < cfg.mars.radius and s.t[-1] < 100.0


def test_track_is_decimated_thinned_and_interpolated():
    tr = Track(period_s=1.0, max_points=10)
    kept = [tr.add(0.1 * k, np.array([0.1 * k, 0.0, 0.0]), "ascent") for k in range(40)]
    assert sum(kept) == 4 and tr.t == pytest.approx([0.0, 1.0, 2.0, 3.0])
    assert tr.add(3.05, np.array([3.05, 0, 0]), "coast")  # a phase change is always kept
    assert not tr.add(2.0, np.zeros(3), "coast")  # not after the last: ignored
    for k in range(4, 40):
        tr.add(float(k), np.array([float(k), 0.0, 0.0]), "coast")
    assert len(tr.t) <= 10 and tr.t[0] == 0.0 and tr.t[-1] == 39.0
    assert tr.position_at(12.5)[0] == pytest.approx(12.5)
    assert Track().position_at(1.0) is None
    assert len(decimate(np.arange(1000), 200)) <= 200 and decimate(np.arange(5), 200).tolist() == [0, 1, 2, 3, 4]


def test_path_and_scene_messages(cfg):
    pytest.importorskip("visualization_msgs")
    from visualization_msgs.msg import Marker

    from mav_replan_ros.ros import conversions as cv

    pts = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    p = cv.path_msg([10.0, 11.5], pts, 12.0)
    assert p.header.frame_id == "mci" and len(p.poses) == 2 and p.poses[1].header.stamp.sec == 11
    assert (p.poses[1].pose.position.x, p.poses[1].pose.orientation.w) == (4.0, 1.0)
    tgt = cfg.mission.target
    ring = circular_ring(tgt.radius, tgt.inclination, tgt.raan, 31)
    m = cv.scene_msg(cfg.mars.radius, ring, 5.0)
    by_ns = {k.ns: k for k in m.markers}
    assert by_ns["mars"].type == Marker.SPHERE and by_ns["mars"].scale.x == 2 * cfg.mars.radius
    assert by_ns["target_orbit"].type == Marker.LINE_STRIP and len(by_ns["target_orbit"].points) == 31
    assert all(by_ns[ns].action == Marker.DELETE for ns in ("decided_orbit", "fault"))  # none yet: none stale
    m = cv.scene_msg(cfg.mars.radius, ring, 5.0, ring * 0.98, "C", ring[3], "fault: t 36.8 s")
    by_ns = {k.ns: k for k in m.markers}
    assert by_ns["decided_orbit"].action == Marker.ADD and by_ns["decided_orbit_label"].text == "decided: C"
    assert by_ns["decided_orbit"].color.r == 1.0 and by_ns["fault"].pose.position.x == pytest.approx(ring[3][0])
    assert all(k.header.frame_id == "mci" for k in m.markers)
