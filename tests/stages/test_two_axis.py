"""The TwoAxisJoint object: model, window statistics, angles, and its per-sample twins."""

import numpy as np
import pytest

from magfree import quat
from magfree.stages import joint
from magfree.stages.two_axis import TwoAxisJoint

from ..conftest import random_quats

J1 = np.array([0.3, -0.2, 0.9]) / np.linalg.norm([0.3, -0.2, 0.9])
J2 = np.array([0.8, 0.5, -0.1]) / np.linalg.norm([0.8, 0.5, -0.1])


def _universal_zero():
    """A zero pose that puts J2 perpendicular to J1 (a universal joint)."""
    target = np.cross(J1, [0.0, 0.0, 1.0])
    return quat.shortest_arc(J2, target / np.linalg.norm(target))


def _model(alpha, beta, j, gamma=None):
    """``R(j1, α) ⊗ R(n, γ) ⊗ q_ref ⊗ R(j2, β)`` for arrays of angles."""
    q_ref = quat.IDENTITY if j.reference_quat_rel is None else j.reference_quat_rel
    q = quat.multiply(quat.from_axis_angle(j.axis1, alpha), q_ref)
    q = quat.multiply(q, quat.from_axis_angle(j.axis2, beta))
    if gamma is not None:
        n = np.cross(j.axis2_zero, j.axis1)
        n /= np.linalg.norm(n)
        # the residual rotation about n sits between the two axis rotations
        q = quat.multiply(
            quat.multiply(quat.from_axis_angle(j.axis1, alpha), quat.from_axis_angle(n, gamma)),
            quat.multiply(q_ref, quat.from_axis_angle(j.axis2, beta)),
        )
    return q


@pytest.mark.parametrize("ref", [None, "universal"])
def test_angles_recover_the_model_and_the_residual(rng, ref):
    j = TwoAxisJoint(J1, J2, None if ref is None else _universal_zero())
    if ref is not None:
        assert abs(j.c0) < 1e-12
    n = 5000
    alpha = rng.uniform(-3.0, 3.0, n)
    beta = rng.uniform(-1.55, 1.55, n)  # β near ±90°: no gimbal lock in this decomposition
    beta[:10] = np.pi / 2
    gamma = rng.uniform(-0.3, 0.3, n)
    angles, res = j.angles_and_residual(_model(alpha, beta, j))
    np.testing.assert_allclose(angles[:, 0], alpha, atol=1e-9)
    np.testing.assert_allclose(angles[:, 1], beta, atol=1e-9)
    np.testing.assert_allclose(res, 0.0, atol=1e-9)
    angles, res = j.angles_and_residual(_model(alpha, beta, j, gamma))
    np.testing.assert_allclose(angles, np.column_stack((alpha, beta)), atol=1e-9)
    # γ changes the angle between the axes by |γ|
    v = quat.rotate(_model(alpha, beta, j, gamma), j.axis2)
    change = np.arccos(np.clip(v @ j.axis1, -1, 1)) - np.arccos(j.c0)
    np.testing.assert_allclose(np.abs(res), np.abs(change), atol=1e-9)
    # the projection onto the model removes γ only
    np.testing.assert_allclose(
        quat.relative_angle(j.model_quat(angles), _model(alpha, beta, j)), 0.0, atol=1e-6
    )
    mid = j.quat_middle(angles[:, 0])
    np.testing.assert_allclose(
        quat.relative_angle(mid, quat.from_axis_angle(j.axis1, alpha)), 0.0, atol=1e-7
    )


def test_parallel_axes_are_refused():
    with pytest.raises(ValueError, match="hinge, track it with dof=1"):
        TwoAxisJoint(J1, J1)
    with pytest.raises(ValueError, match="from parallel"):
        TwoAxisJoint([1, 0, 0], [-0.999, 0.04, 0.0] / np.linalg.norm([0.999, 0.04, 0]))


def test_measurement_is_the_constraint_and_sums_give_the_cost(rng):
    j = TwoAxisJoint(J1, J2, _universal_zero())
    n, block = 600, 5
    # orientations of a perfect joint with a known heading offset
    alpha, beta = rng.uniform(-2, 2, n), rng.uniform(-1, 1, n)
    q_rel = _model(alpha, beta, j)
    q1 = random_quats(rng, n)
    delta_true = 0.7
    # q_E2_S2 = R_z(-δ) ⊗ q_E1_S1 ⊗ q_S1_S2 (eq. 1 solved for q2)
    q2 = quat.multiply(quat.rot_z(-delta_true), quat.multiply(q1, q_rel))
    w, d = j.measurements(q1, q2)
    r = (np.exp(1j * delta_true) * w).real + d
    np.testing.assert_allclose(r, 0.0, atol=1e-12)
    np.testing.assert_allclose(
        joint.relative_orientation(q1, q2, np.full(n, delta_true)) * np.sign(q_rel[:, :1]),
        q_rel * np.sign(q_rel[:, :1]),
        atol=1e-9,
    )
    # window sums: cost, gradient and curvature equal the direct sums at any δ
    rest = rng.random(n) < 0.2
    sums = j.window_sums(w, d, block, 0.1, rest)
    assert len(sums) == n // block
    om = np.where(rest, 0.1, 1.0).reshape(-1, block)
    for delta in (-2.0, 0.1, delta_true, 3.0):
        r = ((np.exp(1j * delta) * w).real + d).reshape(-1, block)
        dr = (-(np.exp(1j * delta) * w).imag).reshape(-1, block)
        np.testing.assert_allclose(j.cost(sums, delta), (om * r * r).sum(1), atol=1e-10)
        g, h = j.gradient_curvature(sums, delta)
        np.testing.assert_allclose(g, (om * r * dr).sum(1), atol=1e-10)
        np.testing.assert_allclose(h, (om * dr * dr).sum(1), atol=1e-10)
    np.testing.assert_allclose(j.cost(sums, delta_true), 0.0, atol=1e-10)
    # not finite orientations measure nothing
    q1[3] = np.nan
    w, d = j.measurements(q1, q2)
    assert w[3] == 0 and d[3] == 0 and np.isfinite(w).all()


def test_per_sample_twins_match_the_vectorised_forms(rng):
    j = TwoAxisJoint(J1, J2, _universal_zero())
    n = 40
    q1, q2 = random_quats(rng, n), random_quats(rng, n)
    delta = rng.uniform(-np.pi, np.pi, n)
    q_rel = j.relative_orientation(q1, q2, delta)
    w, d = j.measurements(q1, q2)
    angles, res = j.angles_and_residual(q_rel)
    for k in range(n):
        t1, t2 = tuple(q1[k].tolist()), tuple(q2[k].tolist())
        wr, wi, dk = j.measurement_1(t1, t2)
        assert abs(complex(wr, wi) - w[k]) < 1e-12 and abs(dk - d[k]) < 1e-12
        q = j.relative_orientation_1(t1, t2, float(delta[k]))
        np.testing.assert_allclose(q, q_rel[k], atol=1e-12)
        a, b, g = j.angles_and_residual_1(q)
        np.testing.assert_allclose([a, b, g], [*angles[k], res[k]], atol=1e-12)


def test_with_angle_sets_the_angle_and_keeps_both_angles(rng):
    j = TwoAxisJoint(J1, J2, _universal_zero())
    k = j.with_angle(np.radians(84.0))
    assert np.degrees(np.arccos(k.c0)) == pytest.approx(84.0, abs=1e-9)
    np.testing.assert_allclose(k.axis1, j.axis1)
    np.testing.assert_allclose(k.axis2, j.axis2)
    alpha, beta = rng.uniform(-1.5, 1.5, (2, 50))
    q = _model(alpha, beta, j, gamma=np.zeros(50))
    (a_j, r_j), (a_k, r_k) = j.angles_and_residual(q), k.angles_and_residual(q)
    np.testing.assert_allclose(a_k, a_j, atol=1e-9)  # α, β as before
    # γ by the difference: the pose has its axes 6° further apart than the new model
    np.testing.assert_allclose(r_k, r_j - np.radians(6.0), atol=1e-9)
    # a pose of the new model has no residual in it
    np.testing.assert_allclose(k.angles_and_residual(k.model_quat(a_k))[1], 0.0, atol=1e-9)


def test_angle_sums_give_the_window_sums_at_any_angle(rng):
    j = TwoAxisJoint(J1, J2, _universal_zero())
    q1, q2 = random_quats(rng, 60), random_quats(rng, 60)
    q1[7] = np.nan  # a dropout measures nothing
    rest = rng.random(60) < 0.3
    for c in (j.c0, 0.2, -0.1):
        k = j.with_angle(np.arccos(c))
        w, d = k.measurements(q1, q2)
        want = TwoAxisJoint.window_sums(w, d, 6, 0.1, rest)
        got = j.angle_sums(*j.measurements(q1, q2), 6, 0.1, rest).at(k.c0)
        for name in ("S1", "S2", "T", "U"):
            np.testing.assert_allclose(getattr(got, name), getattr(want, name), atol=1e-12)


def test_outputs_of_pairs_are_the_outputs_one_by_one(rng):
    j = TwoAxisJoint(J1, J2, _universal_zero())
    q1, q2 = random_quats(rng, 300), random_quats(rng, 300)
    e = np.exp(0.5j * rng.uniform(-3, 3, 300))
    e[5] = np.nan  # no heading yet: no output
    C1, C2 = j.axis_pairs(q1, q2)
    q_rel, angles, res, middle = j.outputs_of_pairs(C1, C2, e)
    np.testing.assert_allclose(q_rel, j.relative_orientation_of_pairs(C1, C2, e), atol=1e-12)
    want_angles, want_res = j.angles_and_residual(q_rel)
    np.testing.assert_allclose(angles, want_angles, atol=1e-9)
    np.testing.assert_allclose(res, want_res, atol=1e-9)
    np.testing.assert_allclose(middle, j.quat_middle(want_angles[:, 0]), atol=1e-9)
    assert np.isnan(q_rel[5]).all() and np.isnan(angles[5]).all() and np.isnan(middle[5]).all()
