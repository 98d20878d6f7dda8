"""Hinge-axis estimation (magfree.stages.axes): accuracy, signs, identifiability, online = batch."""

from __future__ import annotations

import itertools
import math
import warnings

import numpy as np
import pytest

from magfree import quat
from magfree.io.diodem import read_diodem
from magfree.sim.simulate import simulate_hinge
from magfree.stages.axes import (
    AxisSettings,
    HingeAxes,
    HingeAxisEstimator,
    HingeAxisWarning,
    _lifted_gyro,
    estimate_hinge_axes,
)

from ..conftest import random_quats, require_diodem


def line_angle_deg(u: np.ndarray, v: np.ndarray) -> float:
    c = abs(float(u @ v)) / (np.linalg.norm(u) * np.linalg.norm(v))
    return math.degrees(math.acos(min(1.0, c)))


def sign_check(rec, ax: HingeAxes) -> float:
    """mean over samples of (q_S1_S2 · axis2) · axis1: +1 for consistent signs, −1 flipped."""
    return float(np.mean(quat.rotate(rec.quat_rel, ax.axis2) @ ax.axis1))


def estimate(rec, **kwargs) -> HingeAxes:
    return estimate_hinge_axes(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, **kwargs)


# --- accuracy and signs -------------------------------------------------------------------------

MOUNTINGS = {
    "default": {},
    "along sensor axes": {"axis1": (0.0, 0.0, 1.0), "axis2": (1.0, 0.0, 0.0)},
    "oblique": {"axis1": (-0.7, 0.1, 0.7), "axis2": (0.2, -0.9, 0.4)},
    "axis2 flipped": {"axis2": (0.48, -0.60, 0.64)},
}


@pytest.mark.parametrize("rate", [50.0, 100.0, 400.0])
@pytest.mark.parametrize("mounting", sorted(MOUNTINGS))
def test_axes_within_one_degree_and_signs_consistent(rate, mounting):
    rec = simulate_hinge(duration=40.0, rate=rate, seed=3, **MOUNTINGS[mounting])
    ax = estimate(rec)
    assert line_angle_deg(ax.axis1, rec.axis1) < 1.0
    assert line_angle_deg(ax.axis2, rec.axis2) < 1.0
    # q_S1_S2 maps axis2 onto axis1 in the same direction (not onto −axis1)
    assert sign_check(rec, ax) > 0.99
    assert ax.identifiable
    assert ax.certainty > 0.5
    assert ax.message == ""
    assert np.linalg.norm(ax.axis1) == pytest.approx(1.0)
    assert np.linalg.norm(ax.axis2) == pytest.approx(1.0)
    # canonical overall sign: the largest component of axis1 is positive
    assert ax.axis1[np.argmax(np.abs(ax.axis1))] > 0


def test_soft_mounting_and_other_seeds():
    for seed in (0, 1, 2):
        rec = simulate_hinge(duration=60.0, rate=100.0, seed=seed, wobble_rms=0.03)
        ax = estimate(rec)
        assert max(line_angle_deg(ax.axis1, rec.axis1), line_angle_deg(ax.axis2, rec.axis2)) < 1.0
        assert sign_check(rec, ax) > 0.99
        assert ax.identifiable


def test_sign_by_accelerometers_when_inclination_may_not_decide():
    # forbid the inclination test: the joint-centre acceleration (A2) must find the pairing
    rec = simulate_hinge(duration=60.0, rate=100.0, seed=1)
    ax = estimate(rec, settings=AxisSettings(sign_inclination_deg=90.0))
    assert "acceleration" in ax.sign_source.split("+")
    assert ax.sign_evidence["acceleration"] > 0
    assert sign_check(rec, ax) > 0.99
    assert ax.identifiable


def test_causal_orientations_still_accurate():
    rec = simulate_hinge(duration=60.0, rate=100.0, seed=0)
    ax = estimate(rec, causal=True)
    assert max(line_angle_deg(ax.axis1, rec.axis1), line_angle_deg(ax.axis2, rec.axis2)) < 1.0
    assert sign_check(rec, ax) > 0.99


def test_given_orientations_are_used():
    rec = simulate_hinge(duration=30.0, rate=100.0, seed=2)
    # the true 6D orientations: E1 = E, E2 = E turned by 40° about z (any heading offset)
    q1 = rec.quat1
    q2 = quat.multiply(quat.rot_z(math.radians(40.0)), rec.quat2)
    ax = estimate(rec, quat1=q1, quat2=q2)
    assert max(line_angle_deg(ax.axis1, rec.axis1), line_angle_deg(ax.axis2, rec.axis2)) < 0.05
    assert sign_check(rec, ax) > 0.999


def test_dropouts_are_skipped():
    rec = simulate_hinge(duration=60.0, rate=100.0, seed=4)
    gyr1, acc1 = rec.gyr1.copy(), rec.acc1.copy()
    gyr2, acc2 = rec.gyr2.copy(), rec.acc2.copy()
    gyr1[1000:1150] = np.nan  # 1.5 s dropout of sensor 1
    acc2[3000:3003] = np.nan
    ax = estimate_hinge_axes(gyr1, acc1, gyr2, acc2, rec.rate)
    assert max(line_angle_deg(ax.axis1, rec.axis1), line_angle_deg(ax.axis2, rec.axis2)) < 1.0
    assert sign_check(rec, ax) > 0.99


def test_lifted_gyroscope_constraint_is_exact_on_exact_rates(rng):
    # ω2 = R_S2_S1 ω1 + θ̇ j2 exactly: the closed form must return the axes themselves
    j1 = np.array([0.36, 0.80, 0.48])
    j1 /= np.linalg.norm(j1)
    q_rel = random_quats(rng, 1)[0]  # a fixed relative orientation is enough for the rates
    j2 = quat.rotate(quat.conj(q_rel), j1)
    w1 = rng.normal(size=(500, 3))
    w2 = quat.rotate(quat.conj(q_rel), w1) + rng.normal(size=(500, 1)) * j2
    k1, k2 = _lifted_gyro(w1, w2)
    assert line_angle_deg(k1, j1) < 1e-6
    assert line_angle_deg(k2, j2) < 1e-6


# --- identifiability ----------------------------------------------------------------------------

UNEXCITING = {
    "rest": {"phases": (("rest", 60.0),)},
    "hinge axis vertical": {"phases": (("vertical", 60.0),)},
    "frozen joint": {"phases": (("nojoint", 60.0),)},
    "segment 1 fixed": {"heading_amplitude": 0.0, "tilt_amplitude": 0.0},
    "segment 1 fixed, vertical axis": {
        "heading_amplitude": 0.0,
        "tilt_amplitude": 0.0,
        "axis_elevation": math.pi / 2,
    },
    "segment 1 only turning about the vertical": {"tilt_amplitude": 0.0},
}


@pytest.mark.parametrize("case", sorted(UNEXCITING))
@pytest.mark.parametrize("seed", [0, 2])
def test_unexciting_motion_is_flagged_with_a_warning(case, seed):
    rec = simulate_hinge(rate=100.0, seed=seed, **UNEXCITING[case])
    with pytest.warns(HingeAxisWarning, match="not identifiable"):
        ax = estimate(rec)
    assert not ax.identifiable
    assert ax.certainty < 0.3
    assert ax.message


def test_no_warning_when_asked_not_to():
    rec = simulate_hinge(rate=100.0, seed=0, phases=(("rest", 20.0),))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ax = estimate(rec, warn=False)
    assert not ax.identifiable


def test_motion_after_rest_is_used():
    rec = simulate_hinge(rate=100.0, seed=1, phases=(("rest", 30.0), ("motion", 30.0)))
    ax = estimate(rec)
    assert ax.identifiable
    assert max(line_angle_deg(ax.axis1, rec.axis1), line_angle_deg(ax.axis2, rec.axis2)) < 1.0


# --- online form --------------------------------------------------------------------------------


def feed_in_pieces(est: HingeAxisEstimator, rec, rng, with_quats: bool, q1=None, q2=None):
    n = len(rec.gyr1)
    cuts = np.sort(rng.choice(np.arange(1, n), size=40, replace=False))
    bounds = np.concatenate(([0], cuts, [n]))
    for lo, hi in itertools.pairwise(bounds):
        sl = slice(lo, hi)
        extra = {"quat1": q1[sl], "quat2": q2[sl]} if with_quats else {}
        est.update_batch(rec.gyr1[sl], rec.acc1[sl], rec.gyr2[sl], rec.acc2[sl], **extra)
    return est


def assert_same(a: HingeAxes, b: HingeAxes) -> None:
    np.testing.assert_allclose(a.axis1, b.axis1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.axis2, b.axis2, rtol=0, atol=1e-12)
    assert a.certainty == pytest.approx(b.certainty, abs=1e-9)
    assert a.identifiable == b.identifiable
    assert a.samples_used == b.samples_used
    assert a.chunks_used == b.chunks_used


def test_online_equals_batch_with_given_orientations(rng):
    rec = simulate_hinge(duration=45.0, rate=200.0, seed=5)
    q1 = quat.multiply(quat.rot_z(0.3), rec.quat1)
    q2 = rec.quat2
    batch = estimate(rec, quat1=q1, quat2=q2)
    est = feed_in_pieces(HingeAxisEstimator(rec.rate), rec, rng, True, q1, q2)
    assert est.n == len(rec.gyr1)
    assert_same(est.estimate(), batch)


def test_online_equals_causal_batch_with_internal_fusion(rng):
    rec = simulate_hinge(duration=30.0, rate=100.0, seed=6)
    batch = estimate(rec, causal=True)
    est = feed_in_pieces(HingeAxisEstimator(rec.rate), rec, rng, False)
    assert_same(est.estimate(), batch)


@pytest.mark.parametrize("rate", [40.0, 200.0])
def test_online_sample_by_sample_equals_batch(rate):
    rec = simulate_hinge(duration=20.0, rate=rate, seed=7)
    fast, plain = HingeAxisEstimator(rate), HingeAxisEstimator(rate)
    for k in range(len(rec.gyr1)):
        fast.update(rec.gyr1[k], rec.acc1[k], rec.gyr2[k], rec.acc2[k])
        plain.update_batch(rec.gyr1[k], rec.acc1[k], rec.gyr2[k], rec.acc2[k])
    batch = estimate(rec, causal=True, warn=False)
    assert_same(fast.estimate(), batch)
    assert_same(plain.estimate(), batch)


def test_online_sample_by_sample_with_dropouts_equals_batch():
    rec = simulate_hinge(duration=30.0, rate=100.0, seed=8)
    gyr1 = rec.gyr1.copy()
    gyr1[700:760] = np.nan
    gyr1[1500] = np.nan
    est = HingeAxisEstimator(rec.rate)
    for k in range(len(gyr1)):
        est.update(gyr1[k], rec.acc1[k], rec.gyr2[k], rec.acc2[k], rec.quat1[k], rec.quat2[k])
    batch = estimate_hinge_axes(
        gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, quat1=rec.quat1, quat2=rec.quat2
    )
    assert_same(est.estimate(), batch)


def test_memory_is_bounded_and_estimate_converges():
    rate, minutes = 100.0, 4
    settings = AxisSettings(max_chunks=8)
    est = HingeAxisEstimator(rate, settings)
    rec = simulate_hinge(duration=60.0 * minutes, rate=rate, seed=8)
    step = int(20 * rate)
    held = []
    converged_at = None
    for lo in range(0, len(rec.gyr1), step):
        sl = slice(lo, lo + step)
        est.update_batch(rec.gyr1[sl], rec.acc1[sl], rec.gyr2[sl], rec.acc2[sl])
        held.append(est.memory_samples)
        if converged_at is None and est.converged:
            converged_at = lo
    chunk_len = round(settings.chunk_duration * settings.decimated_rate)
    assert max(held) <= (settings.max_chunks + 1) * chunk_len
    assert est.estimate().chunks_used <= settings.max_chunks + 1
    assert converged_at is not None and converged_at < 60 * rate
    ax = est.estimate()
    assert max(line_angle_deg(ax.axis1, rec.axis1), line_angle_deg(ax.axis2, rec.axis2)) < 1.0
    assert sign_check(rec, ax) > 0.99


def test_not_converged_before_motion():
    rec = simulate_hinge(rate=100.0, seed=9, phases=(("rest", 20.0), ("motion", 40.0)))
    est = HingeAxisEstimator(rec.rate)
    n_rest = int(15 * rec.rate)
    est.update_batch(rec.gyr1[:n_rest], rec.acc1[:n_rest], rec.gyr2[:n_rest], rec.acc2[:n_rest])
    assert not est.converged
    assert not est.estimate().identifiable
    est.update_batch(rec.gyr1[n_rest:], rec.acc1[n_rest:], rec.gyr2[n_rest:], rec.acc2[n_rest:])
    assert est.converged


def test_converged_needs_a_full_chunk():
    # 3 s of good motion give an identifiable estimate with a small std, but not a converged
    # one: less than a chunk gives the std neither a spread between chunks nor enough 1-s blocks
    rec = simulate_hinge(duration=6.0, rate=100.0, seed=5)
    est = HingeAxisEstimator(rec.rate)
    n = int(3 * rec.rate)
    est.update_batch(rec.gyr1[:n], rec.acc1[:n], rec.gyr2[:n], rec.acc2[:n])
    ax = est.estimate()
    assert ax.identifiable and max(ax.axis_std_deg) <= est.settings.converged_std_deg
    assert ax.samples_used < est.converge_samples == 4 * rec.rate
    assert not est.converged
    m = int(4 * rec.rate)
    est.update_batch(rec.gyr1[n:m], rec.acc1[n:m], rec.gyr2[n:m], rec.acc2[n:m])
    assert est.estimate().samples_used == est.converge_samples
    assert est.converged


def test_estimate_before_any_data():
    est = HingeAxisEstimator(100.0)
    ax = est.estimate()
    assert not ax.identifiable
    assert ax.certainty == 0.0
    assert ax.samples_used == 0
    assert not est.converged


# --- input checks -------------------------------------------------------------------------------


def test_bad_input_names_the_argument():
    rec = simulate_hinge(duration=5.0, rate=100.0, seed=0)
    with pytest.raises(ValueError, match="acc2"):
        estimate_hinge_axes(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2[:, :2], 100.0)
    with pytest.raises(ValueError, match="rate"):
        estimate_hinge_axes(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, -1.0)
    with pytest.raises(ValueError, match="unequal"):
        estimate_hinge_axes(rec.gyr1, rec.acc1, rec.gyr2[:-1], rec.acc2[:-1], 100.0)
    bad = rec.gyr1.copy()
    bad[3, 1] = np.inf
    with pytest.raises(ValueError, match=r"gyr1.*infinite"):
        estimate_hinge_axes(bad, rec.acc1, rec.gyr2, rec.acc2, 100.0)
    est = HingeAxisEstimator(100.0)
    est.update_batch(rec.gyr1[:10], rec.acc1[:10], rec.gyr2[:10], rec.acc2[:10])
    with pytest.raises(ValueError, match="quat1/quat2"):
        est.update_batch(
            rec.gyr1[:10],
            rec.acc1[:10],
            rec.gyr2[:10],
            rec.acc2[:10],
            rec.quat1[:10],
            rec.quat2[:10],
        )
    with pytest.raises(ValueError, match="max_chunks"):
        AxisSettings(max_chunks=0)


@pytest.mark.parametrize(
    "bad",
    [
        {"max_hinge_residual_deg": -3.0},
        {"converged_std_deg": float("nan")},
        {"max_std_deg": 0.0},
        {"sign_min_t": -1.0},
        {"min_heading_observability": 1.5},
        {"decimated_rate": float("inf")},
        {"max_iterations": 2.5},
        {"max_chunks": True},
    ],
)
def test_axis_settings_refuse_values_out_of_range(bad):
    (name,) = bad
    with pytest.raises(ValueError, match=f"AxisSettings.{name}: must be"):
        AxisSettings(**bad)


# --- real recordings (skipped without ../shared) ------------------------------------------------


@pytest.mark.parametrize(
    ("a", "b", "axis"),
    [("seg3", "seg4", (0.0, 1.0, 0.0)), ("seg4", "seg5", (0.0, 0.0, 1.0))],
)
def test_diodem_rigid_axes_near_nominal(a, b, axis):
    imu = read_diodem(require_diodem() / "imu_rigid.csv")
    g1, a1 = imu.vector(a, "gyr"), imu.vector(a, "acc")
    g2, a2 = imu.vector(b, "gyr"), imu.vector(b, "acc")
    ax = estimate_hinge_axes(g1, a1, g2, a2, imu.rate)
    assert ax.identifiable
    # the IMUs sit about 1° off the segment frames, so "near" is 2°
    assert line_angle_deg(ax.axis1, np.array(axis)) < 2.0
    assert line_angle_deg(ax.axis2, np.array(axis)) < 2.0
    # the same vector in both frames: the signs must agree
    assert ax.axis1 @ ax.axis2 > 0.99
