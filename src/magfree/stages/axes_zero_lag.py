"""Do the two sensors move like the two sides of one hinge with these axes, at zero lag?

The check that provisional online axes (``HingeAxisEstimator.is_provisional``) must pass: an
estimate that has not converged is used only when the gyroscopes in the estimator's buffer
single out zero lag as the time alignment at which the estimated axes form one hinge.

For a hinge the parts of the two angular velocities perpendicular to the axis are the same
vector seen from either side, so ``‖ω1 × j1‖ = ‖ω2 × j2‖`` at every instant — at zero lag only
(``magfree.inputs.pairing``, which uses it for given axes; its mismatch ``D(τ)`` over the lags
is reused here on the buffer's decimated gyroscopes with the estimate's axes). The axes are fit
to the orientations (the constraint (A1) of ``axes.py``), not to this scalar, so it is evidence
the fit has not used. Three conditions:

- ``D(0) ≤ ZERO_LAG_MAX`` (0.25: the swapped-axes check's "plainly fits"): the constraint
  holds at zero lag in absolute terms;
- ``D(0) ≤ D(τ) / LAG_RATIO`` (2, the lag check's "clearly") for every ``|τ| ≥ LAG_SMOOTH``
  (0.5 s, the width of the moving average in ``D``: lags from there on share no averaged
  sample with zero lag, so a hinge's ``D`` there is set by how the motion decorrelates, not by
  the smoothing): zero lag is clearly the best alignment, not one of many;
- no other lag is identified as the better one (``LagEstimate.out_of_sync``): files out of sync
  by less than 0.5 s.

Measured (``D(0)``; ``min D(|τ| ≥ 0.5 s) / D(0)``) on every estimate that passes the other
provisional rules or has converged: DIODEM trial1 (rigid and soft tissue, three pairs) 0.00–0.37;
≥ 2.6 (≥ 3.6 on the provisional ones); OpenAXES circles ≤ 0.002, ≥ 200; simulated robot-like
hinges (five cases, 20 seeds) ≤ 0.09, ≥ 4.3 except two recordings (the base nearly still:
``D(0)`` 0.6, segment 1 hardly turns; a faster joint: 1.4) that lose provisional output; the
default simulated motion ≤ 0.015, ≥ 4.6. Simulated soft tissue with a strong wobble (0.05 rad)
breaks the invariant (``D(0)`` 0.3–1.1) and gets no provisional output either. Pairs that are
*not* a hinge and pass the other provisional rules (robot-like: the sensors of two recordings,
out of sync by 3 s; 9 estimates in 6 of 140 pairs): ``D(0)`` 0.08–0.34 with a ratio of at most
1.17 — zero lag is no better than the others.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..inputs import pairing
from .axes_chunks import _G1, _G2, _Chunk

FloatArray = NDArray[np.float64]

ZERO_LAG_MAX = 0.25  # D(0) at most this: the constraint holds at zero lag
AS_ONE_MAX = 0.004  # the rate mismatch of rate_mismatch() below which the sensors move as one
OTHER_LAG_S = pairing.LAG_SMOOTH  # s: lags from this on must fit at least LAG_RATIO times worse


@dataclass(frozen=True)
class ZeroLagFit:
    """How ``‖ω1 × j1‖ = ‖ω2 × j2‖`` fits at zero lag and at the others (:func:`zero_lag_fit`).

    Attributes
    ----------
    mismatch_zero : float
        ``D(0)`` (0: exactly; about 1: no relation).
    mismatch_other : float
        The least ``D(τ)`` over ``|τ| ≥ OTHER_LAG_S`` (NaN when the buffer is too short for
        such lags).
    lag : LagEstimate
        The best lag overall (``magfree.inputs.pairing``).
    rate : float
        Rate of the samples the lags were computed on, Hz.
    """

    mismatch_zero: float
    mismatch_other: float
    lag: pairing.LagEstimate
    rate: float

    @property
    def hinge(self) -> bool:
        """Whether the pair moves like one hinge at zero lag (all three conditions)."""
        return bool(
            self.mismatch_zero <= ZERO_LAG_MAX
            and self.mismatch_zero * pairing.LAG_RATIO <= self.mismatch_other
            and not self.lag.out_of_sync(self.rate)
        )

    @property
    def out_of_sync(self) -> bool:
        """Whether the hinge plainly fits at another lag (``D ≤ ZERO_LAG_MAX`` there and at most
        half of ``D(0)``, beyond the lag tolerance): files out of sync, whatever else the
        estimate says. The check on converged online estimates (``OnlineAxes``): it holds for
        no hinge measured (the best lags of DIODEM, OpenAXES and the simulated hinges are within
        0.05 s or not identified), while strong simulated soft tissue can show a lag identified
        by :class:`~magfree.inputs.pairing.LagEstimate` alone (``D`` 0.32 there, 0.74 at zero
        lag)."""
        return self.lag.out_of_sync(self.rate) and self.lag.mismatch_best <= ZERO_LAG_MAX

    def describe(self) -> str:
        """Why the pair does not move like one hinge at zero lag (one clause)."""
        if self.lag.out_of_sync(self.rate):
            return (
                f"the gyroscopes fit the estimated hinge {self.lag.lag_s:+.2f} s apart (mismatch "
                f"{100 * self.lag.mismatch_best:.0f} %), not at zero lag "
                f"({100 * self.mismatch_zero:.0f} %)"
            )
        return (
            f"the gyroscopes do not single out zero lag for the estimated hinge (mismatch "
            f"{100 * self.mismatch_zero:.0f} % at zero lag, {100 * self.mismatch_other:.0f} % at "
            f"the best lag of {OTHER_LAG_S:g} s or more)"
        )


def _latest(chunks: list[_Chunk], rate: float) -> FloatArray | None:
    """The rows of the latest chunks, at most ``pairing.LAG_WINDOW`` s of them (a bounded
    cost; at least one chunk), in time order; None without chunks."""
    keep, total = [], 0
    for c in reversed(chunks):
        if keep and total + len(c.data) > pairing.LAG_WINDOW * rate:
            break
        keep.append(c.data)
        total += len(c.data)
    return np.concatenate(keep[::-1]) if keep else None


def zero_lag_fit(
    chunks: list[_Chunk], axis1: FloatArray, axis2: FloatArray, rate: float
) -> ZeroLagFit | None:
    """The zero-lag fit of the axes ``(3,)`` (S1, S2) to the gyroscopes of the estimator's
    ``chunks`` (decimated samples at ``rate`` Hz, in time order; the latest 60 s of them,
    ``pairing.LAG_WINDOW``); None when they hold under 3 s or a scalar does not vary."""
    data = _latest(chunks, rate)
    if data is None:
        return None
    curve = pairing.lag_curve(data[:, _G1], data[:, _G2], axis1, axis2, rate)
    if curve is None:
        return None
    d, r = curve
    k = len(d) // 2
    far = np.abs(np.arange(-k, k + 1)) >= OTHER_LAG_S * r
    other = float(d[far].min()) if far.any() else np.nan
    return ZeroLagFit(float(d[k]), other, pairing.lag_of_curve(d, r), r)


def rate_mismatch(chunks: list[_Chunk], rate: float) -> float:
    """How far ``‖ω1‖ = ‖ω2‖`` is from holding on the estimator's ``chunks`` (the latest 60 s
    of them, decimated samples at ``rate`` Hz):
    ``Σ (‖ω1‖ − ‖ω2‖)² / Σ (‖ω1‖² + ‖ω2‖²)`` (NaN without samples or motion).

    Two sensors on one rigid body turn at the same rate in any frame, so this is 0 up to
    sensor noise and bias; a moving hinge adds ``‖ω2‖² − ‖ω1‖² = 2 θ̇ ω1·j + θ̇²``. Measured on
    the first 6 / 12 s: both sensors on one simulated segment (robot-like and human-like, ten
    seeds each) ≤ 0.004 / 0.0024; hinges (DIODEM, OpenAXES circles, simulated robot-like and
    default motion) ≥ 0.017 / 0.016. At most ``AS_ONE_MAX`` (0.004), on two chunks of motion
    and with a joint that barely moved, the online tracker says the sensors move as one:
    measured, on all 40 simulated one-segment pairs and on 1 of 129 hinge recordings (a
    robot-like joint that barely moved in its first 8 s).
    """
    data = _latest(chunks, rate)
    if data is None:
        return float("nan")
    x = np.linalg.norm(data[:, _G1], axis=1)
    y = np.linalg.norm(data[:, _G2], axis=1)
    energy = float(x @ x + y @ y)
    return float(((x - y) ** 2).sum()) / energy if energy > 0 else float("nan")
