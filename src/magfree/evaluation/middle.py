"""The middle segment of a two-axis joint against its truth (``magfree evaluate``, the report).

A two-axis joint ``q_S1_S2 = R(j1, α) ⊗ R(j2, β)`` made of two hinges in series whose middle
segment carries no sensor gives the middle segment's orientation in S1 as
``TrackResult.quat_middle = R(j1, α)``. Its truth ``q_S1_mid`` (e.g. DIODEM's optical truth of
the left-out segment, ``inverse(q_S1) ⊗ q_mid``) is scored as the relative orientation is
(angle of ``inverse(q_truth) ⊗ q_est``, degrees, after the first 5 s), beside the joint model's
own limit: ``R(j1, α_truth)`` with α taken from the truth of ``q_S1_S2`` itself — how far the
real middle segment is from a rotation about the first axis tracked with (``result.axis1``: the
given one, or as refined from the motion) even with the exact angle (a real hinge whose axis is
off it, soft tissue), which no estimate of α can remove. (``benchmarks/dof2.py``'s ``mid_floor``
takes the nominal axis instead, as issue 15 does: DIODEM seg3–seg5 1.02° there, 1.13° here with
the refined axis.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .. import quat
from ..stages.two_axis import TwoAxisJoint
from ..tracking.results import TrackResult
from . import evaluate

FloatArray = NDArray[np.float64]

FAR_DEG = 10.0
"""A middle truth whose joint-model row (:attr:`MiddleErrors.model`) has a larger mean (deg) is
warned about (:func:`convention_note`): the real middle segments measured are 1–4° from the
model (DIODEM, rigid and soft tissue), a truth of another convention tens of degrees."""


@dataclass(frozen=True)
class MiddleErrors:
    """Per-sample errors of the middle frame, degrees ``(N,)`` (NaN without truth or estimate).

    Attributes
    ----------
    estimate : (N,) array
        ``TrackResult.quat_middle`` against the middle segment's truth.
    model : (N,) array
        ``R(axis1, α_truth)`` (α from the truth of ``q_S1_S2``) against it: the joint model's
        limit.
    """

    estimate: FloatArray
    model: FloatArray

    def summaries(self, rate: float) -> tuple[evaluate.ErrorSummary, evaluate.ErrorSummary]:
        """Mean / max of :attr:`estimate` and :attr:`model` after the first 5 s."""
        return evaluate.summarize(self.estimate, rate), evaluate.summarize(self.model, rate)


def middle_errors(
    result: TrackResult, truth_quat_rel: FloatArray, truth_middle: FloatArray
) -> MiddleErrors:
    """The middle frame's errors of a two-axis joint's ``result``.

    Parameters
    ----------
    result : TrackResult
        Of ``track(..., dof=2)``.
    truth_quat_rel : (N, 4) array
        True ``q_S1_S2`` (for α_truth, in the result's joint model: its axes and zero pose).
    truth_middle : (N, 4) array
        True ``q_S1_mid``, the middle segment in S1 (scalar first; NaN rows: no truth).

    Raises
    ------
    ValueError
        For a hinge's result (it has no middle frame) or truths of the wrong length.
    """
    limit = _model_limit(result, truth_quat_rel, truth_middle)
    return MiddleErrors(
        estimate=evaluate.orientation_error_deg(truth_middle, result.quat_middle),
        model=evaluate.orientation_error_deg(truth_middle, limit),
    )


def _model_limit(
    result: TrackResult, truth_quat_rel: FloatArray, truth_middle: FloatArray
) -> FloatArray:
    """``R(axis1, α_truth)`` ``(N, 4)`` in ``result``'s joint model, the inputs checked
    (:func:`middle_errors`)."""
    if result.dof != 2 or result.quat_middle is None:
        raise ValueError("the middle segment is a two-axis joint's (dof=2): a hinge has none")
    for name, q in (("truth", truth_quat_rel), ("middle truth", truth_middle)):
        if np.shape(q) != (result.n, 4):
            raise ValueError(f"{name}: shape {np.shape(q)}, expected ({result.n}, 4)")
    model = TwoAxisJoint(result.axis1, result.axis2, result.reference_quat_rel)
    return model.quat_middle(model.angles_and_residual(truth_quat_rel)[0][:, 0])


def convention_note(
    result: TrackResult, truth_quat_rel: FloatArray, truth_middle: FloatArray
) -> str:
    """One line when the middle segment's truth is far from the joint model (its row's mean
    above :data:`FAR_DEG`): a truth in another convention than ``q_S1_mid`` — inverted
    (``q_mid_S1``; said when the inverse fits far better), another frame, or S1 at another
    zero than the result's; '' otherwise (also without samples to judge)."""
    limit = _model_limit(result, truth_quat_rel, truth_middle)

    def mean(q: FloatArray) -> float:
        return evaluate.summarize(evaluate.orientation_error_deg(q, limit), result.rate).mean

    far = mean(truth_middle)
    if not far > FAR_DEG:
        return ""
    inv = mean(quat.conj(truth_middle))
    why = (
        f"its inverse is {inv:.1f}° from it: is it q_mid_S1 rather than q_S1_mid?"
        if inv < far / 3
        else "another frame, or S1 at another zero than the output's (angle1 = 0)?"
    )
    return (
        f"the middle segment's truth is {far:.1f}° (mean) from the joint model R(axis1, angle1 "
        f"of the truth; DIODEM's real middle segments: 1–4°): {why}"
    )
