"""Metrics against ground truth, the heading-oracle floor and a Table-1-style summary.

Conventions (``docs/conventions.md``):

- error of a relative orientation = angle of ``inverse(q_truth) ⊗ q_est``, degrees;
- mean and max over the recording after the first 5 s, ignoring samples without truth;
- the heading-oracle floor: the same 6D orientations with δ taken sample by sample from the truth,
  ``δ = 2·atan2(z, w)`` of ``q1 ⊗ q_truth ⊗ inverse(q2)``; "excess" = mean error − floor's mean;
- the estimate scored is the segments' relative orientation under the declared mounting,
  ``TrackResult.quat_rel_segments`` (``Settings.mount``: eq. (1) for ``"rigid"``, projected
  onto the joint model for ``"soft"``, which can go below the floor: it bounds corrections of
  the heading only);
- against the time-aligned truth: a truth from another clock (optical motion capture) is placed
  on the IMU time base after its time offset, estimated from the data by
  :mod:`magfree.evaluation.sync`
  (:func:`magfree.evaluation.sync.sync_truth`; ``magfree evaluate --sync``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .. import quat
from ..stages import joint

FloatArray = NDArray[np.float64]

SKIP_SECONDS = 5.0


def orientation_error_deg(q_truth: FloatArray, q_est: FloatArray) -> FloatArray:
    """Per-sample error (deg) of ``q_est`` against ``q_truth`` ``(N, 4)``; NaN without truth."""
    return np.degrees(quat.relative_angle(q_truth, q_est))


def magnitude_error_deg(q_truth: FloatArray, q_est: FloatArray) -> FloatArray:
    """Per-sample ``| |angle(q_est)| − |angle(q_truth)| |`` (deg), for unknown mountings."""
    return np.degrees(np.abs(quat.angle(q_est) - quat.angle(q_truth)))


@dataclass(frozen=True)
class ErrorSummary:
    """Mean and maximum of a per-sample error after the skipped start, degrees."""

    mean: float
    max: float
    samples: int

    def __str__(self) -> str:
        return f"{self.mean:.2f} / {self.max:.1f}"


def summarize(error_deg: FloatArray, rate: float, skip: float = SKIP_SECONDS) -> ErrorSummary:
    """Mean/max of ``error_deg`` ``(N,)`` after the first ``skip`` seconds, NaN samples ignored."""
    e = np.asarray(error_deg, dtype=np.float64)
    t = np.arange(len(e)) / rate
    sel = e[(t >= skip) & np.isfinite(e)]
    if sel.size == 0:
        return ErrorSummary(float("nan"), float("nan"), 0)
    return ErrorSummary(float(sel.mean()), float(sel.max()), int(sel.size))


def oracle_heading(q_E1_S1: FloatArray, q_E2_S2: FloatArray, q_truth: FloatArray) -> FloatArray:
    """Heading offset taken from the truth, sample by sample (rad; NaN where no truth)."""
    return quat.heading(quat.multiply(quat.multiply(q_E1_S1, q_truth), quat.conj(q_E2_S2)))


def oracle_quat_rel(q_E1_S1: FloatArray, q_E2_S2: FloatArray, q_truth: FloatArray) -> FloatArray:
    """The heading-oracle floor's relative orientation ``(N, 4)`` (NaN where no truth)."""
    return joint.relative_orientation(q_E1_S1, q_E2_S2, oracle_heading(q_E1_S1, q_E2_S2, q_truth))


@dataclass(frozen=True)
class Row:
    """One line of a comparison table: a method's error on one recording."""

    recording: str
    method: str
    summary: ErrorSummary


def format_table(rows: Sequence[Row], markdown: bool = False) -> str:
    """Rows as a table: one line per recording, one column per method (mean / max, deg)."""
    methods: list[str] = []
    recs: list[str] = []
    cell: dict[tuple[str, str], ErrorSummary] = {}
    for r in rows:
        if r.method not in methods:
            methods.append(r.method)
        if r.recording not in recs:
            recs.append(r.recording)
        cell[(r.recording, r.method)] = r.summary
    head = ["recording", *methods]
    body = [
        [rec, *(str(cell[(rec, m)]) if (rec, m) in cell else "—" for m in methods)] for rec in recs
    ]
    if markdown:
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(b) + " |" for b in body]
        return "\n".join(lines)
    widths = [max(len(x[i]) for x in [head, *body]) for i in range(len(head))]
    fmt = "  ".join(f"{{:<{w}}}" if i == 0 else f"{{:>{w}}}" for i, w in enumerate(widths))
    return "\n".join([fmt.format(*head), *(fmt.format(*b) for b in body)])
