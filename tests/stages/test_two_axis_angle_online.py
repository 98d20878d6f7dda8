"""The causal angle between the axes (:class:`CausalAngle`): its refresh schedule."""

from __future__ import annotations

from magfree.settings import Settings
from magfree.stages.two_axis import TwoAxisJoint
from magfree.stages.two_axis_angle_online import FIRST_SECONDS, CausalAngle

WINDOW = (1.0, 0j, 0j, 0j, 1.0, 0.0, 1.0)  # one window's seven sums (their values do not matter)


def test_a_refresh_skipped_after_a_restart_comes_again_once_the_piece_has_two_groups():
    params = Settings().heading_params(50.0)
    ang = CausalAngle(TwoAxisJoint((1, 0, 0), (0, 1, 0)), params, 1.0, 10.0)
    first = ang.windows_to_refresh()  # FIRST_SECONDS of groups
    assert first == round(FIRST_SECONDS / ang.coarse.dt_block) * ang.g
    for _ in range(first - 1):
        assert not ang.add_window(WINDOW, 0.0)
    ang.close_piece()  # a long dropout just before the refresh: the heading starts anew
    due = False
    while not due:
        due = ang.add_window(WINDOW, 0.0)
    # the refresh is due with one group in the new piece: too little to estimate δ now
    assert ang.refresh(FIRST_SECONDS + 3.0) is None and ang.active
    # it comes again at the piece's second group, not a doubled interval (20 s) later
    assert ang.windows_to_refresh() == ang.g


def test_a_right_given_angle_is_not_replaced_by_the_causal_estimates_bias():
    # a universal joint at 90°, given 90°, both axes steep (their inclination from the online
    # orientations less accurate): the causal estimate reads 90.82° ± 0.37° after 72 s, 2.2
    # std "from" the right angle. Taken over, the error was 0.4° → 2.7° for the rest
    import warnings

    import numpy as np

    import magfree
    from magfree.evaluation import evaluate
    from magfree.sim.simulate import simulate_hinge

    r = simulate_hinge(duration=120.0, rate=40.0, seed=1, dof=2, axis_elevation=1.2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", magfree.MagfreeWarning)
        res = magfree.track(
            r.gyr1,
            r.acc1,
            r.gyr2,
            r.acc2,
            r.rate,
            r.axis1,
            r.axis2,
            True,
            dof=2,
            reference_quat_rel=r.quat_rel_zero,
        )
    a = res.axes_angle
    assert 90.5 < a.estimate_deg < 91.5 and a.std_deg < 0.5  # the causal estimate's bias
    assert not a.estimated and abs(a.angle_deg - 90.0) < 1e-9 and not a.reason
    err = evaluate.orientation_error_deg(r.quat_rel, res.quat_rel)[round(80 * r.rate) :]
    assert np.nanmean(err) < 1.0


def test_the_estimate_stops_gathering_after_max_gather_seconds(monkeypatch):
    # a right given angle is never taken over: without an end the groups (3 MB an hour) and
    # the cost of each refresh (in the update() that ends it) grew for the whole stream
    import warnings

    import numpy as np

    import magfree
    from magfree.sim.simulate import simulate_hinge
    from magfree.stages import two_axis_angle_online as tao

    monkeypatch.setattr(tao, "MAX_GATHER_SECONDS", 40.0)
    r = simulate_hinge(duration=90.0, rate=50.0, seed=3, dof=2)
    outs = []
    for size in (1, 1000):
        tr = magfree.HingeTracker(
            r.rate, r.axis1, r.axis2, dof=2, reference_quat_rel=r.quat_rel_zero
        )
        rows = []
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", magfree.MagfreeWarning)
            for a in range(0, len(r.t), size):
                b = a + size
                tr.update_batch(r.gyr1[a:b], r.acc1[a:b], r.gyr2[a:b], r.acc2[a:b])
                rows.append(tr.last_chunk.joint_angles)
        ang = tr._heading.angle
        assert not ang.active and len(ang._rows) == 0 and not ang._pieces  # dropped
        assert not tr.axes_angle.estimated and np.isfinite(tr.axes_angle.estimate_deg)
        outs.append(np.concatenate(rows))
    np.testing.assert_allclose(outs[0], outs[1], atol=2e-5, equal_nan=True)
