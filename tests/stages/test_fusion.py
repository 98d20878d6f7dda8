import numpy as np
import pytest
import vqf

from magfree import quat
from magfree.sim.simulate import simulate_hinge
from magfree.stages import fusion, joint

from ..conftest import inclination_error_deg, random_quats


def test_fuse_is_vqf_offline_and_online():
    rec = simulate_hinge(duration=20.0, rate=50.0, seed=1, magnetometer=True)
    Ts = 1 / rec.rate
    off = fusion.fuse(rec.gyr1, rec.acc1, rec.rate)
    ref = vqf.offlineVQF(rec.gyr1, rec.acc1, None, Ts)
    assert np.array_equal(off.quat, ref["quat6D"])
    assert np.array_equal(off.rest, ref["restDetected"].astype(bool))
    on = fusion.fuse(rec.gyr1, rec.acc1, rec.rate, causal=True)
    assert np.array_equal(on.quat, vqf.VQF(Ts).updateBatch(rec.gyr1, rec.acc1)["quat6D"])
    nine = fusion.fuse(rec.gyr1, rec.acc1, rec.rate, mag=rec.mag1)
    assert np.array_equal(nine.quat, vqf.offlineVQF(rec.gyr1, rec.acc1, rec.mag1, Ts)["quat9D"])
    # the settings reach VQF, offline and online: the same as VQF given those parameters
    tuned = fusion.FusionSettings(tau_acc=1.0, rest_bias_estimation=False)
    params = {"tauAcc": 1.0, "restBiasEstEnabled": False, "motionBiasEstEnabled": True}
    assert tuned.vqf_params() == params
    got = fusion.fuse(rec.gyr1, rec.acc1, rec.rate, settings=tuned).quat
    assert np.array_equal(got, vqf.offlineVQF(rec.gyr1, rec.acc1, None, Ts, params)["quat6D"])
    got = fusion.fuse(rec.gyr1, rec.acc1, rec.rate, causal=True, settings=tuned).quat
    assert np.array_equal(got, vqf.VQF(Ts, **params).updateBatch(rec.gyr1, rec.acc1)["quat6D"])
    assert not np.array_equal(got, on.quat)  # (and they are not VQF's defaults)


@pytest.mark.parametrize(
    "bad",
    [{"tau_acc": -2.0}, {"tau_acc": 0}, {"tau_acc": float("nan")}, {"rest_bias_estimation": 1}],
)
def test_fusion_settings_refuse_what_vqf_would_abort_on(bad):
    # VQF asserts tau > 0 in C++ (the process aborts): refused before it is reached
    (name,) = bad
    with pytest.raises(ValueError, match=f"FusionSettings.{name}: must be"):
        fusion.FusionSettings(**bad)


@pytest.fixture(scope="module")
def clean_field():
    """60 s at 100 Hz, default sensor noise and bias, magnetometers in the earth field alone."""
    return simulate_hinge(
        duration=60.0,
        rate=100.0,
        seed=1,
        magnetometer=True,
        mag_dipoles=0,
        mag_drift_amplitude=0.0,
    )


@pytest.mark.parametrize(("causal", "mean_deg", "max_deg"), [(False, 0.5, 1.5), (True, 1.5, 4.0)])
def test_6d_orientation_has_the_true_inclination(clean_field, causal, mean_deg, max_deg):
    rec = clean_field
    settled = rec.t > 5.0
    for q_true, gyr, acc in ((rec.quat1, rec.gyr1, rec.acc1), (rec.quat2, rec.gyr2, rec.acc2)):
        q = fusion.fuse(gyr, acc, rec.rate, causal=causal).quat
        err = inclination_error_deg(q_true, q)[settled]
        assert err.mean() < mean_deg and err.max() < max_deg
        # … while its heading is its own: the 6D frame E is not the lab frame
        off = quat.heading(quat.multiply(q_true, quat.conj(q)))
        assert np.ptp(np.degrees(np.unwrap(off[settled]))) > 5.0


def test_9d_heading_is_magnetic_north_in_an_undisturbed_field(clean_field):
    # the simulator's lab frame has x to magnetic north; VQF's 9D frame is east-north-up,
    # i.e. the lab frame turned by +90° about the vertical
    rec = clean_field
    settled = rec.t > 5.0
    enu_from_lab = quat.rot_z(np.pi / 2)
    for q_true, gyr, acc, mag in (
        (rec.quat1, rec.gyr1, rec.acc1, rec.mag1),
        (rec.quat2, rec.gyr2, rec.acc2, rec.mag2),
    ):
        nine = fusion.fuse(gyr, acc, rec.rate, mag=mag).quat
        err = np.degrees(quat.relative_angle(quat.multiply(enu_from_lab, q_true), nine))
        assert err[settled].mean() < 1.5 and err[settled].max() < 5.0
        six = fusion.fuse(gyr, acc, rec.rate).quat  # the same without the magnetometer: lost
        err6 = np.degrees(quat.relative_angle(quat.multiply(enu_from_lab, q_true), six))
        assert err6[settled].mean() > 5.0


def test_rest_is_detected():
    rec = simulate_hinge(rate=100.0, seed=2, phases=(("motion", 20.0), ("rest", 20.0)))
    f = fusion.fuse(rec.gyr1, rec.acc1, rec.rate)
    assert f.rest[rec.t > 25].mean() > 0.9 and f.rest[rec.t < 19].mean() < 0.1


def test_online_fusion_per_sample_and_chunks_agree_with_one_causal_run():
    rec = simulate_hinge(duration=10.0, rate=50.0, seed=3)
    whole = fusion.fuse(rec.gyr1, rec.acc1, rec.rate, causal=True)
    one = fusion.OnlineFusion(rec.rate)
    per_sample = np.array([one.step(g, a) for g, a in zip(rec.gyr1, rec.acc1, strict=True)])
    chunked = fusion.OnlineFusion(rec.rate)
    parts = [chunked.run(rec.gyr1[a : a + 37], rec.acc1[a : a + 37]) for a in range(0, 500, 37)]
    np.testing.assert_allclose(per_sample, whole.quat, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.concatenate([q for q, _ in parts]), whole.quat, 0, 1e-12)
    assert np.array_equal(np.concatenate([r for _, r in parts]), whole.rest)
    assert one.rest == bool(whole.rest[-1])


def test_online_fusion_skips_and_restarts_keeping_the_bias():
    rec = simulate_hinge(duration=10.0, rate=50.0, seed=4)
    n = len(rec.gyr1)
    skipped = np.zeros(n, bool)
    skipped[200:260] = True
    reset = np.zeros(n, bool)
    reset[260] = True
    f = fusion.OnlineFusion(rec.rate)
    q, rest = f.run(rec.gyr1, rec.acc1, skipped, reset)
    assert np.isnan(q[200:260]).all() and not rest[200:260].any()
    ref = fusion.OnlineFusion(rec.rate)
    np.testing.assert_array_equal(ref.run(rec.gyr1[:200], rec.acc1[:200])[0], q[:200])
    bias = ref.bias
    ref.restart()
    assert np.array_equal(ref.bias, bias) and bias.any()  # the bias survives a restart
    np.testing.assert_array_equal(ref.run(rec.gyr1[260:], rec.acc1[260:])[0], q[260:])
    # after the restart the heading starts anew: not the continuation of one run
    assert not np.allclose(q[260:], fusion.fuse(rec.gyr1, rec.acc1, rec.rate, True).quat[260:])
    # … and the fresh filter finds the vertical again within a second
    assert inclination_error_deg(rec.quat1[310:], q[310:]).mean() < 1.5


def test_fuse_by_segments_and_fuse_finite():
    rec = simulate_hinge(duration=10.0, rate=50.0, seed=5)
    seg = fusion.fuse(rec.gyr1, rec.acc1, rec.rate, segments=[(0, 100), (150, 500)])
    assert np.isnan(seg.quat[100:150]).all()
    np.testing.assert_array_equal(
        seg.quat[150:], fusion.fuse(rec.gyr1[150:], rec.acc1[150:], rec.rate).quat
    )
    gyr = rec.gyr1.copy()
    gyr[100:150] = np.nan
    q = fusion.fuse_finite(gyr, rec.acc1, rec.rate)
    ok = np.isfinite(gyr).all(axis=1)
    assert np.isnan(q[~ok]).all()
    np.testing.assert_array_equal(q[ok], fusion.fuse(gyr[ok], rec.acc1[ok], rec.rate).quat)


def test_run_finite_leaves_out_the_rows_with_a_nan_without_restarting():
    rec = simulate_hinge(duration=10.0, rate=50.0, seed=6)
    gyr = rec.gyr1.copy()
    gyr[100:140, 1] = np.nan
    acc = rec.acc1.copy()
    acc[300] = np.nan
    ok = np.isfinite(gyr).all(axis=1) & np.isfinite(acc).all(axis=1)
    f = fusion.OnlineFusion(rec.rate)
    q = np.concatenate((f.run_finite(gyr[:120], acc[:120]), f.run_finite(gyr[120:], acc[120:])))
    assert np.isnan(q[~ok]).all() and np.isfinite(q[ok]).all()
    # the finite rows as one continuous causal run (no restart at the gap)
    whole = fusion.fuse(gyr[ok], acc[ok], rec.rate, causal=True).quat
    np.testing.assert_allclose(q[ok], whole, rtol=0, atol=1e-12)


def test_initial_heading_offset_makes_the_given_pose_at_sample_0(rng):
    a, b = random_quats(rng, 2)  # the sensors in a common frame: q_S1_S2 = inverse(a) ⊗ b
    h1, h2 = 2.5, -1.9  # each 6D frame with its own heading
    q1, q2 = quat.multiply(quat.rot_z(h1), a), quat.multiply(quat.rot_z(h2), b)
    q_rel = quat.multiply(quat.conj(a), b)
    delta = fusion.initial_heading_offset(q1, q2, q_rel)
    assert np.isclose(np.exp(1j * delta), np.exp(1j * (h1 - h2)))
    back = joint.relative_orientation(q1[None], q2[None], np.array([delta]))[0]
    assert quat.relative_angle(back, q_rel) < 1e-12
