"""Sign pairing and the "not a hinge pair" verdict (stages.axes_sign, stages.axes)."""

from __future__ import annotations

import math
import warnings
from contextlib import nullcontext

import numpy as np
import pytest

import magfree
from magfree import quat
from magfree.inputs.quality import MagfreeWarning
from magfree.sim.simulate import ROBOT_MOTION, simulate_hinge
from magfree.stages.axes import (
    AxisSettings,
    HingeAxes,
    HingeAxisEstimator,
    estimate_hinge_axes,
)


def estimate(g1, a1, g2, a2, rate, **kw) -> HingeAxes:
    return estimate_hinge_axes(g1, a1, g2, a2, rate, warn=False, **kw)


def pairing(rec, ax: HingeAxes) -> float:
    """mean of (q_S1_S2 · axis2) · axis1: +1 when the signs are paired right, −1 flipped."""
    return float(np.mean(quat.rotate(rec.quat_rel, ax.axis2) @ ax.axis1))


def robot(seed: int, **kw):
    return simulate_hinge(rate=125.0, duration=37.0, seed=seed, **{**ROBOT_MOTION, **kw})


def test_robot_motion_keeps_the_axis_horizontal():
    rec = robot(0)
    a = quat.rotate(rec.quat1, rec.axis1)  # the hinge axis in E
    assert np.degrees(np.max(np.abs(np.arcsin(a[:, 2])))) < 2.5
    # … while segment 1 tilts a lot (about the axis)
    up = quat.rotate(quat.conj(rec.quat1), np.array([0.0, 0.0, 1.0]))
    mean_up = up.mean(axis=0) / np.linalg.norm(up.mean(axis=0))
    assert np.degrees(np.arccos(np.clip(up @ mean_up, -1.0, 1.0))).max() > 10.0


# the failure class of issue 13: the hinge axis within ~2° of horizontal, slow motion; there the
# mirrored solution (axis2 flipped, δ + π) satisfies the constraint as well as the truth
# (overrides, least number of the 8 seeds decided): not a refusal of everything
ROBOT_CASES = {
    "robot": ({}, 3),
    "axis within 0.6°": ({"axis_tilt_amplitude": 0.01}, 1),
    "base nearly still": ({"heading_amplitude": 0.1, "axis_tilt_amplitude": 0.02}, 3),
    "faster joint": ({"joint_band": (0.05, 0.3), "translation_amplitude": 0.3}, 3),
    "axis2 flipped": ({"axis2": (0.48, -0.60, 0.64)}, 3),
}


@pytest.mark.parametrize("case", ROBOT_CASES)
def test_robot_like_motion_right_signs_or_not_identifiable(case):
    overrides, least = ROBOT_CASES[case]
    decided = 0
    for seed in range(8):
        rec = robot(seed, **overrides)
        ax = estimate(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate)
        if ax.identifiable:
            decided += 1
            assert pairing(rec, ax) > 0.99, (seed, ax.sign_source, ax.sign_evidence)
        else:
            assert ax.message, seed
            assert ax.certainty < 0.5
    assert decided >= least


def test_undecided_pairing_is_not_identifiable_and_says_why():
    # slow motion with the axis within 0.6° of horizontal: some seeds leave the pairing open
    found = False
    for seed in range(8):
        rec = robot(seed, axis_tilt_amplitude=0.01)
        ax = estimate(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate)
        if ax.sign_source == "undecided":
            found = True
            assert not ax.identifiable
            assert "relative sign of the axes is undecided" in ax.message
    assert found


def test_gyroscope_identity_separates_the_pairings():
    # (S1): ω1·(v1 × j1) = ω2·(v2 × j2) for the right pairing, with the minus sign for the flip
    rec = robot(3, gyr_bias_std=0.0, gyr_bias_walk=0.0, gyr_noise_density=0.0)
    est = HingeAxisEstimator(rec.rate)
    q2 = quat.multiply(quat.rot_z(0.7), rec.quat2)  # any heading offset
    est.update_batch(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, quat1=rec.quat1, quat2=q2)
    ax = est.estimate()
    # the axis stays horizontal and the motion is slow: the other two sources are silent, so
    # the gyroscopes alone pick the pairing — the right one, decisively
    assert ax.sign_source == "gyroscope" and ax.identifiable
    assert ax.sign_evidence["gyroscope"] > 3.0
    assert ax.sign_evidence["inclination"] == 0.0
    assert math.isnan(ax.sign_evidence["acceleration"])
    assert pairing(rec, ax) > 0.999


def test_accelerometers_silent_in_slow_motion():
    # robot-like motion: the horizontal accelerations are below g times the inclination error,
    # where (A2) is as often confidently wrong as right; it must not vote there
    silent = 0
    for seed in range(6):
        rec = robot(seed)
        ax = estimate(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate)
        if math.isnan(ax.sign_evidence.get("acceleration", 0.0)):
            silent += 1
            assert "acceleration" not in ax.sign_source
    assert silent >= 4
    # … while on the default (limb-like) motion it does
    rec = simulate_hinge(duration=60.0, rate=100.0, seed=1)
    ax = estimate(
        rec.gyr1,
        rec.acc1,
        rec.gyr2,
        rec.acc2,
        100.0,
        settings=AxisSettings(sign_inclination_deg=90.0),
    )
    assert ax.sign_evidence["acceleration"] > 3.0


def test_gyroscope_bias_does_not_decide():
    # a large constant bias on both gyroscopes: the chunk means remove it
    rec = robot(5)
    b = np.array([0.02, -0.015, 0.01])
    ax = estimate(rec.gyr1 + b, rec.acc1, rec.gyr2 - b, rec.acc2, rec.rate)
    assert (not ax.identifiable) or pairing(rec, ax) > 0.99


def test_conflicting_sources_leave_the_pairing_undecided():
    # demanding the gyroscopes and accelerometers to agree with no slack: still never wrong
    s = AxisSettings(sign_conflict_t=0.5)
    for seed in range(4):
        rec = robot(seed)
        ax = estimate(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, settings=s)
        assert (not ax.identifiable) or pairing(rec, ax) > 0.99


# online (causal VQF) orientations: while the filters' gyroscope bias estimates settle, their
# inclination is ~1° off for tens of seconds, more than the axis leaves the horizontal. These
# (overrides, seed, seconds) gave a confidently wrong pairing online before the evidence was
# weighed against what that error can fake through the axes (issue 13; 12 of the 100 recordings
# of benchmarks/axes_online.py then, by inclination, accelerometers and gyroscopes alike)
ONLINE_WRONG_BEFORE = [
    ({"axis_tilt_amplitude": 0.01}, 11, 8.5),  # accelerometers, t 9.0
    ({"axis_tilt_amplitude": 0.01}, 1, 16.4),  # inclination, t 6.3
    ({"axis_tilt_amplitude": 0.01}, 7, 14.4),  # inclination, t 5.5
    ({"axis_tilt_amplitude": 0.01}, 15, 24.3),  # accelerometers, t 4.9
    ({"joint_band": (0.05, 0.3), "translation_amplitude": 0.3}, 3, 6.4),  # inclination
]


@pytest.mark.parametrize(("overrides", "seed", "seconds"), ONLINE_WRONG_BEFORE)
def test_online_robot_like_motion_right_signs_or_not_identifiable(overrides, seed, seconds):
    rec = robot(seed, **overrides)
    n = round(seconds * rec.rate)
    # as HingeTracker estimates online: its own online filters, the first second left out
    est = HingeAxisEstimator(rec.rate, AxisSettings(settle_time=1.0))
    est.update_batch(rec.gyr1[:n], rec.acc1[:n], rec.gyr2[:n], rec.acc2[:n])
    ax = est.estimate()
    if ax.identifiable:
        assert pairing(rec, ax) > 0.99, (ax.sign_source, ax.sign_evidence)
    else:
        assert ax.message


def test_online_inclination_within_the_axis_uncertainty_says_so():
    # the axis within 0.6° of horizontal: online, the axes fitted to the filters' ~1° error show
    # a 1.4° inclination with t 6 over the chunks — refused, naming why
    rec = robot(1, axis_tilt_amplitude=0.01)
    n = round(16.4 * rec.rate)
    est = HingeAxisEstimator(rec.rate, AxisSettings(settle_time=1.0))
    est.update_batch(rec.gyr1[:n], rec.acc1[:n], rec.gyr2[:n], rec.acc2[:n])
    ax = est.estimate()
    assert ax.sign_evidence["inclination"] > 3.0
    assert not ax.identifiable and ax.sign_source == "undecided"
    assert "within what the uncertainty of the axes can fake" in ax.message


# --- not a hinge pair ---------------------------------------------------------------------------


def not_hinge_pairs(seed: int) -> dict[str, tuple[np.ndarray, ...]]:
    a = simulate_hinge(duration=60.0, rate=100.0, seed=seed)
    b = simulate_hinge(duration=60.0, rate=100.0, seed=seed + 10)
    ball = simulate_hinge(duration=60.0, rate=100.0, seed=seed, wobble_rms=0.4)
    return {
        "files of two recordings": (a.gyr1, a.acc1, b.gyr2, b.acc2),
        "out of sync by 3 s": (a.gyr1[300:], a.acc1[300:], a.gyr2[:-300], a.acc2[:-300]),
        # both sensors turning freely on their segments by 0.4 rad RMS: a 3-DoF joint
        "3-DoF joint": (ball.gyr1, ball.acc1, ball.gyr2, ball.acc2),
    }


@pytest.mark.parametrize("seed", [0, 1])
def test_not_a_hinge_pair_is_said_so(seed):
    for name, arrays in not_hinge_pairs(seed).items():
        ax = estimate(*arrays, 100.0)
        assert not ax.identifiable, name
        assert ax.certainty == 0.0, name
        assert ax.message.startswith("not a hinge pair"), (name, ax.message)
        assert ax.residual_rms_deg > AxisSettings().max_hinge_residual_deg


def test_sensors_on_one_segment_are_refused():
    a = simulate_hinge(duration=60.0, rate=100.0, seed=0)
    same = simulate_hinge(
        duration=60.0, rate=100.0, seed=0, axis1=(0, 0, 1), lever1=(0.1, 0.1, 0.1)
    )
    ax = estimate(a.gyr1, a.acc1, same.gyr1, same.acc1, 100.0)
    assert not ax.identifiable
    assert "both sensors on one segment" in ax.message


def test_heading_std_reports_what_the_axis_uncertainty_does_to_delta():
    rec = simulate_hinge(duration=60.0, rate=100.0, seed=1)
    ax = estimate(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, 100.0)
    assert 0.0 < ax.heading_std_deg < 2.0
    # segment 1 fixed: the azimuth of axis1 trades against δ, so δ is as uncertain as the axis
    rec = simulate_hinge(
        duration=60.0, rate=100.0, seed=0, heading_amplitude=0.0, tilt_amplitude=0.0
    )
    ax = estimate(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, 100.0)
    assert ax.heading_std_deg > 5.0


def test_soft_mounting_is_still_a_hinge():
    for seed in (0, 1):
        rec = simulate_hinge(duration=60.0, rate=100.0, seed=seed, wobble_rms=0.05)
        ax = estimate(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, 100.0)
        assert ax.identifiable, ax.message
        assert 0.5 < ax.hinge_fit <= 1.0


@pytest.mark.parametrize("causal", [False, True])
def test_track_refuses_a_pair_that_is_not_a_hinge(causal):
    g1, a1, g2, a2 = not_hinge_pairs(0)["files of two recordings"]
    # causally the online estimate says so as it finds it (a warning), then track() refuses
    said = pytest.warns(MagfreeWarning, match="not a hinge pair") if causal else nullcontext()
    with said, pytest.raises(ValueError, match="not a hinge pair") as info:
        magfree.track(g1, a1, g2, a2, 100.0, causal=causal)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("causal", [False, True])
def test_track_refuses_axes_it_cannot_identify(causal):
    rec = simulate_hinge(duration=30.0, rate=100.0, seed=0, phases=(("rest", 30.0),))
    with pytest.raises(ValueError, match="not identifiable") as info:
        magfree.track(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, 100.0, causal=causal)
    assert "\n" not in str(info.value)
    assert "()" not in str(info.value)  # never an empty reason


def test_streaming_tracker_says_once_that_it_is_not_a_hinge_pair():
    g1, a1, g2, a2 = not_hinge_pairs(0)["files of two recordings"]
    tr = magfree.HingeTracker(100.0)
    with pytest.warns(MagfreeWarning, match="not a hinge pair") as record:
        out = tr.update_batch(g1, a1, g2, a2)
    assert sum("not a hinge pair" in str(w.message) for w in record) == 1
    assert np.isnan(out).all()  # no joint angle
    assert not tr.axes_converged
    assert tr.axes is not None and not tr.axes.hinge_pair
    assert "not a hinge pair" in tr.axes_status()


def test_streaming_tracker_says_why_it_has_no_axes():
    rec = simulate_hinge(duration=30.0, rate=100.0, seed=0, phases=(("rest", 30.0),))
    tr = magfree.HingeTracker(100.0)
    tr.update_batch(rec.gyr1[:50], rec.acc1[:50], rec.gyr2[:50], rec.acc2[:50])
    assert "no estimate" in tr.axes_status()
    tr.update_batch(rec.gyr1[50:], rec.acc1[50:], rec.gyr2[50:], rec.acc2[50:])
    assert not tr.axes_converged
    assert "barely moved" in tr.axes_status()


def test_online_axes_converge_or_say_why():
    converged = 0
    for seed in range(6):
        rec = simulate_hinge(duration=30.0, rate=100.0, seed=seed)
        try:
            with warnings.catch_warnings(record=True) as said:
                warnings.simplefilter("always", MagfreeWarning)
                r = magfree.track(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, 100.0, causal=True)
        except ValueError as exc:  # measured: seed 0, axis std 3.4° after 30 s
            assert "axis std" in str(exc)
            continue
        assert any("estimated online; output from" in str(w.message) for w in said)
        converged += 1
        first = int(np.argmax(np.isfinite(r.quat_rel[:, 0])))
        # measured 4.4–22.4 s: the online orientations of the first seconds are less accurate
        assert first / 100.0 <= 25.0
        assert np.isfinite(r.quat_rel[first:, 0]).all()
        # … and so are the online axes: up to 5.4° off (offline: < 1°)
        assert math.degrees(math.acos(min(1.0, abs(float(r.axis1 @ rec.axis1))))) < 6.0
        assert pairing(rec, r.axes) > 0.99
    assert converged >= 4


def test_cli_stream_fails_with_the_reason_when_the_axes_never_converge(monkeypatch, capsys):
    import io

    from magfree.app import cli

    g1, a1, g2, a2 = not_hinge_pairs(0)["files of two recordings"]
    cols = [f"imu{k}_{s}_{c}" for k in (1, 2) for s in ("gyr", "acc") for c in "xyz"]
    rows = np.hstack((g1, a1, g2, a2))[:3000]
    text = ",".join(cols) + "\n" + "\n".join(",".join(f"{v:.6f}" for v in r) for r in rows)
    monkeypatch.setattr("sys.stdin", io.StringIO(text + "\n"))
    assert cli.main(["stream", "--rate", "100"]) == 1
    err = capsys.readouterr().err
    assert "magfree: error: hinge axes not identifiable" in err
    assert "not a hinge pair" in err
