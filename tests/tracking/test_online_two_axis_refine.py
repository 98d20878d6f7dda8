"""The given axes of a two-axis joint refined online
(:mod:`magfree.tracking.online_two_axis_refine`)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import magfree
from magfree import Settings, quat
from magfree.evaluation import evaluate
from magfree.io.results import output_metadata
from magfree.sim.simulate import simulate_hinge
from magfree.tracking.online_two_axis_refine import DeltaLog


def _off(rec, deg: float) -> tuple[np.ndarray, np.ndarray]:
    """The simulated joint's axes, the first turned by ``deg`` about their common normal."""
    a1, a2 = np.asarray(rec.axis1), np.asarray(rec.axis2)
    n = np.cross(a1, a2)
    return quat.rotate(quat.from_axis_angle(n / np.linalg.norm(n), np.radians(deg)), a1), a2


def _track(rec, a1, a2, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", magfree.MagfreeWarning)
        return magfree.track(
            rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, a1, a2, dof=2, causal=True, **kw
        )


def _pair(rate, a1, a2, **kw):
    """Two quiet trackers of the same joint: one fed per sample, one per chunk."""
    one = magfree.HingeTracker(rate, a1, a2, dof=2, **kw)
    many = magfree.HingeTracker(rate, a1, a2, dof=2, **kw)
    one.warn_notes = many.warn_notes = False
    return one, many


def _error(rec, q, start: int = 0) -> float:
    return float(np.nanmean(evaluate.orientation_error_deg(rec.quat_rel[start:], q[start:])))


@pytest.mark.parametrize("seed", [7, 9])
def test_exact_axes_stay_as_given(seed):
    # seeds 7 and 9: the offline rule alone (moved > 2 std) switched these correct axes online
    # (0.25° ± 0.09° at 130 s; 1.05° ± 0.52° at 66 s, error 0.18° → 0.65° after it)
    rec = simulate_hinge(duration=150.0, rate=40.0, seed=seed, dof=2)
    r = _track(rec, rec.axis1, rec.axis2)
    kept = _track(rec, rec.axis1, rec.axis2, settings=Settings(axes_refine=False))
    ref = r.axes_refinement
    assert ref is not None and ref.dof == 2 and ref.online and not ref.refined
    assert ref.agrees  # checked, and the given axes agree
    np.testing.assert_allclose(r.quat_rel, kept.quat_rel, atol=1e-6)


def test_axes_off_are_refined_online_from_the_next_sample_and_reported():
    rec = simulate_hinge(duration=150.0, rate=40.0, seed=0, dof=2)
    a1, a2 = _off(rec, 2.0)
    r = _track(rec, a1, a2)
    kept = _track(rec, a1, a2, settings=Settings(axes_refine=False))
    ref = r.axes_refinement
    assert ref.refined and ref.online and ref.dof == 2 and 10.0 < ref.time_s < 100.0
    assert ref.moved_deg[0] == pytest.approx(2.0, abs=0.5)
    k = round(ref.time_s * rec.rate)
    # the samples up to the switch are those of the given axes; after it the error drops
    np.testing.assert_allclose(r.quat_rel[:k], kept.quat_rel[:k], atol=1e-6)  # pieces: rounding
    assert _error(rec, r.quat_rel, k + 400) < 0.5 < _error(rec, kept.quat_rel, k + 400)
    np.testing.assert_allclose(r.axis1, ref.axis1)
    assert any("refined from the motion (online, from" in w for w in r.warnings)
    meta = output_metadata(r)
    assert meta["axes_refined"] and meta["axes_refined_from_s"] == pytest.approx(ref.time_s)
    # the angle between the axes is the refined one, used from the switch
    assert r.axes_angle.estimated and r.axes_angle.since_s == ref.time_s
    assert r.axes_angle.angle_deg == pytest.approx(90.0, abs=0.5)


def test_the_switch_is_at_the_same_sample_per_sample_and_per_chunk():
    rec = simulate_hinge(duration=80.0, rate=40.0, seed=0, dof=2)
    a1, a2 = _off(rec, 2.0)
    one, many = _pair(rec.rate, a1, a2)
    rows = zip(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, strict=True)
    q1 = np.array([one.update(*row) for row in rows])
    q2 = np.concatenate(
        [
            many.update_batch(rec.gyr1[a : a + 173], rec.acc1[a : a + 173],
                              rec.gyr2[a : a + 173], rec.acc2[a : a + 173])
            for a in range(0, len(rec.gyr1), 173)
        ]
    )  # fmt: skip
    assert one.axes_refinement.refined and many.axes_refinement.refined
    assert one.axes_refinement.time_s == many.axes_refinement.time_s
    np.testing.assert_allclose(one.axis1, many.axis1, atol=1e-12)
    dot = np.abs(np.sum(q1 * q2, axis=1))
    np.testing.assert_allclose(dot[np.isfinite(dot)], 1.0, atol=1e-9)


def test_the_users_zero_is_kept():
    # joint angles from the user's zero pose: after the switch as close to the truth as the
    # offline refinement's
    rec = simulate_hinge(duration=150.0, rate=40.0, seed=5, dof=2)
    a1, a2 = _off(rec, 2.0)
    r = _track(rec, a1, a2, reference_quat_rel=rec.quat_rel_zero)
    kept = _track(
        rec, a1, a2, reference_quat_rel=rec.quat_rel_zero, settings=Settings(axes_refine=False)
    )
    k = round(r.axes_refinement.time_s * rec.rate) + 400
    err = np.degrees(np.nanmean(np.abs(r.joint_angles[k:] - rec.joint_angles[k:]), axis=0))
    was = np.degrees(np.nanmean(np.abs(kept.joint_angles[k:] - rec.joint_angles[k:]), axis=0))
    assert np.all(err < 0.3) and was[1] > 1.0
    np.testing.assert_allclose(r.reference_quat_rel, rec.quat_rel_zero)


def test_soft_tissue_never_switches_to_wrong_axes():
    rec = simulate_hinge(duration=150.0, rate=40.0, seed=0, dof=2, wobble_rms=0.03)
    r = _track(rec, rec.axis1, rec.axis2)
    assert not r.axes_refinement.refined
    assert "do not identify them on their own" in r.axes_refinement.reason


def test_the_delta_log_keeps_the_stored_samples_only():
    log = DeltaLog(block=2)
    log.add(np.arange(10.0))  # decimated 0..4: the last sample of each block
    log.add_one(10.0)
    np.testing.assert_array_equal(log.at(np.array([1, 3, 7]), recent=0), [3.0, 7.0, np.nan])
    assert list(log.index) == [1, 3]  # the rest dropped
    for _ in range(100):  # an hour at 40 Hz in pieces: bounded by what is kept
        log.add(np.zeros(1440))
        log.at(np.array([1, 3]), recent=200)
    assert len(log.index) <= 2 + 201 + 4096 // 2
    assert np.isnan(log.at(np.array([0]), recent=0)[0])  # dropped: not a stored sample


def test_stream_says_when_the_axes_are_refined(monkeypatch, capsys):
    import io
    import sys

    from magfree.app.cli import main

    rec = simulate_hinge(duration=60.0, rate=40.0, seed=0, dof=2)
    a1, a2 = _off(rec, 2.0)
    names = ["t"] + [f"imu{i}_{k}_{c}" for i in (1, 2) for k in ("gyr", "acc") for c in "xyz"]
    rows = np.column_stack((rec.t, rec.gyr1, rec.acc1, rec.gyr2, rec.acc2))
    text = ",".join(names) + "\n" + "\n".join(",".join(map(repr, r)) for r in rows.tolist())
    monkeypatch.setattr(sys, "stdin", io.StringIO(text + "\n"))
    axes = [
        "--axis1",
        ",".join(f"{v:.12g}" for v in a1),
        "--axis2",
        ",".join(f"{v:.12g}" for v in a2),
    ]
    code = main(["stream", "--rate", "40", *axes, "--dof", "2"])
    out = capsys.readouterr()
    assert code == 0, out.err
    said = [ln for ln in out.err.splitlines() if "joint axes refined from the motion" in ln]
    assert len(said) == 1 and "(online, from" in said[0], out.err


def test_the_delta_log_forgets_what_came_before_a_restart_of_the_heading():
    log = DeltaLog(block=1)
    log.add(np.ones(10))
    log.at(np.arange(10), recent=0)
    log.add(np.ones(5))
    log.forget(before=13)  # restarted at sample 13: the δ from there on are kept
    log.add(np.full(5, 2.0))
    got = log.at(np.arange(20), recent=0)
    assert np.isnan(got[:13]).all() and (got[13:15] == 1.0).all() and (got[15:] == 2.0).all()
    blocks = DeltaLog(block=4)  # a decimated sample's δ is its last tracker sample's
    blocks.add(np.ones(16))
    blocks.forget(before=7)
    np.testing.assert_array_equal(blocks.at(np.arange(4), recent=0), [np.nan, 1.0, 1.0, 1.0])


def test_the_angles_news_before_a_switch_is_said_per_chunk_as_per_sample():
    # seed 5: the causal angle estimate is taken over at 32 s, the refined axes at 40 s; in
    # one update_batch call (as track(causal=True)) the switch dropped the angle's note
    rec = simulate_hinge(duration=60.0, rate=40.0, seed=5, dof=2)
    a1, a2 = _off(rec, 2.0)
    one, many = _pair(rec.rate, a1, a2)
    for row in zip(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, strict=True):
        one.update(*row)
    many.update_batch(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2)
    assert many.axes_refinement.refined and many.axes_refinement.time_s > 32.0
    assert any("angle between the joint axes estimated causally" in n for n in one.notes)
    assert many.notes == one.notes


def test_a_restart_drops_the_delta_before_it_only_per_sample_and_per_chunk():
    from tests.tracking.test_online_two_axis import _wrong_angle_recording

    # the heading restarts on the other branch at 10.15 s (sample 406); the check at 16 s
    # dropped all δ logged so far, the 6 s on the right branch after the restart too
    r, given = _wrong_angle_recording()
    no_angle = Settings(axes_angle_estimate=False)
    one, many = _pair(r.rate, r.axis1, r.axis2, reference_quat_rel=given, settings=no_angle)
    for k in range(len(r.t)):
        one.update(r.gyr1[k], r.acc1[k], r.gyr2[k], r.acc2[k])
    for a in range(0, len(r.t), 133):
        many.update_batch(r.gyr1[a : a + 133], r.acc1[a : a + 133], r.gyr2[a : a + 133],
                          r.acc2[a : a + 133])  # fmt: skip
    start = round(one._heading.restarts[0].at_s * r.rate)  # no reset before it
    assert start == round(many._heading.restarts[0].at_s * r.rate) and 400 < start < 420
    for tr in (one, many):
        log = tr._deltas
        assert log.restarts == 1
        after = log.at(np.arange(start, start + 200) // log.block, recent=10**6)
        assert np.isfinite(after).all()  # tracked on the right branch: kept
        assert np.isnan(log.at(np.arange(start - 1) // log.block, recent=10**6)).all()
    np.testing.assert_array_equal(one._deltas.index, many._deltas.index)
    np.testing.assert_allclose(one._deltas.value, many._deltas.value, atol=1e-6)  # as quat_rel
