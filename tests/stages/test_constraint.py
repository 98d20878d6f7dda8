import numpy as np
import pytest

from magfree import quat
from magfree.stages import constraint, joint
from magfree.stages.hinge import Hinge

from ..hinge_data import perfect_hinge


def test_unit_axis_normalises_and_rejects():
    assert np.allclose(constraint.unit_axis([0, 0, 2]), [0, 0, 1])
    with pytest.raises(ValueError, match="axis1: has zero length"):
        constraint.unit_axis([0, 0, 0], "axis1")
    with pytest.raises(ValueError, match="axis2: must be three numbers"):
        constraint.unit_axis([1, 0], "axis2")
    with pytest.raises(ValueError, match="axis2: must be finite"):
        constraint.unit_axis([1, np.nan, 0], "axis2")


@pytest.mark.parametrize("axes", [((1, 0, 0), (1, 0, 0)), ((0.3, -0.5, 0.8), (-0.7, 0.1, 0.4))])
def test_heading_measurement_gives_delta_and_residuals_vanish(rng, axes):
    j1, j2 = (constraint.unit_axis(a) for a in axes)
    delta = 0.7
    q1, q2, _, _ = perfect_hinge(rng, 200, j1, j2, delta)
    z = constraint.heading_measurement(
        constraint.axis_in_reference(q1, j1), constraint.axis_in_reference(q2, j2)
    )
    ok = np.abs(z) > 1e-3
    assert np.allclose(np.angle(z[ok] * np.exp(-1j * delta)), 0.0, atol=1e-9)
    A, B = constraint.hinge_quat_parts(q1, q2, constraint.HingeFrames.from_axes(j1, j2))
    beta, gamma, _, _ = constraint.residuals(A, B, delta)
    assert np.allclose(beta, 0, atol=1e-7) and np.allclose(gamma, 0, atol=1e-7)
    beta_off, gamma_off, _, _ = constraint.residuals(A, B, delta + 0.3)
    assert np.mean(beta_off**2 + gamma_off**2) > 1e-3  # the cost (eq. 3) sees a wrong δ


@pytest.mark.parametrize(
    "axis", [(1, 0, 0), (0, 0, 1), (0, 0, -1), (0.3, -0.5, 0.8), (1e-12, 0, -1)]
)
def test_heading_measurement_from_quaternions_equals_rotated_axes(rng, axis):
    j1, j2 = constraint.unit_axis(axis), constraint.unit_axis([-0.7, 0.1, 0.4])
    n = 5000  # more than one block
    q1 = quat.normalize(rng.normal(size=(n, 4)))
    q2 = quat.normalize(rng.normal(size=(n, 4)))
    expected = constraint.heading_measurement(
        constraint.axis_in_reference(q1, j1), constraint.axis_in_reference(q2, j2)
    )
    assert np.allclose(Hinge(j1, j2).measurements(q1, q2), expected, atol=1e-12)


def test_residual_derivatives_match_finite_differences(rng):
    j = constraint.unit_axis([0.2, 0.9, -0.3])
    q1, q2, _, _ = perfect_hinge(rng, 100, j, j, 0.4)
    A, B = constraint.hinge_quat_parts(q1, q2, constraint.HingeFrames.from_axes(j, j))
    d, h = 0.5, 1e-6
    beta, _, db, dg = constraint.residuals(A, B, d)
    bp, gp, _, _ = constraint.residuals(A, B, d + h)
    bm, gm, _, _ = constraint.residuals(A, B, d - h)
    regular = np.abs(beta) < 1.3  # away from the Euler singularity β = ±π/2
    assert np.allclose(db[regular], ((bp - bm) / (2 * h))[regular], atol=1e-5)
    assert np.allclose(dg[regular], ((gp - gm) / (2 * h))[regular], atol=1e-5)


def test_eq1_recovers_relative_orientation_and_joint_angle(rng):
    j = np.array([1.0, 0.0, 0.0])
    delta = -2.0
    q1, q2, q_rel, alpha = perfect_hinge(rng, 100, j, j, delta)
    est = joint.relative_orientation(q1, q2, np.full(100, delta))
    assert np.allclose(quat.relative_angle(q_rel, est), 0, atol=1e-7)
    assert np.allclose(np.angle(np.exp(1j * (joint.joint_angle(est, j, j) - alpha))), 0, atol=1e-7)
    assert np.allclose(joint.residual(est, j, j), 0, atol=1e-7)
    # a reference pose sets the zero of the joint angle
    ref_angle = joint.joint_angle(est, j, j, reference_quat_rel=est[10])
    assert np.isclose(ref_angle[10], 0, atol=1e-9)


def test_turning_both_reference_frames_leaves_q_rel_unchanged(rng):
    j = constraint.unit_axis([0.0, 0.6, 0.8])
    q1, q2, _, _ = perfect_hinge(rng, 50, j, j, 0.3)
    turn = quat.rot_z(1.1)
    z_a = constraint.heading_measurement(
        constraint.axis_in_reference(q1, j), constraint.axis_in_reference(q2, j)
    )
    z_b = constraint.heading_measurement(
        constraint.axis_in_reference(quat.multiply(turn, q1), j),
        constraint.axis_in_reference(quat.multiply(turn, q2), j),
    )
    assert np.allclose(z_a, z_b)


def test_swapping_the_sensors_inverts_q_rel(rng):
    j = constraint.unit_axis([0.5, 0.5, 0.2])
    delta = 0.9
    q1, q2, _, _ = perfect_hinge(rng, 50, j, j, delta)
    fwd = joint.relative_orientation(q1, q2, np.full(50, delta))
    z_swapped = constraint.heading_measurement(
        constraint.axis_in_reference(q2, j), constraint.axis_in_reference(q1, j)
    )
    ok = np.abs(z_swapped) > 1e-3
    assert np.allclose(np.angle(z_swapped[ok] * np.exp(1j * delta)), 0, atol=1e-9)  # δ → -δ
    back = joint.relative_orientation(q2, q1, np.full(50, -delta))
    assert np.allclose(quat.relative_angle(quat.conj(fwd), back), 0, atol=1e-7)


def test_euler_xyz_decomposes_the_product_of_the_three_rotations(rng):
    a, b, c = rng.uniform(-3, 3, 20), rng.uniform(-1.5, 1.5, 20), rng.uniform(-3, 3, 20)
    q = quat.multiply(
        quat.multiply(quat.from_axis_angle([1.0, 0, 0], a), quat.from_axis_angle([0, 1.0, 0], b)),
        quat.from_axis_angle([0, 0, 1.0], c),
    )
    alpha, beta, gamma = constraint.euler_xyz(q)
    assert np.allclose(alpha, a) and np.allclose(beta, b) and np.allclose(gamma, c)
