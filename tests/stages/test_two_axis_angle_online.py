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
