"""``stages.two_axis_refine``: the given axes of a two-axis joint refined from the motion, on
simulated universal joints (offline ``track(..., dof=2)``)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import magfree
from magfree import quat
from magfree.sim.simulate import simulate_hinge
from magfree.stages.axes_sign import angle_deg
from magfree.stages.two_axis_refine import refine_two_axes

SETTINGS = magfree.Settings()


def tilted(v: np.ndarray, deg: float, seed: int) -> np.ndarray:
    """``v`` turned by ``deg`` towards a random direction perpendicular to it."""
    p = np.cross(v, np.random.default_rng(seed).normal(size=3))
    p /= np.linalg.norm(p)
    th = np.radians(deg)
    return np.cos(th) * v + np.sin(th) * p


def _track(rec, a1, a2, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", magfree.MagfreeWarning)
        return magfree.track(
            rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, axis1=a1, axis2=a2, dof=2, **kw
        )


def _error(rec, res) -> float:
    skip = int(5 * rec.rate)
    return float(np.degrees(np.mean(quat.relative_angle(res.quat_rel[skip:], rec.quat_rel[skip:]))))


@pytest.fixture(scope="module")
def rec():
    return simulate_hinge(duration=120.0, rate=40.0, seed=4, dof=2)


@pytest.fixture(scope="module")
def exact(rec):
    return _track(rec, rec.axis1, rec.axis2)


def test_exact_axes_stay_exactly_as_given(rec, exact):
    f = exact.axes_refinement
    assert f is not None and f.dof == 2
    assert not f.refined and f.agrees and "agree with the motion" in f.reason
    assert np.array_equal(f.axis1, rec.axis1) and np.array_equal(f.axis2, rec.axis2)
    assert np.max(f.moved_deg) < 0.3  # the estimate found the true axes
    off = _track(rec, rec.axis1, rec.axis2, settings=magfree.Settings(axes_refine=False))
    assert off.axes_refinement is None
    np.testing.assert_array_equal(exact.quat_rel, off.quat_rel)  # the output unchanged


@pytest.mark.parametrize("deg", [2.0, 4.0])
def test_axes_off_are_refined_to_the_true_ones(rec, exact, deg):
    a1, a2 = tilted(rec.axis1, deg, 1), tilted(rec.axis2, deg, 2)
    given = _track(rec, a1, a2, settings=magfree.Settings(axes_refine=False))
    res = _track(rec, a1, a2)
    f = res.axes_refinement
    assert f.refined and not f.reason
    assert angle_deg(f.axis1, rec.axis1) < 0.5 and angle_deg(f.axis2, rec.axis2) < 0.5
    assert np.all(f.std_deg < 0.5)
    np.testing.assert_allclose(np.stack((f.given1, f.given2)), np.stack((a1, a2)), atol=1e-12)
    err, err_given, err_exact = _error(rec, res), _error(rec, given), _error(rec, exact)
    assert err_given > 1.5 * deg / 4 + 0.5  # the wrong axes cost degrees
    assert err < err_exact + 0.1  # refined: as good as the exact axes
    assert "joint axes refined from the motion" in f.message()


def test_soft_tissue_is_not_refined():
    """Sensors that wobble on their segments: the parts disagree, the given axes are kept."""
    rec = simulate_hinge(duration=120.0, rate=40.0, seed=4, dof=2, wobble_rms=0.03)
    a1, a2 = tilted(rec.axis1, 2.0, 1), tilted(rec.axis2, 2.0, 2)
    f = _track(rec, a1, a2).axes_refinement
    assert not f.refined and not f.contradicted
    assert "does not identify" in f.reason
    np.testing.assert_allclose(f.axis1, a1, atol=1e-12)


def test_too_little_motion_keeps_the_given_axes(rec):
    n = int(20 * rec.rate)  # 20 s: fewer groups than the four parts need
    q = np.tile(quat.IDENTITY, (n, 1))
    f, c0, std = refine_two_axes(
        q, q, np.zeros(n), rec.rate, rec.axis1, rec.axis2, 0.0,
        SETTINGS.heading_params(rec.rate), 1.0, 5.0,
    )  # fmt: skip
    assert not f.refined and c0 == 0.0 and np.isnan(std) and "too little" in f.reason


def test_the_refined_angle_is_the_one_used_unless_the_user_gave_it(rec):
    a1, a2 = tilted(rec.axis1, 3.0, 1), tilted(rec.axis2, 3.0, 2)
    res = _track(rec, a1, a2)
    angle, f = res.axes_angle, res.axes_refinement
    assert f.refined and angle.estimated and not angle.reason
    assert abs(angle.angle_deg - 90.0) < 0.3  # the simulated joint's axes are 90° apart
    assert angle.estimate_deg == angle.angle_deg and 0 < angle.std_deg < 0.5
    said = [w for w in res.warnings if w.startswith("angle between the joint axes")]
    assert all(f"{angle.angle_deg:.2f}°" in w for w in said)  # not the first estimate's words
    off = _track(rec, a1, a2, settings=magfree.Settings(axes_refine=False)).axes_angle
    assert abs(off.estimate_deg - 90.0) > abs(angle.angle_deg - 90.0)  # tilted axes: farther
    given = _track(rec, a1, a2, settings=magfree.Settings(axes_angle_deg=88.0))
    assert given.axes_refinement.refined
    assert given.axes_angle.angle_deg == 88.0  # the user's angle stays


def test_causal_refines_the_given_axes_online(rec):
    # (tracking/online_two_axis_refine.py; once the check has enough tracked motion)
    a1, a2 = tilted(rec.axis1, 3.0, 1), tilted(rec.axis2, 3.0, 2)
    res = _track(rec, a1, a2, causal=True)
    f = res.axes_refinement
    assert f.refined and f.online and f.dof == 2 and f.time_s < 100.0
    assert np.all(np.abs(f.moved_deg - 3.0) < 1.0)


def test_a_dropout_splits_the_track_and_the_axes_are_still_refined(rec):
    """A gap longer than the bridge: δ starts anew after it, the random walk does not link
    the two pieces, and the refinement still finds the true axes."""
    gyr2, acc2 = rec.gyr2.copy(), rec.acc2.copy()
    gap = slice(int(50 * rec.rate), int(60 * rec.rate))  # 10 s
    gyr2[gap] = np.nan
    acc2[gap] = np.nan
    a1, a2 = tilted(rec.axis1, 3.0, 1), tilted(rec.axis2, 3.0, 2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", magfree.MagfreeWarning)
        res = magfree.track(rec.gyr1, rec.acc1, gyr2, acc2, rec.rate, a1, a2, dof=2)
    f = res.axes_refinement
    assert f.refined
    assert angle_deg(f.axis1, rec.axis1) < 0.5 and angle_deg(f.axis2, rec.axis2) < 0.5
    assert np.isnan(res.quat_rel[gap]).all()
