"""Tests of magfree.sim.simulate: physics of the synthetic hinge recordings, phases, options."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import vqf

from magfree import quat
from magfree.sim.simulate import (
    PENDULUM_MOTION,
    PHASE_NAMES,
    Recording,
    SimConfig,
    simulate_hinge,
)

from ..conftest import NOISE_FREE, inclination_error_deg

# every error source off: the signals are the ideal ones
CLEAN = NOISE_FREE
G_E = np.array([0.0, 0.0, 9.81])
ALL_PHASES = (
    ("motion", 5.0),
    ("rest", 5.0),
    ("vertical", 6.0),
    ("rest", 4.0),
    ("nojoint", 5.0),
    ("motion", 5.0),
)


@pytest.fixture(scope="module")
def rec_default() -> Recording:
    return simulate_hinge(duration=60.0, rate=100.0, seed=0)


@pytest.fixture(scope="module")
def rec_clean() -> Recording:
    return simulate_hinge(duration=60.0, rate=100.0, seed=0, **CLEAN)


@pytest.fixture(scope="module")
def rec_fast_clean() -> Recording:
    """1 kHz, for finite-difference checks whose error shrinks with the sample time."""
    return simulate_hinge(duration=10.0, rate=1000.0, seed=1, **CLEAN)


@pytest.fixture(scope="module")
def rec_phases() -> Recording:
    return simulate_hinge(rate=1000.0, seed=3, phases=ALL_PHASES, **CLEAN)


def _strapdown(q0: np.ndarray, gyr: np.ndarray, rate: float) -> np.ndarray:
    """Integrate ``q_k = q_{k-1} ⊗ exp(gyr_k·Ts/2)`` (VQF's step) from ``q0``; ``(N, 4)``.

    ``gyr[0]`` (the interval before ``t[0]``) is not used: the result starts with ``q0``.
    """
    steps = quat.from_rotvec(gyr / rate)
    out = np.empty((len(gyr), 4))
    q = tuple(q0)
    out[0] = q
    for k in range(1, len(gyr)):
        q = quat.multiply_1(*q, *steps[k])
        out[k] = q
    return out


def _angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle (rad) between rows of unit vectors."""
    return np.arccos(np.clip(np.sum(a * b, axis=-1), -1.0, 1.0))


# --- shapes, types, reproducibility -------------------------------------------------------------


def test_shapes_and_dtypes(rec_default: Recording) -> None:
    n = 6000
    assert rec_default.rate == 100.0
    assert rec_default.t.shape == (n,)
    np.testing.assert_allclose(rec_default.t, np.arange(n) / 100.0)
    for name in ("gyr1", "acc1", "gyr2", "acc2", "pos1", "pos2", "gyr_bias1", "gyr_bias2"):
        arr = getattr(rec_default, name)
        assert arr.shape == (n, 3), name
        assert arr.dtype == np.float64, name
        assert np.all(np.isfinite(arr)), name
    for name in ("quat1", "quat2", "quat_rel", "sensor_quat1", "sensor_quat2"):
        arr = getattr(rec_default, name)
        assert arr.shape == (n, 4), name
        assert arr.dtype == np.float64, name
        np.testing.assert_allclose(np.linalg.norm(arr, axis=1), 1.0, atol=1e-12)
    assert rec_default.joint_angle.shape == (n,)
    assert rec_default.joint_angle.dtype == np.float64
    for name in ("axis1", "axis2"):
        axis = getattr(rec_default, name)
        assert axis.shape == (3,)
        assert np.linalg.norm(axis) == pytest.approx(1.0)
        assert np.max(np.abs(axis)) < 0.95, "default axis should not be along a sensor axis"
    assert np.linalg.norm(rec_default.axis1 - rec_default.axis2) > 0.5
    assert rec_default.mag1 is None and rec_default.mag2 is None
    assert rec_default.phases == [("motion", 0.0, 60.0)]


def test_reproducible_by_seed() -> None:
    a = simulate_hinge(duration=10.0, seed=7, magnetometer=True, wobble_rms=0.02)
    b = simulate_hinge(duration=10.0, seed=7, magnetometer=True, wobble_rms=0.02)
    c = simulate_hinge(duration=10.0, seed=8, magnetometer=True, wobble_rms=0.02)
    for f in dataclasses.fields(Recording):
        va, vb = getattr(a, f.name), getattr(b, f.name)
        if isinstance(va, np.ndarray):
            assert np.array_equal(va, vb), f.name
            if f.name not in ("t", "axis1", "axis2", "quat_rel_zero"):
                assert not np.array_equal(va, getattr(c, f.name)), f.name
        else:
            assert va == vb, f.name


def test_config_object_and_overrides_agree() -> None:
    cfg = SimConfig(joint_amplitude=0.3, tilt_amplitude=0.1)
    a = simulate_hinge(duration=5.0, config=cfg)
    b = simulate_hinge(duration=5.0, joint_amplitude=0.3, tilt_amplitude=0.1)
    c = simulate_hinge(duration=5.0, config=SimConfig(joint_amplitude=0.3), tilt_amplitude=0.1)
    assert a.config == b.config == c.config
    assert np.array_equal(a.gyr2, b.gyr2) and np.array_equal(a.gyr2, c.gyr2)
    assert np.ptp(a.joint_angle) <= 0.6 + 1e-12  # peak amplitude is a hard bound
    with pytest.raises(TypeError):
        simulate_hinge(duration=5.0, no_such_field=1.0)


@pytest.mark.parametrize(
    "bad",
    [
        {"phases": (("walk", 10.0),)},
        {"phases": (("motion", -1.0),)},
        {"phases": ()},
        {"joint_band": (1.0, 0.5)},
        {"axis1": (0.0, 0.0, 0.0)},
        {"wobble_rms": -0.1},
        {"axis_tilt_amplitude": -0.1},
        {"pivot_distance": 0.0},
        # the pivot's direction is lever1's part off the hinge: none, all-NaN signals before
        {"pivot_distance": 0.35, "lever1": (0.0, 0.0, 0.0)},
        {"pivot_distance": 0.35, "lever1": (0.36, 0.8, 0.48)},  # along the default axis1
        {"quat_rel_zero": (1.0, 0.0, 0.0, 0.0)},  # does not map the default axis2 onto axis1
    ],
)
def test_invalid_config_raises(bad: dict) -> None:
    with pytest.raises(ValueError):
        SimConfig(**bad)


def test_error_sources_are_independent_streams(
    rec_default: Recording, rec_clean: Recording
) -> None:
    # the same seed gives the same motion whatever the noise settings: the truth is identical
    assert np.array_equal(rec_default.quat1, rec_clean.quat1)
    assert np.array_equal(rec_default.quat2, rec_clean.quat2)
    with_mag = simulate_hinge(duration=60.0, rate=100.0, seed=0, magnetometer=True)
    assert np.array_equal(with_mag.gyr1, rec_default.gyr1)
    assert np.array_equal(with_mag.acc2, rec_default.acc2)


# --- gyroscope ----------------------------------------------------------------------------------


@pytest.mark.parametrize("wobble", [0.0, 0.05])
def test_strapdown_integration_reproduces_sensor_orientation(wobble: float) -> None:
    rec = simulate_hinge(duration=60.0, rate=100.0, seed=2, wobble_rms=wobble, **CLEAN)
    for gyr, q_sensor, q_segment in (
        (rec.gyr1, rec.sensor_quat1, rec.quat1),
        (rec.gyr2, rec.sensor_quat2, rec.quat2),
    ):
        integrated = _strapdown(q_sensor[0], gyr, rec.rate)
        assert quat.relative_angle(q_sensor, integrated).max() < 1e-9
        if wobble > 0:  # the signals come from the wobbling sensor, not from the segment
            assert quat.relative_angle(q_segment, integrated).max() > 0.5 * wobble


def test_vqf_estimate_after_sample_k_is_the_truth_at_t_k() -> None:
    # VQF turns its estimate by gyr[k], then corrects it with acc[k]: its estimate after sample
    # k must be the truth at t[k], not at t[k+1] (docs/conventions.md, "Sample instants").
    # Sensor 2 turns fast with the joint; at 40 Hz one sample is several degrees.
    rate = 40.0
    rec = simulate_hinge(duration=30.0, rate=rate, seed=5, **CLEAN)
    est = vqf.VQF(1.0 / rate).updateBatch(rec.gyr2, rec.acc2)["quat6D"]

    def error(q_truth: np.ndarray, q_est: np.ndarray) -> float:
        # against the truth in VQF's frame: the two differ by a constant heading (no bias)
        psi = quat.heading(quat.multiply(q_est, quat.conj(q_truth)))
        delta = np.angle(np.mean(np.exp(1j * psi)))
        q_e = quat.multiply(quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), delta), q_truth)
        return float(np.degrees(quat.relative_angle(q_est, q_e))[int(5 * rate) :].mean())

    aligned = error(rec.quat2, est)
    assert aligned < 0.5 * error(rec.quat2[1:], est[:-1])  # the truth read one sample later
    assert aligned < 0.5 * error(rec.quat2[:-1], est[1:])  # ... one sample earlier


@pytest.mark.parametrize("rate", [40.0, 200.0])
def test_sync_finds_no_offset_between_simulated_gyroscopes_and_truth(rate: float) -> None:
    from magfree.evaluation import sync

    rec = simulate_hinge(duration=30.0, rate=rate, seed=5)
    off = sync.estimate_truth_offset([rec.gyr1, rec.gyr2], [rec.quat1, rec.quat2], rate)
    assert off.ok and abs(off.offset_s) < 0.05 / rate, off


def test_gyro_is_body_rate_in_sensor_frame() -> None:
    # pure heading rotation: the rate seen in E must be vertical and equal to dψ/dt
    rec = simulate_hinge(
        duration=20.0,
        seed=4,
        tilt_amplitude=0.0,
        translation_amplitude=0.0,
        joint_amplitude=0.0,
        **CLEAN,
    )
    gyr_e = quat.rotate(rec.quat1[1:], rec.gyr1[1:])  # sample k: the interval (t[k-1], t[k]]
    psi = quat.heading(quat.multiply(rec.quat1, quat.conj(rec.quat1[0])))
    assert np.abs(gyr_e[:, :2]).max() < 1e-9
    np.testing.assert_allclose(gyr_e[:, 2], np.diff(np.unwrap(psi)) * rec.rate, atol=1e-9)
    assert np.abs(gyr_e[:, 2]).max() > 0.1  # the heading really moved


def test_gyro_hinge_kinematics(rec_fast_clean: Recording) -> None:
    # ω2 - R_S2_S1 ω1 = θ̇·axis2 (relative rate of a hinge), to O(Ts²) with interval-mean rates
    rec = rec_fast_clean
    theta = rec.joint_angle
    q_rel_mid = quat.multiply(
        quat.from_axis_angle(rec.axis1, 0.5 * (theta[1:] + theta[:-1])), rec.quat_rel_zero
    )
    # gyroscope sample k is the mean rate over (t[k-1], t[k]]
    w_rel = rec.gyr2[1:] - quat.rotate(quat.conj(q_rel_mid), rec.gyr1[1:])
    expected = np.diff(theta)[:, None] * rec.rate * rec.axis2
    assert np.abs(w_rel - expected).max() < 1e-5
    assert np.abs(np.diff(theta) * rec.rate).max() > 1.0


# --- accelerometer ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "setting",
    [
        {"duration": 10.0},
        {"duration": 10.0, "wobble_rms": 0.05},
        {"phases": ALL_PHASES},  # through the blends of the time warp
        {"duration": 10.0, **PENDULUM_MOTION},  # the joint centre swings
    ],
    ids=["motion", "wobble", "phases", "pendulum"],
)
def test_acc_is_second_derivative_of_position_plus_gravity(setting: dict) -> None:
    rec = simulate_hinge(rate=1000.0, seed=1, **setting, **CLEAN)
    for pos, q_sensor, acc in (
        (rec.pos1, rec.sensor_quat1, rec.acc1),
        (rec.pos2, rec.sensor_quat2, rec.acc2),
    ):
        p_dd = (pos[2:] - 2.0 * pos[1:-1] + pos[:-2]) * rec.rate**2
        model = quat.rotate(q_sensor[1:-1], acc[1:-1]) - G_E
        assert np.abs(p_dd - model).max() < 1e-3  # central difference error O(Ts²)
        assert np.abs(model).max() > 1.0  # there is motion acceleration


def test_sensors_share_the_joint_centre(rec_default: Recording) -> None:
    cfg = rec_default.config
    centre1 = rec_default.pos1 - quat.rotate(rec_default.quat1, cfg.lever1)
    centre2 = rec_default.pos2 - quat.rotate(rec_default.quat2, cfg.lever2)
    np.testing.assert_allclose(centre1, centre2, atol=1e-12)
    assert np.ptp(centre1, axis=0).min() > 0.05  # the joint centre translates


def test_acc_reads_plus_g_up_at_rest() -> None:
    rec = simulate_hinge(duration=20.0, seed=5, phases=(("rest", 20.0),), **CLEAN)
    for q, acc in ((rec.quat1, rec.acc1), (rec.quat2, rec.acc2)):
        np.testing.assert_allclose(acc, quat.rotate(quat.conj(q), G_E), atol=1e-12)
        np.testing.assert_allclose(quat.rotate(q, acc), np.broadcast_to(G_E, acc.shape), atol=1e-12)


# --- hinge truth --------------------------------------------------------------------------------


def test_hinge_truth_is_consistent(rec_default: Recording) -> None:
    r = rec_default
    np.testing.assert_allclose(
        quat.rotate(r.quat_rel, r.axis2), np.tile(r.axis1, (6000, 1)), atol=1e-12
    )
    assert quat.relative_angle(quat.multiply(quat.conj(r.quat1), r.quat2), r.quat_rel).max() < 1e-12
    built = quat.multiply(quat.from_axis_angle(r.axis1, r.joint_angle), r.quat_rel_zero)
    assert quat.relative_angle(built, r.quat_rel).max() < 1e-12
    assert np.ptp(r.joint_angle) > 0.5
    assert np.all(r.sensor_quat1 == r.quat1) and np.all(r.sensor_quat2 == r.quat2)


def test_default_zero_pose_is_straight(rec_default: Recording) -> None:
    r, cfg = rec_default, rec_default.config
    a1 = r.axis1
    lever2_in_s1 = quat.rotate(r.quat_rel_zero, cfg.lever2)
    perp1 = np.asarray(cfg.lever1) - (np.asarray(cfg.lever1) @ a1) * a1
    perp2 = lever2_in_s1 - (lever2_in_s1 @ a1) * a1
    cos = perp1 @ perp2 / np.linalg.norm(perp1) / np.linalg.norm(perp2)
    assert cos == pytest.approx(-1.0, abs=1e-12)


def test_given_zero_pose_is_used() -> None:
    cfg = SimConfig()
    a1, a2 = np.array(cfg.axis1), np.array(cfg.axis2)
    a1, a2 = a1 / np.linalg.norm(a1), a2 / np.linalg.norm(a2)
    q0 = quat.multiply(quat.from_axis_angle(a1, 0.7), quat.shortest_arc(a2, a1))
    rec = simulate_hinge(duration=5.0, config=dataclasses.replace(cfg, quat_rel_zero=tuple(q0)))
    built = quat.multiply(quat.from_axis_angle(a1, rec.joint_angle), q0)
    assert quat.relative_angle(built, rec.quat_rel).max() < 1e-12


def test_hinge_axis_non_vertical_in_motion(rec_default: Recording) -> None:
    axis_e = quat.rotate(rec_default.quat1, rec_default.axis1)
    from_vertical = np.degrees(np.arccos(np.abs(axis_e[:, 2])))
    assert from_vertical.mean() > 70.0
    assert np.ptp(from_vertical) > 10.0  # the axis does tilt


# --- phases ---------------------------------------------------------------------------------------


def test_phase_layout() -> None:
    phases = (("motion", 10.0), ("rest", 5.0), ("vertical", 5.0))
    full = simulate_hinge(seed=0, phases=phases)
    assert full.t[-1] == pytest.approx(19.99)
    assert full.phases == [("motion", 0.0, 10.0), ("rest", 10.0, 15.0), ("vertical", 15.0, 20.0)]
    cut = simulate_hinge(duration=11.0, seed=0, phases=phases)
    assert cut.phases == [("motion", 0.0, 10.0), ("rest", 10.0, 11.0)]
    longer = simulate_hinge(duration=30.0, seed=0, phases=phases)
    assert longer.phases[-1] == ("vertical", 15.0, 30.0)
    # cutting (even inside a blend) or extending changes nothing of the motion before the end
    for other in (cut, longer):
        m = min(len(other.t), len(full.t))
        for name in ("quat1", "quat2", "pos1", "pos2"):
            np.testing.assert_allclose(
                getattr(other, name)[:m], getattr(full, name)[:m], atol=1e-12
            )
    with pytest.raises(ValueError, match="shorter than transition"):
        SimConfig(phases=(("motion", 10.0), ("rest", 1.0)))
    SimConfig(phases=(("motion", 10.0), ("rest", 1.0)), transition=0.5)
    mask = full.phase_mask("rest")
    assert mask.sum() == 300  # 12 s … 15 s after the 2 s blend
    assert full.phase_mask("rest", settled=False).sum() == 500
    assert set(PHASE_NAMES) == {"motion", "rest", "vertical", "nojoint"}


def test_rest_is_still(rec_phases: Recording) -> None:
    r = rec_phases
    rest = r.phase_mask("rest")
    assert rest.sum() == 5000
    # gyroscope sample k covers (t[k-1], t[k]]: still where the interval before it is rest too
    # (the first settled sample's interval ends the blend, where the motion is not yet frozen)
    still = rest.copy()
    still[1:] &= rest[:-1]
    assert still.sum() == rest.sum() - sum(n == "rest" for n, _, _ in r.phases)
    assert np.abs(r.gyr1[still]).max() < 1e-12
    assert np.abs(r.gyr2[still]).max() < 1e-12
    for q, acc in ((r.quat1, r.acc1), (r.quat2, r.acc2)):
        np.testing.assert_allclose(acc[rest], quat.rotate(quat.conj(q[rest]), G_E), atol=1e-12)
    for name, start, end in r.phases:
        if name == "rest":
            inside = (r.t >= start + r.transition) & (r.t < end)
            assert np.ptp(r.joint_angle[inside]) == 0.0
            assert np.ptp(r.pos2[inside], axis=0).max() == 0.0


def test_rest_with_errors_is_bias_plus_noise() -> None:
    cfg = SimConfig(gyr_bias_walk=0.0)
    rec = simulate_hinge(rate=200.0, seed=6, phases=(("motion", 5.0), ("rest", 60.0)), config=cfg)
    rest = rec.phase_mask("rest")
    for gyr, bias in ((rec.gyr1, rec.gyr_bias1), (rec.gyr2, rec.gyr_bias2)):
        noise = gyr[rest] - bias[rest]
        std = cfg.gyr_noise_density * np.sqrt(rec.rate)
        np.testing.assert_allclose(noise.std(axis=0), std, rtol=0.05)
        np.testing.assert_allclose(noise.mean(axis=0), 0.0, atol=4 * std / np.sqrt(rest.sum()))
        assert np.linalg.norm(bias[0]) > 1e-4


def test_noise_and_bias_levels(rec_default: Recording, rec_clean: Recording) -> None:
    cfg = rec_default.config
    gyr_noise = rec_default.gyr1 - rec_clean.gyr1 - rec_default.gyr_bias1
    acc_noise = rec_default.acc2 - rec_clean.acc2
    np.testing.assert_allclose(gyr_noise.std(0), cfg.gyr_noise_density * 10.0, rtol=0.05)
    np.testing.assert_allclose(acc_noise.std(0), cfg.acc_noise_density * 10.0, rtol=0.05)
    walk = np.vstack(
        (np.diff(rec_default.gyr_bias1, axis=0), np.diff(rec_default.gyr_bias2, axis=0))
    )
    np.testing.assert_allclose(walk.std(0), cfg.gyr_bias_walk / 10.0, rtol=0.05)


def test_vertical_phase_holds_axis_vertical(rec_phases: Recording) -> None:
    r = rec_phases
    vertical = r.phase_mask("vertical")
    axis_e = quat.rotate(r.quat1[vertical], r.axis1)
    from_vertical = np.arccos(np.abs(axis_e[:, 2]))
    assert from_vertical.max() <= r.config.vertical_tilt + 1e-9
    assert np.degrees(from_vertical.max()) < 3.0
    assert np.ptp(r.joint_angle[vertical]) > 0.2  # the joint keeps moving
    assert np.abs(r.gyr1[vertical]).max() > 0.1  # and so does the body
    motion = r.phase_mask("motion")
    axis_m = quat.rotate(r.quat1[motion], r.axis1)
    assert np.degrees(np.arccos(np.abs(axis_m[:, 2]))).min() > 45.0


def test_nojoint_phase_freezes_joint_only(rec_phases: Recording) -> None:
    r = rec_phases
    nojoint = r.phase_mask("nojoint")
    assert nojoint.sum() == 3000
    assert np.ptp(r.joint_angle[nojoint]) == 0.0
    assert np.abs(r.gyr1[nojoint]).max() > 0.1
    rel_rate = r.gyr2[nojoint] - quat.rotate(quat.conj(r.quat_rel[nojoint]), r.gyr1[nojoint])
    assert np.abs(rel_rate).max() < 1e-9


def test_transitions_are_smooth(rec_phases: Recording) -> None:
    # at 1 kHz a rate or acceleration jump would show as one large sample-to-sample step; smooth
    # motion changes by far less per millisecond (bounds ~10x above the largest step seen)
    r = rec_phases
    for gyr, acc in ((r.gyr1, r.acc1), (r.gyr2, r.acc2)):
        assert np.abs(np.diff(gyr, axis=0)).max() < 0.1  # rad/s per ms
        assert np.abs(np.diff(acc, axis=0)).max() < 0.2  # m/s² per ms
    theta_rate = np.diff(r.joint_angle) * r.rate
    assert np.abs(np.diff(theta_rate)).max() < 0.1  # peak joint acceleration is below 50 rad/s²


# --- wobble ---------------------------------------------------------------------------------------


def test_wobble_breaks_the_hinge_by_its_amplitude() -> None:
    rms = np.radians(3.0)
    rec = simulate_hinge(duration=60.0, seed=9, wobble_rms=rms, **CLEAN)

    def rms_of(x: np.ndarray) -> float:
        return float(np.sqrt(np.mean(x**2)))

    for seg, sensor in ((rec.quat1, rec.sensor_quat1), (rec.quat2, rec.sensor_quat2)):
        assert rms_of(quat.relative_angle(seg, sensor)) == pytest.approx(rms, rel=0.25)
    # truth stays the perfect segment hinge; the sensors' relative orientation does not
    np.testing.assert_allclose(
        quat.rotate(rec.quat_rel, rec.axis2), np.tile(rec.axis1, (6000, 1)), atol=1e-12
    )
    sensor_rel = quat.multiply(quat.conj(rec.sensor_quat1), rec.sensor_quat2)
    misalign = _angle_between(quat.rotate(sensor_rel, rec.axis2), rec.axis1)
    assert 0.7 * rms < rms_of(misalign) < 2.0 * rms


# --- magnetometer ---------------------------------------------------------------------------------


def test_magnetometer_undisturbed_is_earth_field() -> None:
    dip = 1.1
    rec = simulate_hinge(
        duration=10.0,
        seed=0,
        magnetometer=True,
        mag_dip=dip,
        mag_dipoles=0,
        mag_drift_amplitude=0.0,
        **CLEAN,
    )
    assert rec.mag1.shape == (1000, 3) and rec.mag2.dtype == np.float64
    earth = np.array([np.cos(dip), 0.0, -np.sin(dip)])
    for q, mag in ((rec.quat1, rec.mag1), (rec.quat2, rec.mag2)):
        np.testing.assert_allclose(quat.rotate(q, mag), np.tile(earth, (1000, 1)), atol=1e-12)


def test_magnetometer_disturbed_varies_with_position_and_time() -> None:
    rec = simulate_hinge(duration=60.0, seed=0, magnetometer=True, **CLEAN)
    field1 = quat.rotate(rec.quat1, rec.mag1)
    field2 = quat.rotate(rec.quat2, rec.mag2)
    earth = np.array([np.cos(1.17), 0.0, -np.sin(1.17)])
    dev = np.linalg.norm(field1 - earth, axis=1)
    assert 0.01 < dev.mean() < 0.5
    assert np.ptp(np.linalg.norm(field1, axis=1)) > 0.01  # the norm changes: not a pure rotation
    assert np.abs(field1 - field2).max() > 1e-3  # the two sensors are at different places
    noisy = simulate_hinge(duration=60.0, seed=0, magnetometer=True)
    std = noisy.config.mag_noise_density * 10.0
    np.testing.assert_allclose((noisy.mag1 - rec.mag1).std(0), std, rtol=0.05)


# --- integration with VQF -------------------------------------------------------------------------


def test_vqf_recovers_inclination(rec_default: Recording) -> None:
    r = rec_default
    settled = r.t >= 5.0
    for gyr, acc, q_true, max_deg in (
        (r.gyr1, r.acc1, r.quat1, 1.0),
        (r.gyr2, r.acc2, r.quat2, 3.0),
    ):
        est = vqf.offlineVQF(gyr, acc, None, 1.0 / r.rate)["quat6D"]
        err = inclination_error_deg(q_true, est)[settled]
        assert err.mean() < 1.0
        assert err.max() < max_deg
    # the check can fail: gyroscope given in E instead of the sensor frame
    wrong = vqf.offlineVQF(quat.rotate(r.quat1, r.gyr1), r.acc1, None, 1.0 / r.rate)["quat6D"]
    assert inclination_error_deg(r.quat1, wrong)[settled].mean() > 5.0


def test_axis_tilt_amplitude_bounds_the_inclination_of_the_hinge_axis() -> None:
    # the pitch alone inclines the axis; the roll about it (tilt_amplitude/√2) does not
    rec = simulate_hinge(duration=60.0, seed=3, tilt_amplitude=0.8, axis_tilt_amplitude=0.02)
    a = quat.rotate(rec.quat1, rec.axis1)
    assert np.max(np.abs(np.arcsin(a[:, 2]))) <= 0.02 + 1e-9
    default = simulate_hinge(duration=60.0, seed=3, tilt_amplitude=0.8)
    a = quat.rotate(default.quat1, default.axis1)
    assert np.max(np.abs(np.arcsin(a[:, 2]))) > 0.1


def test_the_pendulum_swings_about_a_fixed_horizontal_pivot() -> None:
    rec = simulate_hinge(duration=30.0, seed=2, **PENDULUM_MOTION)
    cfg = rec.config
    axis_e = quat.rotate(rec.quat1, rec.axis1)  # the hinge stays horizontal, on one line
    assert np.abs(axis_e[:, 2]).max() < 1e-9 and np.ptp(axis_e, axis=0).max() < 1e-9
    lever = np.asarray(cfg.lever1)
    perp = lever - (lever @ rec.axis1) * rec.axis1
    r_pivot = cfg.pivot_distance * perp / np.linalg.norm(perp)
    centre = rec.pos1 - quat.rotate(rec.quat1, lever)
    pivot = centre + quat.rotate(rec.quat1, r_pivot)
    assert np.ptp(pivot, axis=0).max() < 1e-9  # fixed in the room
    assert np.ptp(centre, axis=0).max() > 0.1  # while the joint swings about it
    assert (pivot[0] - centre[0])[2] > 0.3  # above the joint
    # planar: segment 1 turns about the hinge axis only, segment 2 about it too
    w1_e = quat.rotate(rec.sensor_quat1, rec.gyr1 - rec.gyr_bias1)
    assert np.abs(np.cross(w1_e, axis_e[0])).max() < 0.05


# --- two-axis joints (dof=2) ----------------------------------------------------------------------


@pytest.mark.parametrize("middle", [(0.0, 0.0, 0.0), (0.05, 0.0, 0.25)], ids=["universal", "chain"])
def test_two_axis_truth_and_signals_are_consistent(middle) -> None:
    from magfree.stages.two_axis import TwoAxisJoint

    rec = simulate_hinge(
        duration=10.0, rate=1000.0, seed=6, dof=2, middle_length=middle, wobble_rms=0.02, **CLEAN
    )
    j1, j2, q0 = rec.axis1, rec.axis2, rec.quat_rel_zero
    assert abs(j1 @ quat.rotate(q0, j2)) < 1e-12  # default zero pose: a universal joint
    alpha, beta = rec.joint_angles.T
    model = quat.multiply(
        quat.multiply(quat.from_axis_angle(j1, alpha), q0), quat.from_axis_angle(j2, beta)
    )
    assert quat.relative_angle(model, rec.quat_rel).max() < 1e-9
    assert quat.relative_angle(quat.multiply(quat.conj(rec.quat1), rec.quat2), model).max() < 1e-9
    assert quat.relative_angle(rec.quat_middle, quat.from_axis_angle(j1, alpha)).max() < 1e-12
    assert np.ptp(alpha) > 1.0 and np.ptp(beta) > 1.0  # both angles move
    angles, res = TwoAxisJoint(j1, j2, q0).angles_and_residual(rec.quat_rel)
    np.testing.assert_allclose(angles, rec.joint_angles, atol=1e-9)
    assert np.abs(res).max() < 1e-9
    # the gyroscopes integrate to the sensors, the accelerometers are p̈ + g
    for gyr, q_sensor, pos, acc in (
        (rec.gyr1, rec.sensor_quat1, rec.pos1, rec.acc1),
        (rec.gyr2, rec.sensor_quat2, rec.pos2, rec.acc2),
    ):
        assert quat.relative_angle(q_sensor, _strapdown(q_sensor[0], gyr, rec.rate)).max() < 1e-9
        p_dd = (pos[2:] - 2.0 * pos[1:-1] + pos[:-2]) * rec.rate**2
        assert np.abs(p_dd - (quat.rotate(q_sensor[1:-1], acc[1:-1]) - G_E)).max() < 1e-3
    # the second joint centre sits on the middle segment, middle_length from the first
    centre1 = rec.pos1 - quat.rotate(rec.quat1, rec.config.lever1)
    centre2 = rec.pos2 - quat.rotate(rec.quat2, rec.config.lever2)
    q_mid = quat.multiply(rec.quat1, rec.quat_middle)
    np.testing.assert_allclose(centre2 - centre1, quat.rotate(q_mid, middle), atol=1e-12)


def test_two_axis_leaves_the_hinge_and_its_other_streams_alone() -> None:
    hinge = simulate_hinge(duration=5.0, seed=2)
    two = simulate_hinge(duration=5.0, seed=2, dof=2)
    assert hinge.joint_angles is None and hinge.quat_middle is None
    np.testing.assert_array_equal(hinge.gyr1, two.gyr1)  # segment 1 and its noise unchanged
    np.testing.assert_array_equal(hinge.joint_angle, two.joint_angle)
    with pytest.raises(ValueError, match="10° from parallel"):
        simulate_hinge(
            duration=5.0,
            dof=2,
            quat_rel_zero=tuple(quat.shortest_arc(SimConfig().axis2, SimConfig().axis1)),
        )
    with pytest.raises(ValueError, match="dof must be 1 or 2"):
        SimConfig(dof=3)
