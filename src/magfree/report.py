"""Figures read at a glance: joint angle, heading offset and rating, residual, error."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; never needs a screen

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray

from . import evaluate, joint
from .tracker import TrackResult

FloatArray = NDArray[np.float64]

_COLORS = {
    "kc": "#1f77b4",
    "6d": "#ff7f0e",
    "9d": "#2ca02c",
    "truth": "#222222",
    "floor": "#999999",
}


def _unwrapped_deg(angle: FloatArray) -> FloatArray:
    """An angle (rad) unwrapped over its finite samples, in degrees; NaN stays NaN."""
    out = np.full(len(angle), np.nan)
    ok = np.isfinite(angle)
    out[ok] = np.degrees(np.unwrap(angle[ok]))
    return out


def plot_tracking(
    result: TrackResult,
    truth_quat_rel: FloatArray | None = None,
    baselines: Mapping[str, FloatArray] | None = None,
    title: str = "",
    axes: np.ndarray | None = None,
    t: FloatArray | None = None,
) -> Figure:
    """Draw one recording: joint angle, heading offset and rating, residual, and error if truth.

    Parameters
    ----------
    result : TrackResult
        The KC estimate.
    truth_quat_rel : (N, 4) array, optional
        True ``q_S1_S2``; adds the true joint angle and the error over time.
    baselines : mapping of name to (N, 4) array, optional
        Other estimates of ``q_S1_S2`` (e.g. ``"6d"``, ``"9d"``) drawn in the error panel.
    title : str
        Title above the first panel.
    axes : array of 4 matplotlib Axes, optional
        Where to draw (a column of a larger figure); a new figure when omitted.
    t : (N,) array, optional
        Sample times, s; ``result.t`` (from 0) when omitted.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if axes is None:
        fig, axes = plt.subplots(4, 1, figsize=(10, 9), sharex=True, constrained_layout=True)
    else:
        fig = axes[0].figure
    t = result.t if t is None else np.asarray(t, dtype=np.float64)
    ax_j, ax_d, ax_r, ax_e = axes

    if truth_quat_rel is not None:
        true_angle = joint.joint_angle(truth_quat_rel, result.axis1, result.axis2)
        ax_j.plot(
            t, np.degrees(true_angle), color=_COLORS["truth"], lw=2.2, alpha=0.5, label="truth"
        )
    ax_j.plot(t, np.degrees(result.joint_angle), color=_COLORS["kc"], lw=1.0, label="magfree (KC)")
    ax_j.set_ylabel("joint angle (deg)")
    ax_j.legend(loc="upper right", fontsize=8)
    if title:
        ax_j.set_title(title)

    ax_d.plot(t, _unwrapped_deg(result.heading_offset), color=_COLORS["kc"], lw=1.2)
    ax_d.set_ylabel("heading offset δ (deg)")
    ax_rating = ax_d.twinx()
    ax_rating.fill_between(t, 0, result.rating, color="#d62728", alpha=0.12, step="mid")
    ax_rating.plot(t, result.rating, color="#d62728", lw=0.6, alpha=0.7)
    ax_rating.set_ylim(0, 1.05)
    ax_rating.set_ylabel("rating (0..1)", color="#d62728")
    ax_rating.tick_params(axis="y", colors="#d62728")

    ax_r.plot(t, np.degrees(result.residual), color="#9467bd", lw=0.8)
    ax_r.set_ylabel("constraint\nresidual (deg)")
    ax_r.set_ylim(bottom=0)

    if truth_quat_rel is not None:
        curves = {"magfree (KC)": result.quat_rel}
        floor = evaluate.oracle_quat_rel(result.quat1, result.quat2, truth_quat_rel)
        for name, q in (baselines or {}).items():
            curves[name] = q
        for name, q in curves.items():
            err = evaluate.orientation_error_deg(truth_quat_rel, q)
            s = evaluate.summarize(err, result.rate)
            color = _COLORS.get(name.split()[0].lower(), None)
            ax_e.plot(t, err, lw=0.9, color=color, label=f"{name}: {s.mean:.1f}° mean")
        fe = evaluate.orientation_error_deg(truth_quat_rel, floor)
        ax_e.plot(
            t,
            fe,
            lw=0.8,
            color=_COLORS["floor"],
            ls=":",
            label=f"heading-oracle floor: {evaluate.summarize(fe, result.rate).mean:.1f}°",
        )
        ax_e.set_ylabel("orientation\nerror (deg)")
        ax_e.set_yscale("log")
        ax_e.legend(loc="upper left", fontsize=8, ncol=2)
    else:
        ax_e.set_visible(False)
    ax_e.set_xlabel("time (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
    return fig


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
        Range of the joint angle.
    certain_fraction : float
        Fraction of samples with rating ≥ :data:`UNCERTAIN_RATING` (NaN for the baselines).
    missing_fraction : float
        Fraction of samples without an estimate (NaN output).
    residual_median_deg : float
        Median constraint residual.
    error : evaluate.ErrorSummary or None
        Error against the truth after the first 5 s (None without truth).
    floor : evaluate.ErrorSummary or None
        The heading-oracle floor's error.
    truth_offset_s : float or None
        Time offset applied to the truth, s (read at IMU time + offset); None without truth.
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

    @property
    def excess_deg(self) -> float:
        """Mean error minus the floor's mean error (NaN without truth)."""
        if self.error is None or self.floor is None:
            return float("nan")
        return self.error.mean - self.floor.mean

    def lines(self) -> list[str]:
        """The figures as short lines of text."""
        out = [
            f"{self.samples} samples at {self.rate:.6g} Hz ({self.duration:.1f} s); joint angle "
            f"{self.angle_min_deg:.1f}° … {self.angle_max_deg:.1f}°",
            f"heading offset certain (rating ≥ {UNCERTAIN_RATING:g}) "
            f"{100 * self.certain_fraction:.0f} % of the time; median constraint residual "
            f"{self.residual_median_deg:.2f}°"
            + (
                f"; no estimate {100 * self.missing_fraction:.1f} %"
                if self.missing_fraction
                else ""
            ),
        ]
        if self.error is not None and self.floor is not None:
            out.append(
                f"error vs truth after 5 s: mean {self.error.mean:.2f}°, max {self.error.max:.1f}°"
                f" (heading-oracle floor {self.floor.mean:.2f}°, excess {self.excess_deg:.2f}°)"
                + (
                    f"; truth time offset {1e3 * self.truth_offset_s:+.1f} ms"
                    if self.truth_offset_s is not None
                    else ""
                )
            )
        return out


def _nanrange(x: FloatArray) -> tuple[float, float]:
    f = x[np.isfinite(x)]
    return (float(f.min()), float(f.max())) if f.size else (float("nan"), float("nan"))


def figures(
    result: TrackResult,
    t: FloatArray | None = None,
    truth_quat_rel: FloatArray | None = None,
    truth_offset_s: float | None = None,
) -> Figures:
    """The summary figures of ``result`` (and its error against ``truth_quat_rel`` ``(N, 4)``,
    whose time offset ``truth_offset_s``, s, was applied).
    """
    t = result.t if t is None else np.asarray(t, dtype=np.float64)
    angle = np.degrees(result.joint_angle)
    lo, hi = _nanrange(angle)
    ok = np.isfinite(result.quat_rel).all(axis=1)
    rating = result.rating
    certain = float(np.mean(rating >= UNCERTAIN_RATING)) if np.isfinite(rating).any() else np.nan
    res = np.degrees(result.residual)
    res = res[np.isfinite(res)]
    err = floor = None
    if truth_quat_rel is not None:
        err = evaluate.summarize(
            evaluate.orientation_error_deg(truth_quat_rel, result.quat_rel), result.rate
        )
        q_floor = evaluate.oracle_quat_rel(result.quat1, result.quat2, truth_quat_rel)
        floor = evaluate.summarize(
            evaluate.orientation_error_deg(truth_quat_rel, q_floor), result.rate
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
    )


def _shade(ax, t: FloatArray, mask: NDArray[np.bool_], color: str, label: str | None) -> None:
    """Shade the spans of ``t`` where ``mask`` holds."""
    m = np.concatenate(([False], mask, [False]))
    edges = np.flatnonzero(m[1:] != m[:-1]).reshape(-1, 2)
    half = 0.5 * (t[1] - t[0]) if len(t) > 1 else 0.0
    for k, (a, b) in enumerate(edges):
        ax.axvspan(
            t[a] - half,
            t[b - 1] + half,
            color=color,
            alpha=0.18,
            lw=0,
            label=label if k == 0 else None,
        )


def plot_report(
    result: TrackResult,
    t: FloatArray | None = None,
    truth_quat_rel: FloatArray | None = None,
    title: str = "",
    truth_offset_s: float | None = None,
) -> Figure:
    """The figure of ``magfree track --report``: read at a glance.

    Panels, sharing the time axis: joint angle (with the truth's, if given); heading offset δ
    with its rating; the constraint residual; with truth, the orientation error of ``q_S1_S2``
    over the heading-oracle floor's (grey area: what no heading correction can remove). Spans
    where δ is uncertain (rating below :data:`UNCERTAIN_RATING`) are shaded orange in every
    panel, spans without an estimate grey.
    The summary figures (:func:`figures`) are written under the title.

    Parameters
    ----------
    result : TrackResult
    t : (N,) array, optional
        Sample times, s (default ``result.t``).
    truth_quat_rel : (N, 4) array, optional
        True ``q_S1_S2``.
    title : str
        First line of the title (e.g. the input files).
    truth_offset_s : float, optional
        Time offset applied to the truth, s, shown with the error figures.

    Returns
    -------
    matplotlib.figure.Figure
    """
    t = result.t if t is None else np.asarray(t, dtype=np.float64)
    has_truth = truth_quat_rel is not None
    n_panels = 4 if has_truth else 3
    heights = [3, 2, 1.4] + ([2] if has_truth else [])
    fig, axes = plt.subplots(
        n_panels,
        1,
        figsize=(11, 2.1 * n_panels + 1.4),
        sharex=True,
        gridspec_kw={"height_ratios": heights},
        layout="constrained",
    )
    summary = figures(result, t, truth_quat_rel, truth_offset_s)
    head = title or "magfree"
    mode = "causal" if result.causal else "offline"
    fig.suptitle(
        f"{head}  ·  {result.method.upper()} {mode}\n" + "\n".join(summary.lines()),
        fontsize=10,
        x=0.01,
        ha="left",
    )
    uncertain = np.isfinite(result.rating) & (result.rating < UNCERTAIN_RATING)
    missing = ~np.isfinite(result.quat_rel).all(axis=1)
    for k, ax in enumerate(axes):
        _shade(
            ax,
            t,
            uncertain,
            "#ff7f0e",
            f"δ uncertain (rating < {UNCERTAIN_RATING:g})" if k == 0 else None,
        )
        _shade(ax, t, missing, "#7f7f7f", "no estimate" if k == 0 else None)
        ax.grid(alpha=0.3)

    ax = axes[0]
    if has_truth:
        true_angle = joint.joint_angle(truth_quat_rel, result.axis1, result.axis2)
        ax.plot(
            t, np.degrees(true_angle), color=_COLORS["truth"], lw=2.4, alpha=0.35, label="truth"
        )
    ax.plot(t, np.degrees(result.joint_angle), color=_COLORS["kc"], lw=1.0, label="joint angle")
    ax.set_ylabel("joint angle (deg)")
    ax.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), fontsize=8, ncol=4, frameon=False)

    ax = axes[1]
    ax.plot(t, _unwrapped_deg(result.heading_offset), color=_COLORS["kc"], lw=1.2)
    ax.set_ylabel("heading offset\nδ (deg)")
    ax_r = ax.twinx()
    ax_r.plot(t, result.rating, color="#d62728", lw=0.8, alpha=0.8)
    ax_r.set_ylim(-0.02, 1.05)
    ax_r.set_ylabel("rating (0..1)", color="#d62728")
    ax_r.tick_params(axis="y", colors="#d62728")

    ax = axes[2]
    ax.plot(t, np.degrees(result.residual), color="#9467bd", lw=0.7)
    ax.set_ylabel("constraint\nresidual (deg)")
    ax.set_ylim(bottom=0)

    if has_truth:
        ax = axes[3]
        err = evaluate.orientation_error_deg(truth_quat_rel, result.quat_rel)
        q_floor = evaluate.oracle_quat_rel(result.quat1, result.quat2, truth_quat_rel)
        fe = evaluate.orientation_error_deg(truth_quat_rel, q_floor)
        ax.fill_between(
            t,
            0.0,
            fe,
            color=_COLORS["floor"],
            alpha=0.45,
            lw=0,
            label=f"heading-oracle floor: mean {summary.floor.mean:.2f}°",
        )
        ax.plot(
            t, err, color=_COLORS["kc"], lw=0.8, label=f"magfree: mean {summary.error.mean:.2f}°"
        )
        ax.axvline(t[0] + evaluate.SKIP_SECONDS, color="#444444", lw=0.6, ls="--")
        ax.annotate(
            " summary from here",
            (t[0] + evaluate.SKIP_SECONDS, 1.0),
            xycoords=("data", "axes fraction"),
            va="top",
            fontsize=7,
            color="#444444",
        )
        ax.set_ylabel("orientation\nerror (deg)")
        ax.set_ylim(bottom=0)
        ax.legend(loc="upper right", fontsize=8, ncol=2, framealpha=0.9)
    axes[-1].set_xlabel("time (s)")
    axes[-1].set_xlim(t[0], t[-1])
    return fig


def save(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` to ``path`` (PNG or PDF, by extension) and close it."""
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
