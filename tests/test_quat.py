import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from magfree import quat

from .conftest import random_quats

finite = st.floats(-10, 10, allow_nan=False, allow_infinity=False)
quat4 = arrays(np.float64, (4,), elements=finite).filter(lambda q: np.linalg.norm(q) > 1e-3)
vec3 = arrays(np.float64, (3,), elements=finite)


def test_multiply_matches_scipy_composition(rng):
    p, q = random_quats(rng, 50), random_quats(rng, 50)
    ref = Rotation.from_quat(p, scalar_first=True) * Rotation.from_quat(q, scalar_first=True)
    got = quat.multiply(p, q)
    expected = ref.as_quat(scalar_first=True)
    assert np.allclose(np.abs(np.sum(got * expected, axis=1)), 1.0)


def test_rotate_matches_scipy(rng):
    q = random_quats(rng, 50)
    v = rng.normal(size=(50, 3))
    assert np.allclose(quat.rotate(q, v), Rotation.from_quat(q, scalar_first=True).apply(v))


def test_rotation_convention_q_A_B_maps_B_into_A():
    # B is A turned by +90° about z: the x axis of B is the y axis of A
    q_A_B = quat.from_axis_angle([0.0, 0.0, 1.0], math.pi / 2)
    assert np.allclose(quat.rotate(q_A_B, [1.0, 0.0, 0.0]), [0.0, 1.0, 0.0])
    assert np.allclose(quat.rot_z(math.pi / 2), q_A_B)


@settings(max_examples=200, deadline=None)
@given(quat4, quat4, quat4)
def test_multiply_is_associative(a, b, c):
    a, b, c = (quat.normalize(x) for x in (a, b, c))
    lhs = quat.multiply(quat.multiply(a, b), c)
    rhs = quat.multiply(a, quat.multiply(b, c))
    assert np.allclose(lhs, rhs, atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(quat4, vec3)
def test_conj_undoes_rotation_and_angle_is_sign_free(q, v):
    q = quat.normalize(q)
    assert np.allclose(quat.rotate(quat.conj(q), quat.rotate(q, v)), v, atol=1e-9)
    assert np.isclose(quat.angle(q), quat.angle(-q))
    assert 0.0 <= quat.angle(q) <= math.pi + 1e-12


@settings(max_examples=100, deadline=None)
@given(quat4, vec3)
def test_single_sample_twins_match_vectorised(q, v):
    q = quat.normalize(q)
    p = quat.normalize(q[::-1])
    assert np.allclose(quat.multiply_1(*p, *q), quat.multiply(p, q), atol=1e-12)
    assert np.allclose(quat.rotate_1(*q, *v), quat.rotate(q, v), atol=1e-9)


def test_heading_of_rot_z_and_the_zero_rotation(rng):
    assert np.allclose(quat.from_rotvec(np.zeros(3)), quat.IDENTITY)
    d = rng.uniform(-3, 3, 20)
    assert np.allclose(quat.heading(quat.rot_z(d)), d)


def test_to_rotvec_inverts_from_rotvec_and_matches_scipy():
    # the log map the simulator builds its gyroscopes on, down to the tiniest angles
    gen = np.random.default_rng(0)
    axes = gen.normal(size=(1000, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate((gen.uniform(0.0, np.pi - 1e-6, 990), 10.0 ** -np.arange(4, 14)))
    rotvec = axes * angles[:, None]
    q = quat.from_rotvec(rotvec)
    np.testing.assert_allclose(quat.to_rotvec(q), rotvec, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(quat.to_rotvec(-q), rotvec, rtol=1e-12, atol=1e-15)
    expected = Rotation.from_quat(q, scalar_first=True).as_rotvec()
    np.testing.assert_allclose(quat.to_rotvec(q), expected, atol=1e-12)
    assert np.array_equal(quat.to_rotvec(quat.IDENTITY), np.zeros(3))


def test_shortest_arc_including_antiparallel(rng):
    a = rng.normal(size=(30, 3))
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    b = rng.normal(size=(30, 3))
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    b[0] = -a[0]
    b[1] = -a[1] + [0.0, 1e-6, 0.0]  # nearly antiparallel
    b[1] /= np.linalg.norm(b[1])
    q = quat.shortest_arc(a, b)
    assert np.allclose(quat.rotate(q, a), b, atol=1e-9)
    nearly = quat.shortest_arc([0.0, 0.0, 1.0], [0.0, 1e-6, -1.0])
    assert np.allclose(quat.rotate(nearly, [0.0, 0.0, 1.0]), [0.0, 1e-6, -1.0], atol=1e-12)
    # general directions within 1e-14 to 1e-3 rad of antiparallel: exact to rounding
    for eps in (1e-3, 1e-6, 1e-9, 1e-12, 1e-14):
        u = a[2:12]
        perp = np.cross(u, rng.normal(size=(10, 3)))
        perp /= np.linalg.norm(perp, axis=1, keepdims=True)
        v = -np.cos(eps) * u + np.sin(eps) * perp
        got = quat.rotate(quat.shortest_arc(u, v), u)
        assert np.max(np.linalg.norm(got - v, axis=1)) < 1e-14


def test_make_continuous_returns_a_new_array(rng):
    q = random_quats(rng, 5)
    q = quat.make_continuous(q)  # now continuous: nothing flips
    out = quat.make_continuous(q)
    assert out is not q and np.array_equal(out, q)
    assert quat.sign_flips(q) is None


def test_make_continuous_and_slerp(rng):
    q = quat.normalize(np.cumsum(rng.normal(scale=0.05, size=(100, 4)), axis=0) + [1, 0, 0, 0])
    flipped = q * np.where(rng.random(100) < 0.5, -1.0, 1.0)[:, None]
    cont = quat.make_continuous(flipped)
    assert np.all(np.sum(cont[1:] * cont[:-1], axis=1) > 0)
    a, b = q[0], q[50]
    assert np.allclose(quat.slerp(a, b, 0.0), a)
    assert np.allclose(np.abs(quat.slerp(a, b, 1.0) @ b), 1.0)
    mid = quat.slerp(a, b, 0.5)
    assert np.isclose(quat.relative_angle(a, mid), quat.relative_angle(mid, b))


def test_resample_interpolates_and_marks_gaps():
    t_src = np.arange(5) * 1.0
    angles = np.array([0.0, 0.1, 0.2, 0.3, 0.4])
    q_src = quat.rot_z(angles)
    q_src[3] = np.nan
    out = quat.resample(t_src, q_src, np.array([0.5, 1.25, 2.5, 3.5, 4.0, 5.5]))
    assert np.allclose(quat.heading(out[:2]), [0.05, 0.125])
    assert np.isnan(out[2:4]).all()  # next to the NaN sample
    assert np.allclose(quat.heading(out[4]), 0.4)
    assert np.isnan(out[5]).all()  # outside the source


def test_product_matrices(rng):
    q = random_quats(rng, 40)
    p, s = random_quats(rng, 2)
    assert np.allclose(q @ quat.left_matrix(p).T, quat.multiply(p, q))
    assert np.allclose(q @ quat.right_matrix(s).T, quat.multiply(q, s))


def test_multiply_broadcasts(rng):
    p = random_quats(rng, 1)[0]
    q = random_quats(rng, 7).reshape(7, 4)
    assert quat.multiply(p, q).shape == (7, 4)
    assert np.allclose(quat.multiply(p, q)[3], quat.multiply(p, q[3]))
    assert quat.multiply(np.zeros((2, 3, 4)), np.zeros(4)).shape == (2, 3, 4)


def test_to_matrix_matches_rotate(rng):
    q = random_quats(rng, 20)
    v = rng.normal(size=(20, 3))
    np.testing.assert_allclose(
        np.einsum("nij,nj->ni", quat.to_matrix(q), v), quat.rotate(q, v), atol=1e-12
    )
    np.testing.assert_allclose(quat.to_matrix(-q), quat.to_matrix(q), atol=1e-15)


def test_mean_blocks_of_nearby_quaternions(rng):
    base = random_quats(rng, 1)[0]
    rv = 1e-3 * rng.normal(size=(12, 3))
    q = quat.multiply(base, quat.from_rotvec(rv))
    q[1::2] *= -1.0  # signs must not matter
    m = quat.mean_blocks(q, 4)
    assert m.shape == (3, 4)
    # near one rotation the mean is that of the rotation vectors, to second order (1e-6 rad)
    expected = quat.multiply(base, quat.from_rotvec(rv.reshape(3, 4, 3).mean(axis=1)))
    assert np.all(quat.relative_angle(expected, m) < 1e-5)
    assert np.all(quat.relative_angle(base, m) > 1e-5)  # … and not just the base
    np.testing.assert_allclose(np.linalg.norm(m, axis=1), 1.0)
