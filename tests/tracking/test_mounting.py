"""The declared mounting (Settings.mount): the segments' relative orientation it reports."""

from __future__ import annotations

from contextlib import nullcontext

import numpy as np
import pytest

import magfree
from magfree import Settings
from magfree.evaluation import evaluate
from magfree.sim.simulate import simulate_hinge
from magfree.stages import joint
from magfree.stages.two_axis import TwoAxisJoint

SOFT = Settings(mount="soft")


@pytest.fixture(scope="module")
def wobbly():
    """Sensors on soft tissue: the segments form a perfect hinge, the sensors wobble on them."""
    return simulate_hinge(duration=60.0, rate=100.0, seed=2, wobble_rms=0.04)


def _args(rec):
    return rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2


def _mean(rec, q):
    return evaluate.summarize(evaluate.orientation_error_deg(rec.quat_rel, q), rec.rate).mean


@pytest.mark.parametrize("causal", [False, True])
def test_soft_mount_is_nearer_the_segments_on_soft_tissue(wobbly, causal):
    rigid = magfree.track(*_args(wobbly), causal=causal)
    soft = magfree.track(*_args(wobbly), causal=causal, settings=SOFT)
    assert rigid.mount == "rigid" and soft.mount == "soft"
    floor = _mean(wobbly, evaluate.oracle_quat_rel(soft.quat1, soft.quat2, wobbly.quat_rel))
    # the segments' truth: the soft mount goes below the heading-oracle floor, rigid cannot
    assert _mean(wobbly, soft.quat_rel_segments) < 0.7 * _mean(wobbly, rigid.quat_rel_segments)
    assert _mean(wobbly, soft.quat_rel_segments) < 0.8 * floor < _mean(wobbly, rigid.quat_rel)
    # the tracking is the same: eq. (1), δ and the joint angle do not depend on the mount
    np.testing.assert_array_equal(soft.quat_rel, rigid.quat_rel)
    np.testing.assert_array_equal(soft.joint_angle, rigid.joint_angle)
    np.testing.assert_array_equal(soft.heading_offset, rigid.heading_offset)
    # ... and the reported quaternion is the hinge at exactly that joint angle
    q = soft.quat_rel_segments
    assert np.nanmax(joint.residual(q, soft.axis1, soft.axis2)) < 1e-7
    angle = joint.joint_angle(q, soft.axis1, soft.axis2, soft.reference_quat_rel)
    assert np.nanmax(np.abs(np.angle(np.exp(1j * (angle - soft.joint_angle))))) < 1e-9


@pytest.mark.parametrize("causal", [False, True])
def test_rigid_mount_leaves_the_output_as_it_was(causal):
    rec = simulate_hinge(duration=30.0, rate=100.0, seed=7)  # rigid sensors
    default = magfree.track(*_args(rec), causal=causal)
    rigid = magfree.track(*_args(rec), causal=causal, settings=Settings(mount="rigid"))
    assert default.mount == rigid.mount == "rigid"
    assert rigid.quat_rel_segments is rigid.quat_rel  # eq. (1), nothing removed
    np.testing.assert_array_equal(rigid.quat_rel, default.quat_rel)
    np.testing.assert_array_equal(rigid.joint_angle, default.joint_angle)


def test_the_mount_is_refused_unless_rigid_or_soft():
    with pytest.raises(ValueError, match=r"Settings.mount: must be 'rigid' .* got 'foam'"):
        Settings(mount="foam")


def _by_samples(tr, rec, n):
    out = []
    for k in range(n):
        tr.update(rec.gyr1[k], rec.acc1[k], rec.gyr2[k], rec.acc2[k])
        out.append(tr.quat_rel_segments.copy())
    return np.array(out)


@pytest.mark.parametrize("given", [True, False])
def test_tracker_per_sample_and_per_chunk_give_the_same_projection(wobbly, given):
    n = 3000
    axes = (wobbly.axis1, wobbly.axis2) if given else (None, None)
    one = _by_samples(magfree.HingeTracker(wobbly.rate, *axes, SOFT), wobbly, n)
    tr = magfree.HingeTracker(wobbly.rate, *axes, SOFT)
    for a, b in ((0, 5), (5, 700), (700, n)):  # a few samples (looped) and longer chunks
        tr.update_batch(wobbly.gyr1[a:b], wobbly.acc1[a:b], wobbly.gyr2[a:b], wobbly.acc2[a:b])
        c = tr.last_chunk
        assert c.mount == "soft" and c.quat_rel_joint is not None
        assert np.array_equal(np.isnan(one[a:b, 0]), np.isnan(c.quat_rel_segments[:, 0]))
        ok = np.isfinite(one[a:b, 0])
        err = evaluate.orientation_error_deg(one[a:b][ok], c.quat_rel_segments[ok])
        assert err.size == 0 or err.max() < 1e-6
    assert np.isfinite(one[-1]).all()  # the online axes converged within the 30 s
    # each sample projected onto the hinge of the axes in use then: with given axes one hinge;
    # online the axes are refreshed while tracking, the last ones are not those of every sample
    res = np.degrees(joint.residual(c.quat_rel_segments, tr.axis1, tr.axis2))
    assert (np.nanmax(res) < 1e-6) == given
    # and a causal track() keeps the tracker's own, not one made afterwards with the last axes
    with nullcontext() if given else pytest.warns(magfree.MagfreeWarning, match="online"):
        r = magfree.track(*_args(wobbly)[:5], *axes, causal=True, settings=SOFT)
    q = r.quat_rel_joint_causal
    assert q is not None and r.quat_rel_segments is q


def test_a_rigid_tracker_computes_no_projection(wobbly):
    tr = magfree.HingeTracker(wobbly.rate, wobbly.axis1, wobbly.axis2)
    q = tr.update_batch(wobbly.gyr1[:500], wobbly.acc1[:500], wobbly.gyr2[:500], wobbly.acc2[:500])
    assert tr.last_chunk.mount == "rigid" and tr.last_chunk.quat_rel_joint is None
    assert tr.last_chunk.quat_rel_segments is q and tr.quat_rel_segments is tr.quat_rel


def test_two_axis_soft_mount_keeps_both_angles():
    rec = simulate_hinge(duration=40.0, rate=100.0, seed=3, dof=2, wobble_rms=0.04)
    kw = dict(dof=2, reference_quat_rel=rec.quat_rel_zero)
    with pytest.warns(magfree.MagfreeWarning):
        rigid = magfree.track(*_args(rec), **kw)
        soft = magfree.track(*_args(rec), settings=SOFT, **kw)
    np.testing.assert_array_equal(soft.joint_angles, rigid.joint_angles)
    assert _mean(rec, soft.quat_rel_segments) < _mean(rec, rigid.quat_rel_segments)
    # the model at the reported angles: decomposed again, the same angles and no residual γ
    model = TwoAxisJoint(soft.axis1, soft.axis2, soft.reference_quat_rel)
    if soft.axes_angle is not None and soft.axes_angle.angle_deg != soft.axes_angle.given_deg:
        model = model.with_angle(np.radians(soft.axes_angle.angle_deg))
    angles, gamma = model.angles_and_residual(soft.quat_rel_segments)
    ok = np.isfinite(angles[:, 0])
    d = np.angle(np.exp(1j * (angles[ok] - soft.joint_angles[ok])))
    assert np.abs(d).max() < 1e-9 and np.abs(gamma[ok]).max() < 1e-9
    # causally, per sample and per chunk alike (their 2-DoF filters are twins to ~1e-6 rad)
    one = _by_samples(magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2, SOFT, **kw), rec, 2500)
    tr = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2, SOFT, **kw)
    tr.update_batch(rec.gyr1[:2500], rec.acc1[:2500], rec.gyr2[:2500], rec.acc2[:2500])
    ok = np.isfinite(one[:, 0])
    assert ok[-500:].all()
    err = evaluate.orientation_error_deg(one[ok], tr.last_chunk.quat_rel_segments[ok])
    assert err.max() < 1e-3
