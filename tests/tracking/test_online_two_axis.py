"""``HingeTracker(..., dof=2)``: the one state machine for a two-axis joint, sample and chunk."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import magfree
from magfree.sim.simulate import simulate_hinge


@pytest.fixture(scope="module")
def rec():
    r = simulate_hinge(duration=30.0, rate=50.0, seed=8, dof=2, middle_length=(0, 0, 0.2))
    gyr1 = r.gyr1.copy()
    gyr1[600:610] = np.nan  # a short dropout, bridged
    gyr1[900:1000] = np.nan  # a long one: the fusion and the heading start anew
    return r, gyr1


def test_samples_chunks_and_track_causal_are_one_state_machine(rec):
    r, gyr1 = rec
    args = (r.rate, r.axis1, r.axis2)
    one = magfree.HingeTracker(*args, dof=2, reference_quat_rel=r.quat_rel_zero)
    rows = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", magfree.MagfreeWarning)
        for k in range(len(r.t)):
            one.update(gyr1[k], r.acc1[k], r.gyr2[k], r.acc2[k])
            rows.append((one.quat_rel, one.joint_angles, one.quat_middle, one.rating))
        chunked = magfree.HingeTracker(*args, dof=2, reference_quat_rel=r.quat_rel_zero)
        parts, a = [], 0
        for size in (5, 300, 17, 2000):  # below and above the per-sample threshold
            b = min(len(r.t), a + size)
            chunked.update_batch(gyr1[a:b], r.acc1[a:b], r.gyr2[a:b], r.acc2[a:b])
            parts.append(chunked.last_chunk)
            a = b
        res = magfree.track(
            gyr1,
            r.acc1,
            r.gyr2,
            r.acc2,
            *args,
            causal=True,
            dof=2,
            reference_quat_rel=r.quat_rel_zero,
        )
    q = np.array([x[0] for x in rows])
    angles = np.array([x[1] for x in rows])
    middle = np.array([x[2] for x in rows])
    cq = np.concatenate([p.quat_rel for p in parts])
    ca = np.concatenate([p.joint_angles for p in parts])
    cm = np.concatenate([p.quat_middle for p in parts])
    for x, y in ((q, cq), (angles, ca), (middle, cm), (q, res.quat_rel)):
        np.testing.assert_allclose(x, y, atol=1e-6, equal_nan=True)
    np.testing.assert_allclose(angles, res.joint_angles, atol=1e-6, equal_nan=True)
    assert res.dof == 2 and res.causal
    assert np.isnan(q[950]).all() and np.isfinite(q[-1]).all()  # anew after the long gap
    # the outputs are the truth's (α, β) and middle frame once the heading is found
    good = np.isfinite(angles[:, 0]) & (r.t > 5.0)
    wrapped = np.angle(np.exp(1j * (angles[good] - r.joint_angles[good])))
    assert np.degrees(np.abs(wrapped)).mean(axis=0).max() < 2.0
    assert one.heading_start is not None and not one.heading_start.ambiguous


def test_the_causal_angle_estimate_switches_at_the_same_sample_in_every_path():
    import dataclasses

    from magfree.stages.two_axis import TwoAxisJoint

    r0 = simulate_hinge(duration=60.0, rate=40.0, seed=5, dof=2)
    truth = TwoAxisJoint(r0.axis1, r0.axis2, r0.quat_rel_zero).with_angle(np.radians(85.0))
    r = simulate_hinge(
        duration=60.0, rate=40.0, seed=5, dof=2, quat_rel_zero=tuple(truth.reference_quat_rel)
    )
    args = (r.rate, r.axis1, r.axis2)
    kw = dict(dof=2, reference_quat_rel=r0.quat_rel_zero)  # given 90°, the real 85°
    gyr1 = r.gyr1.copy()
    gyr1[600:680] = np.nan  # a long dropout: the heading starts anew, the groups so far a piece
    r = dataclasses.replace(r, gyr1=gyr1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", magfree.MagfreeWarning)
        one = magfree.HingeTracker(*args, **kw)
        angles = []
        for k in range(len(r.t)):
            one.update(r.gyr1[k], r.acc1[k], r.gyr2[k], r.acc2[k])
            angles.append(one.joint_angles)
        chunked = magfree.HingeTracker(*args, **kw)
        parts, a = [], 0
        while a < len(r.t):
            b = min(len(r.t), a + 700)
            chunked.update_batch(r.gyr1[a:b], r.acc1[a:b], r.gyr2[a:b], r.acc2[a:b])
            parts.append(chunked.last_chunk.joint_angles)
            a = b
    for tr in (one, chunked):
        assert tr.axes_angle.estimated and abs(tr.axes_angle.angle_deg - 85.0) < 0.5
    a1, a2 = one.axes_angle, chunked.axes_angle  # the same refresh, the same estimate
    assert a1.since_s == a2.since_s and a1.angle_deg == pytest.approx(a2.angle_deg, abs=1e-6)
    # the chunks' vectorised filter linearises within what δ moves in a few windows of the
    # per-sample one's points (filter_windows): equal to second order, here within 1e-5 rad
    np.testing.assert_allclose(np.array(angles), np.concatenate(parts), atol=2e-5, equal_nan=True)


def test_a_hinge_tracker_has_no_two_axis_outputs_and_dof2_needs_axes():
    tr = magfree.HingeTracker(50.0, (1, 0, 0), (1, 0, 0))
    assert tr.dof == 1 and tr.joint_angles is None and tr.heading_start is None
    with pytest.raises(ValueError, match="dof=2 needs both axes"):
        magfree.HingeTracker(50.0, dof=2)
    with pytest.raises(ValueError, match="track it with dof=1"):
        magfree.HingeTracker(50.0, (1, 0, 0), (1, 0, 0), dof=2)


def test_track_causal_refuses_a_recording_too_short_to_find_the_heading():
    r = simulate_hinge(duration=0.5, rate=50.0, seed=1, dof=2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", magfree.MagfreeWarning)
        with pytest.raises(ValueError, match="too short for the global search"):
            magfree.track(
                r.gyr1, r.acc1, r.gyr2, r.acc2, r.rate, r.axis1, r.axis2, causal=True, dof=2
            )


@pytest.mark.parametrize("dof", [1, 2])
def test_the_live_tracker_says_once_when_the_given_axes_do_not_fit(dof):
    import dataclasses

    r = simulate_hinge(duration=60.0, rate=50.0, seed=1, dof=dof)
    if dof == 2:  # the two axes swapped: every other check passes
        wrong = dataclasses.replace(r, axis1=r.axis2, axis2=r.axis1)
    else:  # sensor 2's axis in the wrong sign and frame: a hinge axis the motion does not fit
        wrong = dataclasses.replace(r, axis2=np.array([r.axis2[1], -r.axis2[2], r.axis2[0]]))
    said = {}
    for name, rec in (("right", r), ("wrong", wrong)):
        for path in ("samples", "chunks"):
            tr = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2, dof=dof)
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", magfree.MagfreeWarning)
                if path == "samples":
                    for k in range(len(rec.t)):
                        tr.update(rec.gyr1[k], rec.acc1[k], rec.gyr2[k], rec.acc2[k])
                else:
                    for a in range(0, len(rec.t), 777):
                        b = a + 777
                        tr.update_batch(rec.gyr1[a:b], rec.acc1[a:b], rec.gyr2[a:b], rec.acc2[a:b])
            fit = [m for m in tr.notes if "do not fit" in m]
            said[name, path] = fit
            assert all(m in [str(w.message) for w in caught] for m in fit)  # warned too
    assert not said["right", "samples"] and not said["right", "chunks"]
    (note,) = said["wrong", "samples"]
    assert said["wrong", "chunks"] == [note]  # the same check at the same sample, once
    # checked after 30 s of output, then every 10 s: said at one of them, with its time
    assert note.startswith(f"the given {'joint' if dof == 2 else 'hinge'} axes do not fit")
    t = float(note.split("the median of the output up to t = ")[1].removesuffix(" s)"))
    assert 30.0 <= t <= 60.0


def test_the_live_tracker_says_once_when_the_motion_contradicts_the_angle():
    # a hinge, with axis2 90° from axis1 in the coordinates (124° from the real hinge axis)
    r = simulate_hinge(duration=40.0, rate=50.0, seed=2)
    j2 = np.cross(r.axis1, [0.3, 0.5, 0.8])
    j2 /= np.linalg.norm(j2)
    tr = magfree.HingeTracker(r.rate, r.axis1, j2, dof=2)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", magfree.MagfreeWarning)
        for a in range(0, len(r.t), 500):
            b = a + 500
            tr.update_batch(r.gyr1[a:b], r.acc1[a:b], r.gyr2[a:b], r.acc2[a:b])
    assert tr.axes_angle.contradicted and not tr.axes_angle.estimated
    (note,) = [m for m in tr.notes if "does not fit the motion" in m]
    assert "not to be trusted" in note and "after " in note  # with the time of the refresh
    assert note in [str(w.message) for w in caught]


def test_a_switch_of_the_angle_on_a_chunks_last_window_keeps_the_estimates_heading():
    # the causal angle taken over at the window that ends a chunk: the δ of the estimate holds
    # from there, as sample by sample (the chunk's filter at the old angle overwrote it before:
    # the heading ~5° off after the switch, per sample and by chunks 0.1 rad apart)
    from magfree.stages.two_axis import TwoAxisJoint

    r0 = simulate_hinge(duration=40.0, rate=40.0, seed=5, dof=2)
    truth = TwoAxisJoint(r0.axis1, r0.axis2, r0.quat_rel_zero).with_angle(np.radians(85.0))
    r = simulate_hinge(
        duration=40.0, rate=40.0, seed=5, dof=2, quat_rel_zero=tuple(truth.reference_quat_rel)
    )
    kw = dict(dof=2, reference_quat_rel=r0.quat_rel_zero)  # given 90°, the real 85°
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", magfree.MagfreeWarning)
        one = magfree.HingeTracker(r.rate, r.axis1, r.axis2, **kw)
        rows = []
        for k in range(len(r.t)):
            one.update(r.gyr1[k], r.acc1[k], r.gyr2[k], r.acc2[k])
            rows.append(np.r_[one.quat_rel, one.joint_angles, one.heading_offset])
        assert one.axes_angle.estimated
        cut = round(one.axes_angle.since_s * r.rate)  # samples up to the switch's window
        chunked = magfree.HingeTracker(r.rate, r.axis1, r.axis2, **kw)
        parts = []
        for a, b in ((0, cut), (cut, len(r.t))):
            chunked.update_batch(r.gyr1[a:b], r.acc1[a:b], r.gyr2[a:b], r.acc2[a:b])
            c = chunked.last_chunk
            parts.append(np.c_[c.quat_rel, c.joint_angles, c.heading_offset])
    assert chunked.axes_angle.since_s == one.axes_angle.since_s
    np.testing.assert_allclose(np.array(rows), np.concatenate(parts), atol=2e-5, equal_nan=True)


def test_the_live_tracker_says_once_when_the_angle_estimate_is_too_far_from_the_given():
    # a universal joint at 78°, given 90°: the estimate is identified but 12° from the given
    # angle (more than the 10° accepted): kept, and said once live with the estimate, as
    # track(causal=True) says it in its warnings (the live tracker was silent: 14° error)
    from magfree.stages.two_axis import TwoAxisJoint

    r0 = simulate_hinge(duration=2.0, rate=50.0, seed=2, dof=2)
    truth = TwoAxisJoint(r0.axis1, r0.axis2, r0.quat_rel_zero).with_angle(np.radians(78.0))
    r = simulate_hinge(
        duration=60.0, rate=50.0, seed=2, dof=2, quat_rel_zero=tuple(truth.reference_quat_rel)
    )
    said = []
    for size in (1, 500):
        tr = magfree.HingeTracker(
            r.rate, r.axis1, r.axis2, dof=2, reference_quat_rel=r0.quat_rel_zero
        )
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", magfree.MagfreeWarning)
            for a in range(0, len(r.t), size):
                b = a + size
                if size == 1:
                    tr.update(r.gyr1[a], r.acc1[a], r.gyr2[a], r.acc2[a])
                else:
                    tr.update_batch(r.gyr1[a:b], r.acc1[a:b], r.gyr2[a:b], r.acc2[a:b])
        far = [m for m in tr.notes if "check the axes" in m]
        assert len(far) == 1 and far[0] in [str(w.message) for w in caught]
        assert "the given 90.0° kept" in far[0] and not tr.axes_angle.estimated
        said.append(far[0])
    assert said[0] == said[1]  # the same refresh, sample by sample and by chunks


def _wrong_angle_recording():
    """A universal joint at 78° between its axes, given as 90° (seed 1): its first 3 s fit
    the wrong branch of δ clearly (the start's margin 30 on a heading ~170° off)."""
    from magfree.stages.two_axis import TwoAxisJoint

    r0 = simulate_hinge(duration=40.0, rate=40.0, seed=1, dof=2)
    truth = TwoAxisJoint(r0.axis1, r0.axis2, r0.quat_rel_zero).with_angle(np.radians(78.0))
    r = simulate_hinge(
        duration=40.0, rate=40.0, seed=1, dof=2, quat_rel_zero=tuple(truth.reference_quat_rel)
    )
    return r, r0.quat_rel_zero


def _error_deg(q, truth):
    dot = np.clip(np.abs(np.sum(q * truth, axis=1)), 0.0, 1.0)
    return np.degrees(2.0 * np.arccos(dot))


@pytest.mark.parametrize("estimate", [False, True])
def test_a_start_on_the_wrong_branch_is_restarted_on_the_other_one_and_said(estimate):
    r, given = _wrong_angle_recording()
    args = (r.rate, r.axis1, r.axis2)
    # with the angle estimate on, it starts anew at the restart (its groups held the old δ)
    settings = magfree.Settings(axes_angle_estimate=estimate)
    tol = 2e-5 if estimate else 1e-6  # the chunks' filter linearises as the README says
    kw = dict(dof=2, reference_quat_rel=given, settings=settings)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", magfree.MagfreeWarning)
        res = magfree.track(r.gyr1, r.acc1, r.gyr2, r.acc2, *args, causal=True, **kw)
        one = magfree.HingeTracker(*args, **kw)
        q_one = np.array(
            [one.update(r.gyr1[k], r.acc1[k], r.gyr2[k], r.acc2[k]) for k in range(len(r.t))]
        )
        chunked = magfree.HingeTracker(*args, **kw)
        parts, a = [], 0
        for size in (100, 7, 133, 1000, 400):  # the restart (at 10.2 s) inside a chunk
            b = min(len(r.t), a + size)
            parts.append(chunked.update_batch(r.gyr1[a:b], r.acc1[a:b], r.gyr2[a:b], r.acc2[a:b]))
            a = b
    said = [str(w.message) for w in caught if "restarted on the other branch" in str(w.message)]
    assert len(said) == 3  # track, the per-sample and the chunked tracker: once each
    assert any("restarted on the other branch" in m for m in res.warnings)
    assert "restarted on the other branch" in one.notes[-1] and chunked.notes == one.notes
    q_chunks = np.concatenate(parts)
    np.testing.assert_allclose(q_one, q_chunks, atol=tol, equal_nan=True)
    np.testing.assert_allclose(q_one, res.quat_rel, atol=tol, equal_nan=True)
    # after the restart the error is what the wrong angle leaves (offline: ~14°), not ~166°
    late = r.t > 12.0
    assert _error_deg(res.quat_rel[late], r.quat_rel[late]).mean() < 25.0
