"""The summary figures of a tracked recording (:class:`Figures`), as the report and the command
line print them, and the best rating a fully observed hinge reaches."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..evaluation import evaluate
from ..evaluation.middle import middle_errors
from ..settings import Settings
from ..tracking.results import TrackResult

FloatArray = NDArray[np.float64]


UNCERTAIN_RATING = 0.3
"""Rating below which the report marks δ as uncertain."""


@dataclass(frozen=True)
class Figures:
    """The summary figures of one tracked recording (degrees at the edge).

    Attributes
    ----------
    samples : int
    duration : float
        s.
    rate : float
        Hz.
    angle_min_deg, angle_max_deg : float
        Range of the joint angle (of α, the first angle, for a two-axis joint).
    certain_fraction : float
        Fraction of samples with rating ≥ :data:`UNCERTAIN_RATING` (NaN for the baselines).
    missing_fraction : float
        Fraction of samples without an estimate (NaN output).
    residual_median_deg : float
        Median constraint residual.
    error : evaluate.ErrorSummary or None
        Error against the truth after the first 5 s (None without truth).
    floor : evaluate.ErrorSummary or None
        The heading-oracle floor's error, on the samples that have an estimate (so that the
        excess ``error.mean - floor.mean`` compares the same samples).
    truth_offset_s : float or None
        Time offset applied to the truth, s (read at IMU time + offset); None without truth.
    angle2_range_deg : (float, float) or None
        Range of β, the second angle of a two-axis joint (None for a hinge).
    mount : str
        The declared mounting (``Settings.mount``) whose relative orientation was scored:
        ``"rigid"`` (eq. 1) or ``"soft"`` (projected onto the joint model; it may go below
        the floor, which bounds corrections of the heading only).
    middle, middle_model : evaluate.ErrorSummary or None
        A two-axis joint with the middle segment's truth: the error of the middle frame
        ``R(axis1, α)`` and that of ``R(axis1, α_truth)``, the joint model's own limit
        (:mod:`magfree.evaluation.middle`); None otherwise.
    """

    samples: int
    duration: float
    rate: float
    angle_min_deg: float
    angle_max_deg: float
    certain_fraction: float
    missing_fraction: float
    residual_median_deg: float
    error: evaluate.ErrorSummary | None = None
    floor: evaluate.ErrorSummary | None = None
    truth_offset_s: float | None = None
    angle2_range_deg: tuple[float, float] | None = None
    mount: str = "rigid"
    middle: evaluate.ErrorSummary | None = None
    middle_model: evaluate.ErrorSummary | None = None

    @property
    def excess_deg(self) -> float:
        """Mean error minus the floor's mean error (NaN without truth)."""
        if self.error is None or self.floor is None:
            return float("nan")
        return self.error.mean - self.floor.mean

    def lines(self) -> list[str]:
        """The figures as short lines of text."""
        angles = f"joint angle {self.angle_min_deg:.1f}° … {self.angle_max_deg:.1f}°"
        if self.angle2_range_deg is not None:
            lo, hi = self.angle2_range_deg
            angles = (
                f"angle1 α {self.angle_min_deg:.1f}° … {self.angle_max_deg:.1f}°, "
                f"angle2 β {lo:.1f}° … {hi:.1f}°"
            )
        out = [
            f"{self.samples} samples at {self.rate:.6g} Hz ({self.duration:.1f} s); {angles}",
            f"heading offset certain (rating ≥ {UNCERTAIN_RATING:g}) "
            f"{100 * self.certain_fraction:.0f} % of the time; median constraint residual "
            f"{self.residual_median_deg:.2f}°"
            + (
                f"; no estimate {100 * self.missing_fraction:.1f} %"
                if self.missing_fraction
                else ""
            ),
        ]
        if self.mount != "rigid":
            out.append(
                "mount soft (declared): q_S1_S2 projected onto the joint model, the sensors' "
                "motion beyond it removed; the joint angles as with a rigid mount"
            )
        if self.error is not None and self.floor is not None:
            what = "" if self.mount == "rigid" else " (mount soft)"
            out.append(
                f"error vs truth after 5 s{what}: mean {self.error.mean:.2f}°, max "
                f"{self.error.max:.1f}° (heading-oracle floor {self.floor.mean:.2f}°, excess "
                f"{self.excess_deg:.2f}°)"
                + (
                    f"; truth time offset {1e3 * self.truth_offset_s:+.1f} ms"
                    if self.truth_offset_s is not None
                    else ""
                )
            )
        if self.angle2_range_deg is not None:
            line = "middle frame q_S1_mid = R(axis1, α) in the output (qmid_w..qmid_z)"
            if self.middle is not None and self.middle_model is not None:
                line += (
                    f"; vs the middle segment's truth after 5 s: mean {self.middle.mean:.2f}°, "
                    f"max {self.middle.max:.1f}° (R(axis1, α of the truth): mean "
                    f"{self.middle_model.mean:.2f}°, the joint model's limit)"
                )
            out.append(line)
        return out


def _nanrange(x: FloatArray) -> tuple[float, float]:
    f = x[np.isfinite(x)]
    return (float(f.min()), float(f.max())) if f.size else (float("nan"), float("nan"))


def figures(
    result: TrackResult,
    t: FloatArray | None = None,
    truth_quat_rel: FloatArray | None = None,
    truth_offset_s: float | None = None,
    truth_middle: FloatArray | None = None,
) -> Figures:
    """The summary figures of ``result`` (and its error against ``truth_quat_rel`` ``(N, 4)``,
    whose time offset ``truth_offset_s``, s, was applied; a two-axis joint's middle frame
    against ``truth_middle`` ``(N, 4)``, true ``q_S1_mid``, when given with the truth).
    """
    t = result.t if t is None else np.asarray(t, dtype=np.float64)
    angle = np.degrees(result.joint_angle)
    lo, hi = _nanrange(angle)
    ok = np.isfinite(result.quat_rel).all(axis=1)
    rating = result.rating
    certain = float(np.mean(rating >= UNCERTAIN_RATING)) if np.isfinite(rating).any() else np.nan
    res = np.degrees(np.abs(result.residual))  # a two-axis joint's γ is signed
    res = res[np.isfinite(res)]
    err = floor = None
    if truth_quat_rel is not None:
        err = evaluate.summarize(  # the declared mounting's relative orientation
            evaluate.orientation_error_deg(truth_quat_rel, result.quat_rel_segments), result.rate
        )
        q_floor = evaluate.oracle_quat_rel(result.quat1, result.quat2, truth_quat_rel)
        floor_err = evaluate.orientation_error_deg(truth_quat_rel, q_floor)
        floor_err[~ok] = np.nan  # on the samples the estimate has: the excess compares like
        floor = evaluate.summarize(floor_err, result.rate)
    middle = middle_model = None
    if truth_quat_rel is not None and truth_middle is not None and result.dof == 2:
        middle, middle_model = middle_errors(result, truth_quat_rel, truth_middle).summaries(
            result.rate
        )
    return Figures(
        samples=result.n,
        duration=float(t[-1] - t[0]) + 1.0 / result.rate if result.n else 0.0,
        rate=result.rate,
        angle_min_deg=lo,
        angle_max_deg=hi,
        certain_fraction=certain,
        missing_fraction=float(1.0 - ok.mean()) if result.n else 0.0,
        residual_median_deg=float(np.median(res)) if res.size else float("nan"),
        error=err,
        floor=floor,
        truth_offset_s=truth_offset_s if truth_quat_rel is not None else None,
        angle2_range_deg=(
            None
            if result.joint_angles is None
            else _nanrange(np.degrees(result.joint_angles[:, 1]))
        ),
        mount=result.mount,
        middle=middle,
        middle_model=middle_model,
    )


def best_rating(rate: float, causal: bool, settings: Settings | None = None) -> float:
    """The rating of a fully observed hinge (axis horizontal, no rest), in steady state.

    The rating is ``1 / (1 + var(δ) / rating_sigma²)`` of the heading filter's own variance,
    and that variance never reaches 0: δ is modelled as drifting (``Settings.heading_drift``)
    between windows whose information is finite (``Settings.constraint_noise``). So even a
    perfect hinge levels off below 1 — about 0.71 offline and 0.57 causal with the defaults,
    at any rate. This is the scalar Kalman filter's steady state (causal) and that of its
    Rauch–Tung–Striebel smoother (offline) for one window of full information each step.
    """
    p = (settings or Settings()).heading_params(rate)
    r = 1.0 / (p.info_scale * p.block)  # measurement variance of one fully observed window
    post = math.sqrt(p.q * r)
    for _ in range(200):  # the Riccati recurrence converges in a few steps
        post = 1.0 / (1.0 / (post + p.q) + 1.0 / r)
    var = post
    if not causal:
        prior = post + p.q
        gain = post / prior
        var = (post - gain**2 * prior) / (1.0 - gain**2)
    return 1.0 / (1.0 + var / p.rating_var)
