"""The ROS environment of a launch: its own domain id, discovery on localhost only (and no key:
the nodes get the path of the run's key file, ``ros/provenance.py``)."""

from __future__ import annotations

import os


def isolated_env() -> dict:
    """The environment for the launched processes: this one's, with a ROS domain id of its own
    (unless ROS_DOMAIN_ID is set), localhost discovery and no static peers."""
    env = dict(os.environ)
    env.setdefault("ROS_DOMAIN_ID", str(1 + (os.getpid() % 100)))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_STATIC_PEERS", None)
    return env


def adopt(env: dict) -> None:
    """Put the domain id and discovery range of ``env`` into this process (its in-process nodes)."""
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE") if k in env})
