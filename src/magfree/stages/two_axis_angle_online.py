"""The angle between the two axes of a two-axis joint, estimated causally (the data so far).

The causal heading filter (:class:`~magfree.stages.heading_two_axis.CausalTwoAxisHeading`)
hands each window after the start to :class:`CausalAngle`, which sums the windows to groups of
``GROUP_SECONDS`` (the seven :class:`~magfree.stages.two_axis.AngleSums` per group, and the
filter's δ at the group's end, the first guess of the δ track) and at refresh instants runs the
offline estimate on them (:func:`~magfree.stages.two_axis_angle.angle_from_pieces`:
Gauss-Newton on the angle and the δ track together, the same checks: std at most
``Settings.axes_angle_max_std_deg`` and within ``Settings.axes_angle_max_change_deg`` of the
given angle, and further from it than ``AGREE_STD`` std plus ``CAUSAL_BIAS_DEG``, the causal
estimate's bias, which its std does not cover). Refresh instants, as the online axis estimate
has them (:mod:`magfree.tracking.online_axes`), come at intervals that double: the first after
``FIRST_SECONDS`` of motion since the start, then ``FIRST_SECONDS``, 2×, 4× ... later, at most
``MAX_INTERVAL_SECONDS`` apart (7 in the first 10 min, each about 1 ms for 10 min of groups).
They are counted in windows, so the per-sample and the chunked filter refresh at the same
window and switch at the same sample. The first estimate that passes the checks is taken over
once, from the window that ended the refresh on: the filter's δ becomes the estimate's track at
that instant and the joint's angle the estimate (the samples before keep the given angle:
nothing in the past changes). Then the groups are dropped and no more refreshes come. Memory
until then: one row of 8 complex numbers per second of motion (128 bytes; about 0.5 MB per
hour, up to twice that in the doubling array); after ``MAX_GATHER_SECONDS`` of motion without
a switch the given angle stays and the groups are dropped, so the memory of a stream of any
length is bounded (a refresh costs under 1 ms for an hour of groups).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from .heading_filter import HeadingParams
from .heading_two_axis_filter import information_scale
from .two_axis import AngleSums, TwoAxisJoint
from .two_axis_angle import angle_from_pieces, given_angle, grouped_params

FloatArray = NDArray[np.float64]
Sums7 = tuple[float, complex, complex, complex, float, float, float]

FIRST_SECONDS = 10.0  # the first refresh after this much motion since the start, s
MAX_INTERVAL_SECONDS = 120.0  # refresh intervals double up to this, s
# the estimate gathers at most this much motion: the first refresh after it is the last (the
# given angle kept unless it passes; at most ~1 MB of groups, not growing for ever)
MAX_GATHER_SECONDS = 3600.0
# the causal estimate's error that its std does not cover (the online orientations'
# inclination errors: simulated universal joints read mostly 0.5–1° high, 90.82° ± 0.37° for
# a given, right 90°): an estimate within AGREE_STD std plus this of the given angle keeps it.
# Taking over that 2-std "contradiction" made the joint's error 0.4° → 2.7° from 72 s on
CAUSAL_BIAS_DEG = 1.0
_FIELDS = ("S1", "S2", "Tp", "Tw", "Upp", "Up", "Uo")


def add_sums(acc: list, s: Sums7) -> None:
    """``acc += s``, the seven sums of a window (or group) in place, in plain Python."""
    acc[0] += s[0]
    acc[1] += s[1]
    acc[2] += s[2]
    acc[3] += s[3]
    acc[4] += s[4]
    acc[5] += s[5]
    acc[6] += s[6]


class CausalAngle:
    """The causal estimate of the angle between the axes: the grouped windows so far and the
    refresh instants.

    Parameters
    ----------
    joint : TwoAxisJoint
        The joint with the given angle.
    params : HeadingParams
        The heading filter's (per window).
    max_std_deg, max_change_deg : float
        The checks of the estimate (``Settings.axes_angle_max_std_deg``, ``..._change_deg``).

    Attributes
    ----------
    angle : AxesAngle
        The outcome so far: the given angle (with the reason of the last refresh, or that
        none has come yet) until the switch, then the estimate (``since_s``: when); or the
        given angle contradicted by the motion (``contradicted``; no more refreshes).
    switched : TwoAxisJoint or None
        The joint with the estimated angle, once taken over.
    active : bool
        Whether windows are still gathered (no switch yet, the given angle not contradicted,
        and less than ``MAX_GATHER_SECONDS`` of motion gathered); False once it has decided.
    news : bool
        Something to say once (the tracker clears it): the decision (taken over, or the given
        angle contradicted), or the first refresh whose estimate the motion identifies but
        which lies more than ``max_change_deg`` from the given angle (kept; check the axes).
    """

    def __init__(
        self, joint: TwoAxisJoint, params: HeadingParams, max_std_deg: float, max_change_deg: float
    ) -> None:
        self.joint = joint
        self.coarse = grouped_params(params)
        self.g = round(self.coarse.dt_block / params.dt_block)  # windows per group
        self.scale = information_scale(joint, params)
        self.max_std_deg = max_std_deg
        self.max_change_deg = max_change_deg
        self.angle = given_angle(
            joint, f"not estimated yet: the first estimate after {FIRST_SECONDS:g} s of motion"
        )
        self.switched: TwoAxisJoint | None = None
        self.active = True
        self.news = False
        self._far_said = False  # the first identified estimate too far from the given: said
        self._pieces: list[tuple[AngleSums, FloatArray]] = []  # closed at resets
        self._rows = _Rows()  # the groups of the current piece, with δ at the end of each
        self._part = [0.0, 0j, 0j, 0j, 0.0, 0.0, 0.0]  # the partial group
        self._count = 0  # its windows
        self._interval = max(1, round(FIRST_SECONDS / self.coarse.dt_block))  # groups
        self._last = round(MAX_GATHER_SECONDS / self.coarse.dt_block)  # the last refresh after
        self._groups = 0  # over all pieces
        self._next = self._interval

    def close_piece(self) -> None:
        """The heading starts anew (a long dropout): the groups so far are one piece."""
        if len(self._rows) >= 2:
            self._pieces.append(self._rows.piece())
        self._rows = _Rows()
        self._part = [0.0, 0j, 0j, 0j, 0.0, 0.0, 0.0]
        self._count = 0

    def windows_to_refresh(self) -> int:
        """Windows until (and with) the one that ends the next refresh's group."""
        return (self._next - self._groups) * self.g - self._count

    def add_window(self, s: Sums7, x: float) -> bool:
        """One window's sums and the filter's δ after it; True when a refresh is due now."""
        p = self._part
        add_sums(p, s)
        self._count += 1
        if self._count < self.g:
            return False
        self._rows.append([*p, x])
        self._part = [0.0, 0j, 0j, 0j, 0.0, 0.0, 0.0]
        self._count = 0
        self._groups += 1
        return self._groups == self._next

    def add_windows(self, sums: AngleSums, x: FloatArray) -> bool:
        """:meth:`add_window` of windows ``(m,)`` at once (at most :meth:`windows_to_refresh`
        of them); True when a refresh is due after the last."""
        m = len(sums)
        head = min(m, self.g - self._count)
        cols = [getattr(sums, f) for f in _FIELDS]
        xl = x.tolist()
        due = False
        for k in range(head):
            due = self.add_window(tuple(c[k] for c in cols), xl[k])  # type: ignore[arg-type]
        if self._count or head == m:
            return due
        n = (m - head) // self.g
        cut = head + n * self.g
        if n:
            block = np.empty((n, 8), dtype=np.complex128)
            for i, c in enumerate(cols):
                block[:, i] = c[head:cut].reshape(n, self.g).sum(axis=1)
            block[:, 7] = x[head + self.g - 1 : cut : self.g]
            self._rows.extend(block)
            self._groups += n
            due = self._groups == self._next
        for k in range(cut, m):
            self.add_window(tuple(c[k] for c in cols), xl[k])  # type: ignore[arg-type]
        return due

    def refresh(self, seconds: float) -> float | None:
        """The estimate on the groups so far (``seconds``: the time of the refresh, s).

        Returns δ at this instant with the estimated angle when it passes the checks and is
        taken over (:attr:`switched`, :attr:`angle`), else None (:attr:`angle` says why).
        """
        if len(self._rows) < 2:  # δ now is of the current piece: it must be in the estimate;
            # the heading has just started anew (a long dropout): the refresh comes as soon
            # as the piece has two groups, not a doubled interval later
            self._next = self._groups + 2 - len(self._rows)
            return None
        self._interval = min(2 * self._interval, round(MAX_INTERVAL_SECONDS / self.coarse.dt_block))
        self._next = self._groups + self._interval
        arrays = [*self._pieces, self._rows.piece()]
        last = self.angle.estimate_deg  # the last refresh's: most of the way (NaN: none)
        angle, tracks = angle_from_pieces(
            self.joint,
            arrays,
            self.scale,
            self.coarse,
            self.max_std_deg,
            self.max_change_deg,
            None if math.isnan(last) else math.radians(last),
            CAUSAL_BIAS_DEG,
        )
        if not angle.estimated:
            why = f"after {seconds:.1f} s: {angle.reason}" if angle.reason else ""
            self.angle = replace(angle, reason=why)
            if angle.contradicted:  # said once; no more refreshes
                self._pieces, self._rows = [], _Rows()
                self.active = False
                self.news = True
            elif why and angle.std_deg <= self.max_std_deg and not self._far_said:
                self.news = self._far_said = True  # identified, but too far: said once
            if self._groups >= self._last:  # enough motion: the given angle stays, for good
                self._pieces, self._rows = [], _Rows()
                self.active = False
            return None
        self.angle = replace(angle, since_s=seconds)
        self.switched = self.joint.with_angle(math.radians(angle.angle_deg))
        self._pieces, self._rows = [], _Rows()
        self.active = False
        self.news = True
        return float(tracks[-1][-1])


class _Rows:
    """A piece's groups: the seven sums and δ at the group's end, one complex row ``(8,)``
    each, in an array that doubles when full (no conversion at a refresh)."""

    def __init__(self) -> None:
        self._table = np.empty((64, 8), dtype=np.complex128)
        self._n = 0

    def __len__(self) -> int:
        return self._n

    def _room(self, k: int) -> None:
        if self._n + k > len(self._table):
            grown = np.empty((max(2 * len(self._table), self._n + k), 8), dtype=np.complex128)
            grown[: self._n] = self._table[: self._n]
            self._table = grown

    def append(self, row: list) -> None:
        self._room(1)
        self._table[self._n] = row
        self._n += 1

    def extend(self, block: NDArray[np.complex128]) -> None:
        self._room(len(block))
        self._table[self._n : self._n + len(block)] = block
        self._n += len(block)

    def piece(self) -> tuple[AngleSums, FloatArray]:
        """The groups as :class:`AngleSums` and their δ ``(groups,)`` (copies)."""
        t = self._table[: self._n]
        cols = [t[:, i].copy() if i in (1, 2, 3) else t[:, i].real.copy() for i in range(7)]
        return AngleSums(*cols), t[:, 7].real.copy()
