"""Do the two sensors belong together: the same data twice, files out of sync — in ``track``
(offline and causal), ``HingeTracker`` (per sample and per chunk); never refused at zero lag."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import magfree
from magfree.inputs import pairing
from magfree.settings import Settings
from magfree.sim import simulate
from magfree.sim.simulate import simulate_hinge

LATE = "sensor 2 (gyr2, acc2) runs 2.0"


@pytest.fixture(scope="module")
def rec():
    return simulate_hinge(duration=40.0, rate=100.0, seed=3)


def _late(x: np.ndarray, samples: int) -> np.ndarray:
    """``x`` as recorded ``samples`` later than its time base says (wrapped around)."""
    return np.roll(x, samples, axis=0)


def _tracker_batch(rec, g2, a2, chunk: int):
    tr = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2)
    for k in range(0, len(rec.gyr1), chunk):
        s = slice(k, k + chunk)
        tr.update_batch(rec.gyr1[s], rec.acc1[s], g2[s], a2[s])


def _tracker_samples(rec, g2, a2):
    tr = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2)
    for k in range(len(rec.gyr1)):
        tr.update(rec.gyr1[k], rec.acc1[k], g2[k], a2[k])


@pytest.mark.parametrize("seconds", [2.0, -2.0, 0.5])
def test_the_lag_is_found_from_the_gyroscopes(rec, seconds):
    shift = round(seconds * rec.rate)
    lag = pairing.estimate_lag(rec.gyr1, _late(rec.gyr2, shift), rec.axis1, rec.axis2, rec.rate)
    assert lag is not None and lag.identified and lag.out_of_sync(rec.rate)
    assert abs(lag.lag_s - seconds) < 1.5 / rec.rate
    # the constraint's norms do not see the axes' signs
    flipped = pairing.estimate_lag(
        rec.gyr1, _late(rec.gyr2, shift), rec.axis1, -rec.axis2, rec.rate
    )
    assert flipped is not None and flipped.lag_s == lag.lag_s


CONFIGS = {
    "default 100 Hz": ({}, 100.0, 60.0),
    "soft tissue": ({"wobble_rms": 0.03}, 100.0, 60.0),
    "robot-like": (dict(simulate.ROBOT_MOTION), 125.0, 37.0),
    "40 Hz": ({}, 40.0, 60.0),
    "1000 Hz": ({}, 1000.0, 30.0),
}


@pytest.mark.parametrize("name", list(CONFIGS))
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_synchronised_recordings_are_not_refused(name, seed):
    over, rate, duration = CONFIGS[name]
    r = simulate_hinge(duration=duration, rate=rate, seed=seed, **over)
    lag = pairing.estimate_lag(r.gyr1, r.gyr2, r.axis1, r.axis2, rate)
    assert lag is None or not lag.out_of_sync(rate), lag
    pairing.check_pair(r.gyr1, r.acc1, r.gyr2, r.acc2, rate, r.axis1, r.axis2)


def test_track_refuses_files_out_of_sync(rec):
    g2, a2 = _late(rec.gyr2, 200), _late(rec.acc2, 200)
    for causal in (False, True):
        with pytest.raises(ValueError, match="not synchronised") as info:
            magfree.track(rec.gyr1, rec.acc1, g2, a2, rec.rate, rec.axis1, rec.axis2, causal=causal)
        assert str(info.value).startswith(LATE) and "\n" not in str(info.value)
    # the expert's way through: the plausibility judgement off
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", magfree.MagfreeWarning)
        r = magfree.track(
            rec.gyr1, rec.acc1, g2, a2, rec.rate, rec.axis1, rec.axis2,
            settings=Settings(check_units=False),
        )  # fmt: skip
    assert np.isfinite(r.quat_rel).all()


def test_hinge_tracker_refuses_files_out_of_sync_on_its_first_30_s(rec):
    g2, a2 = _late(rec.gyr2, 200), _late(rec.acc2, 200)
    for run in (
        lambda: _tracker_batch(rec, g2, a2, 250),
        lambda: _tracker_batch(rec, g2, a2, 7),
        lambda: _tracker_samples(rec, g2, a2),
    ):
        with pytest.raises(ValueError, match="not synchronised") as info:
            run()
        assert str(info.value).startswith(LATE)
    _tracker_batch(rec, rec.gyr2, rec.acc2, 250)  # in sync: tracked


def test_a_two_axis_joint_is_not_judged_by_the_hinge_constraint():
    u = simulate_hinge(duration=40.0, rate=100.0, seed=1, dof=2)
    late = _late(u.gyr2, 200)
    # the hinge scalar does not hold for a universal joint: no lag is claimed for it
    pairing.check_pair(u.gyr1, u.acc1, late, u.acc2, u.rate, u.axis1, u.axis2, dof=2)


@pytest.mark.parametrize("noise", [0.0, 1e-5])
def test_the_same_data_twice_is_refused(rec, noise):
    rng = np.random.default_rng(0)
    g2 = rec.gyr1 + noise * rng.standard_normal(rec.gyr1.shape)
    a2 = rec.acc1 + noise * rng.standard_normal(rec.acc1.shape)
    for causal in (False, True):
        with pytest.raises(ValueError, match="hold the same data"):
            magfree.track(rec.gyr1, rec.acc1, g2, a2, rec.rate, rec.axis1, rec.axis2, causal=causal)
    with pytest.raises(ValueError, match="hold the same data"):  # axes unknown alike
        magfree.track(rec.gyr1, rec.acc1, g2, a2, rec.rate)
    with pytest.raises(ValueError, match="hold the same data"):
        _tracker_batch(rec, g2, a2, 100)


def test_two_sensors_with_their_own_noise_are_not_the_same_data(rec):
    # two sensors on one rigid body, same orientation: only their noise differs
    rng = np.random.default_rng(1)
    g2 = rec.gyr1 + 0.005 * rng.standard_normal(rec.gyr1.shape)
    a2 = rec.acc1 + 0.02 * rng.standard_normal(rec.acc1.shape)
    assert pairing.same_data(rec.gyr1, rec.acc1, g2, a2) is None


def test_given_axes_whose_signs_do_not_pair_are_refused(rec):
    for a1, a2 in ((rec.axis1, -rec.axis2), (-rec.axis1, rec.axis2)):
        r = pairing.sign_agreement(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, a1, a2, rec.rate)
        assert r <= pairing.SIGN_REFUSE
        for causal in (False, True):
            with pytest.raises(ValueError, match="signs of the given axes do not pair"):
                magfree.track(
                    rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, a1, a2, causal=causal
                )
        with pytest.raises(ValueError, match="signs of the given axes do not pair"):
            tr = magfree.HingeTracker(rec.rate, a1, a2)
            tr.update_batch(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2)
    # both flipped: the same hinge
    r = pairing.sign_agreement(
        rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, -rec.axis1, -rec.axis2, rec.rate
    )
    assert r > 0.5


def test_files_in_the_other_order_than_the_axes_are_refused(rec):
    # the files swapped, the axes not: the gyroscopes fit the axes the other way round
    for causal in (False, True):
        with pytest.raises(ValueError, match="axis1/axis2 fit the other sensors"):
            magfree.track(
                rec.gyr2, rec.acc2, rec.gyr1, rec.acc1, rec.rate, rec.axis1, rec.axis2,
                causal=causal,
            )  # fmt: skip
    # the same vector in both frames (DIODEM's pairs): nothing to tell, nothing said
    assert pairing.swapped_axes(rec.gyr1, rec.gyr2, rec.axis1, rec.axis1, rec.rate) is None


def test_samples_lost_mid_way_in_one_file_are_refused_by_window():
    # 0.5 s of sensor 2 lost at 90 s of a file without time columns: in sync until then
    r = simulate_hinge(duration=180.0, rate=50.0, seed=0)
    k, lost = 4500, 25
    g2 = np.concatenate((r.gyr2[:k], r.gyr2[k + lost :], r.gyr2[-lost:]))
    a2 = np.concatenate((r.acc2[:k], r.acc2[k + lost :], r.acc2[-lost:]))
    with pytest.raises(ValueError, match=r"runs 0\.[45]\d s late against .* at t = \d+–\d+ s"):
        pairing.check_pair(r.gyr1, r.acc1, g2, a2, r.rate, r.axis1, r.axis2)
    pairing.check_pair(r.gyr1, r.acc1, r.gyr2, r.acc2, r.rate, r.axis1, r.axis2)  # clean: passes
