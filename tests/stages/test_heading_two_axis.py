"""The 2-DoF heading estimate on simulated two-axis joints: accuracy, start, twins, low info."""

from __future__ import annotations

import math

import numpy as np
import pytest

from magfree.evaluation import evaluate
from magfree.inputs import quality
from magfree.settings import Settings
from magfree.sim.simulate import simulate_hinge
from magfree.stages import fusion
from magfree.stages import heading_two_axis as h2
from magfree.stages.two_axis import TwoAxisJoint, WindowSums

SETTINGS = Settings()


def _fused(rec, causal=False):
    f1 = fusion.fuse(rec.gyr1, rec.acc1, rec.rate, causal, SETTINGS.fusion)
    f2 = fusion.fuse(rec.gyr2, rec.acc2, rec.rate, causal, SETTINGS.fusion)
    return f1.quat, f2.quat, f1.rest & f2.rest


def _joint(rec):
    return TwoAxisJoint(rec.axis1, rec.axis2, rec.quat_rel_zero)


def _errors(rec, q1, q2, delta):
    q_rel = TwoAxisJoint.relative_orientation(q1, q2, np.nan_to_num(delta))
    q_rel[np.isnan(delta)] = np.nan
    err = evaluate.orientation_error_deg(rec.quat_rel, q_rel)
    floor = evaluate.orientation_error_deg(
        rec.quat_rel, evaluate.oracle_quat_rel(q1, q2, rec.quat_rel)
    )
    return err, floor, q_rel


@pytest.fixture(scope="module")
def ten_minutes():
    """A universal joint over 10 min at a modest rate (40 Hz, as DIODEM)."""
    return simulate_hinge(duration=600.0, rate=40.0, seed=11, dof=2)


def test_offline_is_at_the_floor_without_drift_over_ten_minutes(ten_minutes):
    rec = ten_minutes
    q1, q2, rest = _fused(rec)
    est = h2.estimate_heading_two_axis(q1, q2, _joint(rec), SETTINGS.heading_params(rec.rate), rest)
    assert not est.start.ambiguous
    err, floor, q_rel = _errors(rec, q1, q2, est.delta)
    skip = int(5 * rec.rate)
    assert err[skip:].mean() <= floor[skip:].mean() + 0.1
    last = slice(-int(60 * rec.rate), None)  # no drift: the last minute as good as the floor
    assert err[last].mean() <= floor[last].mean() + 0.1
    assert np.median(est.rating[skip:]) > 0.5 and est.rating[skip:].min() > 0.25
    # the angles with their signs, and the middle frame
    angles, _ = _joint(rec).angles_and_residual(q_rel)
    wrapped = np.angle(np.exp(1j * (angles - rec.joint_angles)))
    assert np.degrees(np.abs(wrapped[skip:])).mean(axis=0).max() < 0.5
    mid = evaluate.orientation_error_deg(rec.quat_middle, _joint(rec).quat_middle(angles[:, 0]))
    assert mid[skip:].mean() < 0.5


def test_causal_is_near_its_floor_over_ten_minutes(ten_minutes):
    rec = ten_minutes
    q1, q2, rest = _fused(rec, causal=True)
    x, _, h = h2.causal_heading_two_axis(
        q1, q2, _joint(rec), SETTINGS.heading_params(rec.rate), rest
    )
    assert h.started and h.start.seconds <= 5.0  # found within the first seconds
    err, floor, _ = _errors(rec, q1, q2, x)
    skip = int(5 * rec.rate)
    assert np.isfinite(err[skip:]).all()
    assert err[skip:].mean() <= floor[skip:].mean() + 0.1
    last = slice(-int(60 * rec.rate), None)
    assert err[last].mean() <= floor[last].mean() + 0.1


def test_hinge_hinge_chain_with_soft_tissue_gives_the_middle_segment():
    rec = simulate_hinge(
        duration=120.0, rate=50.0, seed=4, dof=2, middle_length=(0.0, 0.02, 0.3), wobble_rms=0.03
    )
    q1, q2, rest = _fused(rec)
    j = _joint(rec)
    est = h2.estimate_heading_two_axis(q1, q2, j, SETTINGS.heading_params(rec.rate), rest)
    err, floor, q_rel = _errors(rec, q1, q2, est.delta)
    skip = int(5 * rec.rate)
    assert err[skip:].mean() <= floor[skip:].mean() + 1.0
    angles, _ = j.angles_and_residual(q_rel)
    mid = evaluate.orientation_error_deg(rec.quat_middle, j.quat_middle(angles[:, 0]))
    assert mid[skip:].mean() < 3.0


def test_the_start_is_ambiguous_when_the_motion_does_not_decide():
    scale = 1e4
    # one sample: two roots of equal (zero) cost
    w, d = 0.6 + 0.3j, 0.2
    st = h2.global_minimum(abs(w) ** 2, w * w, d * w, d * d, scale, 0.05)
    assert st.ambiguous and not math.isnan(st.rival)
    assert "fit the motion about equally well" in st.message()
    # nothing at all: a flat cost
    st = h2.global_minimum(0.0, 0j, 0j, 0.0, scale, 10.0)
    assert st.ambiguous and "nearly flat" in st.message()
    # a whole recording at rest: refused, not guessed
    rec = simulate_hinge(duration=20.0, rate=50.0, seed=1, dof=2, phases=(("rest", 20.0),))
    q1, q2, rest = _fused(rec)
    est = h2.estimate_heading_two_axis(q1, q2, _joint(rec), SETTINGS.heading_params(rec.rate), rest)
    assert est.start.ambiguous and np.isnan(est.delta).all() and (est.rating < 0.01).all()
    # varied motion decides
    w = np.array([0.6 + 0.3j, -0.2 + 0.7j, 0.5 - 0.5j])
    d = -(np.exp(0.4j) * w).real
    st = h2.global_minimum(
        float((abs(w) ** 2).sum()),
        complex((w * w).sum()),
        complex((d * w).sum()),
        float((d * d).sum()),
        scale,
        0.15,
    )
    assert not st.ambiguous and abs(st.delta - 0.4) < 1e-9


def test_causal_chunks_and_samples_are_twins(rng):
    rec = simulate_hinge(duration=30.0, rate=100.0, seed=5, dof=2)
    q1, q2, rest = _fused(rec, causal=True)
    j = _joint(rec)
    params = SETTINGS.heading_params(rec.rate)
    w, d = j.measurements(q1, q2)
    w[700:720] = np.nan  # a dropout
    one = h2.CausalTwoAxisHeading(params, j)
    xs, Ps = np.empty(len(w)), np.empty(len(w))
    for k in range(len(w)):
        one.update(w[k].real, w[k].imag, d[k] + j.c0, bool(rest[k]))
        xs[k], Ps[k] = one.x, one.P
    chunked = h2.CausalTwoAxisHeading(params, j)
    parts, a = [], 0
    while a < len(w):
        b = min(len(w), a + int(rng.integers(1, 400)))
        x, P, counts = chunked.update_batch_steps(w[a:b], d[a:b] + j.c0, rest[a:b])
        assert counts.sum() == b - a
        parts.append((np.repeat(x, counts), np.repeat(P, counts)))
        a = b
    x = np.concatenate([p[0] for p in parts])
    P = np.concatenate([p[1] for p in parts])
    # the chunks' vectorised filter linearises where the per-sample one does to within what δ
    # moves in a few windows (filter_windows): equal to second order
    np.testing.assert_allclose(x, xs, atol=1e-6, equal_nan=True)
    np.testing.assert_allclose(P, Ps, rtol=1e-5)
    assert np.isnan(xs[0]) and np.isfinite(xs[-1])


def test_both_axes_vertical_is_held_with_a_low_rating():
    phases = (("motion", 30.0), ("vertical", 30.0), ("motion", 30.0))
    rec = simulate_hinge(rate=50.0, seed=2, dof=2, phases=phases)
    q1, q2, rest = _fused(rec)
    est = h2.estimate_heading_two_axis(q1, q2, _joint(rec), SETTINGS.heading_params(rec.rate), rest)
    vertical = rec.phase_mask("vertical")
    assert est.observability[vertical].mean() < 0.1
    assert est.rating[vertical].min() < 0.25 < est.rating[rec.phase_mask("motion")].min()
    found = quality.unobservable_phases(
        est.rating, est.observability, rest, rec.rate, vertical="both axes near vertical"
    )
    assert found[0][2] == "both axes near vertical"
    assert len(found) == 1 and 30.0 <= found[0][0] < found[0][1] <= 62.0
    err, floor, _ = _errors(rec, q1, q2, est.delta)
    after = rec.t > 65.0
    assert err[after].mean() <= floor[after].mean() + 0.1  # found again after the phase


def test_window_solve_is_one_gauss_newton_step():
    sums = WindowSums(
        np.array([1.0, 0.0]), np.array([0.3 + 0.2j, 0j]), np.array([0.1j, 0j]), np.array([0.2, 0.0])
    )
    y, info = h2.solve_windows(sums, np.array([0.3, 0.3]), 10.0)
    g, H = TwoAxisJoint.gradient_curvature(sums, np.array([0.3, 0.3]))
    assert y[0] == pytest.approx(0.3 - np.clip(g[0] / H[0], -h2.MAX_STEP, h2.MAX_STEP))
    assert info[0] == pytest.approx(10.0 * H[0])
    assert y[1] == 0.3 and info[1] == 0.0  # an empty window: no information
