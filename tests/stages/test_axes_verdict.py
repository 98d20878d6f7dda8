"""The verdict on estimated axes (magfree.stages.axes_verdict): reasons and certainty."""

from __future__ import annotations

import math

import numpy as np
import pytest

from magfree.sim import simulate
from magfree.stages.axes import AxisSettings, HingeAxisWarning, estimate_hinge_axes
from magfree.stages.axes_sign import SignDecision
from magfree.stages.axes_verdict import verdict

S = AxisSettings()
AXES = (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
DECIDED = SignDecision("gyroscope", 5.0, AXES, math.nan, {"gyroscope": 5.0})
UNDECIDED = SignDecision("undecided", 0.0, AXES, math.nan, {}, "the relative sign … undecided")


def judge(**over):
    args = {
        "rate_rms": 1.0,
        "motion_deg": 30.0,
        "axis_std_deg": np.array([0.5, 0.5]),
        "heading_observability": 0.9,
        "residual_deg": 0.5,
        "hinge_fit": 0.99,
        "sign": DECIDED,
        "s": S,
    }
    return verdict(**{**args, **over})


def test_a_good_estimate_is_identifiable():
    v = judge()
    assert v.reasons == [] and v.hinge_pair
    assert v.certainty == math.exp(-0.5 * (0.5 / S.certainty_std_deg) ** 2)


def test_each_failed_condition_gives_its_reason():
    assert "sensors barely moved" in judge(rate_rms=0.01).reasons[0]
    assert "joint barely moved" in judge(motion_deg=1.0).reasons[0]
    assert "does not excite" in judge(axis_std_deg=np.array([0.5, 3.0])).reasons[0]
    assert "vertical" in judge(heading_observability=0.01).reasons[0]
    v = judge(sign=UNDECIDED)
    assert v.reasons == [UNDECIDED.why]
    assert v.certainty == judge().certainty / 2


def test_not_a_hinge_pair_is_the_only_reason_and_certainty_zero():
    v = judge(residual_deg=25.0, axis_std_deg=np.array([9.0, 9.0]), sign=UNDECIDED)
    assert not v.hinge_pair
    assert len(v.reasons) == 1 and v.reasons[0].startswith("not a hinge pair")
    assert v.certainty == 0.0
    # a still joint is not judged as a hinge or not
    assert judge(residual_deg=25.0, motion_deg=1.0).hinge_pair


def test_a_refusal_with_a_high_residual_names_what_else_it_may_be():
    v = judge(residual_deg=7.0, axis_std_deg=np.array([9.0, 9.0]))
    assert v.hinge_pair and len(v.reasons) == 2
    assert "does not excite" in v.reasons[0]
    assert "residual 7.0° is high for a hinge" in v.reasons[1]
    assert "files not recorded together" in v.reasons[1]
    # only with a refusal: the verdict on an otherwise good estimate is the same
    good = judge(residual_deg=7.0)
    assert good.reasons == [] and good.certainty == judge().certainty
    assert len(judge(residual_deg=3.0, axis_std_deg=np.array([9.0, 9.0])).reasons) == 1


def test_slow_robot_like_files_out_of_sync_are_refused_with_that_possibility():
    # slow motion, axis near horizontal: files out of sync by 3 s fit a hinge to about 8°,
    # below the not-a-hinge limit, and the axes are refused as imprecise; the message must
    # not blame only the motion
    rec = simulate.simulate_hinge(rate=125.0, duration=37.0, seed=1, **simulate.ROBOT_MOTION)
    k = 375
    with pytest.warns(HingeAxisWarning, match="files not recorded together"):
        est = estimate_hinge_axes(rec.gyr1[k:], rec.acc1[k:], rec.gyr2[:-k], rec.acc2[:-k], 125.0)
    assert not est.identifiable and est.certainty < 0.05
    assert 5.0 < est.residual_rms_deg < S.max_hinge_residual_deg
    assert "files not recorded together" in est.message and "\n" not in est.message


def test_imprecise_only_when_the_axis_std_is_the_only_reason():
    wide = np.array([0.5, 4.0])
    assert judge(axis_std_deg=wide).imprecise_only
    assert not judge().imprecise_only  # identifiable
    assert not judge(axis_std_deg=wide, sign=UNDECIDED).imprecise_only
    assert not judge(axis_std_deg=wide, motion_deg=1.0).imprecise_only
    assert not judge(axis_std_deg=wide, rate_rms=0.01).imprecise_only
    assert not judge(axis_std_deg=wide, heading_observability=0.01).imprecise_only
    assert not judge(axis_std_deg=wide, residual_deg=25.0).imprecise_only  # not a hinge
    # a residual higher than rigid hinges give: maybe no hinge pair, so not only imprecise
    assert not judge(axis_std_deg=wide, residual_deg=7.0).imprecise_only
    assert judge(axis_std_deg=wide, residual_deg=4.0).imprecise_only


def test_certainty_is_never_negative():
    assert judge(motion_deg=-0.0, axis_std_deg=np.array([np.inf, np.inf])).certainty == 0.0


def test_a_hinge_on_soft_tissue_is_not_refused_as_not_a_hinge():
    # thigh/shank-like wobble of each sensor on its segment: still a hinge, its axes as good as
    # the true ones for tracking (benchmarks/hinge_verdict.py)
    rec = simulate.simulate_hinge(duration=40.0, seed=2, wobble_rms=math.radians(8.0))
    est = estimate_hinge_axes(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, warn=False)
    assert est.hinge_pair, est.message
    assert est.identifiable, est.message


def test_pairs_that_are_no_hinge_stay_refused_at_the_soft_tissue_limit():
    # two sensors 5 s apart (files not recorded together): residual 16-20° on the simulator
    rec = simulate.simulate_hinge(duration=40.0, seed=1)
    s = 500
    est = estimate_hinge_axes(
        rec.gyr1[:-s],
        rec.acc1[:-s],
        rec.gyr2[s:],
        rec.acc2[s:],
        rec.rate,
        settings=AxisSettings(max_hinge_residual_deg=12.0),
        warn=False,
    )
    assert not est.hinge_pair and not est.identifiable
    assert est.message.count("\n") == 0 and "not a hinge pair" in est.message


def test_a_refusal_for_the_axis_std_names_a_gyroscope_bias():
    # the same rich motion as the default, uncalibrated gyroscopes (1.5-2 °/s): the axis std
    # reaches 3.8°; "rest, frozen joint, too short" alone sent the user to the motion
    import warnings

    import magfree
    from magfree.sim.simulate import simulate_hinge

    r = simulate_hinge(duration=60.0, rate=100.0, seed=0, gyr_bias_std=0.01)
    with pytest.raises(ValueError, match=r"axis std .*gyroscopes with a bias of 1 °/s or more"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            magfree.track(r.gyr1, r.acc1, r.gyr2, r.acc2, r.rate)
    clean = simulate_hinge(duration=60.0, rate=100.0, seed=0, gyr_bias_std=0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        magfree.track(clean.gyr1, clean.acc1, clean.gyr2, clean.acc2, clean.rate)  # found
