import numpy as np
import pytest

from magfree.inputs.quality import MagfreeWarning
from magfree.inputs.stream_watch import StreamWatch
from magfree.sim.simulate import simulate_hinge
from magfree.tracking import online_inputs


@pytest.fixture(scope="module")
def rec():
    return simulate_hinge(duration=5.0, rate=100.0, seed=3)


def _screen():
    return StreamWatch(100.0, check=False)


def test_a_sample_beyond_full_scale_is_a_dropout_of_that_sensor_only(rec):
    g1 = rec.gyr1.copy()
    g1[7, 2] = 2000.0  # rad/s: beyond any real IMU
    with pytest.warns(MagfreeWarning, match="full scale"):  # said, with the sample
        g1, a1, g2, a2 = online_inputs.chunk(_screen(), g1, rec.acc1, rec.gyr2, rec.acc2)
    assert np.isnan(g1[7]).all() and np.isnan(a1[7]).all()
    assert np.isfinite(np.delete(g1, 7, axis=0)).all()
    assert np.array_equal(g2, rec.gyr2) and np.array_equal(a2, rec.acc2)


def test_per_sample_and_per_chunk_judge_the_same_samples(rec):
    g1 = rec.gyr1.copy()
    g1[7, 2] = 2000.0
    a2 = rec.acc2.copy()
    a2[9, 0] = np.nan
    with pytest.warns(MagfreeWarning, match="full scale"):
        whole = online_inputs.chunk(_screen(), g1, rec.acc1, rec.gyr2, a2)
    screen = _screen()
    for k in range(20):
        one = online_inputs.sample(screen, g1[k], rec.acc1[k], rec.gyr2[k], a2[k])
        if k == 7:
            with pytest.warns(MagfreeWarning, match="full scale"):
                ok1, ok2 = online_inputs.usable(screen, *one)
        else:
            ok1, ok2 = online_inputs.usable(screen, *one)
        assert ok1 == np.isfinite(whole[0][k]).all() == (k != 7)
        assert ok2 == np.isfinite(whole[3][k]).all() == (k != 9)


def test_an_infinite_value_and_unequal_lengths_are_refused(rec):
    g1 = rec.gyr1[0].copy()
    g1[1] = np.inf
    with pytest.raises(ValueError, match="inf"):
        online_inputs.usable(_screen(), g1, rec.acc1[0], rec.gyr2[0], rec.acc2[0])
    with pytest.raises(ValueError):
        online_inputs.chunk(_screen(), rec.gyr1[:-1], rec.acc1, rec.gyr2, rec.acc2)
    with pytest.raises(ValueError):
        online_inputs.sample(_screen(), rec.gyr1[:2], rec.acc1[0], rec.gyr2[0], rec.acc2[0])
