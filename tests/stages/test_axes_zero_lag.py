"""The zero-lag hinge check of provisional online axes (stages.axes_zero_lag)."""

from __future__ import annotations

import numpy as np
import pytest

from magfree.sim.simulate import ROBOT_MOTION, simulate_hinge
from magfree.stages.axes import HingeAxisEstimator
from magfree.stages.axes_zero_lag import OTHER_LAG_S, ZERO_LAG_MAX, zero_lag_fit


def _fit(g1, a1, g2, a2, rate, axis1, axis2, seconds=12.0):
    """The check on the first ``seconds`` in an estimator's buffer, with the given axes."""
    n = round(seconds * rate)
    est = HingeAxisEstimator(rate)
    est.update_batch(g1[:n], a1[:n], g2[:n], a2[:n])
    return zero_lag_fit(est.kept_chunks(), axis1, axis2, est.decimated_rate)


def _robot(seed: int):
    return simulate_hinge(rate=125.0, duration=37.0, seed=seed, **ROBOT_MOTION)


@pytest.mark.parametrize(("kind", "seed"), [("robot", 1), ("robot", 2), ("human", 0), ("human", 2)])
def test_a_hinge_fits_at_zero_lag_and_clearly_not_elsewhere(kind, seed):
    if kind == "robot":
        rec = _robot(seed)
    else:
        rec = simulate_hinge(duration=20.0, rate=100.0, seed=seed)
    fit = _fit(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2)
    assert fit is not None and fit.hinge, fit
    assert fit.mismatch_zero < 0.1  # measured 0.001–0.06
    assert fit.mismatch_other > 2.0 * fit.mismatch_zero  # measured 2.4–100


def test_a_hinge_whose_scalars_hardly_vary_gets_no_pass():
    # robot-like seed 0: segment 1 barely turns in the first seconds, the scalars are mostly
    # noise (D(0) 0.09–0.13, other lags 0.11–0.16): no evidence for zero lag, no provisional
    # output (lost output, never a wrong one)
    rec = _robot(0)
    fit = _fit(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2)
    assert fit is not None and not fit.hinge
    assert fit.mismatch_zero < ZERO_LAG_MAX and "do not single out zero lag" in fit.describe()


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_files_out_of_sync_fail_it_whatever_the_lag(seed):
    rec = _robot(seed)
    for shift in (0.2, 0.5, 2.0, 5.0):
        k = round(shift * rec.rate)
        g1, a1, g2, a2 = rec.gyr1[k:], rec.acc1[k:], rec.gyr2[:-k], rec.acc2[:-k]
        # even with the true axes: zero lag is not where the hinge fits
        fit = _fit(g1, a1, g2, a2, rec.rate, rec.axis1, rec.axis2)
        assert fit is not None and not fit.hinge, (shift, fit)
        if 0.5 <= shift <= 2.0:  # within the lags searched on 12 s (a third of it): found
            assert fit.lag.out_of_sync(fit.rate)
            assert abs(fit.lag.lag_s - shift) < 0.2  # measured within 0.15 s
            assert "s apart" in fit.describe()


def test_the_sensors_of_two_recordings_fail_it():
    a, b = _robot(0), _robot(10)
    fit = _fit(a.gyr1, a.acc1, b.gyr2, b.acc2, 125.0, a.axis1, b.axis2)
    assert fit is not None and not fit.hinge
    assert "do not single out zero lag" in fit.describe() or "s apart" in fit.describe()


def test_too_short_a_buffer_gives_no_verdict():
    rec = _robot(0)
    assert _fit(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, 125.0, rec.axis1, rec.axis2, 2.0) is None
    est = HingeAxisEstimator(125.0)
    assert zero_lag_fit(est.kept_chunks(), rec.axis1, rec.axis2, est.decimated_rate) is None


def test_other_lags_start_at_the_smoothing_width():
    from magfree.inputs import pairing

    assert OTHER_LAG_S == pairing.LAG_SMOOTH
    rec = _robot(1)
    fit = _fit(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, 125.0, rec.axis1, rec.axis2)
    est = HingeAxisEstimator(125.0)
    est.update_batch(rec.gyr1[:1500], rec.acc1[:1500], rec.gyr2[:1500], rec.acc2[:1500])
    data = np.concatenate([c.data for c in est.kept_chunks()])
    rate = est.decimated_rate
    d, r = pairing.lag_curve(data[:, 8:11], data[:, 14:17], rec.axis1, rec.axis2, rate)
    k = len(d) // 2
    assert fit.mismatch_zero == pytest.approx(d[k])
    lags = np.abs(np.arange(-k, k + 1)) / r
    assert fit.mismatch_other == pytest.approx(d[lags >= 0.5].min())


@pytest.mark.parametrize("seed", [5, 10])
def test_files_half_a_second_out_of_sync_are_refused_offline_and_online(seed):
    # slow robot-like motion: 0.5 s out of sync, the axes still come out within about 1° and
    # used to converge online (at 22 / 32 s) and, seed 10, to be tracked offline
    import warnings

    import magfree

    rec = _robot(seed)
    k = round(0.5 * rec.rate)
    g1, a1, g2, a2 = rec.gyr1[k:], rec.acc1[k:], rec.gyr2[:-k], rec.acc2[:-k]
    with pytest.raises(ValueError, match="not a hinge pair at zero lag") as info:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            magfree.track(g1, a1, g2, a2, rec.rate)
    assert "s apart" in str(info.value) and "\n" not in str(info.value)
    tr = magfree.HingeTracker(rec.rate)
    with pytest.warns(magfree.MagfreeWarning, match="not a hinge pair at zero lag"):
        out = tr.update_batch(g1, a1, g2, a2)
    assert np.isnan(out).all() and not tr.axes_converged


def test_the_stream_says_once_that_the_sensors_move_as_one():
    import warnings

    import magfree
    from magfree.stages.axes_zero_lag import AS_ONE_MAX, rate_mismatch

    a = simulate_hinge(duration=30.0, rate=100.0, seed=0)
    same = simulate_hinge(
        duration=30.0, rate=100.0, seed=0, axis1=(0, 0, 1), lever1=(0.1, 0.1, 0.1)
    )
    tr = magfree.HingeTracker(100.0)
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        out = tr.update_batch(a.gyr1, a.acc1, same.gyr1, same.acc1)
    as_one = [str(w.message) for w in said if "move as one" in str(w.message)]
    assert len(as_one) == 1 and "both sensors on one segment" in as_one[0]
    assert np.isnan(out).all()
    assert rate_mismatch(tr._estimator.kept_chunks(), tr._estimator.decimated_rate) <= AS_ONE_MAX
    # a hinge: not said
    tr = magfree.HingeTracker(100.0)
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        tr.update_batch(a.gyr1, a.acc1, a.gyr2, a.acc2)
    assert not any("move as one" in str(w.message) for w in said)
    assert rate_mismatch(tr._estimator.kept_chunks(), tr._estimator.decimated_rate) > 4 * AS_ONE_MAX
