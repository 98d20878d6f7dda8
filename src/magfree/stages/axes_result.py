"""The result of the hinge-axis estimation: :class:`HingeAxes`, and the warning
:func:`magfree.estimate_hinge_axes` gives when the motion does not identify the axes."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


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
        NaN where a source could not be evaluated); the gyroscopes' at most their evidence over
        what the orientations' tilt error can fake through the axes (``axes_sign.py``).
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
    imprecise_only : bool
        True when the axis standard deviation above ``max_std_deg`` is the only reason the
        estimate is not identifiable (the motion, the heading observability, the sign pairing
        and the hinge fit pass) and the constraint residual is no higher than rigid hinges give
        (5°, ``axes_verdict.HIGH_RESIDUAL_DEG``): the online tracker may use such an estimate
        provisionally (``AxisSettings.provisional_std_deg``).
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
    imprecise_only: bool = False


# --- the estimator ------------------------------------------------------------------------------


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
