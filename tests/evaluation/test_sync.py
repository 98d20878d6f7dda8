"""The truth's time offset: estimated from gyroscopes and truth, refused when not identifiable."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest

from magfree import quat
from magfree.evaluation import evaluate, sync
from magfree.io.diodem import read_diodem
from magfree.sim.simulate import simulate_hinge

from ..conftest import require_diodem

RATE = 100.0


@lru_cache(maxsize=2)
def _rec(seed: int = 3, phases=None):
    return simulate_hinge(duration=40.0, rate=RATE, seed=seed, phases=phases)


def _state_times(rec) -> np.ndarray:
    # The simulator's gyr[k] is the rate over (t[k-1], t[k]], the convention of the estimator
    # and of VQF (docs/conventions.md), so quat[k] is the state at IMU time t[k].
    return rec.t


def _late_truth(rec, q: np.ndarray, lag: float, truth_rate: float, gaps=()) -> tuple:
    """The truth of ``q`` on its own clock at ``truth_rate``, running ``lag`` s late."""
    tau = np.arange(0.0, rec.t[-1], 1.0 / truth_rate)
    out = quat.resample(_state_times(rec), q, tau - lag)
    for a, b in gaps:
        out[(tau >= a) & (tau < b)] = np.nan
    return tau, out


@pytest.mark.parametrize(
    ("lag", "truth_rate"), [(0.0286, 30.0), (-0.0625, 30.0), (0.012, RATE), (0.31, 120.0)]
)
def test_segments_find_the_injected_delay(lag, truth_rate):
    rec = _rec()
    gaps = ((7.0, 8.5), (20.0, 20.4), (31.0, 33.0))  # occlusions
    tau, q1 = _late_truth(rec, rec.sensor_quat1, lag, truth_rate, gaps)
    _, q2 = _late_truth(rec, rec.sensor_quat2, lag, truth_rate, gaps)
    est = sync.estimate_truth_offset([rec.gyr1, rec.gyr2], [q1, q2], RATE, t_truth=tau)
    assert est.ok, est.reason
    assert abs(est.offset_s - lag) < 1e-3, est
    assert all(abs(s - lag) < 1.5e-3 for s in est.per_segment_s)
    assert est.correlation > 0.95 and est.samples > 20 * min(RATE, truth_rate)


def test_truth_on_the_imu_time_base_and_relative_truth():
    rec = _rec()
    lag = 0.047
    _, q_rel = _late_truth(rec, rec.quat_rel, lag, RATE)
    q_rel = quat.resample(np.arange(0.0, rec.t[-1], 1 / RATE), q_rel, rec.t)  # on IMU samples
    est = sync.estimate_relative_truth_offset(rec.gyr1, rec.gyr2, q_rel, RATE)
    assert est.ok, est.reason
    assert abs(est.offset_s - lag) < 1e-3, est


def test_sync_truth_reads_the_truth_late_before_the_slerp():
    rec = _rec()
    lag = 0.0286
    tau, q1 = _late_truth(rec, rec.quat1, lag, 30.0)
    _, q2 = _late_truth(rec, rec.quat2, lag, 30.0)
    got = sync.sync_truth(rec.t, RATE, rec.gyr1, rec.gyr2, tau, segments=(q1, q2))
    assert got.mode == "auto" and abs(got.offset_s - lag) < 1e-3
    want = quat.resample(_state_times(rec), rec.quat_rel, rec.t)
    err = evaluate.orientation_error_deg(want, got.quat_rel)
    off = evaluate.orientation_error_deg(
        want,
        sync.sync_truth(
            rec.t, RATE, rec.gyr1, rec.gyr2, tau, segments=(q1, q2), sync="off"
        ).quat_rel,
    )
    assert np.nanmean(err) < 0.3 * np.nanmean(off)  # the remainder: slerp between 30 Hz samples
    given = sync.sync_truth(rec.t, RATE, rec.gyr1, rec.gyr2, tau, segments=(q1, q2), sync=lag)
    assert given.mode == "given" and given.estimate is None
    assert np.nanmax(evaluate.orientation_error_deg(want, given.quat_rel)) < 0.2


def test_too_little_motion_is_not_identifiable():
    rec = _rec(phases=(("rest", 40.0),))
    tau, q1 = _late_truth(rec, rec.quat1, 0.02, 30.0)
    _, q2 = _late_truth(rec, rec.quat2, 0.02, 30.0)
    est = sync.estimate_truth_offset([rec.gyr1, rec.gyr2], [q1, q2], RATE, t_truth=tau)
    assert not est.ok and "too little motion" in est.reason
    with pytest.raises(ValueError, match=r"too little motion.*--sync off"):
        sync.sync_truth(rec.t, RATE, rec.gyr1, rec.gyr2, tau, segments=(q1, q2))


def test_a_truth_of_another_recording_and_large_offsets_are_refused():
    rec, other = _rec(), _rec(seed=9)
    tau, q1 = _late_truth(other, other.quat1, 0.0, 30.0)
    _, q2 = _late_truth(other, other.quat2, 0.0, 30.0)
    est = sync.estimate_truth_offset([rec.gyr1, rec.gyr2], [q1, q2], RATE, t_truth=tau)
    assert not est.ok and "does not follow" in est.reason
    tau, q1 = _late_truth(rec, rec.quat1, 0.72, 30.0)
    _, q2 = _late_truth(rec, rec.quat2, 0.72, 30.0)
    est = sync.estimate_truth_offset([rec.gyr1, rec.gyr2], [q1, q2], RATE, t_truth=tau)
    assert abs(est.offset_s - 0.72) < 2e-3 and "implausibly large" in est.reason
    with pytest.raises(ValueError, match="implausibly large"):
        est.checked()
    with pytest.raises(ValueError, match="implausibly large"):
        sync.sync_mode(0.6)
    assert sync.sync_mode("off") == ("off", 0.0) and sync.sync_mode(-0.01) == ("given", -0.01)


def test_too_little_truth():
    rec = _rec()
    tau, q1 = _late_truth(rec, rec.quat1, 0.0, 30.0, gaps=((3.0, 40.0),))
    est = sync.estimate_truth_offset([rec.gyr1], [q1], RATE, t_truth=tau)
    assert not est.ok and "too little data with truth" in est.reason


def test_diodem_trial1_truth_runs_28_6_ms_late():
    root = require_diodem()
    imu, omc = read_diodem(root / "imu_rigid.csv"), read_diodem(root / "omc.csv")
    segs = [f"seg{k}" for k in range(1, 6)]
    est = sync.estimate_truth_offset(
        [imu.vector(s, "gyr") for s in segs],
        [omc.quat(s) for s in segs],
        imu.rate,
        t_truth=np.arange(omc.n) / omc.rate,
    )
    assert est.ok, est.reason
    assert abs(est.offset_s - 0.0286) < 0.5e-3, est
    assert max(est.per_segment_s) - min(est.per_segment_s) < 0.5e-3
    assert abs(est.halves_s[0] - est.halves_s[1]) < 0.5e-3


def test_a_relative_truth_says_where_its_offset_comes_from():
    rec = _rec()
    _, q_rel = _late_truth(rec, rec.quat_rel, 0.02, RATE)
    q_rel = quat.resample(np.arange(0.0, rec.t[-1], 1 / RATE), q_rel, rec.t)
    est = sync.estimate_relative_truth_offset(rec.gyr1, rec.gyr2, q_rel, RATE)
    assert est.ok and est.relative
    assert "relative rate of q_S1_S2" in str(est) and "segments" not in str(est)
    _, q1 = _late_truth(rec, rec.sensor_quat1, 0.02, RATE)
    _, q2 = _late_truth(rec, rec.sensor_quat2, 0.02, RATE)
    tau = np.arange(0.0, rec.t[-1], 1 / RATE)
    est = sync.estimate_truth_offset([rec.gyr1, rec.gyr2], [q1, q2], RATE, t_truth=tau)
    assert not est.relative and "segments +20" in str(est)


def _periodic(t: np.ndarray, period: float) -> np.ndarray:
    a = 0.8 * np.sin(2 * np.pi * t / period)
    b = 0.5 * np.sin(4 * np.pi * t / period + 0.3)
    qx = np.stack([np.cos(a / 2), np.sin(a / 2), 0 * a, 0 * a], axis=1)
    qy = np.stack([np.cos(b / 2), 0 * b, np.sin(b / 2), 0 * b], axis=1)
    return quat.multiply(qx, qy)


@pytest.mark.parametrize("period", [0.5, 0.8])
def test_periodic_motion_is_ambiguous_not_a_confident_wrong_offset(period):
    # a robot repeating one path: the correlation peaks alike one period apart (±1 s scanned)
    n = 4000
    q = _periodic(np.arange(n + 1) / RATE - 1 / RATE, period)
    gyr = quat.to_rotvec(quat.multiply(quat.conj(q[:-1]), q[1:])) * RATE  # interval ending at k
    gyr = gyr + 0.01 * np.random.default_rng(0).standard_normal(gyr.shape)
    tau = np.arange(0.0, (n - 1) / RATE, 1 / RATE)
    est = sync.estimate_truth_offset([gyr], [_periodic(tau - 0.03, period)], RATE, t_truth=tau)
    assert not est.ok and "ambiguous" in est.reason and "periodic" in est.reason
    assert "\n" not in est.reason


def test_a_still_truth_of_a_moving_sensor_is_refused_in_words():
    rec = _rec()
    tau = np.arange(0.0, rec.t[-1], 1 / RATE)
    still = np.tile([1.0, 0.0, 0.0, 0.0], (len(tau), 1))
    _, q2 = _late_truth(rec, rec.sensor_quat2, 0.02, RATE)
    est = sync.estimate_truth_offset([rec.gyr1, rec.gyr2], [still, q2], RATE, t_truth=tau)
    assert not est.ok and "does not turn while its gyroscope does" in est.reason
    assert "nan" not in est.reason
    est = sync.estimate_truth_offset([rec.gyr1], [still], RATE, t_truth=tau)
    assert not est.ok and "does not turn while its gyroscope does" in est.reason
