"""Hinge-axis estimation: the joint axis in both sensor frames, from the motion.

The tracker needs the hinge axis ``j1`` in S1 and ``j2`` in S2 (``docs/conventions.md``). Here they
are estimated from the recording itself, with the same 6D orientations the tracker uses.

Method
------
For a hinge, ``q_S1_S2 = inverse(q_E1_S1) ⊗ R_z(δ) ⊗ q_E2_S2`` (eq. 1 of Lehmann et al. 2020)
maps ``j2`` onto ``j1``. In E1 this reads ``a(t) = R_z(δ) b(t)`` with ``a = R_E1_S1 j1`` and
``b = R_E2_S2 j2`` — the same constraint whose residual eq. (2)-(3) of the paper minimise over δ
for known axes. Here the axes are unknown too: the recording is cut into chunks of a few seconds,
in each of which the slowly drifting heading offset is taken as a constant ``δ_c``, and

    F(j1, j2, δ) = Σ_c Σ_{t ∈ c} |a(t) − R_z(δ_c) b(t)|²                                    (A1)

is minimised over the two unit axes and all ``δ_c``. For given axes the best ``δ_c`` is closed
form (``constraint.py``): with ``z = a_h · conj(b_h)`` (horizontal parts as complex numbers),
``δ_c = arg Σ_{t∈c} z`` and the chunk's cost is ``Σ (2 − 2 a_z b_z) − 2 |Σ z|``. Gauss-Newton
steps in the four tangent-plane coordinates of the two axes then use the exact Jacobian with the
``δ_c`` eliminated by a Schur complement (variable projection), so each step solves a 4×4 system.

The vertical part of (A1), ``a_z = b_z`` or ``g1·j1 = g2·j2`` with ``g_k`` the vertical in S_k,
is the accelerometer-based constraint used by Olsson et al. (2020) and Nowka, Kok and Seel (2019)
in 6D-orientation form; the horizontal part adds what the heading offset, constant over a chunk,
ties together. Unlike the gyroscope-only constraint ``|ω1 × j1| = |ω2 × j2|`` of Seel et al.
(2012, 2014), (A1) is sensitive to the relative sign of ``j1`` and ``j2`` whenever the axis
leaves the horizontal, and it is insensitive to high-frequency wobble of soft mountings.

Starting points come from two closed forms: Seel's constraint lifted to a linear least-squares
problem in the matrices ``J_k = j_k j_kᵀ`` (``ω1ᵀ J1 ω1 − ω2ᵀ J2 ω2 = |ω1|² − |ω2|²``, with
``tr J_k = 1``; leading eigenvectors), and the null vectors of the inclination constraint.

Sign and identifiability
------------------------
(A1) is invariant to flipping both axes (the same hinge); flipping one of them is a different
hinge, told apart by the vertical components while the axis is inclined. When the axis stays
horizontal, the flipped pair fits the orientations exactly as well (the mirrored pose, segment 2
turned by π about the vertical). :mod:`magfree.stages.axes_sign` then weighs what the
constraint cannot
fake: the gyroscopes (for a hinge, ``ω1·(v1 × j1) = ω2·(v2 × j2)`` with ``v_k`` the vertical in
S_k, heading-free) and the accelerometers, through the joint-centre constraint of Seel et al.
(2012): with ``r_k`` the position of sensor k relative to the joint centre (in S_k), both sensors
must see the same specific force of the joint centre,

    R_E1_S1 (acc1 − K1 r1) = R_z(δ_c) R_E2_S2 (acc2 − K2 r2),   K r = ω̇ × r + ω × (ω × r),   (A2)

(gravity, vertical, is the same in E1 and E2), linear in ``(r1, r2)``. When the sources
disagree, or none decides, the pairing is undecided.

The axes are not identifiable (:mod:`magfree.stages.axes_verdict`) when the motion does not excite
them: at rest, with a frozen joint, with segment 1 fixed or only turning about the vertical (the
azimuth of ``j1`` about the vertical trades against δ), with the hinge axis vertical throughout
(the vertical of each sensor then satisfies the constraint whatever the joint does, and δ is
unobservable anyway), or with the sign pairing undecided. These show as a near-singular
information matrix, a large standard deviation of the axes, or a small heading observability
``mean(|a_h| |b_h|)``; the result then has ``identifiable=False``, a low certainty and a
message, and :func:`estimate_hinge_axes` warns. A constraint residual far above that of any
hinge says the two sensors are not the two sides of one hinge (out-of-sync files, a joint with
more freedom, sensors not on the two segments): ``hinge_pair=False``, certainty 0.

The chunks assume a heading offset that drifts little within a few seconds (true of 6D filters
with gyroscope bias estimation).

Use with the tracker
--------------------
Pass the tracker's own 6D orientations (``quat1``, ``quat2``) to avoid fusing twice; for the
streaming tracker, :meth:`HingeAxisEstimator.update` takes one sample with its orientations in a
few µs, and :attr:`HingeAxisEstimator.converged` tells when the axes can be trusted.

Bounded memory
--------------
:class:`HingeAxisEstimator` decimates the samples to about ``AxisSettings.decimated_rate``, packs
them into chunks and keeps at most ``AxisSettings.max_chunks`` of them, preferring the chunks with
the most tilt variation; :func:`estimate_hinge_axes` is that estimator fed with the whole
recording at once, so the two agree exactly on the same data.
"""

from __future__ import annotations

import itertools
import math
import warnings
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import quat
from ..inputs import validate
from . import fusion
from ._steps import Stepwise
from ._threads import one_blas_thread
from .axes_sign import SignDecision, SignSteps
from .axes_sign import angle_deg as _angle_deg
from .axes_verdict import MIN_RATE_RMS as _MIN_RATE_RMS
from .axes_verdict import verdict
from .axis_settings import AxisSettings
from .fusion import FusionSettings

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

__all__ = [
    "AxisSettings",
    "HingeAxes",
    "HingeAxisEstimator",
    "HingeAxisWarning",
    "estimate_hinge_axes",
]


class HingeAxisWarning(UserWarning):
    """The motion did not identify the hinge axes; the estimate is not to be trusted."""


@dataclass(frozen=True)
class HingeAxes:
    """Estimated hinge axes and how far to trust them.

    Attributes
    ----------
    axis1 : (3,) array
        Unit hinge axis in S1 (NaN when there were no usable samples).
    axis2 : (3,) array
        Unit hinge axis in S2, its sign consistent with ``axis1``: ``q_S1_S2`` maps ``axis2`` onto
        ``axis1`` (not onto ``-axis1``). The pair is fixed up to flipping both, chosen so that the
        largest component of ``axis1`` is positive.
    certainty : float
        0..1: product of a precision factor ``exp(-(std/certainty_std_deg)²/2)``, the heading
        observability and the joint motion (each ramped up to its minimum for
        ``identifiable``) and 1, or ½ when the sign pairing is undecided. 0 without usable data
        and for a pair that is not a hinge.
    identifiable : bool
        Whether the motion identified the axes: the joint moved, standard deviation at most
        ``max_std_deg``, heading observable, sign pairing decided, and the two sensors move like
        the two sides of one hinge (``hinge_pair``).
    method : str
        How the axes were found, e.g. ``"6d-chunks, sign by inclination"``.
    samples_used : int
        Input samples represented by the chunks used (decimated samples × block size).
    chunks_used : int
        Number of chunks used.
    axis_std_deg : (2,) array
        Standard deviation of the direction of ``axis1`` and ``axis2``, deg (largest over the two
        tangent directions; chunk-clustered sandwich estimate plus the model-error floor). Inf
        when the information matrix is singular.
    excitation : float
        Smallest eigenvalue of the information matrix of the four axis coordinates (δ
        eliminated) per sample, 0..2: near 0 when some direction of the axes is not excited.
    heading_observability : float
        ``mean(|a_h| |b_h|)`` over the samples used, 0..1: 0 when the axis stays vertical.
    joint_motion_deg : float
        Spread (circular standard deviation) of the joint angle about these axes over the
        samples used, deg: near 0 when the joint did not move.
    residual_rms_deg : float
        RMS of ``|a − R_z(δ_c) b|`` at the solution, deg: how well the data fit a hinge.
    sign_source : str
        The evidence that decided the sign pairing: ``"inclination"``, ``"gyroscope"``,
        ``"acceleration"`` or several joined by ``+`` (``axes_sign.py``), or ``"undecided"``.
    sign_margin : float
        Evidence for the chosen pairing over the flipped one: the t-statistic over chunks of the
        deciding test (0 when undecided).
    flip_axis_angle_deg : float
        Angle between the lines of the axes of the best solution with the other sign pairing and
        those of the chosen one (largest of the two), deg: near 0 when the axis stays horizontal
        (the mirrored solution); NaN when the other pairing has no solution of its own (its
        refinement runs back to this hinge).
    gyro_agreement_deg : float
        Largest angle between these axes and those of the gyroscope-only constraint of Seel et
        al. (signs ignored), deg: an independent cross-check on rigid mountings (NaN if that fit
        failed). Soft mountings make the gyroscope fit, not this estimate, wander (tens of
        degrees at 0.03 rad of wobble in the simulator), so a large value alone is no alarm.
    message : str
        Empty when identifiable, else why not.
    sign_evidence : dict of str to float
        t-statistic of each source of sign evidence for the pairing given (positive: for it;
        NaN where a source could not be evaluated).
    hinge_fit : float
        How well the gyroscopes fit a hinge about these axes, 0..1: the share of the relative
        angular velocity (ω2 in S1 minus ω1, mean-square) that lies along ``axis1``: near 1 for
        a rigid hinge, lower with soft mountings (0.65–0.8 at 0.05 rad of wobble) and when the
        sensors do not move like the two sides of one hinge. A diagnostic (the verdict uses
        ``residual_rms_deg``). NaN without motion.
    hinge_pair : bool
        False when the two sensors do not move like the two sides of one hinge (constraint
        residual above ``max_hinge_residual_deg`` with a moving joint); ``message`` then starts
        with "not a hinge pair".
    heading_std_deg : float
        Standard deviation of the heading offset δ caused by the uncertainty of the axes, deg
        (RMS over the chunks): what the axis uncertainty does to the output, since the relative
        orientation depends on the axes through δ only (eq. 1). Inf when singular.
    """

    axis1: FloatArray
    axis2: FloatArray
    certainty: float
    identifiable: bool
    method: str
    samples_used: int
    chunks_used: int
    axis_std_deg: FloatArray
    excitation: float
    heading_observability: float
    joint_motion_deg: float
    residual_rms_deg: float
    sign_source: str
    sign_margin: float
    flip_axis_angle_deg: float
    gyro_agreement_deg: float
    message: str = field(default="")
    sign_evidence: dict[str, float] = field(default_factory=dict)
    hinge_fit: float = float("nan")
    hinge_pair: bool = True
    heading_std_deg: float = float("inf")


# --- the estimator ------------------------------------------------------------------------------


class HingeAxisEstimator:
    """Online hinge-axis estimation with bounded memory.

    Feed samples with :meth:`update_batch` (any number per call) or :meth:`update` (one, fast),
    read the current estimate with :meth:`estimate`. Memory is bounded by ``max_chunks`` chunks
    of decimated samples, whatever the length of the stream.

    Parameters
    ----------
    rate : float
        Sampling rate of the input, Hz.
    settings : AxisSettings, optional
        Estimation parameters; defaults when omitted.
    fusion_settings : FusionSettings, optional
        Parameters of the online VQF filters run here when :meth:`update_batch` gets no
        orientations (the same filter as ``magfree.track(causal=True)``).

    Attributes
    ----------
    rate : float
        Input sampling rate, Hz.
    n : int
        Input samples received so far.
    """

    def __init__(
        self,
        rate: float,
        settings: AxisSettings | None = None,
        fusion_settings: FusionSettings | None = None,
    ) -> None:
        self.rate = validate.rate(rate)
        self.settings = settings or AxisSettings()
        self._fusion = fusion_settings or FusionSettings()
        s = self.settings
        self._block = max(1, round(self.rate / s.decimated_rate))
        self._rate_d = self.rate / self._block
        self._chunk_len = max(4, round(s.chunk_duration * self._rate_d))
        # decimated samples before this index are skipped (settling at the start, after gaps)
        self._skip_until = math.ceil(s.settle_time * self._rate_d)
        self._gap_run = 0  # length of the current run of invalid decimated samples
        self.n = 0
        self._filters: tuple[fusion.OnlineFusion, fusion.OnlineFusion] | None = None
        self._uses_quats: bool | None = None
        # raw samples of the incomplete decimation block: columns q1(4) q2(4) g1 a1 g2 a2 (3 each)
        self._pending = np.empty((self._block, _NCOL))
        self._n_pending = 0
        # rows given one at a time by update(), passed on together
        self._raw = np.empty((max(1, _RAW_BUFFER // self._block) * self._block, _NCOL))
        self._n_raw = 0
        # decimated samples of the chunk being filled, and their decimated-sample indices
        self._chunk = np.empty((self._chunk_len, _NCOL))
        self._chunk_index = np.empty(self._chunk_len, dtype=np.int64)
        self._n_chunk = 0
        self._n_decimated = 0  # decimated samples seen (valid or not)
        self._n_used = 0  # decimated samples appended to chunks
        self._chunk_seq = 0
        self._store: list[_Chunk] = []
        self._cached: HingeAxes | None = None

    # -- input ---------------------------------------------------------------------------------

    def update_batch(
        self,
        gyr1: ArrayLike,
        acc1: ArrayLike,
        gyr2: ArrayLike,
        acc2: ArrayLike,
        quat1: ArrayLike | None = None,
        quat2: ArrayLike | None = None,
    ) -> None:
        """Add samples.

        Parameters
        ----------
        gyr1, acc1 : (n, 3) arrays
            Gyroscope (rad/s) and accelerometer (m/s²) of sensor 1 in S1; ``(3,)`` for one
            sample. Rows with NaN (dropouts) are skipped.
        gyr2, acc2 : (n, 3) arrays
            The same for sensor 2 in S2, at the same instants.
        quat1, quat2 : (n, 4) arrays, optional
            6D orientations ``q_E1_S1``, ``q_E2_S2`` of these samples (e.g. the tracker's own).
            Either give them in every call or never: without them, online VQF filters run here.
        """
        g1 = _rows(gyr1, 3, "gyr1", "rad/s")
        a1 = _rows(acc1, 3, "acc1", "m/s²")
        g2 = _rows(gyr2, 3, "gyr2", "rad/s")
        a2 = _rows(acc2, 3, "acc2", "m/s²")
        validate.same_length({"gyr1": g1, "acc1": a1, "gyr2": g2, "acc2": a2})
        if self._with_quats(quat1, quat2):
            q1 = _rows(quat1, 4, "quat1")
            q2 = _rows(quat2, 4, "quat2")
            validate.same_length({"gyr1": g1, "quat1": q1, "quat2": q2})
        else:
            q1, q2 = self._fuse(g1, a1, g2, a2)
        n = len(g1)
        if n == 0:
            return
        rows = np.concatenate((q1, q2, g1, a1, g2, a2), axis=1)
        self.n += n
        self._cached = None
        self._flush()
        self._push_raw(rows)

    def update(
        self,
        gyr1: ArrayLike,
        acc1: ArrayLike,
        gyr2: ArrayLike,
        acc2: ArrayLike,
        quat1: ArrayLike | None = None,
        quat2: ArrayLike | None = None,
    ) -> None:
        """Add one sample: the fast path for live sensors (a few µs with orientations).

        The same as :meth:`update_batch` with one row, with lighter checks: each argument is
        three (``quat*``: four) numbers; a sample with a NaN or infinite value is a dropout.
        Rows are buffered and passed on in groups of about 64 samples, exactly as one
        :meth:`update_batch` call with them would (the estimate and the counts see them all).
        """
        if self._with_quats(quat1, quat2):
            q1 = quat1
            q2 = quat2
        else:
            q1, q2 = self._fuse_one(gyr1, acc1, gyr2, acc2)
        # rows wait in a small buffer and go on together, as one update_batch would take them
        row = self._raw[self._n_raw]
        row[_Q1] = q1
        row[_Q2] = q2
        row[_G1] = gyr1
        row[_A1] = acc1
        row[_G2] = gyr2
        row[_A2] = acc2
        self.n += 1
        self._cached = None
        self._n_raw += 1
        if self._n_raw == len(self._raw):
            self._flush()

    def _flush(self) -> None:
        """Pass the rows buffered by :meth:`update` on (before anything reads the store)."""
        if self._n_raw:
            rows = self._raw[: self._n_raw]
            self._n_raw = 0
            self._push_raw(np.where(np.isinf(rows), np.nan, rows))

    def _with_quats(self, quat1: ArrayLike | None, quat2: ArrayLike | None) -> bool:
        """Whether orientations are given; the same in every call, and both or neither."""
        with_quats = quat1 is not None or quat2 is not None
        if self._uses_quats is None:
            self._uses_quats = with_quats
        elif self._uses_quats != with_quats:
            raise ValueError("quat1/quat2: give the orientations in every update call or in none")
        if with_quats and (quat1 is None or quat2 is None):
            raise ValueError("quat1/quat2: give both orientations or neither")
        return with_quats

    def estimate(self) -> HingeAxes:
        """The hinge axes from the samples so far (cached until more samples arrive).

        Returns
        -------
        HingeAxes
            With ``identifiable=False`` and a message when the data do not determine the axes.
            No warning is issued here; :func:`estimate_hinge_axes` warns.
        """
        if self._cached is None:
            steps = self.estimate_steps()
            steps.run()
            self._cached = steps.result
        return self._cached

    def estimate_steps(self) -> Stepwise[HingeAxes]:
        """:meth:`estimate` from the samples so far, in bounded steps.

        It works on a copy of the chunks taken now, so samples fed while it is advanced do not
        change its result; each :meth:`~magfree.stages._steps.Stepwise.step` does one pass over
        the chunks' samples (a few ms for a full store), the last one sets ``result``.
        """
        self._flush()
        chunks = sorted(self._store, key=lambda c: c.seq)
        tail = self._tail_chunk()
        if tail is not None:
            chunks.append(tail)
        return _Solve(chunks, self._rate_d, self._block, self.settings)

    def is_converged(self, est: HingeAxes) -> bool:
        """Whether ``est`` is identifiable with ``axis_std_deg`` ≤ the settings'."""
        return bool(
            est.identifiable and np.max(est.axis_std_deg) <= self.settings.converged_std_deg
        )

    @property
    def converged(self) -> bool:
        """Whether the current estimate is identifiable with ``axis_std_deg`` ≤ the settings'."""
        return self.is_converged(self.estimate())

    @property
    def min_new_samples(self) -> int:
        """Decimated samples in half a chunk: the least new data worth a new estimate."""
        return max(1, self._chunk_len // 2)

    @property
    def samples_used(self) -> int:
        """Decimated samples that went into chunks so far (kept or not): the estimate can
        change when this grows."""
        self._flush()
        return self._n_used

    @property
    def chunks_seen(self) -> int:
        """Chunks completed so far (kept or not): the estimate can change when this grows."""
        self._flush()
        return self._chunk_seq

    @property
    def memory_samples(self) -> int:
        """Decimated samples held (stored chunks plus the chunk being filled)."""
        self._flush()
        return sum(len(c.data) for c in self._store) + self._n_chunk

    # -- internals -----------------------------------------------------------------------------

    def _online_filters(self) -> tuple[fusion.OnlineFusion, fusion.OnlineFusion]:
        """The two online filters used when no orientations are given (made once)."""
        if self._filters is None:
            self._filters = (
                fusion.OnlineFusion(self.rate, self._fusion),
                fusion.OnlineFusion(self.rate, self._fusion),
            )
        return self._filters

    def _fuse(
        self, g1: FloatArray, a1: FloatArray, g2: FloatArray, a2: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Online 6D orientations of these samples; NaN rows are skipped by the filters."""
        f1, f2 = self._online_filters()
        return f1.run_finite(g1, a1), f2.run_finite(g2, a2)

    def _fuse_one(
        self, g1: ArrayLike, a1: ArrayLike, g2: ArrayLike, a2: ArrayLike
    ) -> tuple[FloatArray, FloatArray]:
        """Online 6D orientations of one sample (NaN, filters untouched, for a dropout)."""
        filters = self._online_filters()
        out = []
        for filt, g, a in ((filters[0], g1, a1), (filters[1], g2, a2)):
            g = np.asarray(g, dtype=np.float64)
            a = np.asarray(a, dtype=np.float64)
            out.append(filt.step(g, a) if np.isfinite(g).all() and np.isfinite(a).all() else _NAN4)
        return out[0], out[1]

    def _push_raw(self, rows: FloatArray) -> None:
        """Append raw rows; complete decimation blocks go on as decimated samples."""
        d = self._block
        if self._n_pending:
            take = min(d - self._n_pending, len(rows))
            self._pending[self._n_pending : self._n_pending + take] = rows[:take]
            self._n_pending += take
            rows = rows[take:]
            if self._n_pending < d:
                return
            self._push_decimated(_decimate(self._pending, d))
            self._n_pending = 0
        m = len(rows) // d
        if m:
            self._push_decimated(_decimate(rows[: m * d], d))
        rest = rows[m * d :]
        self._pending[: len(rest)] = rest
        self._n_pending = len(rest)

    def _push_decimated(self, dec: FloatArray) -> None:
        """Append decimated samples; a NaN sample ends the chunk and starts a settling time."""
        index = self._n_decimated + np.arange(len(dec), dtype=np.int64)
        self._n_decimated += len(dec)
        ok = np.isfinite(dec).all(axis=1)
        edges = np.flatnonzero(ok[1:] != ok[:-1]) + 1
        bounds = np.concatenate(([0], edges, [len(dec)]))
        s = self.settings
        for lo, hi in itertools.pairwise(bounds):
            if not ok[lo]:  # a run of dropouts (maybe continuing one from the last call)
                self._gap_run += hi - lo
                self._end_chunk()
                gap = self._gap_run / self._rate_d
                settle = min(s.gap_settle_factor * gap, s.gap_settle_max)
                self._skip_until = max(
                    self._skip_until, int(index[hi - 1]) + 1 + math.ceil(settle * self._rate_d)
                )
                continue
            self._gap_run = 0
            keep = index[lo:hi] >= self._skip_until
            self._append(dec[lo:hi][keep], index[lo:hi][keep])

    def _append(self, dec: FloatArray, index: IntArray) -> None:
        """Append valid decimated samples to the chunk being filled; store full chunks."""
        self._n_used += len(dec)
        while len(dec):
            take = min(self._chunk_len - self._n_chunk, len(dec))
            self._chunk[self._n_chunk : self._n_chunk + take] = dec[:take]
            self._chunk_index[self._n_chunk : self._n_chunk + take] = index[:take]
            self._n_chunk += take
            dec, index = dec[take:], index[take:]
            if self._n_chunk == self._chunk_len:
                self._end_chunk()

    def _end_chunk(self) -> None:
        """Close the chunk being filled: kept if long enough (see ``min_partial_chunk``)."""
        chunk = self._tail_chunk()
        if chunk is not None:
            self._keep(chunk)
            self._chunk_seq += 1
        self._n_chunk = 0

    def _keep(self, chunk: _Chunk) -> None:
        """Store a completed chunk, replacing the least-excited one when the store is full."""
        if len(self._store) < self.settings.max_chunks:
            self._store.append(chunk)
            return
        worst = min(range(len(self._store)), key=lambda i: self._store[i].score)
        if chunk.score > self._store[worst].score:
            self._store[worst] = chunk

    def _tail_chunk(self) -> _Chunk | None:
        """The chunk being filled as a chunk, if it holds enough samples, else None."""
        if self._n_chunk >= max(4, self.settings.min_partial_chunk * self._chunk_len):
            return _Chunk.make(
                self._chunk[: self._n_chunk], self._chunk_index[: self._n_chunk], self._chunk_seq
            )
        return None


def estimate_hinge_axes(
    gyr1: ArrayLike,
    acc1: ArrayLike,
    gyr2: ArrayLike,
    acc2: ArrayLike,
    rate: float,
    *,
    quat1: ArrayLike | None = None,
    quat2: ArrayLike | None = None,
    causal: bool = False,
    settings: AxisSettings | None = None,
    fusion_settings: FusionSettings | None = None,
    warn: bool = True,
) -> HingeAxes:
    """Estimate the hinge axis in both sensor frames from a recording.

    Parameters
    ----------
    gyr1, acc1 : (N, 3) arrays
        Gyroscope (rad/s) and accelerometer (m/s²) of sensor 1, in S1.
    gyr2, acc2 : (N, 3) arrays
        The same for sensor 2, in S2, sampled at the same instants.
    rate : float
        Sampling rate, Hz.
    quat1, quat2 : (N, 4) arrays, optional
        6D orientations ``q_E1_S1``, ``q_E2_S2`` (e.g. ``TrackResult.quat1/quat2``); computed
        here by VQF when omitted.
    causal : bool
        When the orientations are computed here: online VQF (then the result equals that of a
        :class:`HingeAxisEstimator` fed the same samples) instead of offline VQF.
    settings : AxisSettings, optional
        Estimation parameters.
    fusion_settings : FusionSettings, optional
        VQF parameters for the orientations computed here.
    warn : bool
        Issue a :class:`HingeAxisWarning` when the axes are not identifiable.

    Returns
    -------
    HingeAxes
        ``axis1`` in S1, ``axis2`` in S2 with consistent signs, certainty and diagnostics.

    Raises
    ------
    ValueError
        For malformed input (naming the argument).
    """
    rate = validate.rate(rate)
    arrays = {
        name: _rows(value, 3, name, unit)
        for name, value, unit in (
            ("gyr1", gyr1, "rad/s"),
            ("acc1", acc1, "m/s²"),
            ("gyr2", gyr2, "rad/s"),
            ("acc2", acc2, "m/s²"),
        )
    }
    validate.same_length(arrays)
    if len(arrays["gyr1"]) == 0:
        raise ValueError("gyr1: has no samples")
    est = HingeAxisEstimator(rate, settings, fusion_settings)
    if quat1 is None and quat2 is None and not causal:
        fs = fusion_settings or FusionSettings()
        quat1, quat2 = (
            fusion.fuse_finite(arrays[g], arrays[a], rate, fs)
            for g, a in (("gyr1", "acc1"), ("gyr2", "acc2"))
        )
    est.update_batch(*arrays.values(), quat1=quat1, quat2=quat2)
    result = est.estimate()
    if warn and not result.identifiable:
        warnings.warn(f"hinge axes not identifiable: {result.message}", HingeAxisWarning, 2)
    return result


# --- chunks and decimation ----------------------------------------------------------------------

_NCOL = 20  # q1(4) q2(4) gyr1 acc1 gyr2 acc2 (3 each)
_RAW_BUFFER = 64  # raw samples update() buffers before passing them on (rounded to blocks)
_NAN4 = np.full(4, np.nan)
_Q1, _Q2 = slice(0, 4), slice(4, 8)
_G1, _A1, _G2, _A2 = slice(8, 11), slice(11, 14), slice(14, 17), slice(17, 20)


@dataclass(frozen=True)
class _Chunk:
    """Decimated samples ``data (L, 20)`` of one chunk, their indices, order and score."""

    data: FloatArray
    index: IntArray
    seq: int
    score: float

    @classmethod
    def make(cls, data: FloatArray, index: IntArray, seq: int) -> _Chunk:
        data = data.copy()
        # tilt variation: 1 − |mean vertical| in each sensor frame (0 when the tilt is constant)
        score = 0.0
        for q in (data[:, _Q1], data[:, _Q2]):
            score += 1.0 - float(np.linalg.norm(_vertical(q).mean(axis=0)))
        return cls(data, index.copy(), seq, score)


def _decimate(rows: FloatArray, d: int) -> FloatArray:
    """Block means of ``(m·d, 20)`` raw rows: ``(m, 20)``; a block with a NaN gives NaN."""
    if d == 1:
        return rows.copy()
    m = len(rows) // d
    blocks = rows[: m * d].reshape(m, d, _NCOL)
    out = blocks.mean(axis=1)
    for sl in (_Q1, _Q2):
        out[:, sl] = quat.mean_blocks(rows[: m * d, sl], d)
    return out


def _rows(value: ArrayLike, width: int, name: str, unit: str = "") -> FloatArray:
    """``value`` as a float64 ``(n, width)`` array; one row may be given as ``(width,)``.

    NaN marks a missing sample (kept, skipped later); an infinite value is refused.
    """
    in_unit = f" in {unit}" if unit else ""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be an (n, {width}) array of numbers{in_unit}") from None
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width:
        raise ValueError(f"{name}: must have shape (n, {width}){in_unit}, got {arr.shape}")
    inf = np.isinf(arr).any(axis=1)
    if inf.any():
        raise ValueError(
            f"{name}: {int(inf.sum())} sample(s) are infinite (first at index "
            f"{int(np.argmax(inf))}); mark missing samples with NaN"
        )
    return arr


def _vertical(q: FloatArray) -> FloatArray:
    """The vertical (z of E) in the sensor frame for ``q = q_E_S``: third row of ``R_E_S``."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack((2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)), -1)


# --- the solver ---------------------------------------------------------------------------------


class _Problem:
    """The stacked decimated samples of the chunks used and the cost (A1) on them.

    Attributes
    ----------
    R1, R2 : (M, 3, 3) arrays
        ``R_E1_S1``, ``R_E2_S2`` of each sample.
    starts : (W,) int array
        First sample of each chunk (samples are ordered chunk by chunk).
    chunk : (M,) int array
        Chunk of each sample.
    """

    def __init__(self, chunks: list[_Chunk], rate_d: float) -> None:
        data = np.concatenate([c.data for c in chunks])
        self.index = np.concatenate([c.index for c in chunks])
        lengths = np.array([len(c.data) for c in chunks])
        self.starts = np.concatenate(([0], np.cumsum(lengths)[:-1]))
        self.chunk = np.repeat(np.arange(len(chunks)), lengths)
        self.m = len(data)
        self.w = len(chunks)
        self.rate_d = rate_d
        self.R1 = quat.to_matrix(data[:, _Q1])
        self.R2 = quat.to_matrix(data[:, _Q2])
        self._R1f = self.R1.reshape(-1, 3)
        self._R2f = self.R2.reshape(-1, 3)
        # sub-blocks of about 1 s within the chunks, for the slow part of the residual
        sub = max(1, round(rate_d))
        subs = [st + np.arange(0, n, sub) for st, n in zip(self.starts, lengths, strict=True)]
        self.sub_starts = np.concatenate(subs)
        self.gyr1, self.acc1 = data[:, _G1], data[:, _A1]
        self.gyr2, self.acc2 = data[:, _G2], data[:, _A2]

    def chunk_sum(self, x: FloatArray) -> FloatArray:
        """Sum of per-sample values ``(M, ...)`` over each chunk: ``(W, ...)``."""
        return np.add.reduceat(x, self.starts, axis=0)

    def axes_in_reference(self, j1: FloatArray, j2: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``a = R_E1_S1 j1`` and ``b = R_E2_S2 j2``, each ``(M, 3)``."""
        return (self._R1f @ j1).reshape(-1, 3), (self._R2f @ j2).reshape(-1, 3)

    def chunk_costs(self, j1: FloatArray, j2: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Cost (A1) of each chunk with its best ``δ_c``, and those ``δ_c`` (rad), ``(W,)`` each.

        ``Σ |a − R_z(δ) b|² = Σ (2 − 2 a_z b_z) − 2 Re(e^{−iδ} Z)`` with ``Z = Σ a_h conj(b_h)``,
        least at ``δ = arg Z`` (``constraint.py``).
        """
        return self._evaluate(j1, j2)[2:]

    def _evaluate(
        self, j1: FloatArray, j2: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        a, b = self.axes_in_reference(j1, j2)
        re = self.chunk_sum(a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1])
        im = self.chunk_sum(a[:, 1] * b[:, 0] - a[:, 0] * b[:, 1])
        base = self.chunk_sum(2.0 - 2.0 * a[:, 2] * b[:, 2])
        return a, b, np.maximum(base - 2.0 * np.hypot(re, im), 0.0), np.arctan2(im, re)

    def cost(self, j1: FloatArray, j2: FloatArray) -> float:
        """Total cost (A1) with the best ``δ_c``."""
        return float(self._evaluate(j1, j2)[2].sum())

    def linearize(self, j1: FloatArray, j2: FloatArray) -> _Linearization:
        """Gauss-Newton normal equations of (A1) in the axes' tangent coordinates, δ eliminated.

        Residual ``r = a − R_z(δ_c) b`` (3 per sample); ``∂r/∂u1 = R1 B1``,
        ``∂r/∂u2 = −R_z R2 B2``, ``∂r/∂δ_c = (c_y, −c_x, 0)`` with ``c = R_z(δ_c) b``. With
        ``H = [[Huu, Hud], [Hdu, Hdd]]`` (Hdd diagonal, one δ per chunk) the Schur complement
        ``S = Huu − Hud Hdd⁻¹ Hdu`` is the information on the axes with the δ_c profiled out.
        """
        a, b, costs, delta = self._evaluate(j1, j2)
        B1, B2 = _tangent_basis(j1), _tangent_basis(j2)
        P1 = (self._R1f @ B1).reshape(-1, 3, 2)
        P2 = (self._R2f @ B2).reshape(-1, 3, 2)
        cd = np.cos(delta)[self.chunk][:, None]
        sd = np.sin(delta)[self.chunk][:, None]
        cx = cd[:, 0] * b[:, 0] - sd[:, 0] * b[:, 1]
        cy = sd[:, 0] * b[:, 0] + cd[:, 0] * b[:, 1]
        rx, ry, rz = a[:, 0] - cx, a[:, 1] - cy, a[:, 2] - b[:, 2]
        # rows x, y, z of ∂r/∂u, each (M, 4)
        Jx = np.concatenate((P1[:, 0], -(cd * P2[:, 0] - sd * P2[:, 1])), axis=1)
        Jy = np.concatenate((P1[:, 1], -(sd * P2[:, 0] + cd * P2[:, 1])), axis=1)
        Jz = np.concatenate((P1[:, 2], -P2[:, 2]), axis=1)
        Huu = Jx.T @ Jx + Jy.T @ Jy + Jz.T @ Jz
        per_u = Jx * rx[:, None] + Jy * ry[:, None] + Jz * rz[:, None]
        Hud = self.chunk_sum(Jx * cy[:, None] - Jy * cx[:, None])  # (W, 4)
        Hdd = self.chunk_sum(cx * cx + cy * cy) + 1e-9  # (W,)
        gd = self.chunk_sum(cy * rx - cx * ry)  # (W,), ≈ 0 at the best δ_c
        S = Huu - (Hud / Hdd[:, None]).T @ Hud
        chunk_grad = self.chunk_sum(per_u) - Hud * (gd / Hdd)[:, None]
        # RMS of the residual averaged over ~1 s: the slow (systematic) part of the misfit
        r = np.stack((rx, ry, rz), axis=1)
        counts = np.diff(np.append(self.sub_starts, self.m))[:, None]
        slow = np.add.reduceat(r, self.sub_starts, axis=0) / counts
        return _Linearization(
            slow_residual=float(np.sqrt(np.mean(np.sum(slow * slow, axis=1)))),
            j1=j1,
            j2=j2,
            costs=costs,
            delta=delta,
            S=0.5 * (S + S.T),
            grad=chunk_grad.sum(axis=0),
            chunk_grad=chunk_grad,
            delta_sens=-Hud / Hdd[:, None],
            B1=B1,
            B2=B2,
            a=a,
            b=b,
        )

    def refine(self, j1: FloatArray, j2: FloatArray, iterations: int) -> _Refine:
        """Levenberg-Marquardt on (A1) from ``(j1, j2)``, in steps of one pass over the samples;
        its result: the axes and their cost."""
        return _Refine(self, j1, j2, iterations)

    def joint_motion_deg(self, lin: _Linearization) -> float:
        """Circular standard deviation (deg) of the joint angle about ``lin``'s axes.

        The joint angle θ(t) is the angle, about ``j1``, of ``q_S1_S2(t) u`` for a fixed ``u ⊥ j2``,
        with ``q_S1_S2 = inverse(q_E1_S1) ⊗ R_z(δ_c) ⊗ q_E2_S2`` (eq. 1).
        """
        u = lin.B2[:, 0]
        w, w_perp = lin.B1[:, 0], lin.B1[:, 1]
        cd = np.cos(lin.delta)[self.chunk]
        sd = np.sin(lin.delta)[self.chunk]
        v_e1 = _rot_z_rows((self._R2f @ u).reshape(-1, 3), cd, sd)  # u in E1
        v = np.einsum("mji,mj->mi", self.R1, v_e1)  # … and in S1
        theta = np.arctan2(v @ w_perp, v @ w)
        r = float(np.hypot(np.mean(np.cos(theta)), np.mean(np.sin(theta))))
        return math.degrees(math.sqrt(-2.0 * math.log(min(max(r, 1e-300), 1.0))))

    def hinge_fit(self, lin: _Linearization) -> float:
        """Share of the relative angular velocity along the axis, 0..1 (NaN without motion).

        ``ω_rel = R_z(δ_c) R_E2_S2 ω2 − R_E1_S1 ω1`` (in E1) lies along ``a = R_E1_S1 j1`` for a
        hinge; the result is ``Σ (ω_rel · a)² / Σ |ω_rel|²``.
        """
        cd = np.cos(lin.delta)[self.chunk]
        sd = np.sin(lin.delta)[self.chunk]
        w1 = np.einsum("mij,mj->mi", self.R1, self.gyr1)
        w2 = _rot_z_rows(np.einsum("mij,mj->mi", self.R2, self.gyr2), cd, sd)
        rel = w2 - w1
        total = float(np.sum(rel * rel))
        if not total > (_MIN_RATE_RMS**2) * self.m * 1e-2:
            return float("nan")
        along = np.einsum("mi,mi->m", rel, lin.a)
        return float(np.sum(along * along) / total)

    def joint_centre_residuals(self, j1: FloatArray, j2: FloatArray) -> FloatArray:
        """Residual energy per sample ``(M,)`` of the least-squares fit of (A2) for this pairing.

        Unknowns: the lever arms ``r1`` (S1), ``r2`` (S2), m; ``δ_c`` from (A1). The gravity in
        both accelerometers cancels (same vertical). ``ω̇`` by central differences within runs of
        consecutive decimated samples.
        """
        _, delta = self.chunk_costs(j1, j2)
        cd = np.cos(delta)[self.chunk]
        sd = np.sin(delta)[self.chunk]
        dw1, dw2 = self._angular_acceleration()
        K1 = _lever_matrix(self.gyr1, dw1)
        K2 = _lever_matrix(self.gyr2, dw2)
        A1 = self.R1 @ K1
        A2 = self.R2 @ K2
        A2r = np.stack([_rot_z_rows(A2[:, :, k], cd, sd) for k in range(3)], axis=2)
        y = np.einsum("mij,mj->mi", self.R1, self.acc1) - _rot_z_rows(
            np.einsum("mij,mj->mi", self.R2, self.acc2), cd, sd
        )
        A = np.concatenate((A1, -A2r), axis=2).reshape(-1, 6)
        lever, *_ = np.linalg.lstsq(A, y.reshape(-1), rcond=None)
        e = (y.reshape(-1) - A @ lever).reshape(-1, 3)
        return np.einsum("mi,mi->m", e, e)

    def _angular_acceleration(self) -> tuple[FloatArray, FloatArray]:
        idx, ch = self.index, self.chunk
        prev = np.concatenate(([False], (idx[1:] == idx[:-1] + 1) & (ch[1:] == ch[:-1])))
        nxt = np.concatenate((prev[1:], [False]))
        i = np.arange(self.m)
        lo = np.where(prev, i - 1, i)
        hi = np.where(nxt, i + 1, i)
        span = (hi - lo) / self.rate_d
        ok = span > 0
        safe = np.where(ok, span, 1.0)[:, None]
        out = []
        for g in (self.gyr1, self.gyr2):
            out.append(np.where(ok[:, None], (g[hi] - g[lo]) / safe, 0.0))
        return out[0], out[1]


class _Refine(Stepwise[tuple[FloatArray, FloatArray, float]]):
    """:meth:`_Problem.refine`: Levenberg-Marquardt on (A1), one pass over the samples a step
    (a linearization, or the cost of a trial step)."""

    def __init__(self, prob: _Problem, j1: FloatArray, j2: FloatArray, iterations: int) -> None:
        super().__init__()
        self._prob = prob
        self._j1 = j1 / np.linalg.norm(j1)
        self._j2 = j2 / np.linalg.norm(j2)
        self._iterations = iterations

    def start(self) -> bool:
        self._lin = self._prob.linearize(self._j1, self._j2)
        return self.pause(self._first)

    def _first(self) -> bool:
        self._f = float(self._lin.costs.sum())
        self._mu = 1e-4
        self._done_iterations = 0
        return self._trial()

    def _trial(self) -> bool:
        if self._done_iterations == self._iterations:
            return self._end()
        self._done_iterations += 1
        lin = self._lin
        A = lin.S + self._mu * np.diag(np.diag(lin.S)) + 1e-12 * np.eye(4)
        try:
            self._u = -np.linalg.solve(A, lin.grad)
        except np.linalg.LinAlgError:
            return self._end()
        self._n1 = _unit(self._j1 + lin.B1 @ self._u[:2])
        self._n2 = _unit(self._j2 + lin.B2 @ self._u[2:])
        self._f_new = self._prob.cost(self._n1, self._n2)
        return self.pause(self._judge)

    def _judge(self) -> bool:
        f, f_new, u = self._f, self._f_new, self._u
        if f_new <= f:
            small = f - f_new <= 1e-10 * max(f, 1e-12) or float(np.abs(u).max()) < 1e-9
            self._j1, self._j2, self._f = self._n1, self._n2, f_new
            if small:
                return self._end()
            self._lin = self._prob.linearize(self._j1, self._j2)
            return self.pause(self._accepted)
        self._mu *= 10.0
        if self._mu > 1e6:
            return self._end()
        return self._trial()

    def _accepted(self) -> bool:
        self._mu = max(0.1 * self._mu, 1e-10)
        return self._trial()

    def _end(self) -> bool:
        return self.finish((self._j1, self._j2, self._f))


@dataclass(frozen=True)
class _Linearization:
    """(A1) at the axes ``j1``, ``j2``: the slow residual (rad, RMS of 1-s means), chunk costs,
    ``δ_c``, information ``S`` (4×4, δ eliminated), gradient, per-chunk gradients ``(W, 4)``,
    the sensitivity ``∂δ_c/∂u`` of each chunk's best heading offset to the axes ``(W, 4)``,
    tangent bases, ``a`` and ``b``."""

    j1: FloatArray
    j2: FloatArray
    slow_residual: float
    costs: FloatArray
    delta: FloatArray
    S: FloatArray
    grad: FloatArray
    chunk_grad: FloatArray
    delta_sens: FloatArray
    B1: FloatArray
    B2: FloatArray
    a: FloatArray
    b: FloatArray


class _Solve(Stepwise[HingeAxes]):
    """The axes from the chunks (the shared core of the batch and online forms), in steps of
    one pass over the samples, each with one BLAS thread."""

    def __init__(self, chunks: list[_Chunk], rate_d: float, block: int, s: AxisSettings) -> None:
        super().__init__(one_blas_thread)
        self._chunks, self._rate_d, self._block, self._s = chunks, rate_d, block, s

    def start(self) -> bool:
        if not self._chunks:
            return self.finish(_no_data("no usable samples yet (not even half a chunk)"))
        self._prob = _Problem(self._chunks, self._rate_d)
        return self.pause(self._lift)

    def _lift(self) -> bool:
        # starting points: lifted gyroscope constraint and inclination null vectors, both pairings
        self._lifted = _lifted_gyro(self._prob.gyr1, self._prob.gyr2)
        return self.pause(self._inclined_start)

    def _inclined_start(self) -> bool:
        prob = self._prob
        self._starts = [] if self._lifted is None else [self._lifted]
        g1 = prob.R1[:, 2, :]  # vertical in S1
        g2 = prob.R2[:, 2, :]
        # g1·j1 − g2·j2 = 0: the right singular vector of [g1, −g2] of the least singular value
        v = np.linalg.svd(np.concatenate((g1, -g2), axis=1), full_matrices=False)[2][-1]
        if min(np.linalg.norm(v[:3]), np.linalg.norm(v[3:])) > 0.1:
            self._starts.append((_unit(v[:3]), _unit(v[3:])))
        return self.pause(self._horizontal_start)

    def _horizontal_start(self) -> bool:
        # axis horizontal throughout: the normals of the planes the verticals move in
        self._normals = (
            np.linalg.svd(self._prob.R1[:, 2, :], full_matrices=False)[2][-1],
            np.linalg.svd(self._prob.R2[:, 2, :], full_matrices=False)[2][-1],
        )
        return self.pause(self._start_costs)

    def _start_costs(self) -> bool:
        self._starts.append(self._normals)
        self._pairs = [(j1, sg * j2) for j1, j2 in self._starts for sg in (1.0, -1.0)]
        self._costs: list[tuple[float, FloatArray, FloatArray]] = []
        return self._next_cost()

    def _next_cost(self) -> bool:
        if len(self._costs) < len(self._pairs):
            j1, j2 = self._pairs[len(self._costs)]
            self._costs.append((self._prob.cost(j1, j2), j1, j2))
            return self.pause(self._next_cost)
        self._scored = sorted(self._costs, key=lambda t: t[0])
        self._refined: list[tuple[FloatArray, FloatArray]] = []
        self._best: tuple[FloatArray, FloatArray, float] | None = None
        return self._next_refine()

    def _next_refine(self) -> bool:
        """Refine the best starts, two at most, on different lines."""
        while self._scored and len(self._refined) < 2:
            _, j1, j2 = self._scored.pop(0)
            # a start on the lines of one already tried (either pairing) adds nothing
            if any(_same_lines((j1, j2), r, 3.0) for r in self._refined):
                continue
            self._refined.append((j1, j2))
            return self.call(self._prob.refine(j1, j2, self._s.max_iterations), self._refined_one)
        assert self._best is not None
        j1, j2, _ = self._best
        self._lin = self._prob.linearize(j1, j2)
        return self.pause(self._sign)

    def _refined_one(self, cand: tuple[FloatArray, FloatArray, float]) -> bool:
        if self._best is None or cand[2] < self._best[2]:
            self._best = cand
        return self._next_refine()

    def _sign(self) -> bool:
        # --- sign pairing (axes_sign.py) --------------------------------------------------------
        return self.call(SignSteps(self._prob, self._lin, self._s), self._signed)

    def _signed(self, sign: SignDecision) -> bool:
        assert self._best is not None
        self._sign_decision = sign
        self._j1, self._j2 = sign.axes
        if not np.allclose(sign.axes, self._best[:2]):
            self._lin = self._prob.linearize(self._j1, self._j2)
            return self.pause(self._uncertainty)
        return self._uncertainty()

    def _uncertainty(self) -> bool:
        prob, lin = self._prob, self._lin
        self._std, self._excitation, self._heading_std = _axis_std(lin, prob, self._s)
        a, b = lin.a, lin.b
        self._h_obs = float(np.mean(np.hypot(a[:, 0], a[:, 1]) * np.hypot(b[:, 0], b[:, 1])))
        self._resid = math.degrees(math.sqrt(max(float(lin.costs.sum()), 0.0) / prob.m))
        self._motion = prob.joint_motion_deg(lin)
        return self.pause(self._gyro)

    def _gyro(self) -> bool:
        """The largest angle (deg, signs ignored) between the axes and the gyroscope-only fit
        started from the lifted constraint (NaN without it)."""
        if self._lifted is None:
            return self._verdict(math.nan)
        j1, j2 = self._j1, self._j2

        def agreement(fit: tuple[FloatArray, FloatArray]) -> bool:
            return self._verdict(
                max(_angle_deg(j1, fit[0], signed=False), _angle_deg(j2, fit[1], signed=False))
            )

        return self.call(_SeelRefine(self._prob.gyr1, self._prob.gyr2, *self._lifted), agreement)

    def _verdict(self, gyro: float) -> bool:
        # --- verdict (axes_verdict.py) ----------------------------------------------------------
        prob, lin, s, sign = self._prob, self._lin, self._s, self._sign_decision
        j1, j2 = self._j1, self._j2
        fit = prob.hinge_fit(lin)
        rate_rms = math.sqrt(float(np.mean(np.sum(prob.gyr1**2 + prob.gyr2**2, axis=1))))
        v = verdict(
            rate_rms=rate_rms,
            motion_deg=self._motion,
            axis_std_deg=self._std,
            heading_observability=self._h_obs,
            residual_deg=self._resid,
            hinge_fit=fit,
            sign=sign,
            s=s,
        )
        if j1[int(np.argmax(np.abs(j1)))] < 0:
            j1, j2 = -j1, -j2
        return self.finish(
            HingeAxes(
                axis1=j1,
                axis2=j2,
                certainty=v.certainty,
                identifiable=not v.reasons,
                method=f"6d-chunks, sign by {sign.source}",
                samples_used=int(prob.m * self._block),
                chunks_used=prob.w,
                axis_std_deg=self._std,
                excitation=self._excitation,
                heading_observability=self._h_obs,
                joint_motion_deg=self._motion,
                residual_rms_deg=self._resid,
                sign_source=sign.source,
                sign_margin=float(sign.margin),
                flip_axis_angle_deg=float(sign.flip_axis_angle_deg),
                gyro_agreement_deg=gyro,
                message="; ".join(v.reasons),
                sign_evidence=sign.evidence,
                hinge_fit=fit,
                hinge_pair=v.hinge_pair,
                heading_std_deg=self._heading_std,
            )
        )


def given_axes(axis1: FloatArray, axis2: FloatArray) -> HingeAxes:
    """The :class:`HingeAxes` record of axes the user gave (unit vectors, not estimated).

    ``method="given"``, certainty 1, identifiable; the estimation figures are NaN (nothing was
    estimated).
    """
    nan = float("nan")
    return HingeAxes(
        axis1=np.array(axis1, dtype=np.float64),
        axis2=np.array(axis2, dtype=np.float64),
        certainty=1.0,
        identifiable=True,
        method="given",
        samples_used=0,
        chunks_used=0,
        axis_std_deg=np.zeros(2),
        excitation=nan,
        heading_observability=nan,
        joint_motion_deg=nan,
        residual_rms_deg=nan,
        sign_source="given",
        sign_margin=nan,
        flip_axis_angle_deg=nan,
        gyro_agreement_deg=nan,
    )


def _no_data(why: str) -> HingeAxes:
    nan3 = np.full(3, np.nan)
    return HingeAxes(
        axis1=nan3,
        axis2=nan3.copy(),
        certainty=0.0,
        identifiable=False,
        method="none",
        samples_used=0,
        chunks_used=0,
        axis_std_deg=np.full(2, np.inf),
        excitation=0.0,
        heading_observability=0.0,
        joint_motion_deg=0.0,
        residual_rms_deg=float("nan"),
        sign_source="undecided",
        sign_margin=0.0,
        flip_axis_angle_deg=float("nan"),
        gyro_agreement_deg=float("nan"),
        message=why,
    )


def _lifted_gyro(gyr1: FloatArray, gyr2: FloatArray) -> tuple[FloatArray, FloatArray] | None:
    """Seel's constraint as linear least squares in ``J_k = j_k j_kᵀ`` (leading eigenvectors).

    ``|ω × j|² = |ω|² − ωᵀ J ω`` for a unit ``j``, so ``|ω1 × j1|² = |ω2 × j2|²`` (Seel et al.
    2012) is linear in the six entries of each symmetric ``J_k``:
    ``ω1ᵀ J1 ω1 − ω2ᵀ J2 ω2 = |ω1|² − |ω2|²``. The pair ``(I − J1, I − J2)`` solves the
    homogeneous equation (it is the constraint itself), so ``tr J1 = tr J2 = 1`` fix the solution.
    Rows are weighted by ``1 / (|ω1|² + |ω2|² + (0.2 rad/s)²)``, so slow samples count little.
    """
    n1 = np.einsum("mi,mi->m", gyr1, gyr1)
    n2 = np.einsum("mi,mi->m", gyr2, gyr2)
    wt = 1.0 / (n1 + n2 + 0.04)
    if float(np.sum((n1 + n2) * wt)) < 3.0:  # fewer than a few moving samples
        return None
    A = np.concatenate((_quad_features(gyr1), -_quad_features(gyr2)), axis=1) * wt[:, None]
    y = (n1 - n2) * wt
    C = np.zeros((2, 12))
    C[0, :3] = 1.0
    C[1, 6:9] = 1.0
    kkt = np.block([[A.T @ A, C.T], [C, np.zeros((2, 2))]])
    rhs = np.concatenate((A.T @ y, [1.0, 1.0]))
    x = np.linalg.lstsq(kkt, rhs, rcond=None)[0][:12]
    axes = []
    for v in (x[:6], x[6:]):
        M = np.array([[v[0], v[3], v[4]], [v[3], v[1], v[5]], [v[4], v[5], v[2]]])
        axes.append(np.linalg.eigh(M)[1][:, -1])
    return axes[0], axes[1]


def _quad_features(w: FloatArray) -> FloatArray:
    """``(x², y², z², 2xy, 2xz, 2yz)`` of each row: ``ωᵀ J ω`` is their product with J's entries."""
    x, y, z = w[:, 0], w[:, 1], w[:, 2]
    return np.stack((x * x, y * y, z * z, 2 * x * y, 2 * x * z, 2 * y * z), axis=1)


class _SeelRefine(Stepwise[tuple[FloatArray, FloatArray]]):
    """Gauss-Newton on the residual ``|ω1 × j1| − |ω2 × j2|`` (Seel et al. 2012, 2014) from
    ``(j1, j2)``, one iteration a step; its result: the axes."""

    def __init__(
        self,
        gyr1: FloatArray,
        gyr2: FloatArray,
        j1: FloatArray,
        j2: FloatArray,
        iterations: int = 20,
    ) -> None:
        super().__init__()
        self._gyr1, self._gyr2 = gyr1, gyr2
        self._j1, self._j2 = j1, j2
        self._iterations = iterations

    def _residual(self, k1: FloatArray, k2: FloatArray) -> tuple[FloatArray, ...]:
        c1, c2 = np.cross(self._gyr1, k1), np.cross(self._gyr2, k2)
        m1 = np.linalg.norm(c1, axis=1) + 1e-9
        m2 = np.linalg.norm(c2, axis=1) + 1e-9
        return m1 - m2, c1, c2, m1, m2

    def start(self) -> bool:
        self._state = self._residual(self._j1, self._j2)
        e = self._state[0]
        self._f = float(e @ e)
        self._mu = 1e-3
        self._done_iterations = 0
        return self._iterate()

    def _iterate(self) -> bool:
        if self._done_iterations == self._iterations:
            return self.finish((self._j1, self._j2))
        self._done_iterations += 1
        e, c1, c2, m1, m2 = self._state
        j1, j2, mu = self._j1, self._j2, self._mu
        B1, B2 = _tangent_basis(j1), _tangent_basis(j2)
        # ∂|ω × j|/∂j = ((ω × j) × ω) / |ω × j|
        d1 = np.cross(c1, self._gyr1) / m1[:, None]
        d2 = -np.cross(c2, self._gyr2) / m2[:, None]
        J = np.concatenate((d1 @ B1, d2 @ B2), axis=1)
        H = J.T @ J
        u = -np.linalg.lstsq(H + mu * np.diag(np.diag(H)) + 1e-12 * np.eye(4), J.T @ e, None)[0]
        self._k = _unit(j1 + B1 @ u[:2]), _unit(j2 + B2 @ u[2:])
        self._trial = self._residual(*self._k)
        return self.pause(self._judge)

    def _judge(self) -> bool:
        e_new = self._trial[0]
        f, f_new = self._f, float(e_new @ e_new)
        if f_new <= f:
            done = f - f_new <= 1e-10 * max(f, 1e-12)
            (self._j1, self._j2), self._state, self._f = self._k, self._trial, f_new
            self._mu = max(0.1 * self._mu, 1e-10)
            if done:
                return self.finish((self._j1, self._j2))
        else:
            self._mu *= 10.0
            if self._mu > 1e6:
                return self.finish((self._j1, self._j2))
        return self._iterate()


def _axis_std(
    lin: _Linearization, prob: _Problem, s: AxisSettings
) -> tuple[FloatArray, float, float]:
    """Standard deviation (deg) of each axis direction, the per-sample excitation, and the
    standard deviation (deg) of the heading offset that the axis uncertainty causes.

    Covariance of the tangent coordinates: the chunk-clustered sandwich
    ``S⁻¹ (Σ_c g_c g_cᵀ) S⁻¹`` (chunks as independent units; ``g_c`` the chunk's gradient with
    its δ profiled out) plus a floor ``(ε² L / 3) S⁻¹`` for a systematic error ε per sample,
    correlated over a chunk of L samples: ε is the RMS of the residual averaged over about 1 s
    (the slow misfit, e.g. inclination errors of the 6D filters), at least ``model_error_deg``.
    Chunks are few and their gradients fitted, so the sandwich alone runs low; the floor keeps a
    weakly excited direction from looking certain when errors of the orientations, not the
    motion, excite it.

    The output depends on the axes through the heading offset only (eq. 1): a direction of the
    axes that the motion does not excite may also leave δ unchanged. The heading standard
    deviation is ``√(Σ_c L_c h_c C h_cᵀ / Σ_c L_c)`` with ``h_c = ∂δ_c/∂u`` and ``C`` the
    covariance above.
    """
    ev, V = np.linalg.eigh(lin.S)
    excitation = float(max(ev[0], 0.0) / prob.m)
    if not ev[0] > 1e-12 * max(ev[-1], 1e-300):
        return np.full(2, np.inf), excitation, math.inf
    S_inv = (V / ev) @ V.T
    eps = max(math.radians(s.model_error_deg), lin.slow_residual)
    mean_len = prob.m / prob.w
    cov = S_inv @ (lin.chunk_grad.T @ lin.chunk_grad) @ S_inv + (eps**2 * mean_len / 3.0) * S_inv
    std = np.array(
        [
            math.degrees(math.sqrt(max(np.linalg.eigvalsh(cov[k : k + 2, k : k + 2])[-1], 0.0)))
            for k in (0, 2)
        ]
    )
    lengths = np.diff(np.append(prob.starts, prob.m))
    h = lin.delta_sens
    var_delta = np.einsum("ci,ij,cj->c", h, cov, h)
    heading_std = math.degrees(math.sqrt(max(float(lengths @ var_delta) / prob.m, 0.0)))
    return std, excitation, heading_std


# --- small vector helpers (quaternion algebra lives in quat.py) ---------------------------------


def _unit(v: FloatArray) -> FloatArray:
    return v / np.linalg.norm(v)


def _tangent_basis(j: FloatArray) -> FloatArray:
    """Two orthonormal vectors ``(3, 2)`` perpendicular to the unit vector ``j``."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(j[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = _unit(np.cross(j, helper))
    return np.stack((e1, np.cross(j, e1)), axis=1)


def _rot_z_rows(v: FloatArray, cos: FloatArray, sin: FloatArray) -> FloatArray:
    """Each row of ``v (M, 3)`` rotated about z by its angle (given by cos, sin)."""
    return np.stack((cos * v[:, 0] - sin * v[:, 1], sin * v[:, 0] + cos * v[:, 1], v[:, 2]), 1)


def _lever_matrix(w: FloatArray, dw: FloatArray) -> FloatArray:
    """``K (M, 3, 3)`` with ``K r = ω̇ × r + ω × (ω × r)``: ``[ω̇]× + ω ωᵀ − |ω|² I``."""
    K = np.einsum("mi,mj->mij", w, w)
    K -= np.einsum("mi,mi->m", w, w)[:, None, None] * np.eye(3)
    K[:, 0, 1] -= dw[:, 2]
    K[:, 0, 2] += dw[:, 1]
    K[:, 1, 0] += dw[:, 2]
    K[:, 1, 2] -= dw[:, 0]
    K[:, 2, 0] -= dw[:, 1]
    K[:, 2, 1] += dw[:, 0]
    return K


def _same_lines(
    p: tuple[FloatArray, FloatArray], q: tuple[FloatArray, FloatArray], tol_deg: float
) -> bool:
    """Whether both axes of ``p`` lie within ``tol_deg`` of the lines of those of ``q``."""
    return max(_angle_deg(p[0], q[0], False), _angle_deg(p[1], q[1], False)) <= tol_deg
