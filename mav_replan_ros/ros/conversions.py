"""Core objects <-> messages, under one name (``from mav_replan_ros.ros import conversions as cv``).

The conversions live by message family in the only modules that know both worlds:
:mod:`.state_conversions` (the messages' enumerations, stamps and frame names, vehicle and orbit
states, orbit decisions, fault injections and Replan goals, diagnostics), :mod:`.plan_conversions`
(plans) and :mod:`.view_conversions` (tf, odometry and the 3D view). This module gathers their
names; it holds none of its own.
"""

from __future__ import annotations

from mav_replan_msgs.msg import OrbitDecision

from ..core.model.orbit import ORBIT_TYPE_COLOURS
from .plan_conversions import (
    cutoff_from_msg,
    end_time_s,
    fault_state_from_msg,
    phases_from_msg,
    plan_from_msg,
    plan_msg,
)
from .state_conversions import (
    BODY_FRAME,
    FAULT_PROFILES,
    INERTIAL_FRAME,
    ORBIT_TYPES,
    REPLAN_PHASES,
    VEHICLE_PHASES,
    decision_msg,
    diag,
    fault_state_from_goal,
    injection_msg,
    orbit_msg,
    profile_from_injection,
    sim_time,
    state_msg,
    time_s,
)
from .view_conversions import VIEW_FRAME, odometry_msg, path_msg, scene_msg, tf_msg

__all__ = [
    "BODY_FRAME",
    "FAULT_PROFILES",
    "INERTIAL_FRAME",
    "ORBIT_TYPES",
    "ORBIT_TYPE_COLOURS",
    "REPLAN_PHASES",
    "VEHICLE_PHASES",
    "VIEW_FRAME",
    "OrbitDecision",
    "cutoff_from_msg",
    "decision_msg",
    "diag",
    "end_time_s",
    "fault_state_from_goal",
    "fault_state_from_msg",
    "injection_msg",
    "odometry_msg",
    "orbit_msg",
    "path_msg",
    "phases_from_msg",
    "plan_from_msg",
    "plan_msg",
    "profile_from_injection",
    "scene_msg",
    "sim_time",
    "state_msg",
    "tf_msg",
    "time_s",
]
