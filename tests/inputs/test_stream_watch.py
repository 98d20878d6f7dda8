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
