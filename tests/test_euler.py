"""Euler channels: the two triples of a rotation, continuity through gimbal lock and wraps."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from armocap.euler import ROTATION_ORDERS, euler_to_quats, quats_to_euler


@pytest.mark.parametrize("order", ROTATION_ORDERS)
def test_twin_triple_is_the_same_rotation(order):
    rng = np.random.default_rng(1)
    a = rng.uniform(-np.pi, np.pi, (50, 3))
    twin = np.stack([a[:, 0] + np.pi, np.pi - a[:, 1], a[:, 2] + np.pi], axis=1)
    r1 = Rotation.from_euler(order, a)
    r2 = Rotation.from_euler(order, twin)
    assert (r1.inv() * r2).magnitude().max() < 1e-9


@pytest.mark.parametrize("order", ROTATION_ORDERS)
def test_continuous_through_gimbal_lock_and_full_turns(order):
    # a smooth path: the first angle turns twice round, the middle one swings through +-90
    t = np.linspace(0, 1, 5000)  # more frames than one chunk of the converter
    angles = np.stack([720 * t, 120 * np.sin(2 * np.pi * t), 400 * t - 100], axis=1)
    q = Rotation.from_euler(order, angles, degrees=True).as_quat()[:, None, :]
    out = quats_to_euler(q, order)[:, 0]
    assert np.abs(np.diff(out, axis=0)).max() < 5.0  # no wraps, no branch flips
    back = Rotation.from_euler(order, out, degrees=True)
    assert (back.inv() * Rotation.from_quat(q[:, 0])).magnitude().max() < 1e-6
    assert np.abs(euler_to_quats(out[:, None], order)[:, 0] - q[:, 0]).min(axis=-1).max() < 2.0  # sanity


def test_bvh_channel_order_is_intrinsic():
    # ZXY channels (z, x, y) mean R = Rz @ Rx @ Ry
    z, x, y = 30.0, 20.0, 10.0
    expected = (
        Rotation.from_euler("z", z, degrees=True)
        * Rotation.from_euler("x", x, degrees=True)
        * Rotation.from_euler("y", y, degrees=True)
    )
    q = euler_to_quats(np.array([[z, x, y]]), "ZXY")[0]
    assert (Rotation.from_quat(q).inv() * expected).magnitude() < 1e-12


def _scipy_principal(q, order):
    import warnings

    with warnings.catch_warnings():  # scipy warns at gimbal lock
        warnings.simplefilter("ignore", UserWarning)
        return Rotation.from_quat(q).as_euler(order)


@pytest.mark.parametrize("order", ROTATION_ORDERS)
def test_kernels_agree_with_scipy(order):
    """The numpy kernels against scipy's Rotation: random angles and rotations, both
    quaternion signs, unnormalised input, exact and near gimbal lock (+-90 degrees and
    1e-9 degrees off), and whole turns."""
    from armocap.euler import principal_euler

    rng = np.random.default_rng(5)
    angles = np.concatenate(
        [
            rng.uniform(-720, 720, (20000, 3)),
            np.c_[
                rng.uniform(-180, 180, (400, 1)),
                rng.choice([90.0, -90.0, 90 - 1e-9, -90 + 1e-9, 89.99, 0.0], (400, 1)),
                rng.uniform(-180, 180, (400, 1)),
            ],
        ]
    )
    q = euler_to_quats(angles, order)
    np.testing.assert_allclose(q, Rotation.from_euler(order, angles, degrees=True).as_quat(), rtol=0, atol=1e-15)
    quats = np.concatenate([q, -q[:500], 3.0 * Rotation.random(5000, random_state=2).as_quat()])
    got, want = principal_euler(quats, order), _scipy_principal(quats, order)
    diff = np.abs(got - want)
    np.testing.assert_allclose(np.minimum(diff, 2 * np.pi - diff), 0, atol=1e-12)  # +-pi are one angle
    assert (np.abs(got[:, 1]) <= np.pi / 2 + 1e-15).all() and (np.abs(got) <= np.pi + 1e-15).all()
    # and every triple is the rotation it came from
    back = Rotation.from_euler(order, got)
    assert (back.inv() * Rotation.from_quat(quats)).magnitude().max() < 1e-7
    # the leading shape is kept
    assert euler_to_quats(angles[:12].reshape(3, 4, 3), order).shape == (3, 4, 4)
    assert principal_euler(quats[:12].reshape(2, 6, 4), order).shape == (2, 6, 3)
