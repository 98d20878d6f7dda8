"""Pairing two sensors' streams by timestamps, and resampling an irregular stream (no LSL)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from magfree.io.lsl import resample
from magfree.io.lslpair import Pairer


def _pair(pairer, s1, s2, lost2=False):
    out = []
    for k in range(max(len(s1), len(s2))):  # interleaved, as they arrive
        if k < len(s1):
            pairer.buf1.append(s1[k])
        if k < len(s2):
            pairer.buf2.append(s2[k])
        out += list(pairer.ready(lost2))
    return out + list(pairer.ready(True))


def test_same_rate_nearest_within_half_an_interval():
    notes = []
    p = Pairer(100.0, 100.0, ("a", "b"), notes.append)
    s1 = [(k * 0.01, [float(k)] * 6) for k in range(100)]
    s2 = [(k * 0.01 + 0.004, [-float(k)] * 6) for k in range(100) if not 40 <= k < 45]
    out = _pair(p, s1, s2)
    assert [t for t, _ in out] == [t for t, _ in s1]  # sensor 1 is the time base
    for k, (_, x) in enumerate(out):
        if 40 <= k < 45:
            assert all(math.isnan(v) for v in x[6:])  # sensor 2 missing: a dropout there
        else:
            assert x[:6] == [k] * 6 and x[6:] == [-k] * 6
    assert p.missing2 == 5 and p.unpaired2 == 0
    assert any("+4 ms" in n for n in notes)


def test_a_sample_waits_for_sensor_2_unless_it_is_lost():
    p = Pairer(50.0, 50.0, ("a", "b"), lambda s: None)
    p.buf1.append((0.0, [1.0] * 6))
    assert list(p.ready(False)) == []  # waits
    ((t, x),) = list(p.ready(True))
    assert t == 0.0 and math.isnan(x[6])


def test_different_rates_interpolate_sensor_2_at_sensor_1s_times():
    notes = []
    p = Pairer(50.0, 120.0, ("a", "b"), notes.append)
    s1 = [(0.02 * k, [0.0] * 6) for k in range(50)]
    s2 = [(k / 120.0 + 0.001, [3.0 * (k / 120.0 + 0.001)] * 6) for k in range(125)]
    out = _pair(p, s1, s2)
    assert "linearly interpolated" in notes[0]
    t = np.array([t for t, _ in out])
    x2 = np.array([x[6] for _, x in out])
    ok = t >= s2[0][0]
    assert np.allclose(x2[ok], 3.0 * t[ok])  # a linear signal: exact
    assert np.isnan(x2[~ok]).all()  # before sensor 2's first sample


def test_clocks_that_never_meet_are_refused():
    p = Pairer(100.0, 100.0, ("a", "b"), lambda s: None)
    s1 = [(k * 0.01, [0.0] * 6) for k in range(200)]
    s2 = [(k * 0.01 + 0.3, [0.0] * 6) for k in range(200)]  # 300 ms apart
    with pytest.raises(ValueError, match="do not meet"):
        _pair(p, s1, s2)


def test_resample_an_irregular_stream_onto_a_grid():
    rng = np.random.default_rng(1)
    t = np.cumsum(rng.uniform(0.005, 0.015, 300))
    t = np.delete(t, range(100, 110))  # a gap of about 0.1 s
    samples = [(float(ti), [2.0 * ti, 1.0]) for ti in t]
    out = list(resample(iter(samples), 100.0))
    tg = np.array([s[0] for s in out])
    assert np.allclose(np.diff(tg)[np.diff(tg) < 0.015], 0.01)  # a regular grid ...
    assert np.diff(tg).max() > 0.05  # ... with the gap left out (a dropout downstream)
    assert np.allclose([s[1][0] for s in out], 2.0 * tg)  # linear interpolation
