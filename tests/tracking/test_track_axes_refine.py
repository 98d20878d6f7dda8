"""Given hinge axes refined from the motion, through ``track`` (offline and causal) and
``HingeTracker``: the output, the zero, the sign, the settings, the words."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import magfree
from magfree.evaluation import evaluate
from magfree.io.results import output_metadata
from magfree.sim.simulate import simulate_hinge
from magfree.stages.axes_refine import zero_pose
from magfree.stages.axes_sign import angle_deg
from magfree.stages.hinge import Hinge
from magfree.stages.joint import joint_angle

from ..stages.test_axes_refine import tilted

OFF = magfree.Settings(axes_refine=False)


def _track(rec, a1, a2, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", magfree.MagfreeWarning)  # the words: tested below
        return magfree.track(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, a1, a2, **kw)


def _excess(rec, r) -> float:
    """Mean error over the heading-oracle floor of the same orientations, deg."""
    floor = evaluate.oracle_quat_rel(r.quat1, r.quat2, rec.quat_rel)
    err = evaluate.orientation_error_deg(rec.quat_rel, r.quat_rel)
    base = evaluate.orientation_error_deg(rec.quat_rel, floor)
    return evaluate.summarize(err, rec.rate).mean - evaluate.summarize(base, rec.rate).mean


def _live(tr, rec):
    """``tr`` fed with ``rec`` in blocks of 100 samples, its live events after each: the
    events and the lines they said."""
    from magfree.app.live_events import Events

    said: list[str] = []
    events = Events(tr, said.append)
    for a in range(0, len(rec.t), 100):
        sl = slice(a, a + 100)
        tr.update_batch(rec.gyr1[sl], rec.acc1[sl], rec.gyr2[sl], rec.acc2[sl])
        events.sample((a + 99) / rec.rate, False, rec.rate)
    return events, said


@pytest.fixture(scope="module")
def minute():
    return simulate_hinge(duration=60.0, rate=100.0, seed=3)


def test_axes_two_degrees_off_are_refined_and_the_error_drops_to_the_floor(minute):
    rec = minute
    g1, g2 = tilted(rec.axis1, 2.0, 1), tilted(rec.axis2, 2.0, 2)
    kept = _track(rec, g1, g2, settings=OFF)
    r = _track(rec, g1, g2)
    exact = _track(rec, rec.axis1, rec.axis2, settings=OFF)
    assert _excess(rec, kept) > 1.0  # the constraint reads the axes' error as heading
    assert _excess(rec, r) < _excess(rec, exact) + 0.05 < 0.1
    ref = r.axes_refinement
    assert ref.refined and (np.abs(ref.moved_deg - 2.0) < 0.4).all()
    np.testing.assert_array_equal(r.axis1, ref.axis1)  # the axes used
    assert angle_deg(r.axis1, rec.axis1) < 0.3 and angle_deg(r.axis2, rec.axis2) < 0.3
    assert r.axes.method == "given"  # the user's axes, echoed
    assert any("hinge axes refined from the motion" in w for w in r.warnings)
    assert kept.axes_refinement.method == "given" and not kept.axes_refinement.reason


def test_exact_axes_barely_move_and_the_output_stays(minute):
    rec = minute
    r = _track(rec, rec.axis1, rec.axis2)
    kept = _track(rec, rec.axis1, rec.axis2, settings=OFF)
    ref = r.axes_refinement
    assert not ref.refined and ref.agrees and (ref.moved_deg < 0.3).all()
    assert not any("hinge axes" in w for w in r.warnings)  # within its uncertainty: no word
    for name in ("quat_rel", "joint_angle", "heading_offset", "axis1", "axis2"):
        np.testing.assert_array_equal(getattr(r, name), getattr(kept, name))
    assert r.reference_quat_rel is None


def test_the_zero_stays_the_given_axes_and_the_sign_never_flips(minute):
    rec = minute
    for sign in (1.0, -1.0):
        g1, g2 = sign * tilted(rec.axis1, 2.0, 1), sign * tilted(rec.axis2, 2.0, 2)
        r = _track(rec, g1, g2)
        assert r.axes_refinement.refined
        assert float(r.axis1 @ g1) > 0 and float(r.axis2 @ g2) > 0
        q0 = zero_pose(g1, g2)
        np.testing.assert_allclose(r.reference_quat_rel, q0)
        # the result is self-consistent: its angle is about its axes, from its zero pose ...
        alpha = joint_angle(r.quat_rel, r.axis1, r.axis2, r.reference_quat_rel)
        np.testing.assert_allclose(alpha, r.joint_angle, atol=1e-12)
        # ... which the refined axes' own hinge frames would have put elsewhere (here 0.56°
        # with these signs, 0.04° with both flipped: it depends on the axes)
        own = np.degrees(Hinge(r.axis1, r.axis2).reference_angle(q0))
        assert abs(own) > (0.4 if sign > 0 else 0.0)
        # so the angle is the true rotation about the hinge from the user's zero pose
        truth = joint_angle(rec.quat_rel, sign * rec.axis1, sign * rec.axis2, q0)
        err = np.degrees(np.abs(np.angle(np.exp(1j * (r.joint_angle - truth)))))[500:]
        assert err.mean() < 0.15
        # with a pose given, that pose stays the zero
        k = 3000
        mine = _track(rec, g1, g2, reference_quat_rel=r.quat_rel[k])
        assert mine.axes_refinement.refined and abs(mine.joint_angle[k]) < 1e-9


def test_axes_far_off_are_kept_with_a_warning(minute):
    rec = minute
    g1, g2 = tilted(rec.axis1, 12.0, 1), tilted(rec.axis2, 12.0, 2)
    with pytest.warns(magfree.MagfreeWarning, match="check the axes"):
        r = magfree.track(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, g1, g2)
    assert not r.axes_refinement.refined and r.axes_refinement.contradicted
    np.testing.assert_array_equal(r.axis1, g1)
    assert r.reference_quat_rel is None


def test_a_declared_soft_mount_turns_the_warning_into_a_note():
    # foam or skin: the sensors sit turned on the segments (DIODEM foam 7–10°), a user who
    # declared it is told so in the reason, summary, batch cell and live events, not warned
    from magfree.app.batch_summary import _refined_words

    rec = simulate_hinge(duration=60.0, rate=100.0, seed=5)  # identified online at ~34 s
    g1, g2 = tilted(rec.axis1, 12.0, 15), tilted(rec.axis2, 12.0, 25)
    soft = magfree.Settings(mount="soft")
    for causal in (False, True):
        with warnings.catch_warnings():
            warnings.simplefilter("error", magfree.MagfreeWarning)
            r = magfree.track(
                rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, g1, g2, causal, settings=soft
            )
        ref = r.axes_refinement
        assert ref.turned and not ref.contradicted and not ref.refined and ref.online == causal
        np.testing.assert_array_equal(r.axis1, g1)
        assert not any("check the axes" in w for w in r.warnings)
        assert _refined_words(ref) == "kept (sensors turned on soft tissue)"
        assert "turned on the segments" in output_metadata(r)["axes_refine_note"]
        # declared rigid, the same recording warns
        with pytest.warns(magfree.MagfreeWarning, match="check the axes"):
            magfree.track(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, g1, g2, causal)
    tr = magfree.HingeTracker(rec.rate, g1, g2, soft)
    _, said = _live(tr, rec)
    turned = [s for s in said if "turned on the segments" in s]
    assert len(turned) == 1 and tr.axes_refinement.turned, said


def test_little_motion_keeps_the_axes_without_a_warning():
    rec = simulate_hinge(duration=12.0, rate=100.0, seed=3)
    g1, g2 = tilted(rec.axis1, 2.0, 1), tilted(rec.axis2, 2.0, 2)
    for causal in (False, True):
        r = magfree.track(  # unexpected warnings fail the test
            rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, g1, g2, causal=causal
        )
        assert not r.axes_refinement.refined and r.axes_refinement.reason
        np.testing.assert_array_equal(r.axis1, g1)


def test_soft_tissue_wobble_refines_as_rigid_sensors(minute):
    # the simulator's wobble is about the segment: the sensors' hinge is the segments', so the
    # refinement finds it as on rigid mounts (measured: 1.26° -> 0.46° over the floor, the same
    # as with exact axes)
    rec = simulate_hinge(duration=60.0, rate=100.0, seed=3, wobble_rms=0.03)
    g1, g2 = tilted(rec.axis1, 2.0, 1), tilted(rec.axis2, 2.0, 2)
    r = _track(rec, g1, g2)
    exact = _track(rec, rec.axis1, rec.axis2, settings=OFF)
    assert r.axes_refinement.refined
    assert _excess(rec, r) < _excess(rec, exact) + 0.05
    assert _excess(rec, _track(rec, g1, g2, settings=OFF)) > _excess(rec, r) + 0.5


def test_settings_switch_it_off_and_set_the_limits(minute):
    rec = minute
    g1, g2 = tilted(rec.axis1, 2.0, 1), tilted(rec.axis2, 2.0, 2)
    narrow = _track(rec, g1, g2, settings=magfree.Settings(axes_refine_max_change_deg=1.0))
    assert not narrow.axes_refinement.refined and "1°" in narrow.axes_refinement.reason
    strict = _track(rec, g1, g2, settings=magfree.Settings(axes_refine_max_std_deg=0.05))
    assert not strict.axes_refinement.refined
    assert "does not identify" in strict.axes_refinement.reason
    for bad in ({"axes_refine": 1}, {"axes_refine_max_std_deg": 0.0}):
        with pytest.raises(ValueError, match=r"Settings\.axes_refine"):
            magfree.Settings(**bad)
    # not for estimated axes, dof=2 or the baselines
    assert _track(rec, None, None).axes_refinement is None
    six = _track(rec, g1, g2, method="6d", initial_quat_rel=rec.quat_rel[0])
    assert six.axes_refinement is None


def test_the_output_file_records_it(minute):
    rec = minute
    g1, g2 = tilted(rec.axis1, 2.0, 1), tilted(rec.axis2, 2.0, 2)
    meta = output_metadata(_track(rec, g1, g2))
    assert meta["axes_source"] == "given, refined from the motion" and meta["axes_refined"]
    assert meta["axes_given"]["axis1_S1"] == pytest.approx(list(g1), abs=1e-6)
    assert all(abs(m - 2.0) < 0.4 for m in meta["axes_refine_moved_deg"])
    assert "hinge frames of the given axes" in meta["joint_angle_zero"]
    mine = output_metadata(_track(rec, g1, g2, reference_quat_rel=rec.quat_rel[3000]))
    assert mine["axes_refined"] and mine["joint_angle_zero"].startswith("given pose")
    from magfree.app.report import _axes_line  # the report's title says it too

    assert "given, refined from the motion: axis1 moved" in _axes_line(_track(rec, g1, g2))
    kept = output_metadata(_track(rec, tilted(rec.axis1, 12.0, 1), g2))
    assert kept["axes_source"] == "given" and not kept["axes_refined"]
    assert "check the axes" in kept["axes_refine_note"]


# --- causal / online --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def online_case():
    """A minute whose online estimate converges and passes the checks at about 34 s."""
    rec = simulate_hinge(duration=60.0, rate=100.0, seed=5)
    return rec, tilted(rec.axis1, 2.0, 15), tilted(rec.axis2, 2.0, 25)


def test_causal_refines_once_identified_without_a_jump_in_the_zero(online_case):
    rec, g1, g2 = online_case
    r = _track(rec, g1, g2, causal=True)
    kept = _track(rec, g1, g2, causal=True, settings=OFF)
    ref = r.axes_refinement
    assert ref.refined and ref.online and 10.0 < ref.time_s < 50.0
    k = round(ref.time_s * rec.rate)
    # the given axes before, the refined ones after
    np.testing.assert_allclose(r.quat_rel[: k - 1], kept.quat_rel[: k - 1], atol=1e-9)
    late = slice(k + 1000, None)
    err = evaluate.orientation_error_deg(rec.quat_rel, r.quat_rel)[late].mean()
    err_kept = evaluate.orientation_error_deg(rec.quat_rel, kept.quat_rel)[late].mean()
    assert err < 0.5 < err_kept
    # the zero stays: the joint angle's error against the truth (from the given zero pose)
    # does not jump at the switch
    truth = joint_angle(rec.quat_rel, rec.axis1, rec.axis2, zero_pose(g1, g2))
    e = np.degrees(np.angle(np.exp(1j * (r.joint_angle - truth))))
    assert abs(e[k + 5] - e[k - 5]) < 0.5 and np.abs(e[500:]).max() < 3.0
    np.testing.assert_allclose(r.reference_quat_rel, zero_pose(g1, g2))
    assert any("online, from" in w for w in r.warnings)


def test_update_and_update_batch_switch_at_the_same_sample(online_case):
    rec, g1, g2 = online_case
    n = 4000
    one = magfree.HingeTracker(rec.rate, g1, g2)
    q1 = np.array(
        [one.update(rec.gyr1[k], rec.acc1[k], rec.gyr2[k], rec.acc2[k]) for k in range(n)]
    )
    batch = magfree.HingeTracker(rec.rate, g1, g2)
    q2 = np.concatenate(
        [
            batch.update_batch(
                rec.gyr1[a : a + 500],
                rec.acc1[a : a + 500],
                rec.gyr2[a : a + 500],
                rec.acc2[a : a + 500],
            )
            for a in range(0, n, 500)
        ]
    )
    assert one.axes_refinement.refined and batch.axes_refinement.refined
    assert one.axes_refinement.time_s == batch.axes_refinement.time_s
    np.testing.assert_allclose(one.axis1, batch.axis1, atol=1e-12)
    d = np.minimum(np.abs(q1 - q2).max(axis=1), np.abs(q1 + q2).max(axis=1))
    assert np.isfinite(d[-1000:]).all() and np.nanmax(d) < 1e-6
    assert "refined" in one.axes_status()


def test_the_live_events_say_when_the_given_axes_are_refined(online_case):
    from magfree.app.live_events import Events

    rec, g1, g2 = online_case
    tr = magfree.HingeTracker(rec.rate, g1, g2)
    said: list[str] = []
    events = Events(tr, said.append)
    for a in range(0, 4000, 100):
        tr.update_batch(
            rec.gyr1[a : a + 100],
            rec.acc1[a : a + 100],
            rec.gyr2[a : a + 100],
            rec.acc2[a : a + 100],
        )
        events.sample((a + 99) / rec.rate, False, rec.rate)
    refined = [s for s in said if "refined from the motion" in s]
    assert len(refined) == 1 and "axis1 moved" in refined[0], said


def test_the_live_events_say_a_contradiction_after_a_turned_note():
    # mount soft: a first check reads the axes as sensors turned on the segments (a note); a
    # later one that finds them beyond SOFT_TURN_DEG (the sensor slipped further) is a warning
    # and must be said too (it was silent: only the first refined/contradicted/turned was)
    from dataclasses import replace

    rec = simulate_hinge(duration=60.0, rate=100.0, seed=5)
    g1, g2 = tilted(rec.axis1, 12.0, 15), tilted(rec.axis2, 12.0, 25)
    tr = magfree.HingeTracker(rec.rate, g1, g2, magfree.Settings(mount="soft"))
    events, said = _live(tr, rec)
    assert tr.axes_refinement.turned and len(said) >= 1
    n = len(said)
    worse = "the motion shows hinge axes 25° from the given ones: check the axes"
    tr.axes_refinement = replace(tr.axes_refinement, turned=False, contradicted=True, reason=worse)
    events.sample(60.0, False, rec.rate)
    assert len(said) == n + 1 and "check the axes" in said[-1], said
    events.sample(61.0, False, rec.rate)  # said once
    assert len(said) == n + 1
