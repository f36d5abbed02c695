"""The body frame the 3D view and tf show (core/model/attitude.py): a rotation with x along the
thrust, z the orbit normal's part perpendicular to it, and its quaternion."""

import numpy as np
import pytest

from mav_replan_ros.core.model.attitude import body_axes, quaternion, rotation

R_MARS = 3_396_200.0


def _check_rotation(R):
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(R), 1.0)


def test_body_x_is_the_thrust_and_z_the_orbit_normal_part(rng):
    for _ in range(200):
        r = rng.normal(size=3) * R_MARS
        v = rng.normal(size=3) * 3e3
        d = rng.normal(size=3)
        R = body_axes(r, v, d)
        _check_rotation(R)
        assert np.allclose(R[:, 0], d / np.linalg.norm(d))
        h = np.cross(r, v)
        assert np.dot(R[:, 2], h) > 0 and abs(np.dot(R[:, 1], h)) < 1e-6 * np.linalg.norm(h)


@pytest.mark.parametrize(
    "r, v, d",
    [
        ([R_MARS, 0, 0], [0, 0, 0], [0, 0, 0]),  # at rest, no thrust: radial up
        ([R_MARS, 0, 0], [1e3, 0, 0], [1, 0, 0]),  # thrust along r x v = 0
        ([0, 0, R_MARS], [0, 0, 5.0], [0, 0, 1]),  # along the inertial z axis
        ([0, 0, 0], [0, 0, 0], [0, 0, 0]),
    ],
)
def test_degenerate_states_still_give_a_rotation(r, v, d):
    R = body_axes(np.array(r, float), np.array(v, float), np.array(d, float))
    _check_rotation(R)
    expect = next(
        (np.array(a, float) / np.linalg.norm(a) for a in (d, v, r) if np.linalg.norm(a) > 0), np.array([1.0, 0, 0])
    )
    assert np.allclose(R[:, 0], expect)


def test_quaternion_round_trips_every_branch(rng):
    # random rotations, and half-turns about each axis (trace -1: the branches without w)
    Rs = [np.linalg.qr(rng.normal(size=(3, 3)))[0] for _ in range(200)] + [
        np.diag(s) for s in ([1, -1, -1], [-1, 1, -1], [-1, -1, 1])
    ]
    for R in Rs:
        if np.linalg.det(R) < 0:
            R = -R
        q = quaternion(R)
        assert np.isclose(np.linalg.norm(q), 1.0) and q[3] >= 0.0
        assert np.allclose(rotation(q), R, atol=1e-12)
