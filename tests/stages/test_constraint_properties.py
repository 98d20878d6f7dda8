"""Property-based tests of the constraint's invariants (hypothesis)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import magfree
from magfree import quat
from magfree.stages import constraint, heading, joint
from magfree.stages.hinge import Hinge

from ..hinge_data import perfect_hinge

seeds = st.integers(0, 2**32 - 1)
angles = st.floats(-np.pi, np.pi, allow_nan=False)
axes = st.tuples(*(st.floats(-1, 1, allow_nan=False),) * 3).filter(
    lambda v: np.linalg.norm(v) > 0.2
)
PARAMS = magfree.Settings().heading_params(50.0)


def _hinge(seed, axis1, axis2, delta, n=200):
    rng = np.random.default_rng(seed)
    j1, j2 = constraint.unit_axis(axis1), constraint.unit_axis(axis2)
    q1, q2, q_rel, _ = perfect_hinge(rng, n, j1, j2, delta)
    return j1, j2, q1, q2, q_rel


@settings(max_examples=40, deadline=None)
@given(seeds, axes, axes, angles, angles)
def test_turning_both_reference_frames_leaves_q_rel_unchanged(seed, a1, a2, delta, turn):
    j1, j2, q1, q2, _ = _hinge(seed, a1, a2, delta)
    r = quat.rot_z(turn)
    hinge = Hinge(j1, j2)
    est = heading.estimate_heading(q1, q2, hinge, PARAMS)
    est_t = heading.estimate_heading(quat.multiply(r, q1), quat.multiply(r, q2), hinge, PARAMS)
    q_a = joint.relative_orientation(q1, q2, est.delta)
    q_b = joint.relative_orientation(quat.multiply(r, q1), quat.multiply(r, q2), est_t.delta)
    assert np.max(quat.relative_angle(q_a, q_b)) < 1e-6


@settings(max_examples=40, deadline=None)
@given(seeds, axes, axes, angles)
def test_swapping_the_sensors_inverts_q_rel(seed, a1, a2, delta):
    j1, j2, q1, q2, _ = _hinge(seed, a1, a2, delta)
    fwd = heading.estimate_heading(q1, q2, Hinge(j1, j2), PARAMS)
    back = heading.estimate_heading(q2, q1, Hinge(j2, j1), PARAMS)
    q_fwd = joint.relative_orientation(q1, q2, fwd.delta)
    q_back = joint.relative_orientation(q2, q1, back.delta)
    assert np.max(quat.relative_angle(quat.conj(q_fwd), q_back)) < 1e-6


@settings(max_examples=40, deadline=None)
@given(seeds, axes, axes, angles)
def test_a_perfect_hinge_gives_zero_residual_and_the_true_q_rel(seed, a1, a2, delta):
    j1, j2, q1, q2, q_rel = _hinge(seed, a1, a2, delta)
    est = heading.estimate_heading(q1, q2, Hinge(j1, j2), PARAMS)
    q = joint.relative_orientation(q1, q2, est.delta)
    assert np.max(joint.residual(q, j1, j2)) < 1e-6
    assert np.max(quat.relative_angle(q_rel, q)) < 1e-6
