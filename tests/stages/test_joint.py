import numpy as np

from magfree import quat
from magfree.stages import constraint, joint

from ..conftest import random_quats


def test_single_sample_twin_matches(rng):
    j1 = constraint.unit_axis([0.3, -0.2, 0.9])
    j2 = constraint.unit_axis([0.8, 0.5, -0.1])
    q = random_quats(rng, 50)
    M = tuple(tuple(r) for r in joint.hinge_map(j1, j2).tolist())
    angles = joint.joint_angle(q, j1, j2)
    res = joint.residual(q, j1, j2)
    for k in range(50):
        alpha, r = joint.angle_and_residual_1(tuple(q[k].tolist()), M)
        assert np.isclose(alpha, angles[k], atol=1e-12)
        assert np.isclose(r, res[k], atol=1e-12)


def test_residual_is_the_angle_between_the_mapped_axes(rng):
    j1 = constraint.unit_axis([0.0, 1.0, 0.0])
    j2 = constraint.unit_axis([1.0, 0.0, 0.0])
    q = random_quats(rng, 30)
    m = quat.rotate(q, j2)
    assert np.allclose(joint.residual(q, j1, j2), np.arccos(np.clip(m @ j1, -1, 1)), atol=1e-7)
    exact = quat.shortest_arc(j2, j1)
    assert np.isclose(joint.residual(exact[None], j1, j2)[0], 0.0, atol=1e-12)


def test_hinge_outputs_equal_eq1_angle_and_residual(rng):
    # the batch path's eq. (1) in axis frames against the plain one, over several blocks
    n = 9000
    q1 = quat.normalize(rng.normal(size=(n, 4)))
    q2 = quat.normalize(rng.normal(size=(n, 4)))
    j1, j2 = constraint.unit_axis([0.3, -0.5, 0.8]), constraint.unit_axis([-0.7, 0.1, 0.4])
    delta = rng.uniform(-4.0, 4.0, n)
    frames = constraint.HingeFrames.from_axes(j1, j2)
    F1, F2 = frames.pair_matrices
    C1, C2 = constraint.axis_pairs(q1, F1), constraint.axis_pairs(q2, F2)
    q_rel, alpha, res = joint.hinge_outputs(C1, C2, np.exp(0.5j * delta), joint.pair_map(frames))
    expected = joint.relative_orientation(q1, q2, delta)
    alpha_ref, res_ref = joint.angle_and_residual(expected, j1, j2)
    assert np.allclose(q_rel, expected, atol=1e-12)
    assert np.allclose(np.angle(np.exp(1j * (alpha - alpha_ref))), 0.0, atol=1e-9)
    assert np.allclose(res, res_ref, atol=1e-9)


def test_projection_onto_the_hinge(rng):
    from ..hinge_data import perfect_hinge

    j1 = constraint.unit_axis([0.3, -0.2, 0.9])
    j2 = constraint.unit_axis([0.8, 0.5, -0.1])
    _, _, q_rel, _ = perfect_hinge(rng, 200, j1, j2, 0.3)
    # a perfect hinge stays as it is (up to sign)
    p = joint.project_onto_hinge(q_rel, j1, j2)
    assert np.allclose(quat.relative_angle(p, q_rel), 0.0, atol=1e-7)
    # a small swing on top is removed: the result is a hinge again, with the input's own
    # joint angle, nearer to the input than the true hinge pose is and nearer to that pose
    swing = quat.from_rotvec(rng.normal(scale=0.05, size=(200, 3)))
    noisy = quat.multiply(q_rel, swing)
    p = joint.project_onto_hinge(noisy, j1, j2)
    assert np.allclose(joint.residual(p, j1, j2), 0.0, atol=1e-7)
    angle = joint.joint_angle(noisy, j1, j2)
    assert np.allclose(np.angle(np.exp(1j * (joint.joint_angle(p, j1, j2) - angle))), 0, atol=1e-9)
    assert np.mean(quat.relative_angle(p, noisy)) < np.mean(quat.relative_angle(q_rel, noisy))
    # within second order in the swing, the nearest hinge rotation (the twist) — and its sign
    M = joint.hinge_map(j1, j2)
    twist = noisy @ M.T
    twist[:, 2:] = 0.0
    twist = (twist / np.linalg.norm(twist, axis=1, keepdims=True)) @ M
    assert np.all(quat.relative_angle(p, twist) < 0.05**2 * 10)
    assert np.all(np.sum(p * noisy, axis=1) > 0)
    # the per-sample twin gives the same
    rows = tuple(tuple(r) for r in M.tolist())
    one = np.array([joint.project_onto_hinge_1(tuple(q), rows) for q in noisy.tolist()])
    assert np.allclose(one, p, atol=1e-12)
    assert np.mean(quat.relative_angle(p, q_rel)) < 0.8 * np.mean(quat.angle(swing))
    noisy[3] = np.nan
    assert np.isnan(joint.project_onto_hinge(noisy, j1, j2)[3]).all()
