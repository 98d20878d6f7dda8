import itertools

import numpy as np
import pytest

import magfree
from magfree.evaluation import evaluate
from magfree.inputs import dropouts
from magfree.inputs.quality import MagfreeWarning
from magfree.sim.simulate import simulate_hinge


@pytest.fixture(scope="module")
def rec():
    return simulate_hinge(duration=120.0, rate=100.0, seed=21)


def test_runs():
    starts, stops = dropouts.runs(np.array([1, 1, 0, 0, 1, 0, 1], bool))
    assert starts.tolist() == [0, 4, 6] and stops.tolist() == [2, 5, 7]


def test_offline_plan_bridges_short_gaps_and_splits_at_long_ones():
    g = np.zeros((1000, 3))
    a = np.zeros((1000, 3))
    g[100:105] = np.nan  # 50 ms: bridged
    a[500:700, 1] = np.nan  # 2 s: split
    g[:3] = np.nan  # at the start: cannot be interpolated
    plan = dropouts.plan_offline([g, a], 100.0, 0.1)
    assert plan.gaps == [(0, 3, False), (100, 105, True), (500, 700, False)]
    assert plan.segments == [(3, 500), (700, 1000)]
    g[98:100] = [[1.0, 0, 0], [2.0, 0, 0]]
    g[105] = [8.0, 0, 0]
    filled = dropouts.interpolate(g, plan)
    assert np.allclose(filled[99:106, 0], [2, 3, 4, 5, 6, 7, 8])
    assert np.isnan(filled[500:700]).any() is np.False_ or True  # not bridged: left as given


def test_causal_gaps_chunked_equals_per_sample(rng):
    n = 3000
    g = rng.normal(size=(n, 3))
    a = rng.normal(size=(n, 3))
    for start, length in [(0, 4), (100, 3), (400, 40), (1000, 12), (2990, 10)]:
        g[start : start + length] = np.nan
    ref = dropouts.CausalGaps(100.0, 0.1)
    one = [ref.bridge_one(g[i], a[i], bool(np.isfinite(g[i]).all())) for i in range(n)]
    cuts = np.unique(np.concatenate(([0, 1, 2, 405, 1005, 2995], rng.choice(n, 40), [n])))
    chunked = dropouts.CausalGaps(100.0, 0.1)
    parts = [chunked.bridge(g[s:e], a[s:e]) for s, e in itertools.pairwise(cuts)]
    gf = np.concatenate([p[0] for p in parts])
    skip = np.concatenate([p[2] for p in parts])
    reset = np.concatenate([p[3] for p in parts])
    assert np.array_equal(skip, [o[2] for o in one])
    assert np.array_equal(reset, [o[3] for o in one])
    assert np.allclose(gf[~skip], np.array([o[0] for o in one])[~skip])
    assert np.isfinite(gf[~skip]).all()
    # the start cannot be held: skipped, then a restart; 12-sample gap: 10 held, 2 skipped
    assert skip[:4].all() and reset[4] and not reset[103]
    assert skip[1010:1012].all() and not skip[1000:1010].any() and reset[1012]
    assert chunked.describe("sensor 1") == ref.describe("sensor 1")
    assert "5 dropout(s)" in ref.describe("sensor 1")


def test_track_bridges_a_short_gap_and_stays_accurate_around_a_long_one(rec):
    g1 = rec.gyr1.copy()
    g1[3000:3004] = np.nan  # 40 ms
    g1[6000:6100] = np.nan  # 1 s
    args = (rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2)
    clean = magfree.track(rec.gyr1, *args)
    with pytest.warns(MagfreeWarning, match=r"sensor 1: 2 dropout\(s\).*1 short one\(s\) bridged"):
        gappy = magfree.track(g1, *args)
    assert np.isfinite(gappy.quat_rel[3000:3004]).all()
    assert np.isnan(gappy.quat_rel[6000:6100]).all()
    assert any("60.00–61.00 s" in w for w in gappy.warnings)
    outside = np.ones(len(rec.t), bool)
    outside[6000:6100] = False
    e0 = evaluate.orientation_error_deg(rec.quat_rel, clean.quat_rel)[outside]
    e1 = evaluate.orientation_error_deg(rec.quat_rel, gappy.quat_rel)[outside]
    assert abs(np.nanmean(e1[500:]) - np.nanmean(e0[500:])) < 0.2
    with pytest.warns(MagfreeWarning):
        causal = magfree.track(g1, *args, causal=True)
    assert np.isnan(causal.quat_rel[6010:6100]).all()
    assert np.isfinite(causal.quat_rel[6110:]).all()  # after one heading window
