"""The given hinge axes refined online (:mod:`magfree.tracking.online_refine`): what the
tracker says when a later check does not confirm the refined axes in use."""

from __future__ import annotations

import warnings

import numpy as np
from scipy.spatial.transform import Rotation

import magfree
from magfree.io.results import output_metadata
from magfree.sim.simulate import simulate_hinge

from ..stages.test_axes_refine import tilted


def test_a_later_check_that_does_not_confirm_the_refined_axes_is_said():
    # axes 2° off, refined online at about 66 s; at 200 s sensor 2 turns by 8° on its segment
    # (a strap that slipped): the later checks no longer fit the refined axes. They stay in
    # use (no jump), and the result says so, as offline does (offline keeps the given axes:
    # the whole recording does not fit one hinge) — not the figures of the first check alone
    rec = simulate_hinge(duration=600.0, rate=100.0, seed=3)
    g1, g2 = tilted(rec.axis1, 2.0, 1), tilted(rec.axis2, 2.0, 2)
    side = np.cross(rec.axis2, (0.0, 0.0, 1.0))
    turn = Rotation.from_rotvec(np.radians(8.0) * side / np.linalg.norm(side))
    gyr2, acc2 = rec.gyr2.copy(), rec.acc2.copy()
    gyr2[20000:] = turn.apply(gyr2[20000:])
    acc2[20000:] = turn.apply(acc2[20000:])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", magfree.MagfreeWarning)
        r = magfree.track(rec.gyr1, rec.acc1, gyr2, acc2, rec.rate, g1, g2, causal=True)
        offline = magfree.track(rec.gyr1, rec.acc1, gyr2, acc2, rec.rate, g1, g2)
    assert not offline.axes_refinement.refined
    ref = r.axes_refinement
    assert ref.refined and ref.time_s < 200.0  # the first switch, before the slip
    assert "a later check, at" in ref.reason and "did not confirm them" in ref.reason
    said = [w for w in r.warnings if "did not confirm" in w]
    assert len(said) == 1 and "tracked with the refined axes" in said[0]
    assert "did not confirm" in output_metadata(r)["axes_refine_note"]
    # live: said once, while it happens
    tr = magfree.HingeTracker(rec.rate, g1, g2)
    tr.warn_notes = False
    for a in range(0, len(gyr2), 5000):
        tr.update_batch(
            rec.gyr1[a : a + 5000], rec.acc1[a : a + 5000], gyr2[a : a + 5000], acc2[a : a + 5000]
        )
    assert len([n for n in tr.notes if "did not confirm" in n]) == 1
    assert tr.axes_refinement.refined


def test_a_stream_that_starts_at_rest_is_refined_soon_after_the_motion_starts():
    # 5 min at rest (setting up), then 200 s of varied motion with axes 2° off; offline they
    # are refined. Causally the checks on the rest (the joint barely moved) stretched the
    # interval to ~17 min, leaving the given axes to the end ("the joint barely moved"), and
    # the rest's chunks made quarters of their own whose axes were anything (65° apart)
    rec = simulate_hinge(rate=100.0, seed=3, phases=(("rest", 300.0), ("motion", 200.0)))
    g1, g2 = tilted(rec.axis1, 2.0, 1), tilted(rec.axis2, 2.0, 2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", magfree.MagfreeWarning)
        offline = magfree.track(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, g1, g2)
        r = magfree.track(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, g1, g2, causal=True)
    assert offline.axes_refinement.refined
    ref = r.axes_refinement
    assert ref.refined, ref.reason
    assert 300.0 < ref.time_s < 300.0 + 70.0 + 60.0  # the motion's own ~66 s, a minute late at most
    assert (np.abs(ref.moved_deg - 2.0) < 0.5).all()
