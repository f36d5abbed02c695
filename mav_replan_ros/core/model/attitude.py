"""The vehicle's body frame, as the 3D view and tf show it (the dynamics need no attitude).

Body axes, in the inertial (MCI) frame:

- x along the thrust direction (with no thrust, e.g. in the coast, along the velocity; with
  neither, radial up);
- z the part of the orbit normal ``r x v`` perpendicular to x (so z points "up" out of the
  flight plane; where ``r x v`` is along x or zero, the inertial z axis, else the inertial x axis);
- y = z x x completes the right-handed triad.

Units: r [m], v [m/s]; the direction is any non-zero vector (it is normalised).
"""

from __future__ import annotations

import numpy as np

_TINY = 1e-9  # a vector shorter than this has no direction


def _unit(a: np.ndarray) -> np.ndarray | None:
    n = float(np.linalg.norm(a))
    return a / n if n > _TINY else None


def body_axes(r: np.ndarray, v: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """R [3, 3], columns the body x, y, z axes in the inertial frame (a rotation: R^T R = I,
    det R = 1), so that ``R @ b`` is a body vector ``b`` in inertial axes."""
    r, v, d = (np.asarray(a, float) for a in (r, v, direction))
    x = _unit(d)
    if x is None:
        x = _unit(v)
    if x is None:
        x = _unit(r)
    if x is None:
        x = np.array([1.0, 0.0, 0.0])
    z = np.array([0.0, 1.0, 0.0])  # replaced below: the inertial z and x axes are never both along x
    for ref in (np.cross(r, v), np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])):
        perp = ref - np.dot(ref, x) * x
        n = float(np.linalg.norm(perp))
        if n > 1e-6 * float(np.linalg.norm(ref)) and n > 0.0:
            z = perp / n
            break
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


def quaternion(R: np.ndarray) -> tuple[float, float, float, float]:
    """The unit quaternion (x, y, z, w) of the rotation matrix R [3, 3], w >= 0 (Shepperd)."""
    R = np.asarray(R, float)
    tr = float(np.trace(R))
    if tr > 0.0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = np.array([(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s])
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = np.zeros(4)
        q[i] = 0.25 * s
        q[j] = (R[j, i] + R[i, j]) / s
        q[k] = (R[k, i] + R[i, k]) / s
        q[3] = (R[k, j] - R[j, k]) / s
    q /= np.linalg.norm(q)
    if q[3] < 0.0:
        q = -q
    return float(q[0]), float(q[1]), float(q[2]), float(q[3])


def rotation(q: tuple[float, float, float, float]) -> np.ndarray:
    """The rotation matrix [3, 3] of the unit quaternion (x, y, z, w)."""
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
