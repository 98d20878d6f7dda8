"""The plausibility rule: full scale without overflow, units judged on the bulk, dead sensors;
and its use by the library (``track``, ``HingeTracker``), which warns where the CLI stops."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import magfree
from magfree import quat
from magfree.inputs import frame, frozen, plausibility
from magfree.inputs.quality import MagfreeWarning
from magfree.settings import Settings
from magfree.sim.simulate import simulate_hinge

# what track() also says of such input (tested in test_tracker): not the subject here
FIT_TOO = "ignore:the given hinge axes do not fit:magfree.inputs.quality.MagfreeWarning"


@pytest.fixture(scope="module")
def rec():
    return simulate_hinge(duration=30.0, rate=100.0, seed=7)


def _track(rec, gyr1=None, acc1=None, **kwargs):
    return magfree.track(
        rec.gyr1 if gyr1 is None else gyr1,
        rec.acc1 if acc1 is None else acc1,
        rec.gyr2,
        rec.acc2,
        rec.rate,
        rec.axis1,
        rec.axis2,
        **kwargs,
    )


def test_huge_values_do_not_overflow_the_check(rec):
    gyr = rec.gyr1.copy()
    gyr[[5, 9]] = [[1e300, 0, 0], [1e200, -1e308, 1e308]]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning (overflow) either
        j = plausibility.judge_unit(gyr, "gyr", "rad/s")
    assert np.flatnonzero(j.beyond_full_scale).tolist() == [5, 9]
    assert j.likely is None and not j.dead
    assert j.median < 5.0


def test_the_unit_is_judged_on_the_bulk(rec):
    gyr = rec.gyr1.copy()
    gyr[1234] = [100.0, 0.0, 0.0]  # one glitch: not "deg/s"
    j = plausibility.judge_unit(gyr, "gyr", "rad/s")
    assert j.likely is None
    assert np.flatnonzero(j.glitches).tolist() == [1234]
    acc = rec.acc1.copy()
    acc[[10, 2000]] = [[0.0, 900.0, 0.0], [-300.0, 0.0, 0.0]]  # two glitches: 92 g, 31 g
    assert np.flatnonzero(plausibility.judge_unit(acc, "acc", "m/s^2").glitches).tolist() == [
        10,
        2000,
    ]
    deg = np.degrees(rec.gyr1)
    assert plausibility.judge_unit(deg, "gyr", "rad/s").likely == "deg/s"
    assert plausibility.judge_unit(deg, "gyr", "deg/s").likely is None
    assert plausibility.judge_unit(rec.acc1 / 9.80665, "acc", "m/s^2").likely == "g"
    assert plausibility.judge_unit(rec.acc1 / 9.80665 * 1000, "acc", "g").likely == "mg"
    # without the unit check: no judgement, no glitches, the full-scale bound stays
    gyr[99] = 1e300
    j = plausibility.judge_unit(gyr, "gyr", "rad/s", check=False)
    assert j.likely is None and not j.glitches.any()
    assert np.flatnonzero(j.beyond_full_scale).tolist() == [99]


def test_many_samples_beyond_35_rad_s_are_a_unit_not_glitches(rec):
    gyr = rec.gyr1.copy()
    gyr[100:120] = [50.0, 0.0, 0.0]  # 20 samples: more than 5 and 0.1 %
    j = plausibility.judge_unit(gyr, "gyr", "rad/s")
    assert j.likely == "deg/s" and "in 20 of 3000 samples" in j.evidence


@pytest.mark.filterwarnings(FIT_TOO)  # garbage in: the constraint does not fit either
def test_track_warns_on_deg_s_and_g_like_the_cli_refuses(rec):
    with pytest.warns(MagfreeWarning, match=r"gyr1: the values .* which is deg/s, not rad/s"):
        _track(rec, gyr1=np.degrees(rec.gyr1))
    with pytest.warns(
        MagfreeWarning, match=r"acc1: the values have a median norm of 1.01, which is g"
    ):
        _track(rec, acc1=rec.acc1 / 9.80665)


def test_track_takes_glitches_and_huge_values_as_dropouts(rec):
    clean = _track(rec)
    gyr, acc = rec.gyr1.copy(), rec.acc1.copy()
    gyr[700] = [0.0, 100.0, 0.0]
    acc[1500] = [1e300, 0.0, 0.0]
    with pytest.warns(MagfreeWarning) as caught:
        r = _track(rec, gyr1=gyr, acc1=acc)
    text = " | ".join(str(w.message) for w in caught)
    assert "gyr1: 1 isolated sample(s) beyond 35 rad/s" in text
    assert "sample 700 (t = 7.000 s)" in text
    assert "acc1: 1 sample(s) beyond the full scale" in text and "sample 1500" in text
    assert "sensor 1: 2 dropout(s)" in text
    assert any("isolated sample(s)" in w for w in r.warnings)  # in the result too
    assert any("beyond the full scale" in w for w in r.warnings)
    assert np.isfinite(r.quat_rel).all()
    assert np.degrees(quat.relative_angle(clean.quat_rel, r.quat_rel)).max() < 0.2
    assert np.all(np.isfinite(gyr[700]))  # the caller's arrays are not changed


def test_check_units_off_keeps_fast_samples(rec):
    gyr = rec.gyr1.copy()
    gyr[700] = [0.0, 40.0, 0.0]
    with warnings.catch_warnings():
        warnings.simplefilter("error", MagfreeWarning)
        r = _track(rec, gyr1=gyr, settings=Settings(check_units=False))
    assert np.isfinite(r.quat_rel).all()


@pytest.mark.parametrize(
    ("gyr", "acc", "message"),
    [
        (0.0, 0.0, "sensor 1 \\(gyr1, acc1\\): gyroscope and accelerometer are constant"),
        (0.02, [0.0, 9.81, 0.0], "constant in all 3000 samples"),
        (None, 1e-3, "acc1: median norm 0.00987 m/s², far below gravity"),
    ],
)
def test_a_dead_sensor_is_refused(rec, gyr, acc, message):
    g = rec.gyr1 if gyr is None else np.broadcast_to(gyr, rec.gyr1.shape)
    a = rec.acc1 * acc if gyr is None else np.broadcast_to(acc, rec.acc1.shape)
    with pytest.raises(ValueError, match=message) as info:
        _track(rec, gyr1=g, acc1=a)
    assert "\n" not in str(info.value)


def test_hinge_tracker_warns_once_on_the_first_seconds(rec):
    tr = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2)
    deg = np.degrees(rec.gyr2)
    with pytest.warns(MagfreeWarning, match="gyr2: the values .* which is deg/s") as caught:
        for a in range(0, len(rec.t), 250):  # chunks of 2.5 s: judged after 10 s
            tr.update_batch(rec.gyr1[a : a + 250], rec.acc1[a : a + 250], deg[a : a + 250],
                            rec.acc2[a : a + 250])  # fmt: skip
    assert len([w for w in caught if "deg/s" in str(w.message)]) == 1
    tr = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2)
    with pytest.warns(MagfreeWarning, match="acc1: the values have a median norm of 1"):
        for k in range(1001):
            tr.update(rec.gyr1[k], rec.acc1[k] / 9.80665, rec.gyr2[k], rec.acc2[k])


def test_hinge_tracker_takes_samples_beyond_full_scale_as_dropouts(rec):
    n = 1200
    ref = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2)
    q_ref = ref.update_batch(rec.gyr1[:n], rec.acc1[:n], rec.gyr2[:n], rec.acc2[:n])
    gyr = rec.gyr1[:n].copy()
    gyr[500] = 1e300
    for stepwise in (False, True):
        tr = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2)
        with pytest.warns(MagfreeWarning, match="beyond the full scale of any real IMU"):
            if stepwise:
                q = np.array(
                    [tr.update(gyr[k], rec.acc1[k], rec.gyr2[k], rec.acc2[k]) for k in range(n)]
                )
            else:
                q = tr.update_batch(gyr, rec.acc1[:n], rec.gyr2[:n], rec.acc2[:n])
        assert np.array_equal(np.isnan(q), np.isnan(q_ref))  # a one-sample gap is bridged
        assert np.isfinite(q[500:]).all()
        assert "1 dropout(s)" in tr.dropout_notes()[0]
        assert np.nanmax(np.degrees(quat.relative_angle(q_ref, q))) < 0.2


def test_the_accelerometer_tells_deg_s_from_rad_s(rec):
    for gyr, acc in ((rec.gyr1, rec.acc1), (rec.gyr2, rec.acc2)):
        k, fit = plausibility.gyro_scale(gyr, acc, rec.rate)
        assert 0.3 < k < 2.0 and fit > 0.05
        k_deg, fit_deg = plausibility.gyro_scale(np.degrees(gyr), acc, rec.rate)
        assert k_deg == pytest.approx(k * np.pi / 180) and fit_deg == pytest.approx(fit)
    # at rest (noise only) the scale means nothing, and nothing is claimed
    rng = np.random.default_rng(1)
    still_gyr = rng.normal(0, 0.002, (3000, 3))
    still_acc = rng.normal(0, 0.02, (3000, 3)) + [0.0, 0.0, 9.81]
    with warnings.catch_warnings():
        warnings.simplefilter("error", MagfreeWarning)
        plausibility.check_gyro_scale(np.degrees(still_gyr), still_acc, 100.0, "gyr1")


@pytest.mark.filterwarnings(FIT_TOO)  # garbage in: the constraint does not fit either
def test_track_warns_on_slow_motion_in_deg_s(rec):
    # the same samples at a tenth of the rate: the motion is 10 times slower, its deg/s
    # look like rad/s in median and peaks; the accelerometer shows 57 times less rotation
    slow = np.degrees(rec.gyr1) / 10
    assert plausibility.judge_unit(slow, "gyr", "rad/s").likely is None
    with pytest.warns(
        MagfreeWarning,
        match="gyr1: the values say the sensor turns 5.* times as fast as the accelerometer's",
    ):
        magfree.track(slow, rec.acc1, rec.gyr2 / 10, rec.acc2, rec.rate / 10, rec.axis1, rec.axis2)


@pytest.mark.filterwarnings(FIT_TOO)  # garbage in: the live tracker's fit check says so too
def test_hinge_tracker_tells_slow_deg_s_by_the_accelerometer(rec):
    tr = magfree.HingeTracker(rec.rate / 10, rec.axis1, rec.axis2)
    with pytest.warns(
        MagfreeWarning,
        match="gyr1: the values say the sensor turns 5.* times as fast as the accelerometer's",
    ):
        tr.update_batch(np.degrees(rec.gyr1) / 10, rec.acc1, rec.gyr2 / 10, rec.acc2)


@pytest.mark.parametrize(
    ("columns", "signs"),
    [([1, 0, 2], [1, 1, 1]), ([0, 1, 2], [1, -1, 1])],
    ids=["x and y swapped", "y sign flipped"],
)
@pytest.mark.filterwarnings(FIT_TOO)  # garbage in: the constraint does not fit either
def test_a_left_handed_frame_is_told_by_the_accelerometer(rec, columns, signs):
    # two axes swapped, or one axis's sign flipped, in both the gyroscope and the accelerometer:
    # the gyroscope (an axial vector) then turns against the gravity direction, k = -1
    gyr, acc = rec.gyr2[:, columns] * signs, rec.acc2[:, columns] * signs
    k, fit = plausibility.gyro_scale(gyr, acc, rec.rate)
    assert -2.0 < k < -0.3 and fit > 0.05
    message = "gyr2: the gyroscope turns against the accelerometer's gravity direction"
    with pytest.warns(MagfreeWarning, match=message):
        magfree.track(rec.gyr1, rec.acc1, gyr, acc, rec.rate, rec.axis1, rec.axis2)
    with pytest.raises(ValueError, match=r"left-handed frame.*--no-unit-check"):
        plausibility.check_gyro_scale(gyr, acc, rec.rate, "gyr2", strict=True, flags=True)
    # the rule needs 10 s: a shorter piece claims nothing, and the right frame passes
    with warnings.catch_warnings():
        warnings.simplefilter("error", MagfreeWarning)
        plausibility.check_gyro_scale(gyr[:500], acc[:500], rec.rate, "gyr2", strict=True)
        plausibility.check_gyro_scale(rec.gyr2, rec.acc2, rec.rate, "gyr2", strict=True)


# --- step 6: frozen runs ---------------------------------------------------------------------


def _frozen_from(rec, k: int):
    """Sensor 2 repeating its reading of sample ``k`` from there on (a stuck sensor)."""
    g2, a2 = rec.gyr2.copy(), rec.acc2.copy()
    g2[k:] = g2[k]
    a2[k:] = a2[k]
    return g2, a2


def test_the_frozen_limit_is_a_quarter_second_and_ten_samples():
    assert frozen.frozen_limit(100.0) == 25
    assert frozen.frozen_limit(1000.0) == 250
    assert frozen.frozen_limit(40.0) == 10
    assert frozen.frozen_limit(10.0) == 10


@pytest.mark.parametrize("causal", [False, True])
def test_a_frozen_run_is_exactly_its_repeats_as_dropouts(rec, causal):
    k = 2000
    g2, a2 = _frozen_from(rec, k)
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always", MagfreeWarning)
        r = magfree.track(rec.gyr1, rec.acc1, g2, a2, rec.rate, rec.axis1, rec.axis2, causal=causal)
    text = " ".join(str(w.message) for w in said)
    assert "all six channels repeat one reading" in text
    assert "sensor 2 (gyr2, acc2)" in text and "20.01–29.99 s" in text
    assert "the 999 repeated sample(s)" in text
    # offline: no output exactly where the repeats are; causal: the held 0.1 s bridge first
    none = np.isnan(r.quat_rel[:, 0])
    bridge = 0 if not causal else round(magfree.Settings().max_bridge_gap * rec.rate)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MagfreeWarning)
        clean = _track(rec, causal=causal)
    first = k + 1 + bridge
    assert np.array_equal(none[:first], np.isnan(clean.quat_rel[:first, 0]))
    assert none[first:].all()
    if not causal:  # before the run, the output is the clean one's (but near the cut)
        diff = np.degrees(quat.relative_angle(r.quat_rel[:1500], clean.quat_rel[:1500]))
        assert diff.max() < 0.2


def test_holds_of_upsampled_data_are_not_frozen(rec):
    # each sample repeated 4 times (25 Hz shown as 100 Hz): no warning, nothing dropped
    up = [np.repeat(x[::4], 4, axis=0) for x in (rec.gyr1, rec.acc1, rec.gyr2, rec.acc2)]
    with warnings.catch_warnings():
        warnings.simplefilter("error", MagfreeWarning)
        warnings.filterwarnings("ignore", "the given hinge axes do not fit")
        warnings.filterwarnings("ignore", "heading offset not observable")
        r = magfree.track(*up, rec.rate, rec.axis1, rec.axis2)
    assert np.isfinite(r.quat_rel).all()
    assert not frozen.frozen_runs(up[0], up[1], rec.rate)


def test_check_units_off_keeps_a_frozen_run(rec):
    g2, a2 = _frozen_from(rec, 2000)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MagfreeWarning)
        r = magfree.track(
            rec.gyr1, rec.acc1, g2, a2, rec.rate, rec.axis1, rec.axis2,
            settings=Settings(check_units=False),
        )  # fmt: skip
    assert np.isfinite(r.quat_rel).all()


@pytest.mark.parametrize("chunk", [None, 1, 7, 250, 3000])
def test_hinge_tracker_drops_a_frozen_run_once_it_has_lasted_the_limit(rec, chunk):
    k = 1500
    g2, a2 = _frozen_from(rec, k)
    limit = frozen.frozen_limit(rec.rate)
    tr = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2)
    q1 = []
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always", MagfreeWarning)
        if chunk is None:
            for i in range(len(g2)):
                q1.append(tr.update(rec.gyr1[i], rec.acc1[i], g2[i], a2[i]))
            q = np.array(q1)
        else:
            q = np.vstack(
                [
                    tr.update_batch(
                        rec.gyr1[i : i + chunk],
                        rec.acc1[i : i + chunk],
                        g2[i : i + chunk],
                        a2[i : i + chunk],
                    )
                    for i in range(0, len(g2), chunk)
                ]
            )
    told = [str(w.message) for w in said if "have repeated one reading" in str(w.message)]
    assert len(told) == 1 and "since t = 15.00 s" in told[0]
    # the first limit - 1 repeats went out before the run was known; then the 0.1 s bridge
    first = k + limit - 1 + round(magfree.Settings().max_bridge_gap * rec.rate)
    none = np.isnan(q[:, 0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MagfreeWarning)
        clean = _track(rec, causal=True)  # the same numbers before the run is known
    assert np.array_equal(none[:first], np.isnan(clean.quat_rel[:first, 0]))
    assert none[first:].all()


# --- step 4: the accelerometer's axes against the gyroscope's ---------------------------------


def _turned(acc: np.ndarray, axis: int, degrees: float) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    rv = np.zeros(3)
    rv[axis] = np.radians(degrees)
    return acc @ Rotation.from_rotvec(rv).as_matrix().T


@pytest.fixture(scope="module")
def long_rec():
    return simulate_hinge(duration=40.0, rate=100.0, seed=5)


@pytest.mark.parametrize(("axis", "degrees"), [(2, 90.0), (0, 90.0), (1, -90.0)])
def test_an_accelerometer_turned_against_its_gyroscope_is_refused(long_rec, axis, degrees):
    r = long_rec
    a2 = _turned(r.acc2, axis, degrees)
    fit = frame.gyro_frame(r.gyr2, a2, r.rate)
    assert fit is not None and fit.turned
    for causal in (False, True):
        with pytest.raises(ValueError, match="do not share their axes") as info:
            magfree.track(r.gyr1, r.acc1, r.gyr2, a2, r.rate, r.axis1, r.axis2, causal=causal)
        assert str(info.value).startswith("gyr2: ") and "turned by" in str(info.value)
    with pytest.raises(ValueError, match="do not share their axes"):  # live, by 30 s
        tr = magfree.HingeTracker(r.rate, r.axis1, r.axis2)
        for k in range(0, len(r.gyr1), 500):
            s = slice(k, k + 500)
            tr.update_batch(r.gyr1[s], r.acc1[s], r.gyr2[s], a2[s])
    with warnings.catch_warnings():  # the expert's way through
        warnings.simplefilter("ignore", MagfreeWarning)
        magfree.track(
            r.gyr1, r.acc1, r.gyr2, a2, r.rate, r.axis1, r.axis2,
            settings=Settings(check_units=False),
        )  # fmt: skip


@pytest.mark.parametrize(
    "over",
    [{}, {"wobble_rms": 0.03}, {"dof": 2, "axis2": (0.8, 0.0, -0.6)}],
    ids=["default", "soft tissue", "2-DoF"],
)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sensors_whose_axes_agree_are_not_refused(over, seed):
    r = simulate_hinge(duration=60.0, rate=100.0, seed=seed, **over)
    for g, a in ((r.gyr1, r.acc1), (r.gyr2, r.acc2)):
        fit = frame.gyro_frame(g, a, r.rate)
        assert fit is not None and not fit.turned
        assert fit.explained_scale > 0.8 * fit.explained


@pytest.mark.parametrize(
    ("spoil", "message"),
    [
        (lambda g, a: g.fill(0.0), "the gyroscope is constant in all"),
        (lambda g, a: a.__setitem__((slice(None), 2), 0.0), "accelerometer's z axis is 0 in all"),
        (lambda g, a: g.__setitem__((slice(None), 0), 0.01), "gyroscope's x axis is 0.01 in all"),
    ],
    ids=["gyroscope of zeros", "accelerometer z of zeros", "one gyroscope axis constant"],
)
def test_a_dead_gyroscope_or_axis_beside_live_ones_is_refused(rec, spoil, message):
    g2, a2 = rec.gyr2.copy(), rec.acc2.copy()
    spoil(g2, a2)
    with pytest.raises(ValueError, match=message) as info:
        magfree.track(rec.gyr1, rec.acc1, g2, a2, rec.rate, rec.axis1, rec.axis2)
    assert str(info.value).startswith("sensor 2 (gyr2, acc2): ")
