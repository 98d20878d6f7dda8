"""``HingeAxisEstimator``: the hinge-axis estimate fed sample by sample or in chunks, in bounded
memory (:mod:`magfree.stages.axes` describes the method).

It decimates the samples to about ``AxisSettings.decimated_rate``, packs them into chunks and
keeps at most ``AxisSettings.max_chunks`` of them, preferring the chunks with the most tilt
variation; without orientations given, it runs its own online 6D filters.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..inputs import validate
from . import fusion
from ._steps import Stepwise
from .axes_chunks import (
    _A1,
    _A2,
    _G1,
    _G2,
    _NAN4,
    _NCOL,
    _Q1,
    _Q2,
    _RAW_BUFFER,
    _Chunk,
    _decimate,
    chunk_scores,
)
from .axes_result import HingeAxes
from .axes_solve import _Solve
from .axes_zero_lag import ZeroLagFit, zero_lag_fit
from .axis_settings import AxisSettings
from .fusion import FusionSettings

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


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
    zero_lag : ZeroLagFit or None
        The zero-lag hinge check of the last estimate that passed the other provisional rules
        (:meth:`is_provisional`); None before one did.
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
        self._scores: list[float] = []  # the stored chunks' scores
        self._cached: HingeAxes | None = None
        # the zero-lag check of the last estimate that passed the other provisional rules
        self.zero_lag: ZeroLagFit | None = None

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
        g1 = validate.rows(gyr1, 3, "gyr1", "rad/s")
        a1 = validate.rows(acc1, 3, "acc1", "m/s²")
        g2 = validate.rows(gyr2, 3, "gyr2", "rad/s")
        a2 = validate.rows(acc2, 3, "acc2", "m/s²")
        validate.same_length({"gyr1": g1, "acc1": a1, "gyr2": g2, "acc2": a2})
        if self._with_quats(quat1, quat2):
            q1 = validate.rows(quat1, 4, "quat1")
            q2 = validate.rows(quat2, 4, "quat2")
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

    def update_rows(self, rows: FloatArray) -> None:
        """Add samples of a tracker: :meth:`update_batch` with orientations, given as the rows
        ``q1, q2, gyr1, acc1, gyr2, acc2`` ``(n, 20)`` (a row with a NaN is a dropout), without
        its checks (the tracker checked its input; an infinite value is not caught here)."""
        if self._with_quats(rows, rows) and len(rows):
            self.n += len(rows)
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
        """Add one sample: the fast path for live sensors (buffered, no estimate here).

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
        the chunks' samples, the last one sets ``result``.
        """
        return _Solve(self.kept_chunks(), self._rate_d, self._block, self.settings)

    def kept_chunks(self) -> list[_Chunk]:
        """The chunks an estimate now would use, in time order (the stored ones and the chunk
        being filled, if it holds enough samples); their samples are at
        :attr:`decimated_rate`."""
        self._flush()
        chunks = sorted(self._store, key=lambda c: c.seq)
        tail = self._tail_chunk()
        if tail is not None:
            chunks.append(tail)
        return chunks

    @property
    def decimated_rate(self) -> float:
        """Rate of the decimated samples in the chunks, Hz."""
        return self._rate_d

    def is_converged(self, est: HingeAxes) -> bool:
        """Whether ``est`` is identifiable with ``axis_std_deg`` ≤ the settings' and rests on
        at least one full chunk of valid samples (:attr:`converge_samples`).

        Less than a chunk gives the standard deviation neither a spread between chunks nor
        more than a few 1-s blocks for its floor (``axes_solve._axis_std``): on the first 3 s
        of DIODEM trial1's soft-tissue seg2–seg3 pair, axes 11° off fit with a slow residual of
        0.16° and came out with a standard deviation of 0.6° / 1.1°.
        """
        return bool(
            est.identifiable
            and np.max(est.axis_std_deg) <= self.settings.converged_std_deg
            and est.samples_used >= self.converge_samples
        )

    def is_provisional(self, est: HingeAxes, previous: HingeAxes | None) -> bool:
        """Whether ``est``, not converged, may be tracked with provisionally: only its axis
        standard deviation stands against it, at most ``provisional_std_deg``, on a full chunk
        of samples, and ``previous`` (the estimate before it) was such one too, with the same
        sign pairing and both axes within ``provisional_agreement_deg`` (two estimates that
        share most of their data agree: a check against an estimate thrown off by a few
        seconds of motion, not a proof of accuracy), and the gyroscopes in the buffer say the
        pair moves like one hinge with ``est``'s axes at zero lag
        (:func:`~magfree.stages.axes_zero_lag.zero_lag_fit`; the last such check is kept in
        :attr:`zero_lag`). Never with ``provisional_std_deg`` 0."""
        s = self.settings

        def usable(e: HingeAxes) -> bool:
            return bool(
                (e.identifiable or e.imprecise_only)
                and np.max(e.axis_std_deg) <= s.provisional_std_deg
                and e.samples_used >= self.converge_samples
            )

        if previous is None or self.is_converged(est) or not (usable(est) and usable(previous)):
            return False
        flip = 1.0 if float(est.axis1 @ previous.axis1) >= 0 else -1.0
        c1 = float(est.axis1 @ previous.axis1) * flip
        c2 = float(est.axis2 @ previous.axis2) * flip  # negative: the other sign pairing
        if min(c1, c2) < math.cos(math.radians(s.provisional_agreement_deg)):
            return False
        self.zero_lag = zero_lag_fit(self.kept_chunks(), est.axis1, est.axis2, self._rate_d)
        return self.zero_lag is not None and self.zero_lag.hinge

    def refuse_out_of_sync(self, est: HingeAxes) -> HingeAxes:
        """``est``, or, when the gyroscopes in the buffer plainly fit its hinge at another lag
        (:attr:`~magfree.stages.axes_zero_lag.ZeroLagFit.out_of_sync`: files out of sync), the
        estimate refused as not a hinge pair (not identifiable, certainty 0). Simulated
        robot-like recordings out of sync by 0.5 s converged online with axes within 1° and
        were tracked as if in sync."""
        fit = zero_lag_fit(self.kept_chunks(), est.axis1, est.axis2, self._rate_d)
        if fit is None or not fit.out_of_sync:
            return est
        return replace(
            est,
            identifiable=False,
            certainty=0.0,
            hinge_pair=False,
            imprecise_only=False,
            message=(
                f"not a hinge pair at zero lag: {fit.describe()}: the two files are not "
                "synchronised; align their times"
            ),
        )

    @property
    def converge_samples(self) -> int:
        """Input samples (valid, after settling) the least a converged estimate rests on: one
        chunk (``AxisSettings.chunk_duration``, rounded to whole decimated samples)."""
        return self._chunk_len * self._block

    @property
    def converged(self) -> bool:
        """Whether the current estimate has converged (:meth:`is_converged`)."""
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
    def capacity_samples(self) -> int:
        """Decimated samples a full store holds (``max_chunks`` chunks)."""
        return self.settings.max_chunks * self._chunk_len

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
            whole = len(dec) // self._chunk_len
            if self._n_chunk == 0 and whole > 1:  # whole chunks at once (offline, long calls)
                cut = whole * self._chunk_len
                self._whole_chunks(dec[:cut], index[:cut])
                dec, index = dec[cut:], index[cut:]
                continue
            take = min(self._chunk_len - self._n_chunk, len(dec))
            self._chunk[self._n_chunk : self._n_chunk + take] = dec[:take]
            self._chunk_index[self._n_chunk : self._n_chunk + take] = index[:take]
            self._n_chunk += take
            dec, index = dec[take:], index[take:]
            if self._n_chunk == self._chunk_len:
                self._end_chunk()

    def _whole_chunks(self, dec: FloatArray, index: IntArray) -> None:
        """Store ``len(dec) / chunk length`` whole chunks of consecutive valid samples, as
        :meth:`_end_chunk` would one by one: their scores at once, only the chunks the store
        keeps copied."""
        L = self._chunk_len
        blocks = dec.reshape(-1, L, _NCOL)
        scores = chunk_scores(blocks)
        for k, score in enumerate(scores):
            if len(self._store) < self.settings.max_chunks or score > min(self._scores):
                rows = slice(k * L, (k + 1) * L)
                self._keep(_Chunk(blocks[k].copy(), index[rows].copy(), self._chunk_seq, score))
            self._chunk_seq += 1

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
            self._scores.append(chunk.score)
            return
        least = min(self._scores)  # the first chunk of the least score is replaced
        if chunk.score > least:
            worst = self._scores.index(least)
            self._store[worst] = chunk
            self._scores[worst] = chunk.score

    def _tail_chunk(self) -> _Chunk | None:
        """The chunk being filled as a chunk, if it holds enough samples, else None."""
        if self._n_chunk >= max(4, self.settings.min_partial_chunk * self._chunk_len):
            return _Chunk.make(
                self._chunk[: self._n_chunk], self._chunk_index[: self._n_chunk], self._chunk_seq
            )
        return None
