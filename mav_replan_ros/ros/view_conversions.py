"""The vehicle's frames and the 3D view as messages: tf and odometry of the vehicle
(ros/nodes/simulator.py), and paths and markers in the MCI frame, metres (ros/nodes/scene.py)."""

from __future__ import annotations

import numpy as np

from ..core.model.orbit import ORBIT_TYPE_COLOURS
from .state_conversions import BODY_FRAME, INERTIAL_FRAME, sim_time

# --- frames: tf and odometry of the vehicle (ros/nodes/simulator.py) -------------------------


def _set_pose(pose, r_m, q) -> None:
    pose.position.x, pose.position.y, pose.position.z = (float(c) for c in r_m)
    pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = q


def tf_msg(t_s: float, r_m, body_axes_mci, child: str = BODY_FRAME, parent: str = INERTIAL_FRAME):
    """tf2_msgs/TFMessage of one transform ``parent`` -> ``child`` at sim time ``t_s``: the body's
    origin at ``r_m`` [3] (m) and its axes ``body_axes_mci`` [3, 3] (columns, in ``parent``)."""
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage

    from ..core.model.attitude import quaternion

    ts = TransformStamped()
    ts.header.stamp = sim_time(t_s)
    ts.header.frame_id, ts.child_frame_id = parent, child
    tr = ts.transform
    tr.translation.x, tr.translation.y, tr.translation.z = (float(c) for c in r_m)
    tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w = quaternion(body_axes_mci)
    return TFMessage(transforms=[ts])


def odometry_msg(t_s: float, r_m, v_mps, body_axes_mci, child: str = BODY_FRAME, parent: str = INERTIAL_FRAME):
    """nav_msgs/Odometry of the vehicle at sim time ``t_s``: the pose (``r_m`` [3] m, the body axes
    [3, 3]) in ``parent``; the twist, as REP 105 has it, in the body frame ``child`` (the velocity
    ``v_mps`` [3] m/s rotated into body axes; no angular rate is modelled: its covariance is -1)."""
    from nav_msgs.msg import Odometry

    from ..core.model.attitude import quaternion

    R = np.asarray(body_axes_mci, float)
    m = Odometry()
    m.header.stamp = sim_time(t_s)
    m.header.frame_id, m.child_frame_id = parent, child
    _set_pose(m.pose.pose, r_m, quaternion(R))
    vb = R.T @ np.asarray(v_mps, float)
    m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.linear.z = (float(c) for c in vb)
    cov = [0.0] * 36
    cov[21] = -1.0  # angular velocity unknown
    m.twist.covariance = cov
    return m


# --- the 3D view (ros/nodes/scene.py): paths and markers in the MCI frame, metres -------------

VIEW_FRAME = INERTIAL_FRAME


def path_msg(t_s, r_m, stamp_s: float, frame_id: str = VIEW_FRAME):
    """nav_msgs/Path through the positions ``r_m`` [n, 3] (m), each pose stamped with its time
    ``t_s`` [n] (sim s), orientation identity."""
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path

    m = Path()
    m.header.stamp = sim_time(stamp_s)
    m.header.frame_id = frame_id
    for t, r in zip(np.asarray(t_s, float), np.asarray(r_m, float)):
        p = PoseStamped()
        p.header.stamp = sim_time(float(t))
        p.header.frame_id = frame_id
        p.pose.position.x, p.pose.position.y, p.pose.position.z = (float(c) for c in r)
        p.pose.orientation.w = 1.0
        m.poses.append(p)
    return m


def _marker(ns: str, kind: int, stamp_s: float, rgba, frame_id: str = VIEW_FRAME):
    from visualization_msgs.msg import Marker

    k = Marker()
    k.header.stamp = sim_time(stamp_s)
    k.header.frame_id = frame_id
    k.ns, k.id, k.type, k.action = ns, 0, kind, Marker.ADD
    k.pose.orientation.w = 1.0
    k.color.r, k.color.g, k.color.b, k.color.a = (float(c) for c in rgba)
    return k


def _points(k, pts) -> None:
    from geometry_msgs.msg import Point

    k.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in np.asarray(pts, float)]


def _deleted(ns: str, stamp_s: float, frame_id: str = VIEW_FRAME):
    from visualization_msgs.msg import Marker

    k = _marker(ns, Marker.SPHERE, stamp_s, (0, 0, 0, 0), frame_id)
    k.action = Marker.DELETE
    return k


def scene_msg(
    mars_radius_m: float,
    target_ring,
    stamp_s: float,
    decided_ring=None,
    orbit_type: str = "",
    fault_point=None,
    fault_label: str = "",
    line_width_m: float = 15e3,
    frame_id: str = VIEW_FRAME,
):
    """visualization_msgs/MarkerArray of the view: Mars (a sphere of ``mars_radius_m``), the target
    orbit ring and the decided orbit ring ([n, 3] points, LINE_STRIPs, the latter coloured by
    ``orbit_type``) with its label, and the fault point. What is None is sent as a DELETE of its
    namespace, so a view never keeps a stale one."""
    from visualization_msgs.msg import Marker, MarkerArray

    out = MarkerArray()
    mars = _marker("mars", Marker.SPHERE, stamp_s, (0.76, 0.38, 0.22, 1.0), frame_id)
    mars.scale.x = mars.scale.y = mars.scale.z = 2.0 * float(mars_radius_m)
    target = _marker("target_orbit", Marker.LINE_STRIP, stamp_s, (0.3, 0.6, 1.0, 0.8), frame_id)
    target.scale.x = float(line_width_m)
    _points(target, target_ring)
    out.markers = [mars, target]
    if decided_ring is not None:
        dec = _marker(
            "decided_orbit",
            Marker.LINE_STRIP,
            stamp_s,
            ORBIT_TYPE_COLOURS.get(orbit_type, (1.0, 1.0, 1.0, 1.0)),
            frame_id,
        )
        dec.scale.x = 2.0 * float(line_width_m)
        _points(dec, decided_ring)
        label = _marker("decided_orbit_label", Marker.TEXT_VIEW_FACING, stamp_s, (1.0, 1.0, 1.0, 1.0), frame_id)
        p0 = np.asarray(decided_ring, float)[0]
        label.pose.position.x, label.pose.position.y, label.pose.position.z = (float(c) for c in p0 * 1.08)
        label.scale.z = 20.0 * float(line_width_m)
        label.text = f"decided: {orbit_type}" if orbit_type else "decided orbit"
        out.markers += [dec, label]
    else:
        out.markers += [
            _deleted("decided_orbit", stamp_s, frame_id),
            _deleted("decided_orbit_label", stamp_s, frame_id),
        ]
    if fault_point is not None:
        f = _marker("fault", Marker.SPHERE, stamp_s, (1.0, 0.1, 0.1, 1.0), frame_id)
        f.scale.x = f.scale.y = f.scale.z = 4.0 * float(line_width_m)
        f.pose.position.x, f.pose.position.y, f.pose.position.z = (float(c) for c in np.asarray(fault_point, float))
        out.markers.append(f)
        if fault_label:
            fl = _marker("fault_label", Marker.TEXT_VIEW_FACING, stamp_s, (1.0, 0.6, 0.6, 1.0), frame_id)
            fl.pose.position.x, fl.pose.position.y, fl.pose.position.z = (
                float(c) for c in np.asarray(fault_point, float) * 1.03
            )
            fl.scale.z = 10.0 * float(line_width_m)
            fl.text = fault_label
            out.markers.append(fl)
    else:
        out.markers += [_deleted("fault", stamp_s, frame_id), _deleted("fault_label", stamp_s, frame_id)]
    return out
