"""The Hinge object: its vectorised forms, its per-sample twins and the functions it wraps agree."""

import numpy as np

from magfree import quat
from magfree.stages import constraint, joint
from magfree.stages.hinge import Hinge

from ..conftest import random_quats


def _hinge():
    return Hinge(constraint.unit_axis([0.3, -0.2, 0.9]), constraint.unit_axis([0.8, 0.5, -0.1]))


def test_vectorised_outputs_are_eq1_angle_and_residual(rng):
    h = _hinge()
    n = 3000  # more than one block
    q1, q2 = random_quats(rng, n), random_quats(rng, n)
    delta = rng.uniform(-np.pi, np.pi, n)
    C1, C2 = h.axis_pairs(q1, q2)
    q_rel, alpha, res = h.outputs(C1, C2, np.exp(0.5j * delta))
    expected = h.relative_orientation(q1, q2, delta)  # eq. (1), as track() computes it
    np.testing.assert_array_equal(expected, joint.relative_orientation(q1, q2, delta))
    np.testing.assert_allclose(q_rel, expected, atol=1e-12)
    a_ref, r_ref = joint.angle_and_residual(expected, h.axis1, h.axis2)
    np.testing.assert_allclose(np.angle(np.exp(1j * (alpha - a_ref))), 0.0, atol=1e-9)
    np.testing.assert_allclose(res, r_ref, atol=1e-7)
    a2, r2 = h.angle_and_residual(expected)
    np.testing.assert_array_equal(a2, a_ref)
    np.testing.assert_array_equal(r2, r_ref)
    z = h.measurements_of_pairs(C1, C2)
    np.testing.assert_array_equal(z, h.measurements(q1, q2))
    a_E1, b_E2 = quat.rotate(q1, h.axis1), quat.rotate(q2, h.axis2)
    np.testing.assert_allclose(z, constraint.heading_measurement(a_E1, b_E2), atol=1e-12)
    # eq. (1) in hinge frames: q_H1_H2(δ) = cos(δ/2) A + sin(δ/2) B
    A, B = h.quat_parts(q1, q2)
    q_H = np.cos(0.5 * delta)[:, None] * A + np.sin(0.5 * delta)[:, None] * B
    np.testing.assert_allclose(
        quat.make_continuous(q_H), quat.make_continuous(expected @ h.hinge_map.T), atol=1e-12
    )


def test_per_sample_twins_match_the_vectorised_forms(rng):
    h = _hinge()
    n = 40
    q1, q2 = random_quats(rng, n), random_quats(rng, n)
    delta = rng.uniform(-np.pi, np.pi, n)
    q_rel = joint.relative_orientation(q1, q2, delta)
    z = h.measurements(q1, q2)
    alpha, res = h.angle_and_residual(q_rel)
    for k in range(n):
        t1, t2 = tuple(q1[k].tolist()), tuple(q2[k].tolist())
        zr, zi = h.measurement_1(t1, t2)
        assert abs(complex(zr, zi) - z[k]) < 1e-12
        q = h.relative_orientation_1(t1, t2, float(delta[k]))
        np.testing.assert_allclose(q, q_rel[k], atol=1e-12)
        a, r = h.angle_and_residual_1(q)
        assert np.isclose(a, alpha[k], atol=1e-12) and np.isclose(r, res[k], atol=1e-12)


def test_reference_angle_is_the_zero_of_the_joint_angle(rng):
    h = _hinge()
    q = random_quats(rng, 20)
    assert h.reference_angle(None) == 0.0
    alpha, _ = h.angle_and_residual(q, reference_quat_rel=q[3])
    assert abs(alpha[3]) < 1e-12
    raw, _ = h.angle_and_residual(q)
    assert np.isclose(h.reference_angle(q[3]), raw[3], atol=1e-15)
    np.testing.assert_array_equal(h.hinge_map, joint.hinge_map(h.axis1, h.axis2))
