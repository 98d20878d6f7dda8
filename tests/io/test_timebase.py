"""One time base for two sensors: gaps, jitter, offsets, other rates, bad time columns."""

import numpy as np
import pytest

from magfree.io.checks import DataWarning
from magfree.io.imu import ImuData
from magfree.io.timebase import align, interpolate


def _imu(t, n=None, source="s.csv", rate=None, seed=0):
    n = len(t) if t is not None else n
    rng = np.random.default_rng(seed)
    base = np.arange(n, dtype=float)[:, None]
    return ImuData(
        source=source,
        t=None if t is None else np.asarray(t, float),
        gyr=np.sin(base * 0.01 + rng.normal(size=3)),
        acc=9.81 * np.cos(base * 0.01 + rng.normal(size=3)),
        mag=None,
        rate=rate,
        names={"t": ["t"], "gyr": ["gx", "gy", "gz"], "acc": ["ax", "ay", "az"]},
    )


def test_same_instants_pass_through_unchanged():
    t = 10.0 + np.arange(500) / 100.0
    a, b = _imu(t), _imu(t, seed=1)
    out = align(a, b)
    assert out.rate == 100.0 and np.array_equal(out.t, t)
    assert np.array_equal(out.gyr1, a.gyr) and np.array_equal(out.acc2, b.acc)


def test_without_time_columns_unequal_lengths_use_the_first_samples():
    with pytest.warns(DataWarning, match="using the first 300 of each"):
        out = align(_imu(None, 400), _imu(None, 300), rate=50.0)
    assert out.n == 300 and np.allclose(out.t[-1], 299 / 50)
    with pytest.raises(ValueError, match="no time column and no stated rate: give --rate"):
        align(_imu(None, 10), _imu(None, 10))
    assert align(_imu(None, 10, rate=40.0), _imu(None, 10, rate=40.0)).rate == 40.0


def test_missing_samples_become_nan_rows():
    t = np.arange(1000) / 100.0
    keep = np.ones(1000, bool)
    keep[300:400] = False  # a 1 s dropout of rows
    a = _imu(t[keep])
    b = _imu(t, seed=2)
    with pytest.warns(DataWarning, match=r"100 sample\(s\) missing in the time column"):
        out = align(a, b)
    assert out.n == 1000 and np.isnan(out.gyr1[300:400]).all()
    assert np.array_equal(out.gyr1[keep], a.gyr) and np.allclose(out.t, t)


def test_other_rate_and_offset_start_are_resampled_on_the_overlap():
    t1 = np.arange(1000) / 100.0
    t2 = 0.5 + np.arange(600) / 50.0  # 50 Hz, starts 0.5 s later, runs to 12.48 s
    a = _imu(t1)
    b = ImuData(
        "b.csv", t2, np.column_stack([t2, 2 * t2, -t2]), np.ones((600, 3)) * 9.81, None, None
    )
    with pytest.warns(DataWarning) as record:
        out = align(a, b)
    text = " ".join(str(w.message) for w in record)
    assert "using the overlap, t = 0.5–9.99 s" in text and "resampled onto the time base" in text
    assert out.t[0] == 0.5 and out.rate == 100.0
    assert np.allclose(out.gyr2[:, 0], out.t) and np.allclose(out.gyr2[:, 1], 2 * out.t)
    assert np.array_equal(out.gyr1, a.gyr[50:])


def test_jittery_times_are_resampled_on_a_regular_grid():
    rng = np.random.default_rng(5)
    t = np.arange(2000) / 100.0 + rng.uniform(-0.003, 0.003, 2000)
    t[0] = 0.0
    with pytest.warns(DataWarning) as record:
        out = align(_imu(t), _imu(t, seed=1))
    assert "jitter" in str(record[0].message) and "resampled onto" in str(record[1].message)
    assert np.allclose(np.diff(out.t), 0.01, rtol=1e-3)


@pytest.mark.parametrize(
    ("t", "message"),
    [
        (np.array([0.0, 0.01, 0.01, 0.03]), "repeats at sample 2"),
        (np.array([0.0, 0.02, 0.01, 0.03]), "goes backwards"),
        (np.array([0.0, np.nan, 0.02, 0.03]), "missing or NaN"),
    ],
)
def test_bad_time_columns_are_refused(t, message):
    good = np.arange(4) / 100.0
    imu = _imu(t)
    imu = ImuData(imu.source, t, imu.gyr, imu.acc, None, None, imu.names)
    with pytest.raises(ValueError, match=message):
        align(imu, _imu(good))


def test_rate_must_agree_and_time_columns_must_be_on_both():
    t = np.arange(100) / 100.0
    with pytest.raises(ValueError, match="--rate 50 Hz contradicts the time column"):
        align(_imu(t), _imu(t), rate=50.0)
    with pytest.raises(ValueError, match="has a time column but"):
        align(_imu(t), _imu(None, 100))
    assert align(_imu(t), _imu(None, 100), rate=100.0, use_time=False).n == 100
    with pytest.raises(ValueError, match="no time in common"):
        align(_imu(t), _imu(t + 5.0))


def test_interpolate_leaves_gaps_nan():
    t_src = np.array([0.0, 1.0, 2.0, 5.0, 6.0])
    v = t_src[:, None] * 2.0
    out = interpolate(np.array([0.5, 1.5, 3.0, 5.0, 5.5, 7.0]), t_src, v, max_interval=1.5)
    assert np.allclose(out[[0, 1, 3, 4], 0], [1.0, 3.0, 10.0, 11.0])
    assert np.isnan(out[[2, 5], 0]).all()


@pytest.mark.parametrize(
    ("t", "rate", "message"),
    [
        (np.arange(200) * 10.0, None, r"\(0.1 Hz\), implausible .* add --time-unit ms"),
        (np.arange(200) * 1e7, None, "add --time-unit ns"),
        (np.arange(200) * 10.0, 100.0, "--rate 100 Hz contradicts .* fits it in ms"),
        (np.arange(200) / 40000.0, None, r"\(40000 Hz\).*check the time column, or give --no-time"),
    ],
)
def test_an_implausible_time_unit_stops_with_the_flag(t, rate, message):
    with pytest.raises(ValueError, match=message):
        align(_imu(t), _imu(t, seed=1), rate=rate)
    assert align(_imu(t), _imu(t, seed=1), check_units=False).n == 200  # --no-unit-check


def test_an_implausible_rate_without_time_columns_stops():
    with pytest.raises(ValueError, match=r"--rate: 0\.1 Hz is implausible for an IMU"):
        align(_imu(None, 100), _imu(None, 100), rate=0.1)
    with pytest.raises(ValueError, match=r"the rate stated in s\.csv: 1e\+06 Hz is implausible"):
        align(_imu(None, 100, rate=1e6), _imu(None, 100, rate=1e6))
    assert align(_imu(None, 100), _imu(None, 100), rate=0.1, check_units=False).rate == 0.1
