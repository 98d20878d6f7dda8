"""One sign for the relative orientation across samples, chunks and dropouts
(``magfree.tracking.continuity``): the outputs are compared with their signs, not up to sign."""

import itertools

import numpy as np
import pytest

import magfree
from magfree import quat
from magfree.sim.simulate import simulate_hinge
from magfree.tracking.continuity import SignContinuity

from ..conftest import random_quats


def _finite_steps(q):
    """Dot products of consecutive finite rows of ``q`` ``(N, 4)``, across NaN rows."""
    f = q[np.isfinite(q[:, 0])]
    return np.sum(f[1:] * f[:-1], axis=1)


def test_one_and_chunk_continue_the_last_output_across_calls_and_gaps(rng):
    # a sign-scrambled smooth path with NaN runs: both forms give the same signs, the first
    # output has w ≥ 0 and each later one continues the last finite one
    step = quat.from_rotvec(rng.normal(scale=0.05, size=(400, 3)))
    path = np.empty((400, 4))
    path[0] = -np.abs(random_quats(rng, 1)[0])  # w < 0: the first output is flipped
    for k in range(1, 400):
        path[k] = quat.multiply(path[k - 1], step[k])
    scrambled = path * rng.choice([-1.0, 1.0], size=(400, 1))
    scrambled[:3] = np.nan  # no estimate yet
    scrambled[150:170] = np.nan  # a dropout
    one = SignContinuity()
    by_one = np.array(
        [one.one(tuple(q)) if np.isfinite(q[0]) else (np.nan,) * 4 for q in scrambled]
    )
    chunks = SignContinuity()
    edges = (0, 1, 2, 5, 150, 160, 171, 399, 400)
    by_chunk = np.concatenate(
        [chunks.chunk(scrambled[a:b].copy()) for a, b in itertools.pairwise(edges)]
    )
    assert np.array_equal(by_one, by_chunk, equal_nan=True)
    assert by_chunk[3, 0] >= 0
    assert (_finite_steps(by_chunk) > 0).all()
    # and each output is the input's rotation
    f = np.isfinite(scrambled[:, 0])
    assert np.allclose(np.abs(np.sum(by_chunk[f] * scrambled[f], axis=1)), 1.0)


@pytest.fixture(scope="module")
def gapped():
    """30 s at 100 Hz with a 1 s dropout of both sensors at 10 s (longer than any bridge)."""
    rec = simulate_hinge(duration=30.0, rate=100.0, seed=3)
    arrays = [a.copy() for a in (rec.gyr1, rec.acc1, rec.gyr2, rec.acc2)]
    for a in arrays:
        a[1000:1100] = np.nan
    return rec, arrays


@pytest.mark.filterwarnings("ignore::magfree.MagfreeWarning")  # the dropout's warning
def test_the_tracker_paths_give_one_sign(gapped):
    rec, (g1, a1, g2, a2) = gapped
    causal = magfree.track(g1, a1, g2, a2, rec.rate, rec.axis1, rec.axis2, causal=True)
    q = causal.quat_rel
    assert np.isnan(q[1050, 0]) and np.isfinite(q[-1, 0])
    first = int(np.argmax(np.isfinite(q[:, 0])))
    assert q[first, 0] >= 0
    assert (_finite_steps(q) > 0).all()  # across the gap too
    per_sample = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2)
    one = np.array([per_sample.update(g1[k], a1[k], g2[k], a2[k]) for k in range(len(g1))])
    chunked = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2)
    edges = (0, 1, 7, 999, 1001, 1100, 1234, 2999, 3000)
    parts = [
        chunked.update_batch(g1[a:b], a1[a:b], g2[a:b], a2[a:b])
        for a, b in itertools.pairwise(edges)
    ]
    # the same signs, not the same up to sign
    assert np.nanmax(np.abs(one - q)) <= 1e-9
    assert np.nanmax(np.abs(np.concatenate(parts) - q)) <= 1e-9
    offline = magfree.track(g1, a1, g2, a2, rec.rate, rec.axis1, rec.axis2).quat_rel
    assert offline[int(np.argmax(np.isfinite(offline[:, 0]))), 0] >= 0
    assert (_finite_steps(offline) > 0).all()


@pytest.mark.filterwarnings("ignore::magfree.MagfreeWarning")  # the dropouts' warning
def test_offline_continues_the_last_output_across_many_gaps():
    # eleven 1-s dropouts of both sensors (each filter starts anew after each): offline, every
    # run of finite rows continues the last finite row before it, as the trackers' rule does,
    # so offline and causal outputs share their sign wherever both are finite (the earlier
    # offline rule kept the flip parity across NaN runs: 6-7 of the 11 gaps flipped here)
    rec = simulate_hinge(duration=60.0, rate=100.0, seed=1)
    arrays = [a.copy() for a in (rec.gyr1, rec.acc1, rec.gyr2, rec.acc2)]
    for start in range(500, 6000, 500):
        for a in arrays:
            a[start : start + 100] = np.nan
    offline = magfree.track(*arrays, rec.rate, rec.axis1, rec.axis2).quat_rel
    causal = magfree.track(*arrays, rec.rate, rec.axis1, rec.axis2, causal=True).quat_rel
    assert (_finite_steps(offline) > 0).all()
    both = np.isfinite(offline[:, 0]) & np.isfinite(causal[:, 0])
    assert both.sum() > 4000
    assert (np.sum(offline[both] * causal[both], axis=1) > 0).all()
