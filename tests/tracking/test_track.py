import warnings

import numpy as np
import pytest
import vqf

import magfree
from magfree import quat
from magfree.evaluation import evaluate
from magfree.inputs.quality import MagfreeWarning
from magfree.sim import simulate
from magfree.sim.simulate import simulate_hinge
from magfree.stages import joint


@pytest.fixture(scope="module")
def ten_minutes():
    # non-vertical hinge, axes not along any sensor axis, at 100 Hz
    return simulate_hinge(duration=600.0, rate=100.0, seed=3)


def _errors(rec, result):
    return evaluate.orientation_error_deg(rec.quat_rel, result.quat_rel)


@pytest.mark.parametrize("causal", [False, True])
def test_ten_minutes_accurate_and_drift_free(ten_minutes, causal):
    rec = ten_minutes
    r = magfree.track(
        rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2, causal
    )
    err = _errors(rec, r)
    assert evaluate.summarize(err, rec.rate).mean <= 1.0
    minute = int(60 * rec.rate)
    after_convergence = np.mean([err[k * minute : (k + 1) * minute].mean() for k in (1, 2, 3)])
    assert err[-minute:].mean() <= after_convergence + 0.1  # no drift
    assert r.quat_rel.shape == (rec.t.size, 4) and r.joint_angle.shape == (rec.t.size,)
    assert np.all((r.rating >= 0) & (r.rating <= 1))
    # the joint angle follows the truth (same decomposition, same hinge frames)
    true_angle = magfree.stages.joint.joint_angle(rec.quat_rel, r.axis1, r.axis2)
    d = np.degrees(np.angle(np.exp(1j * (r.joint_angle - true_angle))))
    assert np.mean(np.abs(d[minute:])) < 1.5


def test_kc_close_to_the_heading_oracle_floor(ten_minutes):
    rec = ten_minutes
    r = magfree.track(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2)
    floor = evaluate.oracle_quat_rel(r.quat1, r.quat2, rec.quat_rel)
    kc = evaluate.summarize(_errors(rec, r), rec.rate).mean
    fl = evaluate.summarize(evaluate.orientation_error_deg(rec.quat_rel, floor), rec.rate).mean
    assert kc - fl < 0.1


@pytest.mark.parametrize("seed", [0, 1])
def test_the_repoimu_like_pendulum_stays_at_its_floor(seed):
    # issue 11's pendulum case (simulate.PENDULUM_MOTION): a planar double pendulum, the hinge
    # horizontal throughout; offline within 0.1° of the heading-oracle floor, causal close
    rec = simulate_hinge(duration=40.0, rate=100.0, seed=seed, **simulate.PENDULUM_MOTION)
    for causal, margin in ((False, 0.1), (True, 0.15)):
        r = magfree.track(
            rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2, causal
        )
        floor = evaluate.oracle_quat_rel(r.quat1, r.quat2, rec.quat_rel)
        kc = evaluate.summarize(_errors(rec, r), rec.rate).mean
        fl = evaluate.summarize(evaluate.orientation_error_deg(rec.quat_rel, floor), rec.rate)
        assert kc - fl.mean < margin
    # with the wrong heading the error is far from the floor: the test can fail
    wrong = quat.rotate(quat.from_axis_angle([0, 0, 1], 0.3), rec.axis2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MagfreeWarning)
        r = magfree.track(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, wrong)
    assert evaluate.summarize(_errors(rec, r), rec.rate).mean > fl.mean + 1.0


def test_wrong_axes_make_it_worse(ten_minutes):
    # the constraint must matter: the test above cannot pass with any axis
    rec = ten_minutes
    wrong = quat.rotate(quat.from_axis_angle([0, 0, 1], 0.6), rec.axis2)
    with pytest.warns(MagfreeWarning) as said:  # and it is said, twice: the fit and by how far
        r = magfree.track(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, wrong)
    messages = [str(w.message) for w in said]
    assert any("do not fit the motion" in m for m in messages)
    assert any("26." in m and "check the axes" in m for m in messages)
    assert not r.axes_refinement.refined and r.axes_refinement.contradicted
    assert evaluate.summarize(_errors(rec, r), rec.rate).mean > 3.0


@pytest.mark.parametrize("rate", [40.0, 90.9, 125.0, 1000.0])
def test_any_rate(rate):
    rec = simulate_hinge(duration=40.0, rate=rate, seed=5)
    r = magfree.track(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rate, rec.axis1, rec.axis2)
    assert evaluate.summarize(_errors(rec, r), rate).mean < 2.0


def test_baselines_equal_vqf_run_directly():
    rec = simulate_hinge(duration=30.0, rate=100.0, seed=2, magnetometer=True)
    Ts = 1.0 / rec.rate
    six = magfree.track(
        rec.gyr1,
        rec.acc1,
        rec.gyr2,
        rec.acc2,
        rec.rate,
        rec.axis1,
        rec.axis2,
        method="6d",
        initial_quat_rel=rec.quat_rel[0],
    )
    q1 = vqf.offlineVQF(rec.gyr1, rec.acc1, None, Ts)["quat6D"]
    q2 = vqf.offlineVQF(rec.gyr2, rec.acc2, None, Ts)["quat6D"]
    assert np.allclose(six.quat1, q1) and np.allclose(six.quat2, q2)
    delta0 = quat.heading(quat.multiply(quat.multiply(q1[0], rec.quat_rel[0]), quat.conj(q2[0])))
    expected = quat.multiply(quat.multiply(quat.conj(q1), quat.rot_z(delta0)), q2)
    assert np.allclose(quat.relative_angle(expected, six.quat_rel), 0, atol=1e-7)
    # at sample 0 only the 6D inclination errors remain
    assert np.degrees(quat.relative_angle(rec.quat_rel[0], six.quat_rel[0])) < 2.0

    nine = magfree.track(
        rec.gyr1,
        rec.acc1,
        rec.gyr2,
        rec.acc2,
        rec.rate,
        rec.axis1,
        rec.axis2,
        method="9d",
        mag1=rec.mag1,
        mag2=rec.mag2,
    )
    p1 = vqf.offlineVQF(rec.gyr1, rec.acc1, rec.mag1, Ts)["quat9D"]
    p2 = vqf.offlineVQF(rec.gyr2, rec.acc2, rec.mag2, Ts)["quat9D"]
    expected = quat.multiply(quat.conj(p1), p2)
    assert np.allclose(quat.relative_angle(expected, nine.quat_rel), 0, atol=1e-7)

    causal = magfree.track(
        rec.gyr1,
        rec.acc1,
        rec.gyr2,
        rec.acc2,
        rec.rate,
        rec.axis1,
        rec.axis2,
        True,
        method="9d",
        mag1=rec.mag1,
        mag2=rec.mag2,
    )
    f1 = vqf.VQF(Ts)
    assert np.allclose(causal.quat1, f1.updateBatch(rec.gyr1, rec.acc1, rec.mag1)["quat9D"])


def test_causal_output_depends_only_on_the_past():
    rec = simulate_hinge(duration=30.0, rate=50.0, seed=4)
    k = 900
    full = magfree.track(
        rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2, True
    )
    cut = magfree.track(
        rec.gyr1[: k + 1],
        rec.acc1[: k + 1],
        rec.gyr2[: k + 1],
        rec.acc2[: k + 1],
        rec.rate,
        rec.axis1,
        rec.axis2,
        True,
    )
    assert np.allclose(full.quat_rel[: k + 1], cut.quat_rel, atol=1e-12, equal_nan=True)
    assert np.allclose(full.heading_offset[: k + 1], cut.heading_offset, atol=1e-12, equal_nan=True)


BAD = [
    ({"gyr1": np.zeros((10, 2))}, "gyr1: must have shape \\(N, 3\\)"),
    ({"acc2": np.zeros((9, 3))}, "unequal numbers of samples"),
    ({"gyr2": np.full((10, 3), np.nan)}, "gyr2: every sample is NaN"),
    ({"acc1": np.full((10, 3), np.inf)}, "acc1: 10 sample\\(s\\) are infinite"),
    ({"rate": 0.0}, "rate: must be positive"),
    ({"rate": "fast"}, "rate: must be a number"),
    ({"axis1": (0, 0, 0)}, "axis1: has zero length"),
    ({"axis2": (1, 0)}, "axis2: must be three numbers"),
    ({"axis1": None}, "axis1/axis2: give both axes, or neither"),
    ({"method": "8d"}, "method: must be"),
    ({"method": "6d"}, "initial_quat_rel"),
    ({"method": "9d"}, "mag1 and mag2"),
]


@pytest.mark.parametrize(("change", "message"), BAD)
def test_bad_input_names_the_argument(change, message):
    args = {
        "gyr1": np.zeros((10, 3)),
        "acc1": np.tile([0, 0, 9.81], (10, 1)),
        "gyr2": np.zeros((10, 3)),
        "acc2": np.tile([0, 0, 9.81], (10, 1)),
        "rate": 100.0,
        "axis1": (1, 0, 0),
        "axis2": (1, 0, 0),
    }
    method = change.pop("method", "kc")
    args.update(change)
    with pytest.raises(ValueError, match=message):
        magfree.track(**args, method=method)


def test_settings_are_validated():
    with pytest.raises(ValueError, match=r"Settings\.estimation_rate"):
        magfree.Settings(estimation_rate=0)
    with pytest.raises(ValueError, match=r"Settings\.gauss_newton_steps"):
        magfree.Settings(gauss_newton_steps=-1)


@pytest.mark.parametrize("causal", [False, True])
def test_axes_estimated_when_not_given(causal):
    rec = simulate_hinge(duration=90.0, rate=100.0, seed=11)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", MagfreeWarning)
        r = magfree.track(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, causal=causal)
    issued = [str(w.message) for w in caught if issubclass(w.category, MagfreeWarning)]
    assert issued == list(r.warnings)  # causally the late start is warned of, as it is returned
    assert r.axes is not None and r.axes.identifiable
    sign = np.sign(r.axis1 @ rec.axis1)
    assert np.degrees(np.arccos(min(1.0, sign * (r.axis1 @ rec.axis1)))) < 1.0
    assert np.degrees(np.arccos(min(1.0, sign * (r.axis2 @ rec.axis2)))) < 1.0
    err = evaluate.orientation_error_deg(rec.quat_rel, r.quat_rel)
    assert np.nanmean(err[rec.t > 30]) < 1.5
    if causal:
        assert np.isnan(r.quat_rel[0]).all()  # no output before the axes converged
        assert any("hinge axes estimated online" in w for w in r.warnings)
        tr = magfree.HingeTracker(rec.rate)
        q = np.array(
            [
                tr.update(*(x[k] for x in (rec.gyr1, rec.acc1, rec.gyr2, rec.acc2)))
                for k in range(len(rec.t))
            ]
        )
        assert np.array_equal(np.isnan(q), np.isnan(r.quat_rel))
        sign = np.sign(np.sum(q * r.quat_rel, axis=1))[:, None]
        assert np.nanmax(np.abs(q * sign - r.quat_rel)) <= 1e-9
        assert tr.axes_converged


def test_hinge_projection_removes_soft_tissue_wobble():
    rec = simulate_hinge(duration=60.0, rate=100.0, seed=2, wobble_rms=0.04)
    r = magfree.track(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2)

    def mean(q):
        return evaluate.summarize(evaluate.orientation_error_deg(rec.quat_rel, q), rec.rate).mean

    floor = mean(evaluate.oracle_quat_rel(r.quat1, r.quat2, rec.quat_rel))
    # the segments form a perfect hinge, the sensors wobble: below the heading-oracle floor
    assert mean(r.quat_rel_hinge) < 0.8 * floor < mean(r.quat_rel)
    assert np.allclose(joint.residual(r.quat_rel_hinge, r.axis1, r.axis2), 0.0, atol=1e-7)


@pytest.mark.parametrize("causal", [False, True])
def test_given_axes_that_do_not_fit_the_motion_are_warned_of(causal):
    rec = simulate_hinge(duration=30.0, rate=100.0, seed=5)
    args = (rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2)
    r = magfree.track(*args, causal=causal)  # right axes: no word (unexpected warnings fail)
    assert not any("do not fit" in w for w in r.warnings)
    # each axis given in the other sensor's frame (median residual 23°, error 160–170°): the
    # gyroscopes fit the axes the other way round, refused (magfree.inputs.pairing)
    swapped = (rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis2, rec.axis1)
    with pytest.raises(ValueError, match="axis1/axis2 fit the other sensors"):
        magfree.track(*swapped, causal=causal)
    # axis1's vector given for axis2 too (in S2, where it is not the axis): median residual 60°
    wrong = (rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis1)
    with warnings.catch_warnings(record=True) as said:  # (wrong axes look vertical too)
        warnings.simplefilter("always", MagfreeWarning)
        r = magfree.track(*wrong, causal=causal)
    assert any("the given hinge axes do not fit the motion" in str(w.message) for w in said)
    assert any("do not fit" in w for w in r.warnings)


@pytest.mark.parametrize("causal", [False, True])
def test_axis_settings_reach_track_through_settings(causal):
    # Settings.axes is the one place the axis estimation is set, offline and online: a residual
    # limit no real hinge meets makes the same motion "not a hinge pair"
    rec = simulate_hinge(duration=60.0, rate=100.0, seed=11)
    args = (rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate)
    strict = magfree.Settings(axes=magfree.AxisSettings(max_hinge_residual_deg=1e-3))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", MagfreeWarning)  # causally: each online estimate's note
        with pytest.raises(ValueError, match="not a hinge pair"):
            magfree.track(*args, causal=causal, settings=strict)
    assert all("not a hinge pair" in str(w.message) for w in caught)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MagfreeWarning)
        r = magfree.track(*args, causal=causal)
    assert r.axes is not None and r.axes.identifiable
    # given axes are judged against the same limit
    with pytest.warns(MagfreeWarning, match="do not fit the motion"):
        magfree.track(*args, rec.axis1, rec.axis2, causal, settings=strict)
    tr = magfree.HingeTracker(rec.rate, settings=strict)
    assert tr.settings.axes.max_hinge_residual_deg == 1e-3
    with pytest.raises(TypeError, match=r"Settings\.axes: must be a AxisSettings"):
        magfree.Settings(axes=magfree.FusionSettings())


def test_causal_result_is_the_tracker_chunk_under_one_naming():
    rec = simulate_hinge(duration=20.0, rate=100.0, seed=4)
    args = (rec.gyr1, rec.acc1, rec.gyr2, rec.acc2)
    r = magfree.track(*args, rec.rate, rec.axis1, rec.axis2, causal=True)
    tr = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2)
    tr.update_batch(*args)
    chunk = tr.last_chunk
    c = magfree.TrackResult.from_chunk(chunk, tr.axis1, tr.axis2, rec.rate)
    assert (c.method, c.causal, c.rate, c.n) == ("kc", True, rec.rate, len(rec.t))
    for name in ("quat_rel", "joint_angle", "heading_offset", "rating", "heading_std", "residual"):
        assert np.array_equal(getattr(c, name), getattr(r, name), equal_nan=True), name
    # heading_std and heading_variance mean the same on the result, the chunk and the tracker
    assert np.array_equal(chunk.heading_std, np.sqrt(chunk.heading_variance))
    assert np.allclose(r.heading_variance, chunk.heading_variance, rtol=1e-12, atol=0)
    assert tr.heading_std == pytest.approx(np.sqrt(tr.heading_variance), rel=1e-15)
    assert tr.heading_std == r.heading_std[-1]
