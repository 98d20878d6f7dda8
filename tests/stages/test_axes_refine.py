"""``stages.axes_refine``: given hinge axes refined from the motion, on simulated hinges."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import magfree
from magfree.sim.simulate import simulate_hinge
from magfree.stages.axes_estimator import HingeAxisEstimator
from magfree.stages.axes_refine import AxesRefinement, given, refine_axes, zero_pose
from magfree.stages.axes_sign import angle_deg
from magfree.stages.hinge import Hinge


def tilted(v: np.ndarray, deg: float, seed: int) -> np.ndarray:
    """``v`` turned by ``deg`` towards a random direction perpendicular to it."""
    p = np.cross(v, np.random.default_rng(seed).normal(size=3))
    p /= np.linalg.norm(p)
    th = np.radians(deg)
    return np.cos(th) * v + np.sin(th) * p


def _estimator(rec) -> HingeAxisEstimator:
    r = magfree.track(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2)
    est = HingeAxisEstimator(rec.rate)
    est.update_batch(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, quat1=r.quat1, quat2=r.quat2)
    return est


@pytest.fixture(scope="module")
def minute():
    return simulate_hinge(duration=60.0, rate=100.0, seed=3)


@pytest.fixture(scope="module")
def est(minute):
    return _estimator(minute)


@pytest.mark.parametrize("off", [1.5, 2.0, 4.0])
def test_from_axes_a_few_degrees_off_to_the_truth(minute, est, off):
    rec = minute
    g1, g2 = tilted(rec.axis1, off, 1), tilted(rec.axis2, off, 2)
    r = refine_axes(est, g1, g2, 1.0, 5.0)
    assert r.refined and r.method == "refined" and not r.reason
    assert angle_deg(r.axis1, rec.axis1) < 0.3 and angle_deg(r.axis2, rec.axis2) < 0.3
    np.testing.assert_allclose(r.moved_deg, [angle_deg(g1, r.axis1), angle_deg(g2, r.axis2)])
    assert (r.moved_deg > off - 0.4).all() and (r.moved_deg < off + 0.4).all()
    assert (r.std_deg < 1.0).all() and (r.quarters_deg < 1.0).all()
    np.testing.assert_array_equal(r.given1, g1)
    assert "tracked with the refined axes" in r.message()  # beyond their uncertainty: said


def test_exact_axes_agree_and_stay(minute, est):
    rec = minute
    r = refine_axes(est, rec.axis1, rec.axis2, 1.0, 5.0)
    assert not r.refined and r.agrees and not r.contradicted and r.message() == ""
    assert (r.moved_deg <= r.std_deg).all() and (r.moved_deg < 0.3).all()
    np.testing.assert_array_equal(r.axis1, rec.axis1)
    assert "agree with the motion" in r.reason


def test_the_sign_pairing_given_is_kept(minute, est):
    rec = minute
    for sign in (1.0, -1.0):  # both axes flipped: the same hinge
        g1, g2 = sign * tilted(rec.axis1, 2.0, 1), sign * tilted(rec.axis2, 2.0, 2)
        r = refine_axes(est, g1, g2, 1.0, 5.0)
        assert r.refined and float(r.axis1 @ g1) > 0 and float(r.axis2 @ g2) > 0
        assert angle_deg(r.axis1, sign * rec.axis1) < 0.3


def test_axes_far_off_are_kept_and_the_user_warned(minute, est):
    rec = minute
    g1, g2 = tilted(rec.axis1, 12.0, 1), tilted(rec.axis2, 12.0, 2)
    r = refine_axes(est, g1, g2, 1.0, 5.0)
    assert not r.refined and r.contradicted
    np.testing.assert_array_equal(r.axis1, g1)
    assert angle_deg(r.estimate1, rec.axis1) < 0.3  # the motion knows better, and says so
    assert "check the axes" in r.message() and "5°" in r.message()


def test_a_soft_mount_reads_a_moderate_contradiction_as_turned_sensors(minute, est):
    rec = minute
    g1, g2 = tilted(rec.axis1, 12.0, 1), tilted(rec.axis2, 12.0, 2)
    r = refine_axes(est, g1, g2, 1.0, 5.0, soft_mount=True)
    assert not r.refined and r.turned and not r.contradicted and r.message() == ""
    np.testing.assert_array_equal(r.axis1, g1)  # kept: the segments' axes, the joint model
    assert "turned on the segments" in r.reason and "check the axes" not in r.reason
    assert "turned on the segments" in r.summary()
    # beyond SOFT_TURN_DEG a wrong axis or frame is likelier: still the warning
    far1, far2 = tilted(rec.axis1, 30.0, 1), tilted(rec.axis2, 30.0, 2)
    r = refine_axes(est, far1, far2, 1.0, 5.0, soft_mount=True)
    if not r.contradicted:  # the fit from 30° off may not reach the truth: then unidentified
        assert not r.turned and not r.refined
    else:
        assert not r.turned and "check the axes" in r.message()


def test_little_motion_keeps_the_axes_with_a_note_only():
    rec = simulate_hinge(duration=60.0, rate=100.0, seed=3, joint_amplitude=0.02)
    r = refine_axes(_estimator(rec), rec.axis1, rec.axis2, 1.0, 5.0)
    assert not r.refined and not r.contradicted and r.message() == ""
    assert "barely moved" in r.reason or "does not identify" in r.reason
    short = simulate_hinge(duration=12.0, rate=100.0, seed=3)
    r = refine_axes(_estimator(short), short.axis1, short.axis2, 1.0, 5.0)
    assert not r.refined and "too little" in r.reason and r.message() == ""
    assert np.isnan(r.moved_deg).all()


def test_a_joint_whose_parts_disagree_is_not_refined(minute, est):
    # the quarter check: half the recording about one hinge, half about another 4° away — no
    # fixed hinge fits it, whatever the curvature of the whole says
    rec = minute
    r_whole = refine_axes(est, rec.axis1, rec.axis2, 1.0, 5.0)
    assert r_whole.agrees  # identified on its own
    other = simulate_hinge(duration=60.0, rate=100.0, seed=3, axis1=tuple(tilted(rec.axis1, 4, 5)))
    both = HingeAxisEstimator(rec.rate)
    for part in (rec, other):
        q = magfree.track(
            part.gyr1, part.acc1, part.gyr2, part.acc2, part.rate, part.axis1, part.axis2
        )
        both.update_batch(part.gyr1, part.acc1, part.gyr2, part.acc2, quat1=q.quat1, quat2=q.quat2)
    r = refine_axes(both, rec.axis1, rec.axis2, 1.0, 5.0)
    # the whole recording's own std sees the misfit here already (the quarters are then not
    # checked); where it does not, the quarters' scatter is added
    assert not r.refined and "does not identify" in r.reason and np.max(r.std_deg) > 1.0


def test_zero_pose_is_where_the_hinge_frames_coincide():
    rng = np.random.default_rng(0)
    for _ in range(5):
        a1, a2 = (v / np.linalg.norm(v) for v in rng.normal(size=(2, 3)))
        q0 = zero_pose(a1, a2)
        alpha, res = Hinge(a1, a2).angle_and_residual(q0[None])
        assert abs(alpha[0]) < 1e-12 and abs(res[0]) < 1e-7


def test_given_is_an_echo():
    r = given(np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), "switched off")
    assert isinstance(r, AxesRefinement) and r.method == "given" and r.message() == ""
    assert "switched off" in r.summary()


def test_a_joint_that_changes_its_hinge_is_not_blamed_on_too_little_motion():
    # the same varied motion as the minute above, but sensor 2 turns by 8° on its segment
    # after 60 s: the whole recording fits no hinge (std 5°, the quarters not checked). The
    # reason must not say only that the motion was not varied enough: it was
    rec = simulate_hinge(duration=120.0, rate=100.0, seed=3)
    side = np.cross(rec.axis2, (0.0, 0.0, 1.0))
    turn = Rotation.from_rotvec(np.radians(8.0) * side / np.linalg.norm(side))
    gyr2, acc2 = rec.gyr2.copy(), rec.acc2.copy()
    gyr2[6000:], acc2[6000:] = turn.apply(gyr2[6000:]), turn.apply(acc2[6000:])
    g1, g2 = tilted(rec.axis1, 2.0, 1), tilted(rec.axis2, 2.0, 2)
    r = magfree.track(rec.gyr1, rec.acc1, gyr2, acc2, rec.rate, g1, g2)
    ref = r.axes_refinement
    assert not ref.refined and "does not identify" in ref.reason
    assert "does not fit one hinge throughout" in ref.reason
