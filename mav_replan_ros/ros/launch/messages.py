"""ROS messages as plain Python, for the run record."""

from __future__ import annotations


def msg_dict(m):
    """A message as plain Python (dicts, lists, numbers, strings)."""
    if hasattr(m, "get_fields_and_field_types"):
        return {k: msg_dict(getattr(m, k)) for k in m.get_fields_and_field_types()}
    if isinstance(m, (list, tuple)) or hasattr(m, "tolist"):
        return [msg_dict(x) for x in (m.tolist() if hasattr(m, "tolist") else m)]
    if isinstance(m, bytes):
        return list(m)
    return m
