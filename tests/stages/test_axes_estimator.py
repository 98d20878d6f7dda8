"""The axis estimator's store is the same however its samples arrive: at once (whole chunks
scored together), in pieces of checked rows (``update_rows``) or one by one."""

import numpy as np
import pytest

from magfree.sim.simulate import simulate_hinge
from magfree.stages.axes import AxisSettings, HingeAxisEstimator


def _rows(rec, gyr1):
    return np.concatenate((rec.quat1, rec.quat2, gyr1, rec.acc1, rec.gyr2, rec.acc2), axis=1)


def _same_store(a: HingeAxisEstimator, b: HingeAxisEstimator) -> None:
    ca, cb = a.kept_chunks(), b.kept_chunks()
    assert [c.seq for c in ca] == [c.seq for c in cb]
    for x, y in zip(ca, cb, strict=True):
        np.testing.assert_array_equal(x.data, y.data)
        np.testing.assert_array_equal(x.index, y.index)
        assert x.score == y.score
    assert a.samples_used == b.samples_used and a.chunks_seen == b.chunks_seen


@pytest.mark.parametrize("rate", [40.0, 100.0, 150.0])
def test_rows_in_pieces_at_once_and_one_by_one_keep_the_same_chunks(rate):
    rec = simulate_hinge(duration=150.0, rate=rate, seed=11)
    gyr1 = rec.gyr1.copy()
    gyr1[int(20 * rate) : int(21.5 * rate)] = np.nan  # a dropout: a partial chunk, settling
    settings = AxisSettings(max_chunks=6)  # the store full: chunks replaced by better ones
    whole, pieces, single = (HingeAxisEstimator(rate, settings) for _ in range(3))
    whole.update_batch(gyr1, rec.acc1, rec.gyr2, rec.acc2, quat1=rec.quat1, quat2=rec.quat2)
    rows = _rows(rec, gyr1)
    rng = np.random.default_rng(2)
    a = 0
    while a < len(rows):
        b = a + int(rng.integers(1, 3000))
        pieces.update_rows(rows[a:b])
        a = b
    for r in rows:  # a sample at a time (buffered, passed on in groups)
        single.update(r[8:11], r[11:14], r[14:17], r[17:20], r[0:4], r[4:8])
    assert whole.n == pieces.n == single.n == len(rows)
    assert whole.chunks_seen > settings.max_chunks
    _same_store(whole, pieces)
    _same_store(whole, single)
