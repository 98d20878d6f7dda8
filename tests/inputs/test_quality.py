import numpy as np
import pytest

import magfree
from magfree.inputs import quality
from magfree.inputs.quality import MagfreeWarning
from magfree.sim.simulate import simulate_hinge


def test_saturation_is_found_only_at_a_plausible_full_scale():
    x = np.sin(np.linspace(0, 20, 2000))[:, None] * np.array([[40.0, 1.0, 0.5]])
    clipped = np.clip(x, -34.9, 34.9)
    msg = quality.saturation("gyr2", clipped, 100.0)
    assert "gyr2: flat tops at ±34.9 rad/s on axis x" in msg
    assert quality.saturation("gyr2", x, 100.0) == ""
    still = np.tile([0.0, 0.0, 9.81], (100, 1))  # noise-free rest: not saturation
    assert quality.saturation("acc1", still, 100.0) == ""


def test_track_warns_about_saturation():
    # a fast joint on a ±250 °/s gyroscope (the data scaled up instead would contradict the
    # accelerometer: refused by magfree.inputs.timescale)
    rec = simulate_hinge(duration=20.0, rate=100.0, seed=3, joint_amplitude=3.0)
    g2 = np.clip(rec.gyr2, -4.4, 4.4)
    with pytest.warns(MagfreeWarning, match="gyr2: flat tops at ±4.4 rad/s"):
        magfree.track(rec.gyr1, rec.acc1, g2, rec.acc2, rec.rate, rec.axis1, rec.axis2)


@pytest.mark.parametrize("causal", [False, True])
def test_rest_and_vertical_phases_are_held_named_and_do_not_jump(causal):
    # issue 6: 10 minutes with a 2-minute rest and a 2-minute vertical-axis phase
    phases = (
        ("motion", 180.0),
        ("rest", 120.0),
        ("motion", 60.0),
        ("vertical", 120.0),
        ("motion", 120.0),
    )
    rec = simulate_hinge(rate=100.0, seed=1, phases=phases)
    with pytest.warns(MagfreeWarning, match="not observable in 2 phase") as caught:
        r = magfree.track(
            rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2, causal
        )
    text = str(caught[-1].message)
    assert "both sensors at rest" in text and "hinge axis near vertical" in text
    t = rec.t
    delta = np.degrees(np.unwrap(np.nan_to_num(r.heading_offset)))  # NaN only before 50 ms
    err = magfree.evaluation.evaluate.orientation_error_deg(rec.quat_rel, r.quat_rel)
    for name, a, b in rec.phases[1:]:
        inside = (t >= a + 20) & (t < b - 20)
        if name in ("rest", "vertical"):
            assert r.rating[inside].mean() < 0.25  # low rating while held
        # no jump when motion resumes: δ moves less than 2° in the 5 s after a phase ends
        after = (t >= b) & (t < b + 5)
        if after.any():
            assert np.ptp(delta[after]) < 2.0
    assert np.nanmean(err[t > 5]) < 1.5
