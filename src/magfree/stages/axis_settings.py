"""Settings of the hinge-axis estimation (:mod:`magfree.stages.axes`): a small module of its own so
that :class:`magfree.settings.Settings` can hold them without importing the solver."""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["AxisSettings"]


@dataclass(frozen=True)
class AxisSettings:
    """Parameters of the hinge-axis estimation. Units SI; angles in degrees where named ``_deg``.

    Attributes
    ----------
    decimated_rate : float
        Target rate of the decimated samples, Hz: blocks of ``round(rate / decimated_rate)``
        samples (at least 1) are averaged. Default 50.
    chunk_duration : float
        Length of a chunk, s: the heading offset is taken as constant within it. Default 4.
    max_chunks : int
        Most chunks kept (memory bound of the online estimator; a longer recording keeps the
        chunks with the most tilt variation). Default 64 (256 s at the default chunk length).
    min_partial_chunk : float
        A trailing incomplete chunk is used when it holds at least this fraction of a chunk.
        Default 0.5.
    settle_time : float
        Samples of the first ``settle_time`` s are skipped, while the orientation filters
        converge. Default 0.
    gap_settle_factor : float
        After a dropout (a sample with NaN) of duration T the current chunk ends (the
        orientation filters skip the gap, so the heading may jump across it) and the next
        ``min(gap_settle_factor·T, gap_settle_max)`` s are skipped while the filters recover.
        Default 10.
    gap_settle_max : float
        See ``gap_settle_factor``, s. Default 3.
    model_error_deg : float
        Floor of the systematic error of the constraint per sample (inclination error of a 6D
        filter, mounting play), deg, taken as correlated over a chunk; it sets the least axis
        uncertainty reported, however clean the data. Default 0.25.
    certainty_std_deg : float
        Axis standard deviation at which the precision part of the certainty is ``e^{-1/2}``,
        deg. Default 2.
    max_std_deg : float
        Largest axis standard deviation for ``identifiable``, deg. Default 2.5.
    min_joint_motion_deg : float
        Least spread (circular standard deviation) of the joint angle over the samples used for
        ``identifiable``, deg: a joint that barely moves does not show its axis. Default 5.
    min_heading_observability : float
        Smallest ``mean(|a_h||b_h|)`` (product of the horizontal projections of the axes, 0..1)
        for ``identifiable``. Default 0.1 (the axis stays within about 18° of vertical below it).
    sign_inclination_deg : float
        Least RMS inclination of the axis, deg, for the vertical components to decide the sign
        pairing (and at least twice the slow residual). Default 1.
    sign_min_t : float
        Least t-statistic over chunks of a sign decision (or the chunks against it carry at
        most 5 % of the evidence); the inclination and gyroscope evidence must also stand this
        many standard deviations above what the uncertainty of the axes could fake
        (``axes_sign.py``). Default 3.
    sign_min_reduction : float
        Least relative reduction of the joint-centre residual (A2) for the accelerometers to
        decide the sign pairing. Default 0.2.
    max_hinge_residual_deg : float
        Largest RMS constraint residual ``residual_rms_deg`` for a hinge, deg; above it (with a
        moving joint) the result says "not a hinge pair". Default 12 (measured: rigid and
        foam-mounted hinges 0.3–3.7°, simulated hinges with 7–10° RMS soft-tissue wobble per
        sensor 8–11.5°; 2-DoF joints, joints turning freely, out-of-sync files 14.5–33°).
    sign_acc_min_ratio : float
        The accelerometers take part in the sign decision only where the RMS horizontal
        specific force is at least this many times ``g`` times the slow residual (the
        inclination error that fakes it; ``axes_sign.py``). Default 2 (measured: robot-like
        slow motion 0.1–1.3, DIODEM, OpenAXES and the default simulation 3.9–34).
    sign_conflict_t : float
        A source of sign evidence (inclination, gyroscopes, accelerometers; ``axes_sign.py``)
        whose t-statistic points against the pairing by at least this much makes it undecided.
        Default 2.
    converged_std_deg : float
        :attr:`HingeAxisEstimator.converged` once identifiable with an axis standard deviation
        at most this, deg, on at least ``chunk_duration`` s of valid samples. Default 2.5
        (``max_std_deg``): the online tracker starts with the first such estimate and refines
        it at each refresh.
    provisional_std_deg : float
        The online tracker tracks provisionally, before an estimate has converged, with one
        whose axis standard deviation is the only reason against it and at most this, deg, when
        the estimate before it was such one too, with the same sign pairing and both axes
        within ``provisional_agreement_deg``, and the gyroscopes fit its hinge at zero lag and
        clearly not at any other (``axes_zero_lag.py``: pairs that are not a hinge — the
        sensors of two recordings, files out of sync, a 3-DoF joint, both sensors on one
        segment — fail it); its rating then includes the heading uncertainty the axes cause
        (``HingeAxes.heading_std_deg``). Default 6: an axis error of 2σ = 12° changes a 90°
        flexion measured about it by 90°·(1 − cos 12°) = 2.0°, the bound of a good clinical
        joint angle; measured, the provisional axes in use were at most 8.3° off on simulated
        hinges and 2.5° on DIODEM seg2–seg3 (output from 10.2 s instead of 20.2 s). 0: never.
    provisional_agreement_deg : float
        See ``provisional_std_deg``. Default 2.5.
    max_iterations : int
        Gauss-Newton iterations per start. Default 50.
    """

    decimated_rate: float = 50.0
    chunk_duration: float = 4.0
    max_chunks: int = 64
    min_partial_chunk: float = 0.5
    settle_time: float = 0.0
    gap_settle_factor: float = 10.0
    gap_settle_max: float = 3.0
    model_error_deg: float = 0.25
    certainty_std_deg: float = 2.0
    max_std_deg: float = 2.5
    min_joint_motion_deg: float = 5.0
    min_heading_observability: float = 0.1
    sign_inclination_deg: float = 1.0
    sign_min_t: float = 3.0
    sign_min_reduction: float = 0.2
    sign_conflict_t: float = 2.0
    sign_acc_min_ratio: float = 2.0
    max_hinge_residual_deg: float = 12.0
    converged_std_deg: float = 2.5
    provisional_std_deg: float = 6.0
    provisional_agreement_deg: float = 2.5
    max_iterations: int = 50

    def __post_init__(self) -> None:
        # every field checked, so that a value out of range is refused here in one line (naming
        # the field) and not met later as a confusing verdict ("limit -3°") or a crash
        ranges = {
            "> 0": (
                "decimated_rate",
                "chunk_duration",
                "model_error_deg",
                "certainty_std_deg",
                "max_std_deg",
                "max_hinge_residual_deg",
                "converged_std_deg",
                "provisional_agreement_deg",
            ),
            "≥ 0": (
                "provisional_std_deg",
                "settle_time",
                "gap_settle_factor",
                "gap_settle_max",
                "min_joint_motion_deg",
                "sign_inclination_deg",
                "sign_min_t",
                "sign_conflict_t",
                "sign_acc_min_ratio",
            ),
            "in [0, 1]": ("min_heading_observability", "sign_min_reduction"),
            "in (0, 1]": ("min_partial_chunk",),
        }
        inside = {
            "> 0": lambda v: v > 0,
            "≥ 0": lambda v: v >= 0,
            "in [0, 1]": lambda v: 0 <= v <= 1,
            "in (0, 1]": lambda v: 0 < v <= 1,
        }
        for rule, names in ranges.items():
            for name in names:
                value = getattr(self, name)
                number = isinstance(value, (int, float)) and not isinstance(value, bool)
                if not (number and math.isfinite(value) and inside[rule](value)):
                    raise ValueError(
                        f"AxisSettings.{name}: must be a finite number {rule}, got {value!r}"
                    )
        for name in ("max_chunks", "max_iterations"):
            value = getattr(self, name)
            if not (isinstance(value, int) and not isinstance(value, bool) and value >= 1):
                raise ValueError(f"AxisSettings.{name}: must be an integer ≥ 1, got {value!r}")
