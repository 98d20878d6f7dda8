"""The causal 2-DoF start watched: the other branch of δ tracked beside the filter for a while.

The 2-DoF constraint has two roots in δ per sample, and the summed cost of the first seconds
(:func:`~magfree.stages.heading_two_axis_start.global_minimum`) can be clearly lowest on the
wrong one: a few seconds of motion that happen to fit the mirrored branch better, most often
when the angle between the axes is not the given one (a simulated universal joint at 78° given
as 90°, seed 1, started at 3 s on a heading 166° off, margin 30, and stayed there). Offline
this cannot happen (the track is searched on the whole recording); causally the decision must
be taken on the first seconds, so it is watched: from the start a second extended Kalman filter
runs on the rival minimum (:class:`BranchWatch`), and the cost of each window at each track's
prediction is summed (the negative log-likelihood of the windows under each track, in units of
the constraint noise). When over the seconds since the start the rival's summed cost is lower
by ``MIN_MARGIN`` and by the factor ``MIN_RATIO`` — the thresholds the start itself decides
by — the filter restarts on the rival's track (:class:`BranchRestart`, said in a warning).

The watch ends after ``WATCH_SECONDS`` (or at the restart, a reset, or when the angle between
the axes is taken over): it is one more EKF per window while it runs. On simulated universal
joints with the right angle (seeds 0–9, 40/100/200 Hz, wobble 0 and 0.03 rad, weak motion)
it never restarted; the 78° case restarts at 5.7 s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .heading_filter import HeadingParams
from .heading_two_axis_filter import ekf_step, filter_windows
from .heading_two_axis_start import MIN_MARGIN, MIN_RATIO, HeadingStart
from .two_axis import TwoAxisJoint, WindowSums

FloatArray = NDArray[np.float64]

WATCH_SECONDS = 30.0  # how long after the start the rival branch is tracked beside the filter


@dataclass(frozen=True)
class BranchRestart:
    """The causal 2-DoF filter restarted on the other branch of δ.

    Attributes
    ----------
    start_s, at_s : float
        When the filter had started (the end of the global search's stretch) and when it was
        restarted, s from the start of the heading (the recording, or the last reset).
    old, new : float
        δ of the two tracks at the restart, rad.
    margin : float
        How much more the abandoned track's windows cost since the start, in units of the
        constraint noise.
    """

    start_s: float
    at_s: float
    old: float
    new: float
    margin: float

    def message(self) -> str:
        """One line for the warning."""
        off = math.degrees(abs(math.remainder(self.new - self.old, 2.0 * math.pi)))
        return (
            f"heading offset restarted on the other branch at {self.at_s:.1f} s: the motion "
            f"since the start at {self.start_s:.1f} s fits a heading {off:.0f}° away clearly "
            f"better (margin {self.margin:.0f}); the output {self.start_s:.1f}–{self.at_s:.1f} "
            "s was on the wrong branch (check the angle between the axes and the zero pose)"
        )


def _cost_1(S1: float, S2: complex, T: complex, U: float, delta: float) -> float:
    """One window's ``J(δ)`` (:meth:`TwoAxisJoint.cost`) in plain floats."""
    e = complex(math.cos(delta), math.sin(delta))
    return 0.5 * S1 + 0.5 * (e * e * S2).real + 2.0 * (e * T).real + U


class BranchWatch:
    """The rival branch tracked beside the causal filter after its start (module docstring).

    ``step`` is one window in plain floats, ``windows`` its vectorised twin for a chunk; both
    return a :class:`BranchRestart` (the filter takes the rival's state, :attr:`x`, :attr:`P`)
    or None. :attr:`active` turns False at the end of the watch or at a restart.
    """

    def __init__(self, start: HeadingStart, params: HeadingParams, scale: float) -> None:
        self.params = params
        self.scale = scale
        # the rival minimum; a cost with one minimum: the far side (the rival track falls into
        # the one minimum, and the two cost the same from then on)
        rival = start.rival if math.isfinite(start.rival) else start.delta + math.pi
        self.x, self.P = rival, start.variance
        self.start_s = start.seconds
        # the rival must win by MIN_MARGIN over all the data: the start's stretch, which chose
        # the filter's branch by ``start.margin``, and the windows since
        self.need = MIN_MARGIN + start.margin
        self.left = max(1, round(WATCH_SECONDS / params.dt_block))  # windows still watched
        self.done = 0  # windows watched
        self.main_cost = 0.0  # the filter's windows at its predictions, summed
        self.rival_cost = 0.0
        self.active = True

    def _clear(self, main: float, rival: float) -> bool:
        return (main - rival) * self.scale >= self.need and main >= MIN_RATIO * rival

    def _restart(self, old: float) -> BranchRestart:
        self.active = False
        at = self.start_s + self.done * self.params.dt_block
        margin = (self.main_cost - self.rival_cost) * self.scale
        return BranchRestart(self.start_s, at, old, self.x, margin)

    def step(
        self, S1: float, S2: complex, T: complex, U: float, x_main: float, x_after: float
    ) -> BranchRestart | None:
        """One window's sums (at the joint's angle); ``x_main`` the filter's prediction,
        ``x_after`` its state after the window."""
        self.main_cost += _cost_1(S1, S2, T, U, x_main)
        self.rival_cost += _cost_1(S1, S2, T, U, self.x)
        self.x, self.P = ekf_step(self.x, self.P, S1, S2, T, self.scale, self.params.q)
        self.done += 1
        self.left -= 1
        if self._clear(self.main_cost, self.rival_cost):
            return self._restart(x_after)
        self.active = self.left > 0
        return None

    def windows(
        self, sums: WindowSums, x0: float, x: FloatArray
    ) -> tuple[int, BranchRestart] | None:
        """:meth:`step` over a chunk's windows ``(M,)``: the filter's state before them ``x0``
        and after each ``x``. Returns the window of the restart and the restart, or None."""
        m = min(len(sums), self.left)
        if m == 0:
            return None
        part = WindowSums(sums.S1[:m], sums.S2[:m], sums.T[:m], sums.U[:m])
        xs, Ps = filter_windows(part, self.scale, self.params, self.x, self.P)
        main = self.main_cost + np.cumsum(
            TwoAxisJoint.cost(part, np.concatenate(([x0], x[: m - 1])))
        )
        rival = self.rival_cost + np.cumsum(
            TwoAxisJoint.cost(part, np.concatenate(([self.x], xs[:-1])))
        )
        clear = (main - rival) * self.scale >= self.need
        clear &= main >= MIN_RATIO * rival
        j = int(np.argmax(clear)) if clear.any() else m - 1
        self.main_cost, self.rival_cost = float(main[j]), float(rival[j])
        self.x, self.P = float(xs[j]), float(Ps[j])
        self.done += j + 1
        self.left -= j + 1
        if clear[j]:
            return j, self._restart(float(x[j]))
        self.active = self.left > 0
        return None
