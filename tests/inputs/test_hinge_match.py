"""Not a hinge pair with given axes (``magfree.inputs.hinge_match``): two recordings that were
never one hinge refused in ``track`` (offline, causal) and ``HingeTracker``; hinges with soft
tissue, robot-like motion, other rates and a still base never."""

from __future__ import annotations

import numpy as np
import pytest

import magfree
from magfree.inputs import hinge_match
from magfree.sim import simulate
from magfree.sim.simulate import simulate_hinge

HINGES = {
    "default": ({}, 100.0, 60.0),
    "soft tissue": ({"wobble_rms": 0.03}, 100.0, 60.0),
    "soft tissue ×2": ({"wobble_rms": 0.06}, 100.0, 60.0),
    "robot-like": (dict(simulate.ROBOT_MOTION), 125.0, 37.0),
    "40 Hz": ({}, 40.0, 60.0),
    "1000 Hz": ({}, 1000.0, 30.0),
}


@pytest.mark.parametrize("name", list(HINGES))
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_hinge_is_never_refused(name, seed):
    over, rate, duration = HINGES[name]
    r = simulate_hinge(duration=duration, rate=rate, seed=seed, **over)
    m = hinge_match.hinge_match(r.gyr1, r.gyr2, r.axis1, r.axis2, rate)
    assert m is not None and not m.not_a_hinge, m
    assert m.mismatch < 0.25


def test_a_still_base_is_not_judged_as_not_a_hinge():
    # segment 1 still, segment 2 turning about the axis: both scalars are noise
    r = simulate_hinge(
        duration=60.0, rate=100.0, seed=0,
        tilt_amplitude=0.0, heading_amplitude=0.0, translation_amplitude=0.0,
    )  # fmt: skip
    m = hinge_match.hinge_match(r.gyr1, r.gyr2, r.axis1, r.axis2, r.rate)
    assert m is None or not m.not_a_hinge


def _two_recordings(seed: int, **over):
    a = simulate_hinge(duration=60.0, rate=100.0, seed=seed, **over)
    b = simulate_hinge(duration=60.0, rate=100.0, seed=seed + 100, **over)
    return a, b


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_two_recordings_are_not_a_hinge(seed):
    a, b = _two_recordings(seed)
    m = hinge_match.hinge_match(a.gyr1, b.gyr2, a.axis1, b.axis2, a.rate)
    assert m is not None and m.not_a_hinge, m


def test_track_and_the_live_tracker_refuse_two_recordings():
    a, b = _two_recordings(1)
    for causal in (False, True):
        with pytest.raises(ValueError, match="do not move like the two sides of a hinge") as info:
            magfree.track(a.gyr1, a.acc1, b.gyr2, b.acc2, a.rate, a.axis1, b.axis2, causal=causal)
        assert "\n" not in str(info.value)
    tr = magfree.HingeTracker(a.rate, a.axis1, b.axis2)
    with pytest.raises(ValueError, match="do not move like the two sides of a hinge"):
        for k in range(0, len(a.gyr1), 100):
            s = slice(k, k + 100)
            tr.update_batch(a.gyr1[s], a.acc1[s], b.gyr2[s], b.acc2[s])


def test_dropouts_are_left_out():
    r = simulate_hinge(duration=60.0, rate=100.0, seed=0, wobble_rms=0.03)
    g1 = r.gyr1.copy()
    g1[1000:1300] = np.nan
    g1[4000:4010] = np.nan
    m = hinge_match.hinge_match(g1, r.gyr2, r.axis1, r.axis2, r.rate)
    assert m is not None and m.mismatch < 0.25


def test_wrong_axes_on_a_hinge_are_not_called_not_a_hinge():
    # axis1's vector given for axis2 too: the given axes do not fit (warned about elsewhere),
    # other axes do: a hinge
    r = simulate_hinge(duration=60.0, rate=100.0, seed=0)
    m = hinge_match.hinge_match(r.gyr1, r.gyr2, r.axis1, r.axis1, r.rate)
    assert m is not None and m.mismatch > 0.9 and m.best < 0.1 and not m.not_a_hinge


def test_a_unit_warned_about_is_no_reason_and_its_note_stays_with_the_refusal():
    a, b = _two_recordings(1)
    r = simulate_hinge(duration=60.0, rate=100.0, seed=1)
    # a hinge with one gyroscope in deg/s: the scalars scaled alike, not "not a hinge"
    m = hinge_match.hinge_match(r.gyr1, np.degrees(r.gyr2), r.axis1, r.axis2, r.rate)
    assert m is not None and m.mismatch < 0.05
    # two recordings, one in deg/s: refused, and the library's unit note told in the same line
    with pytest.raises(ValueError, match=r"two sides of a hinge.*also noted: gyr2: the values"):
        magfree.track(a.gyr1, a.acc1, np.degrees(b.gyr2), b.acc2, a.rate, a.axis1, b.axis2)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_nearly_still_base_with_soft_tissue_is_not_called_not_a_hinge(seed):
    # a seated knee extension: the thigh hardly moves, soft tissue shakes both sensors; the
    # scalars are noise (their 0.5-s means keep little of their RMS): not judged
    r = simulate_hinge(
        duration=60.0, rate=100.0, seed=seed, tilt_amplitude=0.3, wobble_rms=0.06,
        heading_amplitude=0.1, translation_amplitude=0.0,
    )  # fmt: skip
    m = hinge_match.hinge_match(r.gyr1, r.gyr2, r.axis1, r.axis2, r.rate)
    assert m is not None and not m.not_a_hinge, m


def test_two_soft_tissue_recordings_are_not_a_hinge():
    a, b = _two_recordings(0, wobble_rms=0.03)
    m = hinge_match.hinge_match(a.gyr1, b.gyr2, a.axis1, b.axis2, a.rate)
    assert m is not None and m.not_a_hinge, m


@pytest.mark.parametrize("seed", [2, 19])
def test_a_hinge_seen_through_biased_gyroscopes_is_not_refused(seed):
    # robot-like slow motion, uncalibrated gyroscopes (about 3 °/s per component): the bias
    # makes |ω × j| disagree (D 0.66-0.80, 0.42-0.54 with any axes); refused before the bias fit
    over = dict(simulate.ROBOT_MOTION, gyr_bias_std=0.03)
    r = simulate_hinge(duration=37.0, rate=125.0, seed=seed, **over)
    m = hinge_match.hinge_match(r.gyr1, r.gyr2, r.axis1, r.axis2, 125.0)
    assert m is not None and m.mismatch >= hinge_match.MISMATCH_REFUSE  # the case is the one
    assert m.best >= hinge_match.ANY_AXES_REFUSE
    assert not m.not_a_hinge, m
    assert m.debiased < 0.01
    magfree.track(  # and the whole offline path runs
        r.gyr1, r.acc1, r.gyr2, r.acc2, r.rate, axis1=r.axis1, axis2=r.axis2
    )


@pytest.mark.parametrize("seed", range(3))
def test_the_bias_fit_does_not_clear_two_recordings(seed):
    for over, rate, duration in ((dict(simulate.ROBOT_MOTION), 125.0, 37.0), ({}, 100.0, 60.0)):
        a = simulate_hinge(duration=duration, rate=rate, seed=seed, **over)
        b = simulate_hinge(duration=duration, rate=rate, seed=seed + 100, **over)
        m = hinge_match.hinge_match(a.gyr1, b.gyr2, a.axis1, b.axis2, rate)
        assert m is not None
        if m.mismatch >= hinge_match.MISMATCH_REFUSE and m.best >= hinge_match.ANY_AXES_REFUSE:
            assert m.not_a_hinge, m  # the bias fit leaves them far from a hinge (0.23-1.26)


def test_the_live_tracker_takes_a_hinge_seen_through_biased_gyroscopes():
    # the same hinge live: its first 30 s said "runs 7.13 s late" before the bias fit
    over = dict(simulate.ROBOT_MOTION, gyr_bias_std=0.03)
    r = simulate_hinge(duration=37.0, rate=125.0, seed=2, **over)
    t = magfree.HingeTracker(125.0, axis1=r.axis1, axis2=r.axis2)
    t.update_batch(r.gyr1, r.acc1, r.gyr2, r.acc2)


@pytest.mark.parametrize("shift", [0.2, 0.5])
def test_the_bias_fit_does_not_clear_files_out_of_sync_by_a_short_lag(shift):
    # fitted biases make a 0.2-0.5 s lag fit at zero lag too (D < 0.1): zero lag must also fit
    # clearly better than that lag with its own biases fitted, else it stays "runs ... late"
    from magfree.inputs import pairing

    r = simulate_hinge(duration=60.0, rate=100.0, seed=0)
    k = round(shift * r.rate)
    g1, a1, g2, a2 = r.gyr1[k:], r.acc1[k:], r.gyr2[:-k], r.acc2[:-k]
    with pytest.raises(ValueError, match=r"runs 0\.[2-5]\d s late"):
        pairing.check_pair(g1, a1, g2, a2, r.rate, r.axis1, r.axis2)
    assert not hinge_match.fits_with_bias(g1, g2, r.axis1, r.axis2, r.rate, shift)
