import itertools
import tracemalloc
from dataclasses import replace

import numpy as np
import pytest

import magfree
from magfree.evaluation import evaluate
from magfree.settings import Settings
from magfree.sim.simulate import simulate_hinge
from magfree.stages._steps import Stepwise
from magfree.stages.axes import HingeAxisEstimator


@pytest.fixture(scope="module")
def rec():
    return simulate_hinge(duration=40.0, rate=100.0, seed=8)


def _same_up_to_sign(a, b):
    sign = np.sign(np.sum(a * b, axis=1))[:, None]
    return np.nanmax(np.abs(a * sign - b))


SETTINGS = [magfree.Settings(), magfree.Settings(estimation_rate=7.0, gauss_newton_steps=2)]


def _track_causal(rec, settings):
    args = (rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2)
    return magfree.track(*args, causal=True, settings=settings)


@pytest.mark.parametrize("settings", SETTINGS)
def test_update_gives_the_numbers_of_track_causal(rec, settings):
    r = _track_causal(rec, settings)
    tr = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2, settings)
    q, angle, delta, rating = [], [], [], []
    for k in range(len(rec.t)):
        q.append(tr.update(rec.gyr1[k], rec.acc1[k], rec.gyr2[k], rec.acc2[k]))
        angle.append(tr.joint_angle)
        delta.append(tr.heading_offset)
        rating.append(tr.rating)
    assert _same_up_to_sign(np.array(q), r.quat_rel) <= 1e-9
    # no estimate before the first heading window has ended: NaN in both
    first = r.quat_rel[: settings.heading_params(rec.rate).block + 1]
    assert np.isnan(first[0]).all() and np.isfinite(first[-1]).all()
    assert np.array_equal(np.isnan(np.array(angle)), np.isnan(r.joint_angle))
    assert np.nanmax(np.abs(np.array(angle) - r.joint_angle)) <= 1e-9
    assert np.nanmax(np.abs(np.angle(np.exp(1j * (np.array(delta) - r.heading_offset))))) <= 1e-9
    assert np.max(np.abs(np.array(rating) - r.rating)) <= 1e-9
    assert tr.n == len(rec.t)


@pytest.mark.parametrize("settings", SETTINGS)
def test_update_batch_in_any_chunks_gives_the_same_numbers(rec, settings, rng):
    r = _track_causal(rec, settings)
    tr = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2, settings)
    cuts = np.unique(np.concatenate(([0, 1, 2, 3], rng.choice(len(rec.t), 30), [len(rec.t)])))
    parts = [
        tr.update_batch(rec.gyr1[a:b], rec.acc1[a:b], rec.gyr2[a:b], rec.acc2[a:b])
        for a, b in itertools.pairwise(cuts)
    ]
    assert _same_up_to_sign(np.concatenate(parts), r.quat_rel) <= 1e-9
    # mixing both entry points keeps one state machine
    tr2 = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2, settings)
    tr2.update_batch(rec.gyr1[:777], rec.acc1[:777], rec.gyr2[:777], rec.acc2[:777])
    for k in range(777, 800):
        tr2.update(rec.gyr1[k], rec.acc1[k], rec.gyr2[k], rec.acc2[k])
    assert _same_up_to_sign(tr2.quat_rel[None], r.quat_rel[799][None]) <= 1e-9


def test_converges_from_an_unknown_start_and_is_accurate(rec):
    tr = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2)
    q = tr.update_batch(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2)
    err = evaluate.orientation_error_deg(rec.quat_rel, q)
    assert np.mean(err[500:]) < 1.0
    assert tr.last_chunk.rating[0] < 0.01 and tr.last_chunk.rating[-1] > 0.4


def test_dropouts_bridge_then_nan_then_restart(rec):
    g1 = rec.gyr1.copy()
    g1[1000:1100] = np.nan  # 1 s dropout in sensor 1
    g2 = rec.gyr2.copy()
    g2[2000:2005] = np.nan  # 50 ms dropout in sensor 2: bridged
    tr = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2)
    q = tr.update_batch(g1, rec.acc1, g2, rec.acc2)
    k = round(tr.settings.max_bridge_gap * rec.rate)
    assert np.isfinite(q[10 : 1000 + k]).all()  # the first max_bridge_gap s are held
    assert np.isnan(q[1000 + k : 1100]).all()  # then no output
    assert np.isnan(q[1100]).all()  # the restarted heading has no window yet
    assert np.isfinite(q[1100 + tr.settings.heading_params(rec.rate).block :]).all()
    assert np.isfinite(tr.last_chunk.heading_offset[10:1100]).all()  # held through the gap
    err = evaluate.orientation_error_deg(rec.quat_rel, q)
    assert np.nanmean(err[1200:]) < 1.5  # converged again after the restart
    assert np.nanmean(err[1995:2020]) < 2.0
    notes = tr.dropout_notes()
    assert "sensor 1: 1 dropout(s)" in notes[0] and "too long to bridge (10.00–11.00 s)" in notes[0]
    assert "sensor 2: 1 dropout(s)" in notes[1] and "1 short one(s) bridged" in notes[1]
    # sample by sample, and in chunks cut inside the gaps: the same numbers
    tr1 = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2)
    q1 = np.array([tr1.update(g1[i], rec.acc1[i], g2[i], rec.acc2[i]) for i in range(2100)])
    assert _same_up_to_sign(q1, q[:2100]) <= 1e-9
    assert np.array_equal(np.isnan(q1), np.isnan(q[:2100]))
    tr2 = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2)
    cuts = [0, 1003, 1050, 1099, 1100, 1101, 2002, 2100]
    q2 = np.concatenate(
        [
            tr2.update_batch(g1[a:b], rec.acc1[a:b], g2[a:b], rec.acc2[a:b])
            for a, b in itertools.pairwise(cuts)
        ]
    )
    assert _same_up_to_sign(q2, q[:2100]) <= 1e-9
    assert tr2.dropout_notes() == [tr1.dropout_notes()[0], tr1.dropout_notes()[1]]


def test_infinite_values_are_refused():
    tr = magfree.HingeTracker(100.0)
    with pytest.raises(ValueError, match="gyr2: infinite"):
        tr.update([0, 0, 0], [0, 0, 9.8], [np.inf, 0, 0], [0, 0, 9.8])


def test_memory_does_not_grow_with_the_samples(rec):
    # per sample, Gauss-Newton windows (the path that holds a window's orientations): what the
    # tracker holds stays one window, so 20 s more of samples allocate (almost) nothing more;
    # a buffer that kept every sample would hold about 250 bytes per sample (500 kB here).
    # Without the axis refinement, whose estimator holds up to AxisSettings.max_chunks chunks
    # (bounded; tested with the estimator)
    tr = magfree.HingeTracker(
        rec.rate, rec.axis1, rec.axis2, magfree.Settings(gauss_newton_steps=1, axes_refine=False)
    )
    held = {}
    tracemalloc.start()
    try:
        for k in range(len(rec.t)):
            tr.update(rec.gyr1[k], rec.acc1[k], rec.gyr2[k], rec.acc2[k])
            if k in (1999, len(rec.t) - 1):
                held[k] = tracemalloc.get_traced_memory()[0]
    finally:
        tracemalloc.stop()
    assert held[len(rec.t) - 1] - held[1999] < 20_000  # bytes, over 2000 samples
    assert np.isfinite(tr.quat_rel).all()


def test_reference_pose_sets_zero_angle(rec):
    tr = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2, reference_quat_rel=rec.quat_rel[0])
    tr.update_batch(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2)
    true = magfree.stages.joint.joint_angle(rec.quat_rel, tr.axis1, tr.axis2, rec.quat_rel[0])
    d = np.degrees(np.angle(np.exp(1j * (tr.last_chunk.joint_angle - true))))
    assert np.mean(np.abs(d[500:])) < 1.5


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda tr: tr.update([0, 0], [0, 0, 9.8], [0, 0, 0], [0, 0, 9.8]), "gyr1: one sample"),
        (
            lambda tr: tr.update_batch(
                np.zeros((5, 3)), np.zeros((4, 3)), np.zeros((5, 3)), np.zeros((5, 3))
            ),
            "unequal numbers of samples",
        ),
        (
            lambda tr: tr.update_batch(
                np.zeros((5, 2)), np.zeros((5, 3)), np.zeros((5, 3)), np.zeros((5, 3))
            ),
            r"gyr1: must have shape \(N, 3\)",
        ),
    ],
)
def test_bad_input(call, message):
    with pytest.raises(ValueError, match=message):
        call(magfree.HingeTracker(100.0))
    with pytest.raises(ValueError, match="rate: must be positive"):
        magfree.HingeTracker(-1.0)


def _takeovers(sim, settings, n):
    """Outputs of ``update`` over ``n`` samples and the sample counts at which the tracker's
    axis estimate changed."""
    samples = [tuple(x[k] for x in (sim.gyr1, sim.acc1, sim.gyr2, sim.acc2)) for k in range(n)]
    tr = magfree.HingeTracker(sim.rate, settings=settings)
    out, axes_after = [], []
    for s in samples:
        out.append(tr.update(*s))
        axes_after.append(tr.axes)
    changes = [k + 1 for k in range(1, len(axes_after)) if axes_after[k] is not axes_after[k - 1]]
    return samples, np.array(out), changes


def test_online_axis_estimate_early_is_taken_over_soon():
    # a small store: a sample does several steps (together the work of one pass over a full
    # store), so the first estimates (30-120 steps) are taken over within 0.3 s of the refresh
    # instant, not up to 2 s later
    sim = simulate_hinge(duration=40.0, rate=50.0, seed=11)
    _, _, changes = _takeovers(sim, Settings(), 1000)
    refresh = round(Settings().axis_refresh * sim.rate)
    assert len(changes) >= 3
    assert all(c % refresh <= 15 for c in changes)


def test_online_status_names_the_data_missing_to_converge():
    rec = simulate_hinge(duration=8.0, rate=100.0, seed=5)
    tr = magfree.HingeTracker(rec.rate)
    n = 450  # the estimate of the 4-s refresh rests on 3 s (1 s settling skipped)
    tr.update_batch(rec.gyr1[:n], rec.acc1[:n], rec.gyr2[:n], rec.acc2[:n])
    assert tr.axes is not None and tr.axes.identifiable and not tr.axes_converged
    assert tr.axes_status() == "after 4.5 s: 3.0 s of valid motion used, 4 s needed to converge"
    tr.update_batch(rec.gyr1[n:], rec.acc1[n:], rec.gyr2[n:], rec.acc2[n:])
    assert tr.axes_converged


def test_online_axis_estimate_is_spread_over_samples():
    sim = simulate_hinge(duration=40.0, rate=50.0, seed=11)
    # a store of 3 chunks, full after 12 s: then one step per sample
    settings = replace(Settings(), axes=replace(Settings().axes, max_chunks=3))
    samples, out, changes = _takeovers(sim, settings, 1400)
    refresh = round(settings.axis_refresh * sim.rate)
    # each new estimate is taken over some samples after the refresh instant that started it,
    # not at it: its passes over the data ran a few per sample in between
    assert len(changes) >= 3
    assert all(0 < c % refresh < refresh // 2 for c in changes)
    # output from the first heading window after the converged estimate is taken over
    start = int(np.argmax(np.isfinite(out[:, 0])))
    take = max(c for c in changes if c <= start)
    assert start - take < 5
    # a batch that begins while that estimate is in progress takes it over at the same sample
    mixed = magfree.HingeTracker(sim.rate, settings=settings)
    for s in samples[: take - 3]:
        mixed.update(*s)
    got = mixed.update_batch(*(np.array(x) for x in zip(*samples[take - 3 :], strict=True)))
    expected = out[take - 3 :]
    assert np.array_equal(np.isnan(got), np.isnan(expected))
    assert _same_up_to_sign(got, expected) <= 1e-9


def test_refreshes_of_converged_axes_back_off_to_the_longest_interval():
    sim = simulate_hinge(duration=80.0, rate=50.0, seed=11)
    settings = magfree.Settings(axis_refresh=2.0, axis_refresh_max=8.0)
    tr = magfree.HingeTracker(sim.rate, settings=settings)
    takeovers, last = [], None
    for k in range(len(sim.t)):
        tr.update(*(x[k] for x in (sim.gyr1, sim.acc1, sim.gyr2, sim.acc2)))
        if tr.axes is not last:
            takeovers.append(k + 1)
            last = tr.axes
    # s between takeovers: the refresh intervals (an instant without a new chunk of motion
    # starts no estimate; each takeover comes a few steps after its instant)
    gaps = np.diff(takeovers) / sim.rate
    assert tr.axes_converged
    assert gaps[0] < 6.0
    assert np.all(np.abs(gaps[-3:] - 8.0) < 1.0)
    with pytest.raises(ValueError, match="axis_refresh_max: must be at least axis_refresh"):
        magfree.Settings(axis_refresh=5.0, axis_refresh_max=2.0)


def test_a_failing_axis_estimate_is_dropped_and_the_next_refresh_starts_another(
    monkeypatch,
):
    sim = simulate_hinge(duration=30.0, rate=50.0, seed=11)
    samples = [tuple(x[k] for x in (sim.gyr1, sim.acc1, sim.gyr2, sim.acc2)) for k in range(750)]
    tr = magfree.HingeTracker(sim.rate)
    real = HingeAxisEstimator.estimate_steps
    calls = []

    def failing_once(self):
        calls.append(tr.n)
        if len(calls) > 1:
            return real(self)

        class Failing(Stepwise):
            def start(self):
                return self.pause(self.fail)

            def fail(self):
                raise RuntimeError("step failed")

        return Failing()

    monkeypatch.setattr(HingeAxisEstimator, "estimate_steps", failing_once)
    failed = 0
    for s in samples:
        try:
            tr.update(*s)
        except RuntimeError:
            failed += 1
    assert failed == 1  # the update that ran the failing step, and no other
    assert len(calls) >= 2 and tr.axes is not None  # a later refresh estimated the axes


@pytest.mark.parametrize("given_axes", [True, False])
def test_small_chunks_give_every_output_of_one_large_chunk(given_axes):
    # update_batch loops over update() below a few samples: every field must still agree
    sim = simulate_hinge(duration=60.0, rate=50.0, seed=11)
    g1, g2 = sim.gyr1.copy(), sim.gyr2.copy()
    g1[300:303] = np.nan  # bridged, sensor 1 only
    g2[2000:2060] = np.nan  # too long to bridge, sensor 2 only
    axes = (sim.axis1, sim.axis2) if given_axes else ()
    whole = magfree.HingeTracker(sim.rate, *axes)
    whole.update_batch(g1, sim.acc1, g2, sim.acc2)
    ref = whole.last_chunk
    small = magfree.HingeTracker(sim.rate, *axes)
    chunks, a = [], 0
    rng = np.random.default_rng(3)
    while a < len(sim.t):
        b = min(len(sim.t), a + int(rng.integers(1, 16)))
        small.update_batch(g1[a:b], sim.acc1[a:b], g2[a:b], sim.acc2[a:b])
        chunks.append(small.last_chunk)
        a = b
    for name in ("joint_angle", "residual", "heading_variance", "rating", "observability"):
        got = np.concatenate([getattr(c, name) for c in chunks])
        want = getattr(ref, name)
        assert np.array_equal(np.isnan(got), np.isnan(want)), name
        ok = np.isfinite(want)
        assert ok.any() and np.max(np.abs(got[ok] - want[ok])) <= 1e-9, name
    delta = np.concatenate([c.heading_offset for c in chunks])
    assert np.array_equal(np.isnan(delta), np.isnan(ref.heading_offset))
    assert np.nanmax(np.abs(np.angle(np.exp(1j * (delta - ref.heading_offset))))) <= 1e-9
    assert np.array_equal(np.concatenate([c.rest for c in chunks]), ref.rest)
    for name in ("quat_rel", "quat1", "quat2"):
        got = np.concatenate([getattr(c, name) for c in chunks])
        want = getattr(ref, name)
        assert np.array_equal(np.isnan(got), np.isnan(want)), name
        assert _same_up_to_sign(got, want) <= 1e-9, name
    assert np.isfinite(ref.quat_rel[-1]).all()  # online axes: converged within the recording
