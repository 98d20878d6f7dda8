"""The angle between the two axes from the motion: recovered, and refused when not identified."""

from __future__ import annotations

import math

import numpy as np
import pytest

from magfree.sim.motion import _straight_pose
from magfree.sim.simulate import simulate_hinge
from magfree.stages import fusion
from magfree.stages import heading_two_axis as h2
from magfree.stages import two_axis_angle as ta
from magfree.stages.two_axis import TwoAxisJoint

from .test_heading_two_axis import SETTINGS, _errors

A1 = np.array((0.36, 0.80, 0.48)) / np.linalg.norm((0.36, 0.80, 0.48))
A2 = np.array((-0.48, 0.60, -0.64)) / np.linalg.norm((-0.48, 0.60, -0.64))
# the simulator's default universal zero pose: the axes at 90°
Q90 = _straight_pose(A1, A2, np.array((0.12, -0.15, 0.10)), np.array((0.10, 0.16, 0.05)), True)
GIVEN = TwoAxisJoint(A1, A2, Q90)


def _case(true_deg, seed=11, duration=120.0, **kw):
    """A universal joint whose axes are ``true_deg`` apart, its orientations and measurements
    with the axes given at 90°."""
    truth = GIVEN.with_angle(math.radians(true_deg))
    rec = simulate_hinge(
        duration=duration,
        rate=40.0,
        seed=seed,
        dof=2,
        quat_rel_zero=tuple(truth.reference_quat_rel),
        **kw,
    )
    f1 = fusion.fuse(rec.gyr1, rec.acc1, rec.rate, False, SETTINGS.fusion)
    f2 = fusion.fuse(rec.gyr2, rec.acc2, rec.rate, False, SETTINGS.fusion)
    q1, q2, rest = f1.quat, f2.quat, f1.rest & f2.rest
    params = SETTINGS.heading_params(rec.rate)
    seg = h2.measure_segment(q1, q2, GIVEN, params, rest)
    angle = ta.estimate_axes_angle(GIVEN, [seg], params, 1.0, 10.0)
    return rec, q1, q2, seg, params, angle


def _error_with(case, joint):
    rec, q1, q2, seg, params, _ = case
    est = h2.track_segment(seg, joint, params)
    err, floor, _ = _errors(rec, q1, q2, est.delta)
    skip = int(5 * rec.rate)
    return err[skip:].mean(), floor[skip:].mean()


@pytest.mark.parametrize("true_deg", [90.0, 85.0, 95.0])
def test_the_angle_is_recovered_and_the_error_is_at_the_floor(true_deg):
    case = _case(true_deg)
    angle = case[-1]
    assert angle.given_deg == pytest.approx(90.0) and not angle.reason
    assert abs(angle.estimate_deg - true_deg) < 0.3  # a fraction of a degree
    assert 0.0 < angle.std_deg <= 1.0
    # used where it contradicts the given angle; where it agrees, the given one is kept
    # silently (the estimate would add only its own error)
    agrees = abs(angle.estimate_deg - 90.0) <= ta.AGREE_STD * angle.std_deg
    assert angle.estimated == (not agrees) == (true_deg != 90.0)
    assert angle.angle_deg == pytest.approx(90.0 if agrees else angle.estimate_deg)
    assert (angle.message() == "") == agrees
    err, floor = _error_with(case, GIVEN.with_angle(math.radians(angle.angle_deg)))
    assert err <= floor + 0.1  # the floor, as with the exact angle
    if true_deg != 90.0:  # the given 90° is 5° off: the constraint reads that as heading
        assert _error_with(case, GIVEN)[0] > floor + 3.0


def test_soft_tissue_wobble_still_recovers_most_of_the_angle():
    case = _case(85.0, wobble_rms=0.05)
    angle = case[-1]
    assert angle.estimated and abs(angle.angle_deg - 85.0) < 1.0
    err, floor = _error_with(case, GIVEN.with_angle(math.radians(angle.angle_deg)))
    assert err <= floor + 1.0 < _error_with(case, GIVEN)[0]


def test_weak_motion_keeps_the_given_angle_and_says_why():
    # a quarter of the joint motion and of the tilts: δ is found, the angle is not identified
    case = _case(85.0, seed=21, joint_amplitude=0.2, joint2_amplitude=0.2, tilt_amplitude=0.1)
    angle = case[-1]
    assert case[3].start is not None and not case[3].start.ambiguous
    assert not angle.estimated and angle.angle_deg == pytest.approx(90.0)
    assert angle.std_deg > 1.0 and "does not identify" in angle.reason
    assert "kept" in angle.message()


def test_an_angle_far_from_the_given_one_is_refused_and_no_segment_is_no_estimate():
    _, q1, q2, _, params, _ = _case(90.0, duration=60.0)
    far = GIVEN.with_angle(math.radians(70.0))  # the user's axes 20° off the real ones
    angle = ta.estimate_axes_angle(far, [h2.measure_segment(q1, q2, far, params)], params, 1.0, 5.0)
    assert not angle.estimated and angle.angle_deg == pytest.approx(70.0)
    # at the search's edge, far beyond its std: the motion contradicts the given angle
    assert angle.contradicted and "contradicts" in angle.reason and "parts" in angle.reason
    assert "does not fit the motion" in angle.refusal()
    # 8° off, beyond the 5° accepted but inside the search: kept with a word, not refused
    near = GIVEN.with_angle(math.radians(82.0))
    angle = ta.estimate_axes_angle(
        near, [h2.measure_segment(q1, q2, near, params)], params, 1.0, 5.0
    )
    assert not angle.estimated and not angle.contradicted and "check the axes" in angle.reason
    assert abs(angle.estimate_deg - 90.0) < 0.5
    none = ta.estimate_axes_angle(GIVEN, [], params, 1.0, 10.0)
    assert not none.estimated and math.isnan(none.estimate_deg) and none.reason


def test_the_joint_fit_is_the_minimum_of_the_profile():
    # Gauss-Newton on the angle and the δ track together lands where Φ(θ), δ profiled out,
    # is least: Φ is higher 0.3° to either side, and the std is its curvature's
    _, _, _, seg, params, angle = _case(86.0, duration=60.0)
    scale = h2.information_scale(GIVEN, params)
    g = round(ta.GROUP_SECONDS / params.dt_block)
    coarse = ta.replace(params, q=params.q * g, dt_block=params.dt_block * g)
    sums = seg.sums.grouped(g)
    track = h2.smoothed_track(sums.at(GIVEN.c0), scale, coarse, seg.start.delta)[0]
    theta, std, quarters, tracks = ta.joint_fit(
        [(sums, track)], math.radians(90.0), (1.2, 1.9), scale, coarse
    )
    assert abs(math.degrees(theta) - 86.0) < 0.5 and len(quarters) == ta.PARTS
    # (estimate_axes_angle starts from the filtered track: the same minimum to the tolerance)
    assert math.degrees(theta) == pytest.approx(angle.estimate_deg, abs=ta.TOLERANCE_DEG)

    def phi(t):
        return ta.profile_cost(sums.at(math.cos(t)), tracks[0], scale, coarse, 4)[0].sum()

    h = math.radians(0.3)
    f0, fp, fm = phi(theta), phi(theta + h), phi(theta - h)
    assert fp > f0 and fm > f0
    assert abs(0.5 * (fp - fm) / h / ((fp + fm - 2 * f0) / h**2)) < math.radians(0.02)
    formal = math.degrees(1.0 / math.sqrt((fp + fm - 2 * f0) / h**2))
    assert std >= formal * 0.8  # the curvature's std (the spread and quarters only add)


@pytest.mark.parametrize("given_deg", [30.0, 35.123, 152.0])
def test_the_estimate_at_the_searchs_edge_is_seen_whatever_the_rounding(monkeypatch, given_deg):
    # joint_fit clamps cos θ to the bound's cosine; acos of it is the bound only to rounding
    # (not bit-equal for edges below ~55° or above ~150°): the edge, and the refusal of an
    # angle the motion contradicts, must not hang on a bit (kept with a warning before)
    rad = math.radians(given_deg)
    joint = TwoAxisJoint((1.0, 0.0, 0.0), (math.cos(rad), math.sin(rad), 0.0))
    theta0 = math.acos(joint.c0)
    span = math.radians(ta.MAX_SEARCH_DEG)
    for edge in (max(theta0 - span, 0.01), min(theta0 + span, math.pi - 0.01)):
        clamped = math.acos(math.cos(edge))  # what joint_fit returns at the bound
        quarters = [clamped] * ta.PARTS

        def fit(pieces, first, bounds, scale, coarse, at=clamped, qs=quarters):
            return at, 0.2, qs, []

        monkeypatch.setattr(ta, "joint_fit", fit)
        angle, _ = ta.angle_from_pieces(joint, [], 1.0, None, 1.0, 10.0)
        assert angle.contradicted and "contradicts" in angle.reason
