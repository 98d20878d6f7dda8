"""``track(..., dof=2)``: two-axis joints through the library's entry point."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

import magfree
from magfree.evaluation import evaluate
from magfree.sim.simulate import simulate_hinge


def _track(rec, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", magfree.MagfreeWarning)  # tested below, and in r.warnings
        return _track_warned(rec, **kw)


def _track_warned(rec, **kw):
    return magfree.track(
        rec.gyr1,
        rec.acc1,
        rec.gyr2,
        rec.acc2,
        rec.rate,
        axis1=rec.axis1,
        axis2=rec.axis2,
        dof=2,
        **kw,
    )


@pytest.fixture(scope="module")
def chain():
    """Two hinges in series, the middle segment without a sensor: 10 min at 40 Hz."""
    return simulate_hinge(duration=600.0, rate=40.0, seed=21, dof=2, middle_length=(0, 0, 0.25))


@pytest.mark.parametrize("causal", [False, True], ids=["offline", "causal"])
def test_a_chain_over_ten_minutes_is_at_its_floor_with_the_right_angles(chain, causal):
    rec = chain
    r = _track(rec, causal=causal, reference_quat_rel=rec.quat_rel_zero)
    assert r.dof == 2 and r.causal == causal
    if causal:  # no output until the global search has decided, and the user is told
        assert any("found by the global search after" in w for w in r.warnings)
        assert np.isnan(r.quat_rel[0]).all()
    assert r.joint_angles.shape == (rec.t.size, 2) and r.quat_middle.shape == (rec.t.size, 4)
    err = evaluate.orientation_error_deg(rec.quat_rel, r.quat_rel)
    floor = evaluate.orientation_error_deg(
        rec.quat_rel, evaluate.oracle_quat_rel(r.quat1, r.quat2, rec.quat_rel)
    )
    skip = int(5 * rec.rate)
    margin = 0.1  # the issue: within 0.1° of the floor, offline and causal
    assert np.nanmean(err[skip:]) <= floor[skip:].mean() + margin
    last = slice(-int(60 * rec.rate), None)  # no drift over 10 min
    assert np.nanmean(err[last]) <= floor[last].mean() + margin
    # α about axis1, β about axis2, with their signs, counted from the zero pose
    wrapped = np.angle(np.exp(1j * (r.joint_angles - rec.joint_angles)))
    assert np.degrees(np.nanmean(np.abs(wrapped[skip:]), axis=0)).max() < 1.0
    np.testing.assert_array_equal(r.joint_angle, r.joint_angles[:, 0])
    mid = evaluate.orientation_error_deg(rec.quat_middle, r.quat_middle)
    assert np.nanmean(mid[skip:]) < 1.0
    # the projection onto the model is within the residual of quat_rel
    gap = evaluate.orientation_error_deg(r.quat_rel, r.quat_rel_joint)
    np.testing.assert_allclose(gap[skip:], np.degrees(np.abs(r.residual[skip:])), atol=1e-6)


def test_given_no_zero_pose_the_angles_count_from_the_identity():
    rec = simulate_hinge(duration=30.0, rate=50.0, seed=2, dof=2)
    r = _track(rec)
    model = magfree.stages.two_axis.TwoAxisJoint(rec.axis1, rec.axis2)
    np.testing.assert_allclose(r.joint_angles, model.angles_and_residual(r.quat_rel)[0])


def test_refusals_name_the_problem():
    rec = simulate_hinge(duration=10.0, rate=50.0, seed=1, dof=2)
    g = (rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate)
    with pytest.raises(ValueError, match="dof=2 needs both axes"):
        magfree.track(*g, dof=2)
    with pytest.raises(ValueError, match="that joint is a hinge, track it with dof=1"):
        magfree.track(*g, axis1=rec.axis1, axis2=rec.axis1, dof=2)
    with pytest.raises(ValueError, match="dof: must be 1"):
        magfree.track(*g, axis1=rec.axis1, axis2=rec.axis2, dof=3)
    still = simulate_hinge(duration=20.0, rate=50.0, seed=1, dof=2, phases=(("rest", 20.0),))
    for causal in (False, True):
        with pytest.raises(ValueError, match="heading offset: heading offset ambiguous"):
            _track(still, causal=causal)
    # a wrong zero pose (90° about x: the axes 51° apart instead of 90°): also ambiguous, and
    # the refusal names the axes and the zero pose beside the motion
    moving = simulate_hinge(duration=30.0, rate=50.0, seed=1, dof=2)
    tilted = (np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0)
    for causal in (False, True):
        with pytest.raises(ValueError, match="or axis1/axis2 or the zero pose do not fit"):
            _track(moving, causal=causal, reference_quat_rel=tilted)


@pytest.mark.parametrize("causal", [False, True])
def test_swapped_axes_are_said_not_to_fit(causal):
    # axis1 and axis2 swapped (both unit, 90° apart, so every other check passes): the
    # relative orientation is several degrees off and α, β are tens of degrees off; correct
    # axes on the same recording are not warned about
    rec = simulate_hinge(duration=60.0, rate=50.0, seed=1, dof=2)
    right = _track(rec, causal=causal)
    assert not any("do not fit" in w for w in right.warnings)
    swapped = dataclasses.replace(rec, axis1=rec.axis2, axis2=rec.axis1)
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always", magfree.MagfreeWarning)
        r = _track_warned(swapped, causal=causal)
    (note,) = [w for w in r.warnings if "do not fit" in w]
    assert note.startswith("the given joint axes do not fit the motion: median")
    assert any(str(w.message) == note for w in said)  # issued as a warning too
    assert "the two axes swapped" in note and "leave them out" not in note


def test_both_axes_vertical_is_warned_with_its_time_span():
    phases = (("motion", 20.0), ("vertical", 20.0), ("motion", 20.0))
    rec = simulate_hinge(rate=50.0, seed=2, dof=2, phases=phases)
    with pytest.warns(magfree.MagfreeWarning, match="both axes near vertical"):
        r = _track_warned(rec)
    (note,) = [w for w in r.warnings if "not observable" in w]
    assert "2" in note and "both axes near vertical" in note
    assert r.rating[rec.phase_mask("vertical")].min() < 0.25


def test_a_start_with_both_axes_vertical_waits_for_motion_that_fixes_the_heading():
    # with both axes near vertical the cost has one minimum, but a flat one (δ ± 20–35°):
    # the causal start waits for the motion (it started there, tens of degrees off), and
    # a recording that never leaves that pose is refused offline with the reason
    rec = simulate_hinge(rate=50.0, seed=3, dof=2, phases=(("vertical", 30.0), ("motion", 30.0)))
    r = _track(rec, causal=True, reference_quat_rel=rec.quat_rel_zero)
    (note,) = [w for w in r.warnings if "found by the global search" in w]
    assert float(note.split("after ")[1].split(" s")[0]) >= 30.0
    err = evaluate.orientation_error_deg(rec.quat_rel, r.quat_rel)
    assert np.nanmean(err[rec.phase_mask("motion")]) < 1.5
    still = simulate_hinge(rate=50.0, seed=3, dof=2, phases=(("vertical", 60.0),))
    with pytest.raises(ValueError, match=r"known only to ± \d+° \(both axes near vertical"):
        _track(still, reference_quat_rel=still.quat_rel_zero)


def test_the_hinge_path_is_unchanged():
    rec = simulate_hinge(duration=20.0, rate=50.0, seed=3)
    a = magfree.track(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2)
    b = magfree.track(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2, dof=1)
    np.testing.assert_array_equal(a.quat_rel, b.quat_rel)
    assert a.dof == 1 and a.joint_angles is None and a.quat_middle is None
    np.testing.assert_array_equal(a.quat_rel_joint, a.quat_rel_hinge)


def test_the_angle_between_the_axes_is_estimated_offline_and_can_be_given_or_kept():
    from magfree.stages.two_axis import TwoAxisJoint

    # the real axes 86° apart, given as the simulator's default 90° zero pose
    rec0 = simulate_hinge(duration=90.0, rate=40.0, seed=5, dof=2)
    given = TwoAxisJoint(rec0.axis1, rec0.axis2, rec0.quat_rel_zero)
    truth = given.with_angle(np.radians(86.0))
    rec = simulate_hinge(
        duration=90.0, rate=40.0, seed=5, dof=2, quat_rel_zero=tuple(truth.reference_quat_rel)
    )
    skip = int(5 * rec.rate)

    def error(r):
        return np.nanmean(evaluate.orientation_error_deg(rec.quat_rel, r.quat_rel)[skip:])

    r = _track(rec, reference_quat_rel=rec0.quat_rel_zero)
    a = r.axes_angle
    assert a.estimated and a.given_deg == pytest.approx(90.0) and abs(a.angle_deg - 86.0) < 0.3
    assert any("estimated from the motion" in w for w in r.warnings)  # 4° off: the user is told
    floor = evaluate.orientation_error_deg(
        rec.quat_rel, evaluate.oracle_quat_rel(r.quat1, r.quat2, rec.quat_rel)
    )[skip:].mean()
    assert error(r) <= floor + 0.1
    # the model the outputs use is the estimated one: α, β and the projection follow it
    wrapped = np.angle(np.exp(1j * (r.joint_angles - rec.joint_angles)))
    assert np.degrees(np.nanmean(np.abs(wrapped[skip:]), axis=0)).max() < 1.0
    gap = evaluate.orientation_error_deg(r.quat_rel, r.quat_rel_joint)
    np.testing.assert_allclose(gap[skip:], np.degrees(np.abs(r.residual[skip:])), atol=1e-6)
    # switched off: the given angle, and the 4° read as heading
    off = _track(
        rec,
        reference_quat_rel=rec0.quat_rel_zero,
        settings=magfree.Settings(axes_angle_estimate=False),
    )
    assert not off.axes_angle.estimated and off.axes_angle.angle_deg == pytest.approx(90.0)
    assert error(off) > floor + 2.0
    # given by the user: used offline and causally, not estimated
    for causal in (False, True):
        mine = _track(
            rec,
            causal=causal,
            reference_quat_rel=rec0.quat_rel_zero,
            settings=magfree.Settings(axes_angle_deg=86.0),
        )
        assert mine.axes_angle.method == "given" and mine.axes_angle.angle_deg == 86.0
        assert np.isnan(mine.axes_angle.estimate_deg)
        assert error(mine) <= floor + (0.3 if causal else 0.1)
    # causal: estimated from the data so far, taken over once; before, the given angle
    cau = _track(rec, causal=True, reference_quat_rel=rec0.quat_rel_zero)
    a = cau.axes_angle
    assert a.estimated and abs(a.angle_deg - 86.0) < 0.5 and 0 < a.std_deg <= 1.0
    assert 10.0 <= a.since_s < 60.0  # the first refreshes, 10 s of motion after the start
    assert any("estimated causally" in w and f"{a.since_s:.1f} s" in w for w in cau.warnings)
    held = _track(
        rec,
        causal=True,
        reference_quat_rel=rec0.quat_rel_zero,
        settings=magfree.Settings(axes_angle_estimate=False),
    )
    k = round(a.since_s * rec.rate) - 1  # the sample whose window ended the refresh
    # nothing in the past changes: up to the switch the outputs are those of the given angle
    # (to rounding: the vectorised filter runs in pieces between refreshes)
    np.testing.assert_allclose(cau.quat_rel[:k], held.quat_rel[:k], atol=1e-6)
    np.testing.assert_allclose(cau.joint_angles[:k], held.joint_angles[:k], atol=1e-6)
    assert np.abs(cau.joint_angles[k + 1 :] - held.joint_angles[k + 1 :]).max() > 0.01
    after = slice(k + int(5 * rec.rate), None)
    e_cau = evaluate.orientation_error_deg(rec.quat_rel, cau.quat_rel)[after]
    e_held = evaluate.orientation_error_deg(rec.quat_rel, held.quat_rel)[after]
    floor_c = evaluate.orientation_error_deg(
        rec.quat_rel, evaluate.oracle_quat_rel(cau.quat1, cau.quat2, rec.quat_rel)
    )[after]
    assert np.nanmean(e_cau) <= floor_c.mean() + 0.3 < np.nanmean(e_held) - 1.0
    # the outputs after the switch follow the estimated model
    gap = evaluate.orientation_error_deg(cau.quat_rel, cau.quat_rel_joint)
    np.testing.assert_allclose(gap[skip:], np.degrees(np.abs(cau.residual[skip:])), atol=1e-6)
    assert not held.axes_angle.estimated and held.axes_angle.angle_deg == pytest.approx(90.0)


@pytest.mark.parametrize("causal", [False, True], ids=["offline", "causal"])
def test_a_hinge_tracked_with_two_axes_of_a_wrong_angle_is_refused(causal):
    # a hinge, tracked as a two-axis joint: axis1 its axis, axis2 90° from axis1 in the
    # coordinates but 124° from the real hinge axis in S2. The joint fits no fixed 90°; the
    # heading read from it was 40° off, with a small residual (exit 0 before)
    rec = simulate_hinge(duration=60.0, rate=50.0, seed=2)
    j2 = np.cross(rec.axis1, [0.3, 0.5, 0.8])
    j2 /= np.linalg.norm(j2)
    assert np.degrees(np.arccos(rec.axis2 @ j2)) > 120.0
    with pytest.raises(ValueError, match=r"axis1/axis2: the given angle .* does not fit the"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", magfree.MagfreeWarning)
            magfree.track(
                rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, j2, causal, dof=2
            )


def test_settings_of_the_angle_are_checked():
    with pytest.raises(ValueError, match=r"Settings\.axes_angle_deg"):
        magfree.Settings(axes_angle_deg=5.0)
    with pytest.raises(ValueError, match=r"Settings\.axes_angle_estimate"):
        magfree.Settings(axes_angle_estimate="no")
    with pytest.raises(ValueError, match=r"Settings\.axes_angle_max_std_deg"):
        magfree.Settings(axes_angle_max_std_deg=0.0)
    rec = simulate_hinge(duration=10.0, rate=50.0, seed=3)
    r = magfree.track(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2)
    assert r.axes_angle is None  # a hinge has none
