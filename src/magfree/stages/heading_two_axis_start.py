"""The start of a two-axis joint's heading offset δ: the global search on a stretch of windows.

The cost ``J(δ)`` of a stretch (the sums ``S1, S2, T, U`` of its windows,
:class:`~magfree.stages.two_axis.WindowSums`) is a trigonometric polynomial of order 2, so it
has at most two local minima: :func:`global_minimum` finds them on a grid refined by Newton
steps. The start is *ambiguous* when the rival minimum (or, with one minimum, the maximum) is
not clearly deeper, or the best one is not sharp (:attr:`HeadingStart.ambiguous`); offline
:func:`find_start` lengthens the stretch until it decides. Used by the offline and causal
2-DoF heading (:mod:`magfree.stages.heading_two_axis`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .heading_filter import INITIAL_VARIANCE, HeadingParams
from .two_axis import TwoAxisJoint, WindowSums

GRID = 720  # points of the global search over δ (0.5°), refined by Newton steps after
MIN_MARGIN = 25.0  # the rival must cost this much more, in units of the constraint noise
MIN_RATIO = 2.0  # ... and at least this many times the best minimum's cost
# ... and the best minimum must be sharp: std of δ from its curvature at most this (rad). A
# start on a stretch with both axes near vertical is one clear minimum of a nearly flat cost
# (std 20–35° on simulated ones, against ~1° with varied motion), and a causal filter started
# there stays tens of degrees off while nothing observes δ
MAX_START_STD = math.radians(10.0)
START_SECONDS = 2.0  # offline: the first stretch searched; doubled until it decides


@dataclass(frozen=True)
class HeadingStart:
    """The outcome of the global search for δ on a stretch of windows.

    Attributes
    ----------
    delta : float
        Global minimum of the stretch's cost, rad in (-π, π] (NaN: no stretch decided).
    rival : float
        The other local minimum, rad (NaN when the cost has one minimum).
    margin : float
        How much more the rival (or, with one minimum, the maximum) costs, in units of the
        constraint noise (a χ²-like number).
    ratio : float
        Rival cost over best cost.
    variance : float
        ``1 / curvature`` of the stretch's cost at ``delta``, rad².
    seconds : float
        Length of the stretch, s.
    ambiguous : bool
        Whether the stretch leaves two headings (or none) about equally likely, or its best
        one known only to more than ``MAX_START_STD``.
    """

    delta: float
    rival: float
    margin: float
    ratio: float
    variance: float
    seconds: float
    ambiguous: bool

    def message(self) -> str:
        """One line on an ambiguous outcome ('' otherwise)."""
        if not self.ambiguous:
            return ""
        std = math.sqrt(self.variance)
        if self.margin >= MIN_MARGIN and self.ratio >= MIN_RATIO and std > MAX_START_STD:
            what = (
                f"the best fit, {math.degrees(self.delta):.0f}°, is known only to "
                f"± {math.degrees(std):.0f}° (both axes near vertical, or too little motion)"
            )
        elif math.isnan(self.rival):
            what = "the motion does not fix it (the cost is nearly flat)"
        else:
            what = (
                f"{math.degrees(self.delta):.0f}° and {math.degrees(self.rival):.0f}° fit the "
                f"motion about equally well (margin {self.margin:.1f})"
            )
        return (
            f"heading offset ambiguous over {self.seconds:.1f} s: {what}; the 2-DoF constraint "
            "needs motion that turns both axes through varied directions"
        )


def global_minimum(
    S1: float, S2: complex, T: complex, U: float, scale: float, seconds: float
) -> HeadingStart:
    """Global search over δ on the summed cost of a stretch (sums of its windows).

    ``scale``: :func:`information_scale`; ``seconds``: the stretch's length (for messages).
    """
    grid = np.linspace(-math.pi, math.pi, GRID, endpoint=False)
    sums = WindowSums(np.array([S1]), np.array([S2]), np.array([T]), np.array([U]))
    J = TwoAxisJoint.cost(sums, grid)
    local = np.flatnonzero((J < np.roll(J, 1)) & (J <= np.roll(J, -1)))
    order = local[np.argsort(J[local])]
    if len(order) == 0:  # a constant cost: nothing to go by
        return HeadingStart(math.nan, math.nan, 0.0, 1.0, INITIAL_VARIANCE, seconds, True)
    best = float(_refine(S1, S2, T, float(grid[order[0]])))
    J_best = float(TwoAxisJoint.cost(sums, best)[0])
    if len(order) > 1:
        rival = float(_refine(S1, S2, T, float(grid[order[1]])))
        J_rival = float(TwoAxisJoint.cost(sums, rival)[0])
    else:
        rival, J_rival = math.nan, float(J.max())
    H = TwoAxisJoint.gradient_curvature_1(S1, S2, T, best)[1]
    margin = (J_rival - J_best) * scale
    ratio = J_rival / J_best if J_best > 0 else math.inf
    variance = 1.0 / (H * scale) if H > 0 else INITIAL_VARIANCE
    sharp = variance <= MAX_START_STD * MAX_START_STD
    ambiguous = not (margin >= MIN_MARGIN and ratio >= MIN_RATIO and sharp)
    return HeadingStart(
        delta=math.atan2(math.sin(best), math.cos(best)),
        rival=rival if math.isnan(rival) else math.atan2(math.sin(rival), math.cos(rival)),
        margin=margin,
        ratio=ratio,
        variance=variance,
        seconds=seconds,
        ambiguous=ambiguous,
    )


def _refine(S1: float, S2: complex, T: complex, delta: float) -> float:
    """A few Newton steps on the cost from a grid point (the grid is 0.5° fine)."""
    for _ in range(4):
        g, H = TwoAxisJoint.gradient_curvature_1(S1, S2, T, delta)
        if H <= 0:
            break
        delta -= max(-0.01, min(0.01, g / H))
    return delta


def find_start(sums: WindowSums, scale: float, params: HeadingParams) -> HeadingStart:
    """The global search on stretches from the first window: 2 s, doubled until it decides.

    Returns the first unambiguous outcome, or the whole recording's ambiguous one.
    """
    m = len(sums)
    cum = [np.cumsum(x) for x in (sums.S1, sums.S2, sums.T, sums.U)]
    k = max(1, round(START_SECONDS / params.dt_block))
    while True:
        k = min(k, m)
        out = global_minimum(
            float(cum[0][k - 1]),
            complex(cum[1][k - 1]),
            complex(cum[2][k - 1]),
            float(cum[3][k - 1]),
            scale,
            k * params.dt_block,
        )
        if not out.ambiguous or k == m:
            return out
        k *= 2
