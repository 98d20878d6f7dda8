"""The watch of the causal 2-DoF start: the rival branch tracked beside the filter."""

from __future__ import annotations

import math

import numpy as np
import pytest

from magfree.settings import Settings
from magfree.stages.heading_two_axis_filter import ekf_step
from magfree.stages.heading_two_axis_start import MIN_MARGIN, HeadingStart
from magfree.stages.heading_two_axis_watch import WATCH_SECONDS, BranchWatch
from magfree.stages.two_axis import TwoAxisJoint

PARAMS = Settings().heading_params(40.0)
SCALE = 100.0
TRUE = 0.6


@pytest.fixture(scope="module")
def sums():
    """Windows of a constraint ``Re(e^{iδ} w) + d = 0`` at δ = 0.6 rad, with noise."""
    rng = np.random.default_rng(3)
    n = 2 * 40 * 40  # 40 s at 40 Hz
    w = 0.6 * np.exp(1j * np.cumsum(rng.normal(0.0, 0.05, n)))
    d = -(np.exp(1j * TRUE) * w).real + rng.normal(0.0, 0.01, n)
    return TwoAxisJoint.window_sums(w, d, PARAMS.block)


def _start(delta: float, rival: float) -> HeadingStart:
    return HeadingStart(delta, rival, 30.0, 5.0, 1e-4, 3.0, False)


def _run_steps(watch: BranchWatch, sums, x0: float, P0: float):
    x, P = x0, P0
    for k in range(len(sums)):
        S1, S2, T, U = sums.S1[k], complex(sums.S2[k]), complex(sums.T[k]), sums.U[k]
        before = x
        x, P = ekf_step(x, P, S1, S2, T, SCALE, PARAMS.q)
        found = watch.step(S1, S2, T, U, before, x)
        if found is not None:
            return k, found
        if not watch.active:
            return k, None
    return None


def test_a_filter_on_the_wrong_branch_is_restarted_on_the_rival_one(sums):
    wrong = TRUE + 2.5  # the filter started far off, the rival on the truth
    watch = BranchWatch(_start(wrong, TRUE), PARAMS, SCALE)
    k, found = _run_steps(watch, sums, wrong, 1e-4)
    assert found is not None and not watch.active
    assert abs(math.remainder(watch.x - TRUE, 2 * math.pi)) < 0.05
    assert found.margin >= MIN_MARGIN + 30.0  # beyond the start's own margin
    assert "restarted on the other branch" in found.message()
    # the chunk form finds the same window and state
    x = []
    xi, Pi = wrong, 1e-4
    for j in range(len(sums)):
        S1, S2, T = sums.S1[j], complex(sums.S2[j]), complex(sums.T[j])
        xi, Pi = ekf_step(xi, Pi, S1, S2, T, SCALE, PARAMS.q)
        x.append(xi)
    chunk = BranchWatch(_start(wrong, TRUE), PARAMS, SCALE)
    got = chunk.windows(sums, wrong, np.array(x))
    assert got is not None and got[0] == k
    assert got[1].at_s == pytest.approx(found.at_s) and chunk.x == pytest.approx(watch.x, abs=1e-6)


def test_a_filter_on_the_right_branch_is_left_and_the_watch_ends(sums):
    watch = BranchWatch(_start(TRUE, TRUE + 2.5), PARAMS, SCALE)
    out = _run_steps(watch, sums, TRUE, 1e-4)
    assert out is not None and out[1] is None  # no restart; the watch ended
    assert out[0] + 1 == round(WATCH_SECONDS / PARAMS.dt_block)
    assert watch.rival_cost > watch.main_cost
