"""The sampling rate against the gyroscopes' turns of gravity (``magfree.inputs.timescale``): a
rate off by ×2 refused in ``track`` (offline, causal) and ``HingeTracker``; never at the right
rate."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import magfree
from magfree.inputs import timescale
from magfree.settings import Settings
from magfree.sim import simulate
from magfree.sim.simulate import simulate_hinge

RIGHT = {
    "default": ({}, 100.0, 60.0),
    "soft tissue": ({"wobble_rms": 0.03}, 100.0, 60.0),
    "robot-like": (dict(simulate.ROBOT_MOTION), 125.0, 37.0),
    "40 Hz": ({}, 40.0, 60.0),
    "1000 Hz": ({}, 1000.0, 30.0),
    "short": ({}, 100.0, 15.0),
}


@pytest.fixture(scope="module")
def rec():
    return simulate_hinge(duration=60.0, rate=100.0, seed=0)


def _data(r):
    return r.gyr1, r.acc1, r.gyr2, r.acc2


@pytest.mark.parametrize("name", list(RIGHT))
@pytest.mark.parametrize("seed", [0, 1])
def test_the_right_rate_is_neither_refused_nor_warned(name, seed):
    over, rate, duration = RIGHT[name]
    r = simulate_hinge(duration=duration, rate=rate, seed=seed, **over)
    fit = timescale.rate_scale(*_data(r), rate)
    assert fit is not None
    assert timescale.judge(fit) == "ok", fit
    assert 0.85 <= fit.scale <= 1.18


def test_dropouts_do_not_make_a_false_alarm(rec):
    g1, a1 = rec.gyr1.copy(), rec.acc1.copy()
    for start in range(300, 5500, 700):
        g1[start : start + 50] = np.nan
        a1[start : start + 50] = np.nan
    fit = timescale.rate_scale(g1, a1, rec.gyr2, rec.acc2, rec.rate)
    assert fit is None or timescale.judge(fit) == "ok"


@pytest.mark.parametrize("factor", [0.5, 2.0])
def test_the_scale_found_is_the_factor(rec, factor):
    fit = timescale.rate_scale(*_data(rec), rec.rate * factor)
    assert fit is not None and timescale.judge(fit) == "refuse"
    assert abs(np.log(fit.scale / factor)) < np.log(1.15)


@pytest.mark.parametrize("factor", [0.5, 2.0])
def test_track_refuses_a_rate_off_by_two(rec, factor):
    for causal in (False, True):
        with pytest.raises(ValueError, match="is the time column / the rate right") as info:
            magfree.track(*_data(rec), rec.rate * factor, rec.axis1, rec.axis2, causal=causal)
        text = str(info.value)
        assert "\n" not in text and f"at the rate given ({rec.rate * factor:g} Hz)" in text
    with pytest.raises(ValueError, match="the rate right"):  # axes estimated alike
        magfree.track(*_data(rec), rec.rate * factor)


def test_the_unit_check_off_lets_it_through(rec):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", magfree.MagfreeWarning)
        r = magfree.track(
            *_data(rec), rec.rate * 0.5, rec.axis1, rec.axis2,
            settings=Settings(check_units=False),
        )  # fmt: skip
    assert np.isfinite(r.quat_rel).all()


def test_thin_evidence_is_a_warning():
    r = simulate_hinge(duration=37.0, rate=125.0, seed=0, **dict(simulate.ROBOT_MOTION))
    fit = timescale.rate_scale(*_data(r), r.rate * 1.25)
    assert fit is not None and 1.1 < fit.scale < 1.25
    assert timescale.judge(fit) == "warn"
    with pytest.warns(magfree.MagfreeWarning, match="the evidence is thin"):
        timescale.check_rate(*_data(r), r.rate * 1.25)


def test_hinge_tracker_refuses_a_rate_off_by_two_on_its_first_30_s(rec):
    tr = magfree.HingeTracker(rec.rate * 0.5, rec.axis1, rec.axis2)
    with pytest.raises(ValueError, match="the rate right"):
        for k in range(0, len(rec.gyr1), 50):
            s = slice(k, k + 50)
            tr.update_batch(rec.gyr1[s], rec.acc1[s], rec.gyr2[s], rec.acc2[s])
    tr = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2)  # the right rate: tracked
    for k in range(0, 4000, 50):
        s = slice(k, k + 50)
        tr.update_batch(rec.gyr1[s], rec.acc1[s], rec.gyr2[s], rec.acc2[s])


def test_short_or_still_recordings_are_not_judged(rec):
    n = round(5 * rec.rate)
    assert timescale.rate_scale(*(x[:n] for x in _data(rec)), rec.rate) is None
    still_g = np.zeros((2000, 3)) + 1e-3
    still_a = np.tile([0.0, 0.0, 9.81], (2000, 1))
    fit = timescale.rate_scale(still_g, still_a, still_g, still_a, 100.0)
    assert fit is None or timescale.judge(fit) == "ok"


def test_a_refusal_on_one_sensor_says_what_the_other_one_showed(rec):
    # one rate is given for both files: a refusal that rests on one sensor must say so (the
    # OpenAXES circle-200 refusal rests on the radius file alone, the carpus hardly tilts)
    g1, a1, g2, a2 = _data(rec)
    with pytest.raises(ValueError) as err:  # sensor 2's gyroscope at twice its scale
        timescale.check_rate(g1, a1, 2.0 * g2, a2, rec.rate, names=("a.csv", "b.csv"))
    msg = str(err.value)
    assert msg.startswith("b.csv: the gyroscope") and "; a.csv does not show it)" in msg, msg
    assert "gyroscope's scale wrong" in msg and "\n" not in msg
    fit = timescale.RateFit(1.97, 9.36, (0.11, float("nan")))
    msg = timescale.rate_message(fit, 125.0, ("imu_radius.csv", "imu_carpus.csv"), True)
    assert msg.startswith("imu_radius.csv: the gyroscope"), msg
    assert "= 9.36; imu_carpus.csv hardly tilts: not judged): is the time" in msg, msg
    fit = timescale.RateFit(0.5, 9.0, (0.1, 0.1))  # both show it: the rate given
    msg = timescale.rate_message(fit, 50.0, ("a.csv", "b.csv"), True)
    assert msg.startswith("a.csv and b.csv: the gyroscope") and "scale wrong" not in msg
    assert "not judged" not in msg and "does not show" not in msg
