"""The plausibility rule for streams: judged once on the first seconds without dropouts."""

from __future__ import annotations

import numpy as np
import pytest

from magfree.inputs.quality import MagfreeWarning
from magfree.inputs.stream_watch import StreamWatch
from magfree.sim.simulate import simulate_hinge


@pytest.fixture(scope="module")
def rec():
    return simulate_hinge(duration=30.0, rate=100.0, seed=7)


def test_stream_watch_strict_raises_with_the_flag(rec):
    watch = StreamWatch(rec.rate, seconds=1.0, strict=True, flags=True)
    with pytest.raises(ValueError, match="add --acc-unit g"):
        watch.add(rec.gyr1[:200], rec.acc1[:200] / 9.80665, rec.gyr2[:200], rec.acc2[:200])


def test_stream_watch_waits_through_dropouts(rec):
    watch = StreamWatch(rec.rate, seconds=2.0)
    nan = np.full((300, 3), np.nan)
    watch.add(nan, nan, nan, nan)  # a sensor not yet connected: not "dead"
    assert not watch.done
    with pytest.warns(MagfreeWarning, match="acc2: the values have a median norm"):
        watch.add(rec.gyr1[:250], rec.acc1[:250], rec.gyr2[:250], rec.acc2[:250] / 9.80665)
    assert watch.done


def test_beyond_full_scale_is_warned_once(rec):
    watch = StreamWatch(rec.rate)
    gyr = rec.gyr1[:100].copy()
    gyr[[3, 50]] = 1e300
    with pytest.warns(MagfreeWarning, match="beyond the full scale") as caught:
        bad = watch.beyond_full_scale(gyr, rec.acc1[:100])
        watch.beyond_full_scale(gyr, rec.acc1[:100])
    assert np.flatnonzero(bad).tolist() == [3, 50]
    assert len(caught) == 1


def test_the_later_checks_run_one_per_sample_and_all_in_a_chunk():
    # a rate off by two (the data at 100 Hz, 50 Hz claimed): refused by the rate check of the
    # first 30 s; sample by sample that check is one of a few steps after the 30 s are in (no
    # update() does them all), in a chunk all of them run in that chunk
    r = simulate_hinge(duration=70.0, rate=100.0, seed=7)
    rate = 50.0
    need = round(30.0 * rate)
    watch = StreamWatch(rate, axes=(r.axis1, r.axis2))
    at = None
    with pytest.raises(ValueError, match="the rate right"):
        for k in range(len(r.gyr1)):
            at = k
            watch.add(r.gyr1[k], r.acc1[k], r.gyr2[k], r.acc2[k])
    assert need <= at <= need + 4  # the collecting sample, the frame tests, then the rate
    assert watch.later_done  # refused once: not asked again
    watch = StreamWatch(rate, axes=(r.axis1, r.axis2))
    s = slice(0, need)
    with pytest.raises(ValueError, match="the rate right"):
        watch.add(r.gyr1[s], r.acc1[s], r.gyr2[s], r.acc2[s])
    watch = StreamWatch(100.0, axes=(r.axis1, r.axis2))  # the right rate: all checks pass
    for k in range(round(30.0 * 100.0) + 10):
        watch.add(r.gyr1[k], r.acc1[k], r.gyr2[k], r.acc2[k])
    assert watch.later_done
