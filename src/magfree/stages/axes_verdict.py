"""The verdict on estimated hinge axes: identifiable or not, why, and how certain (``axes.py``).

The axes are trusted only when the motion showed them: the sensors and the joint moved, the
axis directions are precise (standard deviation at most ``max_std_deg``), the heading offset is
observable (the axis not vertical throughout), the sign pairing is decided
(``axes_sign.py``), and the two sensors move like the two sides of one hinge (constraint
residual at most ``max_hinge_residual_deg``). Each failed condition gives one reason; a pair
that is not a hinge gets that one reason alone, since the others then describe a fit of the
wrong model. A refused estimate whose residual is above what a rigid hinge gives
(``HIGH_RESIDUAL_DEG``) but below that limit says so too: slow robot-like motion recorded by
sensors of two different recordings, or out of sync by 3 s, fits a hinge to 5–12° (simulated)
and is refused for its imprecise axes, which alone would blame the motion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from .axes_sign import SignDecision
    from .axis_settings import AxisSettings

MIN_RATE_RMS = 0.1  # rad/s: below it (both gyroscopes together) the sensors are taken as still
# deg: above the constraint residual of rigid and foam-mounted hinges (measured 0.3–3.7°)
HIGH_RESIDUAL_DEG = 5.0


@dataclass(frozen=True)
class Verdict:
    """``reasons`` (empty: identifiable), ``certainty`` 0..1, whether the pair is a hinge and
    whether the axis standard deviation is the only reason against the estimate."""

    reasons: list[str]
    certainty: float
    hinge_pair: bool
    imprecise_only: bool = False


# the reason given when the sensors turn but the joint does not (the online tracker says it once)
JOINT_STILL = "the joint barely moved"


def verdict(
    *,
    rate_rms: float,
    motion_deg: float,
    axis_std_deg: NDArray[np.float64],
    heading_observability: float,
    residual_deg: float,
    hinge_fit: float,
    sign: SignDecision,
    s: AxisSettings,
) -> Verdict:
    """The verdict from the diagnostics of an estimate.

    Parameters
    ----------
    rate_rms : float
        RMS angular rate of both gyroscopes together, rad/s.
    motion_deg : float
        Spread of the joint angle, deg.
    axis_std_deg : (2,) array
        Standard deviation of each axis direction, deg.
    heading_observability : float
        ``mean(|a_h| |b_h|)``, 0..1.
    residual_deg : float
        RMS residual of the constraint (A1), deg.
    hinge_fit : float
        Share of the relative angular velocity along the axis, 0..1 (for the message).
    sign : SignDecision
        The sign pairing.
    s : AxisSettings
        Thresholds.
    """
    reasons = []
    if rate_rms < MIN_RATE_RMS:
        reasons.append(f"the sensors barely moved (RMS angular rate {rate_rms:.3f} rad/s)")
    elif motion_deg < s.min_joint_motion_deg:
        reasons.append(
            f"{JOINT_STILL} (joint angle spread {motion_deg:.1f}° < "
            f"{s.min_joint_motion_deg:g}°: a frozen joint, or both sensors on one segment)"
        )
    worst = float(np.max(axis_std_deg))
    before = len(reasons)
    if not worst <= s.max_std_deg:
        reasons.append(
            f"the motion does not excite the axes enough (axis std {worst:.1f}° > "
            f"{s.max_std_deg:g}°: rest, frozen joint, too short, segment 1 fixed or only "
            "turning about the vertical, or gyroscopes with a bias of 1 °/s or more)"
        )
    if heading_observability < s.min_heading_observability:
        reasons.append(
            f"the axes found stay (near) vertical (heading observability "
            f"{heading_observability:.2f} < {s.min_heading_observability:g}): a vertical axis "
            "meets the hinge constraint whatever the joint does, and the heading offset is then "
            "unobservable"
        )
    undecided = sign.source == "undecided"
    if undecided:
        reasons.append(sign.why)
    # only imprecise, and a fit like a hinge's: a pair that fits to more than rigid hinges do
    # may be none (slow robot-like motion out of sync fits to 5–12°, below the 12° limit)
    imprecise_only = (
        before == 0
        and len(reasons) == 1
        and not worst <= s.max_std_deg
        and residual_deg <= HIGH_RESIDUAL_DEG
    )
    hinge_pair = not (
        motion_deg >= s.min_joint_motion_deg and residual_deg > s.max_hinge_residual_deg
    )
    if not hinge_pair:
        reasons = [
            "not a hinge pair: the two sensors do not move like the two sides of one hinge "
            f"(constraint residual {residual_deg:.1f}°, limit {s.max_hinge_residual_deg:g}°; "
            f"{100 * hinge_fit:.0f}% of their relative angular velocity along the best axis): a "
            "joint with more freedom, sensors not on the two segments, or files not recorded "
            "together"
        ]
        return Verdict(reasons, 0.0, False)
    if reasons and residual_deg > HIGH_RESIDUAL_DEG:
        reasons.append(
            f"the constraint residual {residual_deg:.1f}° is high for a hinge (rigid mounts: "
            f"< {HIGH_RESIDUAL_DEG:g}°): soft tissue, a joint with more freedom, sensors not on "
            "the two segments, or files not recorded together"
        )
    precision = math.exp(-0.5 * (worst / s.certainty_std_deg) ** 2) if np.isfinite(worst) else 0.0
    certainty = (
        precision
        * _ramp(heading_observability, s.min_heading_observability)
        * _ramp(motion_deg, s.min_joint_motion_deg)
        * (0.5 if undecided else 1.0)
    )
    return Verdict(reasons, float(certainty), True, imprecise_only)


def _ramp(x: float, lo: float) -> float:
    """``x / lo`` clipped to 0..1 (1 when ``lo`` is 0): a factor that reaches 1 at the minimum."""
    return min(1.0, max(0.0, x / lo)) if lo > 0 else 1.0
