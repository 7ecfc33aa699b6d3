"""The numpy quaternion kernels agree with scipy's Rotation, and the fast number
formatter with Python's own."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import armocap.compiled
from armocap import transforms
from armocap.io.numtext import format_rows
from armocap.transforms import (
    quat_angle,
    quat_apply,
    quat_from_matrix,
    quat_inverse,
    quat_multiply,
    quat_slerp,
    quat_to_matrix,
)
from same_bits import same_bits_every_call

R1 = Rotation.random(5000, random_state=1)
R2 = Rotation.random(5000, random_state=2)


class _Loops:
    """Switches numba's loops on and off for a test (see the fixture)."""

    def __init__(self, monkeypatch):
        self._mp = monkeypatch

    def off(self) -> None:
        self._mp.setattr(armocap.compiled, "COMPILED", False)

    def on(self) -> None:
        self._mp.setattr(armocap.compiled, "COMPILED", True)


@pytest.fixture
def compiled_loops(monkeypatch):
    """The compiled loops from 1,000 rows on (the test is skipped without numba);
    ``.off()`` runs what follows as numpy, for the reference."""
    if not armocap.compiled.COMPILED:
        pytest.skip("numba is not installed: these run as numpy only")
    monkeypatch.setattr(transforms, "COMPILED_MIN_ROWS", 1000)
    return _Loops(monkeypatch)


def same_rotation(q, r):
    return np.abs(np.abs(np.sum(q * r.as_quat(), axis=-1)) - 1).max() < 1e-12


def test_multiply_inverse_apply():
    assert same_rotation(quat_multiply(R1.as_quat(), R2.as_quat()), R1 * R2)
    assert same_rotation(quat_inverse(R1.as_quat()), R1.inv())
    v = np.random.default_rng(0).normal(size=(5000, 3))
    assert np.abs(quat_apply(R1.as_quat(), v) - R1.apply(v)).max() < 1e-12


@pytest.mark.parametrize("special", [np.eye(3), np.diag([1.0, -1, -1]), np.diag([-1.0, 1, -1]), np.diag([-1.0, -1, 1])])
def test_from_matrix(special):
    mats = np.concatenate([R1.as_matrix(), special[None]])
    assert same_rotation(quat_from_matrix(mats), Rotation.from_matrix(mats))
    # float32 matrices, as ARKit sends them
    assert (
        np.abs(
            np.abs(np.sum(quat_from_matrix(mats.astype(np.float32)) * Rotation.from_matrix(mats).as_quat(), -1)) - 1
        ).max()
        < 1e-6
    )
    assert np.abs(quat_to_matrix(R1.as_quat()) - R1.as_matrix()).max() < 1e-12


def test_slerp_and_angle():
    alpha = np.random.default_rng(3).uniform(0, 1, 5000)
    ref = R1 * Rotation.from_rotvec((R1.inv() * R2).as_rotvec() * alpha[:, None])
    assert same_rotation(quat_slerp(R1.as_quat(), R2.as_quat(), alpha), ref)
    assert np.abs(quat_angle(R1.as_quat(), R2.as_quat()) - (R1.inv() * R2).magnitude()).max() < 1e-9
    same = quat_slerp(R1.as_quat(), R1.as_quat(), alpha)
    assert same_rotation(same, R1)


@pytest.mark.parametrize("scale", [1e-7, 1.0, 180.0, 5e4, 3e6])
def test_format_rows_matches_printf(scale):
    x = np.random.default_rng(4).normal(0, scale, (300, 7))
    x[0, 0], x[1, 1], x[2, 2] = -0.0, -1e-9, 0.9999999
    expected = "\n".join(" ".join("%.6f" % (v + 0.0) for v in row) for row in x) + "\n"
    expected = expected.replace("-0.000000", "0.000000")
    assert format_rows(x).decode() == expected


def test_rotvec_round_trip():
    from armocap.transforms import quat_from_rotvec, quat_to_rotvec

    v = R1.as_rotvec()
    assert same_rotation(quat_from_rotvec(v), R1)
    assert np.abs(quat_to_rotvec(R1.as_quat()) - v).max() < 1e-9
    tiny = np.array([[1e-10, 0, 0], [0, 0, 0]])
    assert np.abs(quat_to_rotvec(quat_from_rotvec(tiny)) - tiny).max() < 1e-15


def test_split_scale_against_the_polar_decomposition():
    """split_scale's rotation is the polar factor of the basis (scipy's polar), for
    uniform scale, non-uniform scale with shear, and reflections; rigid matrices come
    back bit for bit; non-finite ones are left as they are (LAPACK's SVD can loop for
    ever on them)."""
    from scipy.linalg import polar
    from scipy.spatial.transform import Rotation

    from armocap.transforms import split_scale

    rng = np.random.default_rng(4)
    r = Rotation.random(50, random_state=rng).as_matrix()
    m = np.tile(np.eye(4), (50, 1, 1))
    m[:, :3, :3] = r
    m[:, :3, 3] = rng.normal(size=(50, 3))
    same, scale, _ = split_scale(m)
    assert same is m and (scale == 1).all()
    scaled = m.copy()
    scaled[:25, :3, :3] *= rng.uniform(0.8, 1.25, 25)[:, None, None]
    scaled[25:, :3, :3] = r[25:] @ (np.eye(3) + 0.1 * rng.normal(size=(25, 3, 3)))  # shear, non-uniform
    rigid, scale, distortion = split_scale(scaled)
    for k in range(50):
        u, p = polar(scaled[k, :3, :3])
        if np.linalg.det(u) > 0:
            assert np.allclose(rigid[k, :3, :3], u, atol=1e-9)
        assert np.allclose(rigid[k, :3, :3] @ rigid[k, :3, :3].T, np.eye(3), atol=1e-9)
        assert np.linalg.det(rigid[k, :3, :3]) > 0
    assert np.array_equal(rigid[:, :3, 3], scaled[:, :3, 3])
    assert (distortion[:25] < 1e-9).all() and (distortion[25:] > 0.01).all()
    bad = scaled.copy()
    bad[3, 0, 0], bad[30, 1, 1] = np.nan, np.inf
    out, _, _ = split_scale(bad)  # returns (no endless SVD)
    assert np.isnan(out[3, 0, 0]) and np.isinf(out[30, 1, 1])


@pytest.mark.parametrize(
    "shape_a, shape_b",
    [((9000, 15, 4), (9000, 15, 4)), ((9000, 1, 4), (9000, 15, 4)), ((15, 4), (900, 15, 4)), ((4,), (20000, 4))],
)
def test_compiled_quat_multiply_gives_numpys_bits(compiled_loops, shape_a, shape_b):
    """Large products run compiled over blocks of rows: numpy's broadcast shape and bits,
    with NaN where numpy has it."""
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=shape_a), rng.normal(size=shape_b)
    b.reshape(-1, 4)[7, 2] = np.nan
    fast = transforms.quat_multiply(a, b)
    compiled_loops.off()
    slow = transforms.quat_multiply(a, b)
    assert fast.shape == slow.shape == np.broadcast_shapes(shape_a, shape_b)
    np.testing.assert_array_equal(fast, slow)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_compiled_quat_from_matrix_gives_numpys_bits(compiled_loops, dtype):
    """Many matrices convert as one compiled loop over blocks on the cores: numpy's bits
    for every Shepperd branch (random rotations, and ones near 180 degrees about each
    axis, where a diagonal term dominates), float32 input, and NaN where numpy has it."""
    m = Rotation.random(3000, random_state=4).as_matrix()
    m[:300] = Rotation.from_rotvec(np.repeat(np.eye(3), 100, axis=0) * 3.1).as_matrix()
    m[400] = np.nan
    m = m.astype(dtype).reshape(30, 100, 3, 3)
    fast = transforms.quat_from_matrix(m)
    compiled_loops.off()
    slow = transforms.quat_from_matrix(m)
    assert fast.shape == slow.shape == (30, 100, 4)
    np.testing.assert_array_equal(fast, slow)
    assert np.isnan(fast.reshape(-1, 4)[400]).all()


def test_compiled_rotation_vectors_within_an_ulp_of_numpys(compiled_loops):
    """Many rotation vectors convert as the compiled loops (libm's transcendental functions
    against numpy's vectorised ones): within a few ulps, shapes as numpy's, tiny angles and
    the identity included."""
    rng = np.random.default_rng(6)
    q = rng.normal(size=(40, 100, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    q[0] = [0.0, 0.0, 0.0, 1.0]
    q[1, :, :3] *= 1e-13
    v = rng.normal(size=(40, 100, 3)) * 2.0
    v[0] *= 1e-10
    v[1] = 0.0
    fast = transforms.quat_to_rotvec(q), transforms.quat_from_rotvec(v)
    compiled_loops.off()
    slow = transforms.quat_to_rotvec(q), transforms.quat_from_rotvec(v)
    for a, b in zip(fast, slow):
        assert a.shape == b.shape
        np.testing.assert_allclose(a, b, rtol=0, atol=4e-15)


@pytest.mark.parametrize("alpha_shape", [(60, 1), (60, 100), ()])
def test_compiled_slerp_within_an_ulp_of_numpys(compiled_loops, alpha_shape):
    """Many interpolations run as the compiled loop (libm's acos and sin against numpy's):
    within a few ulps, numpy's broadcast shape, the short way round, equal rotations
    (the linear blend) and the ends of the interval included."""
    a = Rotation.random(6000, random_state=7).as_quat().reshape(60, 100, 4)
    b = Rotation.random(6000, random_state=8).as_quat().reshape(60, 100, 4)
    b[0] = a[0]  # equal: the linear blend
    b[1] = -a[1]  # the same rotations, the other sign
    b[2, :, :3] = a[2, :, :3] + 1e-12
    alpha = np.random.default_rng(9).uniform(0, 1, alpha_shape)
    if alpha.ndim == 2:
        alpha[3] = 0.0
        alpha[4] = 1.0
    fast = transforms.quat_slerp(a, b, alpha)
    compiled_loops.off()
    slow = transforms.quat_slerp(a, b, alpha)
    assert fast.shape == slow.shape == (60, 100, 4)
    np.testing.assert_allclose(fast, slow, rtol=0, atol=4e-15)


@pytest.mark.parametrize("axis", [0, 1])
def test_compiled_quat_continuous_gives_numpys_bits(compiled_loops, axis):
    """Many quats are made continuous as one compiled loop: numpy's bits along either
    axis, for a strided view, with NaN rows (which flip nothing) and the sign of zero."""
    rng = np.random.default_rng(10)
    q = rng.normal(size=(3000, 10, 4))[:, ::2]  # strided: every other joint
    q[5, 1] = np.nan
    q[9, 2] = [0.0, 0.0, 0.0, -1.0]
    if axis == 1:
        q = q.swapaxes(0, 1)
    fast = transforms.quat_continuous(q, axis=axis)
    compiled_loops.off()
    slow = transforms.quat_continuous(q, axis=axis)
    assert fast.shape == slow.shape == q.shape
    np.testing.assert_array_equal(fast, slow)
    assert np.signbit(fast).tolist() == np.signbit(slow).tolist()
    dots = np.sum(np.moveaxis(fast, axis, 0)[1:] * np.moveaxis(fast, axis, 0)[:-1], axis=-1)
    assert (dots[np.isfinite(dots)] >= 0).all()


def test_compiled_quat_angle_within_an_ulp_of_numpys(compiled_loops):
    """Many angles run as the compiled loop (libm's atan2 against numpy's): within a few
    ulps, either sign of either quat, equal and tiny-angle pairs, NaN where numpy has
    it; operands of other shapes take numpy's broadcast."""
    a = Rotation.random(4000, random_state=13).as_quat().reshape(40, 100, 4)
    b = Rotation.random(4000, random_state=14).as_quat().reshape(40, 100, 4)
    b[0] = a[0]
    b[1] = -a[1]
    b[2] = (Rotation.from_quat(a[2].reshape(-1, 4)) * Rotation.from_rotvec([1e-9, 0, 0])).as_quat()
    b[3, 5] = np.nan
    fast = transforms.quat_angle(a, b), transforms.quat_angle(a, b[0, 0])
    compiled_loops.off()
    slow = transforms.quat_angle(a, b), transforms.quat_angle(a, b[0, 0])
    for x, y in zip(fast, slow):
        assert x.shape == y.shape == (40, 100)
        np.testing.assert_allclose(x, y, rtol=0, atol=4e-15)
    assert np.isnan(fast[0][3, 5]) and np.isnan(slow[0][3, 5])


def test_compiled_step_angles_within_an_ulp_of_numpys(compiled_loops):
    """Many step angles run as the compiled loop (libm's acos against numpy's; the dot
    products summed in numpy's order, so acos's steep end sees the same arguments):
    within a few ulps, shapes as numpy's, the first frame zero, NaN where numpy has it."""
    q = Rotation.from_rotvec(np.cumsum(np.random.default_rng(16).normal(0, 0.1, (2000, 3, 3)), axis=0).reshape(-1, 3))
    q = q.as_quat().reshape(2000, 3, 4)
    q[100:110, 1] = q[99, 1]  # no turn
    q[500, 2] = np.nan
    for x in (q, q[:, 0]):
        fast = transforms.quat_step_angles(x)
        compiled_loops.off()
        slow = transforms.quat_step_angles(x)
        compiled_loops.on()
        assert fast.shape == slow.shape == x.shape[:-1]
        np.testing.assert_allclose(fast, slow, rtol=0, atol=4e-15)
        assert (fast[0] == 0).all() and np.isnan(fast[500:502]).any() == np.isnan(slow[500:502]).any()


def test_compiled_log_between_and_exp_after_within_an_ulp_of_numpys(compiled_loops):
    """b relative to a as rotation vectors, and a turned by them, as compiled loops:
    within a few ulps of the numpy steps, equal and opposite-sign pairs included, and
    each the other's inverse."""
    a = Rotation.random(3000, random_state=20).as_quat().reshape(30, 100, 4)
    b = Rotation.random(3000, random_state=21).as_quat().reshape(30, 100, 4)
    b[0] = a[0]
    b[1] = -a[1]
    fast = transforms.quat_log_between(a, b)
    back = transforms.quat_exp_after(a, fast)
    compiled_loops.off()
    np.testing.assert_allclose(fast, transforms.quat_log_between(a, b), rtol=0, atol=4e-15)
    np.testing.assert_allclose(back, transforms.quat_exp_after(a, fast), rtol=0, atol=4e-15)
    assert transforms.quat_angle(back, b).max() < 1e-7


@pytest.mark.parametrize("rows", [3000, 7194])
def test_rotation_vectors_have_the_same_bits_wherever_numpy_puts_its_arrays(monkeypatch, rows):
    """Regression: numpy's vectorised arctan2 falls back to libm's (other last bits) when
    its output lands within a strided input's span as numpy reckons it (the span runs
    past the array's end by the slice's offset), so the numpy path of quat_to_rotvec
    on q[..., 3] gave different bits from run to run - and the feet's corrections, a
    clean's output, with them."""
    monkeypatch.setattr(transforms, "COMPILED_MIN_ROWS", 1 << 30)  # the numpy path
    q = Rotation.random(rows, random_state=3).as_quat()
    assert same_bits_every_call(transforms.quat_to_rotvec, q)
