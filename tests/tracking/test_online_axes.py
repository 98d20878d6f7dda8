"""The online axis estimate's takeover (magfree.tracking.online_axes): provisional axes before
convergence, flagged in the rating and the notes."""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np
import pytest

import magfree
from magfree.settings import Settings
from magfree.sim.simulate import simulate_hinge
from magfree.stages.axes import HingeAxisEstimator
from magfree.stages.heading import rating_from_variance

# provisional axes are opt-in (AxisSettings.provisional_std_deg, default 0)
OPT_IN = replace(Settings(), axes=replace(Settings().axes, provisional_std_deg=6.0))


def _estimate(seed: int = 2, seconds: float = 30.0):
    rec = simulate_hinge(duration=30.0, rate=100.0, seed=seed)
    est = HingeAxisEstimator(rec.rate, OPT_IN.axes)
    n = int(seconds * rec.rate)
    est.update_batch(rec.gyr1[:n], rec.acc1[:n], rec.gyr2[:n], rec.acc2[:n])
    return est, est.estimate()


def _turned(ax, axis1_deg: float = 0.0, flip2: bool = False):
    """``ax`` with axis1 turned by ``axis1_deg`` about a perpendicular, axis2 maybe flipped."""
    j1 = ax.axis1
    perp = np.cross(j1, [0.0, 0.0, 1.0] if abs(j1[2]) < 0.9 else [1.0, 0.0, 0.0])
    perp /= np.linalg.norm(perp)
    a = math.radians(axis1_deg)
    turned = math.cos(a) * j1 + math.sin(a) * perp
    return replace(ax, axis1=turned, axis2=-ax.axis2 if flip2 else ax.axis2)


def test_provisional_needs_an_imprecise_only_estimate_agreeing_with_the_one_before():
    est, ax = _estimate()
    s = est.settings
    imprecise = replace(ax, identifiable=False, imprecise_only=True, axis_std_deg=np.array([4, 3]))
    assert est.is_provisional(imprecise, imprecise)
    assert est.is_provisional(imprecise, _turned(imprecise, 0.8 * s.provisional_agreement_deg))
    assert not est.is_provisional(imprecise, None)  # no estimate before it
    assert not est.is_provisional(imprecise, _turned(imprecise, 1.2 * s.provisional_agreement_deg))
    assert not est.is_provisional(imprecise, _turned(imprecise, flip2=True))  # other pairing
    # the pair flipped together is the same hinge
    both = replace(imprecise, axis1=-imprecise.axis1, axis2=-imprecise.axis2)
    assert est.is_provisional(imprecise, both)
    wide = replace(imprecise, axis_std_deg=np.array([s.provisional_std_deg + 0.5, 1.0]))
    assert not est.is_provisional(wide, imprecise) and not est.is_provisional(imprecise, wide)
    other = replace(imprecise, imprecise_only=False)  # another reason against it too
    assert not est.is_provisional(other, imprecise) and not est.is_provisional(imprecise, other)
    short = replace(imprecise, samples_used=est.converge_samples - 1)
    assert not est.is_provisional(short, imprecise)
    assert est.is_converged(ax) and not est.is_provisional(ax, ax)  # converged: not provisional


def test_tracker_uses_provisional_axes_and_flags_them_in_the_rating():
    # measured: seed 2 converges at 20.0 s; two agreeing imprecise estimates from 8.0 s
    rec = simulate_hinge(duration=30.0, rate=100.0, seed=2)
    tr = magfree.HingeTracker(rec.rate, settings=OPT_IN)
    n = int(12 * rec.rate)
    out = tr.update_batch(rec.gyr1[:n], rec.acc1[:n], rec.gyr2[:n], rec.acc2[:n])
    assert tr.axes_provisional and not tr.axes_converged
    assert tr.axes.imprecise_only and not tr.axes.identifiable
    since = tr.axes_provisional_since
    assert since is not None and 4.0 <= since < 12.0
    first = int(np.argmax(np.isfinite(out[:, 0])))
    assert 0 <= first - round(since * rec.rate) < 5  # from the next heading window on
    assert "provisional axes in use from" in tr.axes_status()
    # the rating is the heading filter's, with the heading variance the axes in use cause added
    c = tr.last_chunk
    var = math.radians(tr.axes.heading_std_deg) ** 2
    params = tr.settings.heading_params(rec.rate)
    assert c.rating[-1] == pytest.approx(rating_from_variance(c.heading_variance[-1] + var, params))
    k = slice(first, n)
    assert np.all(c.rating[k] < rating_from_variance(c.heading_variance[k], params))
    out = tr.update_batch(rec.gyr1[n:], rec.acc1[n:], rec.gyr2[n:], rec.acc2[n:])
    assert tr.axes_converged and not tr.axes_provisional
    assert tr.axes_converged_at is not None and tr.axes_converged_at > since
    # converged: the rating is the filter's alone again
    c = tr.last_chunk
    k = slice(int(tr.axes_converged_at * rec.rate) - n + 1, None)
    np.testing.assert_array_equal(c.rating[k], rating_from_variance(c.heading_variance[k], params))


def test_provisional_axes_sample_by_sample_equal_the_batch():
    rec = simulate_hinge(duration=24.0, rate=100.0, seed=2)
    batch = magfree.HingeTracker(rec.rate, settings=OPT_IN)
    batch.update_batch(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2)
    single = magfree.HingeTracker(rec.rate, settings=OPT_IN)
    rating = []
    for k in range(len(rec.gyr1)):
        single.update(rec.gyr1[k], rec.acc1[k], rec.gyr2[k], rec.acc2[k])
        rating.append(single.rating)
    np.testing.assert_array_equal(np.isnan(rating), np.isnan(batch.last_chunk.rating))
    np.testing.assert_allclose(np.array(rating), batch.last_chunk.rating, rtol=1e-9, equal_nan=True)
    assert single.axes_provisional_since == batch.axes_provisional_since


def test_causal_track_names_the_provisional_span():
    rec = simulate_hinge(duration=30.0, rate=100.0, seed=2)
    with pytest.warns(magfree.MagfreeWarning) as said:
        r = magfree.track(
            rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, causal=True, settings=OPT_IN
        )
    text = [str(w.message) for w in said]
    note = next(t for t in text if "estimated online" in t)
    assert "on provisional axes" in note and "converged from " in note
    first = int(np.argmax(np.isfinite(r.quat_rel[:, 0])))
    assert f"output from {first / rec.rate:.1f} s" in note
    converged = float(note.split("converged from ")[1].split(" s")[0])
    assert first / rec.rate + 2.0 < converged < 25.0  # measured 20.1 s
    # the provisional span's low rating is not described as a phase without heading information
    assert not any("not observable" in t for t in text)


def test_provisional_axes_are_on_by_default_and_can_be_turned_off():
    rec = simulate_hinge(duration=30.0, rate=100.0, seed=2)
    assert Settings().axes.provisional_std_deg == 6.0
    off = replace(Settings(), axes=replace(Settings().axes, provisional_std_deg=0.0))
    first = {}
    for name, settings in (("default", Settings()), ("off", off)):
        tr = magfree.HingeTracker(rec.rate, settings=settings)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out = tr.update_batch(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2)
        first[name] = int(np.argmax(np.isfinite(out[:, 0])))
        converged = round(tr.axes_converged_at * rec.rate)
        if name == "off":  # from the first converged estimate
            assert first[name] >= converged
        else:  # from provisional axes (measured 8.1 s, converged at 20.1 s)
            assert first[name] < converged - 5 * rec.rate


def _line_deg(u, v) -> float:
    return math.degrees(math.acos(min(1.0, abs(float(u @ v)))))


@pytest.mark.parametrize("kind", ["rigid", "nonrigid"])
def test_diodem_seg2_seg3_online_axes_in_use_are_never_far_off(kind):
    # the joint with play: before an estimate needed a full chunk, the soft-tissue pair was
    # tracked from 4 s to 20 s with axes 11° off; now provisional axes from about 10 s, within
    # 3° of the offline axes, and converged ones later
    from magfree.io.diodem import read_diodem
    from magfree.stages.axes import estimate_hinge_axes

    from ..conftest import require_diodem

    imu = read_diodem(require_diodem() / f"imu_{kind}.csv")
    g1, a1 = imu.vector("seg2", "gyr"), imu.vector("seg2", "acc")
    g2, a2 = imu.vector("seg3", "gyr"), imu.vector("seg3", "acc")
    off = estimate_hinge_axes(g1, a1, g2, a2, imu.rate)
    assert off.identifiable
    tr = magfree.HingeTracker(imu.rate, settings=OPT_IN)
    step = round(imu.rate)
    worst, first, provisional = 0.0, None, False
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for k in range(0, int(40 * imu.rate), step):
            out = tr.update_batch(
                g1[k : k + step], a1[k : k + step], g2[k : k + step], a2[k : k + step]
            )
            if np.isfinite(out[:, 0]).any():
                first = k / imu.rate if first is None else first
                provisional |= tr.axes_provisional
                worst = max(worst, _line_deg(tr.axis1, off.axis1), _line_deg(tr.axis2, off.axis2))
    assert first is not None and first <= 12.0  # measured 10.2 s (provisional)
    assert provisional and tr.axes_converged
    assert worst < 3.0  # measured 1.5–2.5°


@pytest.mark.parametrize(("seed", "shift"), [(0, 0), (2, 0), (2, 375)])
def test_robot_like_pairs_that_are_not_a_hinge_give_no_output_by_default(seed, shift):
    # slow motion, axis near horizontal: the sensors of two recordings, or out of sync by 3 s,
    # fit a hinge to 5–12° (below the not-a-hinge limit) and are refused as imprecise; in their
    # first 10–26 s they fit well enough (axes 75–85° off) to pass the provisional criterion,
    # which is therefore off by default: no output
    from magfree.sim import simulate

    a = simulate_hinge(rate=125.0, duration=37.0, seed=seed, **simulate.ROBOT_MOTION)
    if shift:
        g1, a1, g2, a2 = a.gyr1[shift:], a.acc1[shift:], a.gyr2[:-shift], a.acc2[:-shift]
    else:
        b = simulate_hinge(rate=125.0, duration=37.0, seed=seed + 10, **simulate.ROBOT_MOTION)
        g1, a1, g2, a2 = a.gyr1, a.acc1, b.gyr2, b.acc2
    tr = magfree.HingeTracker(125.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = tr.update_batch(g1, a1, g2, a2)
    assert np.isnan(out).all()
    assert tr.axes_provisional_since is None and not tr.axes_converged
