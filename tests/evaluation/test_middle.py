"""The middle frame of a two-axis joint against its truth (``evaluation.middle``)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import magfree
from magfree import quat
from magfree.evaluation.middle import middle_errors
from magfree.sim.simulate import simulate_hinge


def _track(rec, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", magfree.MagfreeWarning)
        return magfree.track(
            rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2, **kw
        )


def middle_chain(**overrides):
    """Two hinges in series, the middle one without a sensor (20 s at 50 Hz), with the zero
    pose q_S1_S2 = 1: the middle frame's truth ``R(axis1, θ)`` is in magfree's default
    convention."""
    kw = dict(
        duration=20.0,
        rate=50.0,
        seed=4,
        dof=2,
        quat_rel_zero=(1.0, 0.0, 0.0, 0.0),
        axis1=(0.0, 0.6, 0.8),
        axis2=(1.0, 0.0, 0.0),
    )
    return simulate_hinge(**{**kw, **overrides})


@pytest.fixture(scope="module")
def rec():
    return middle_chain()


def test_the_middle_frame_is_scored_against_its_truth_beside_the_models_limit(rec):
    r = _track(rec, dof=2)
    e = middle_errors(r, rec.quat_rel, rec.quat_middle)
    est, model = e.summaries(rec.rate)
    assert model.mean < 1e-6  # the simulated chain is the model: its truth's α is exact
    assert 0.0 < est.mean < 0.5  # the estimate's α error, nothing else
    alpha_err = np.degrees(np.abs(r.joint_angles[:, 0] - rec.joint_angles[:, 0]))
    np.testing.assert_allclose(e.estimate, alpha_err, atol=1e-6, equal_nan=True)


def test_a_middle_truth_off_the_first_axis_shows_in_the_models_limit(rec):
    r = _track(rec, dof=2)
    tilt = quat.from_axis_angle(np.array([0.0, 0.8, -0.6]), np.full(r.n, np.radians(3.0)))
    e = middle_errors(r, rec.quat_rel, quat.multiply(rec.quat_middle, tilt))
    est, model = e.summaries(rec.rate)
    assert model.mean == pytest.approx(3.0, abs=1e-6)  # no estimate of α can remove it
    assert est.mean > 2.5


def test_a_hinge_or_a_wrong_length_is_refused(rec):
    hinge = simulate_hinge(duration=10.0, rate=50.0, seed=1)
    r1 = _track(hinge)
    with pytest.raises(ValueError, match="two-axis joint"):
        middle_errors(r1, hinge.quat_rel, hinge.quat_rel)
    r = _track(rec, dof=2)
    with pytest.raises(ValueError, match="middle truth: shape"):
        middle_errors(r, rec.quat_rel, rec.quat_middle[:-1])
