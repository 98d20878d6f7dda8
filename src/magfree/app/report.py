"""Figures read at a glance: joint angle, heading offset and rating, residual, error.

The summary figures printed beside them are :mod:`magfree.app.figures` (re-exported here).
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; never needs a screen

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray

from ..evaluation import evaluate
from ..evaluation.middle import middle_errors
from ..io.results import mount_words
from ..stages import joint
from ..stages.two_axis import TwoAxisJoint
from ..tracking.results import TrackResult
from ._plotting import MAX_POINTS as MAX_POINTS  # re-exported: the report's limits
from ._plotting import MISSING_STYLE, UNCERTAIN_STYLE, ZOOM_SECONDS, area, shade, trace
from .figures import UNCERTAIN_RATING, Figures, best_rating, figures

__all__ = [
    "MAX_POINTS",
    "UNCERTAIN_RATING",
    "Figures",
    "best_rating",
    "figures",
    "plot_report",
    "plot_tracking",
    "save",
]

FloatArray = NDArray[np.float64]

_COLORS = {
    "kc": "#1f77b4",
    "6d": "#ff7f0e",
    "9d": "#2ca02c",
    "truth": "#222222",
    "floor": "#999999",
    "angle2": "#9467bd",
    "middle": "#2ca02c",
}


def _true_angles(
    result: TrackResult, truth_quat_rel: FloatArray, with_zero: bool = True
) -> FloatArray:
    """The truth's joint angle(s) ``(N, 1)`` (hinge) or ``(N, 2)`` (two-axis joint), rad, in
    the result's convention (its zero pose with ``with_zero``; a two-axis joint's is always
    its model's)."""
    if result.dof == 2:
        model = TwoAxisJoint(result.axis1, result.axis2, result.reference_quat_rel)
        return model.angles_and_residual(truth_quat_rel)[0]
    ref = result.reference_quat_rel if with_zero else None
    return joint.joint_angle(truth_quat_rel, result.axis1, result.axis2, ref)[:, None]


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
        fig, axes = plt.subplots(4, 1, figsize=(10, 9), constrained_layout=True)
    else:
        fig = axes[0].figure
    t = result.t if t is None else np.asarray(t, dtype=np.float64)
    ax_j, ax_d, ax_r, ax_e = axes
    for ax in (ax_r, ax_e):  # the joint angle may be a zoom; the rest share the whole time axis
        ax.sharex(ax_d)

    # a long recording's joint angle is a solid block at full length: show a readable window
    zoom = len(t) > 1 and t[-1] - t[0] > 3 * ZOOM_SECONDS
    if truth_quat_rel is not None:
        true_angle = _true_angles(result, truth_quat_rel, with_zero=False)[:, 0]
        ax_j.plot(
            t, np.degrees(true_angle), color=_COLORS["truth"], lw=2.2, alpha=0.5, label="truth"
        )
    ax_j.plot(t, np.degrees(result.joint_angle), color=_COLORS["kc"], lw=1.0, label="magfree (KC)")
    if zoom:
        mid = 0.5 * (t[0] + t[-1])
        ax_j.set_xlim(mid - ZOOM_SECONDS / 2, mid + ZOOM_SECONDS / 2)
        ax_j.set_ylabel(f"joint angle (deg)\n{ZOOM_SECONDS:g} s zoom")
        ax_j.set_xlabel("time (s)", fontsize=8)
    else:
        ax_j.sharex(ax_d)
        ax_j.set_ylabel("joint angle (deg)")
    ax_j.legend(loc="upper right", fontsize=8)
    if title:
        ax_j.set_title(title)

    ax_d.plot(t, _unwrapped_deg(result.heading_offset), color=_COLORS["kc"], lw=1.2)
    ax_d.set_ylabel("heading offset δ (deg)")
    ax_rating = ax_d.twinx()
    area(ax_rating, t, result.rating, "#d62728", 0.12, 0)
    trace(ax_rating, t, result.rating, "#d62728", 0.6, alpha=0.7)
    best = best_rating(result.rate, result.causal)
    ax_rating.axhline(best, color="#d62728", lw=0.8, ls="--", alpha=0.8)
    label = f" best possible {best:.2f}"
    ax_rating.text(t[-1], best, label, color="#d62728", fontsize=7, va="bottom", ha="right")
    ax_rating.set_ylim(0, 1.05)
    ax_rating.set_ylabel("rating (0..1)", color="#d62728")
    ax_rating.tick_params(axis="y", colors="#d62728")

    trace(ax_r, t, np.degrees(result.residual), "#9467bd", 0.8)
    _residual_axis(ax_r, result)

    if truth_quat_rel is not None:
        # the baselines first, magfree over them, so that it is not hidden where they are close
        curves = [
            (name, q, _COLORS.get(name.lower(), "#444444")) for name, q in (baselines or {}).items()
        ]
        kc = "magfree (KC)" if result.mount == "rigid" else "magfree (KC, mount soft)"
        curves.append((kc, result.quat_rel_segments, _COLORS["kc"]))
        floor = evaluate.oracle_quat_rel(result.quat1, result.quat2, truth_quat_rel)
        for name, q, color in curves:
            err = evaluate.orientation_error_deg(truth_quat_rel, q)
            s = evaluate.summarize(err, result.rate)
            trace(ax_e, t, err, color, 0.9, label=f"{name}: {s.mean:.1f}° mean")
        fe = evaluate.orientation_error_deg(truth_quat_rel, floor)
        trace(
            ax_e,
            t,
            fe,
            _COLORS["floor"],
            0.8,
            label=f"heading-oracle floor: {evaluate.summarize(fe, result.rate).mean:.1f}°",
            ls=":",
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


def _axes_line(result: TrackResult) -> str:
    a1 = ", ".join(f"{c:.3f}" for c in result.axis1)
    a2 = ", ".join(f"{c:.3f}" for c in result.axis2)
    ax = result.axes
    ref = result.axes_refinement
    if ax is None or ax.method == "given":
        how = "given"
        if ref is not None and ref.refined:
            how = ref.summary().replace("hinge axes ", "given, ").replace("joint axes ", "given, ")
        elif ref is not None and ref.reason:
            how = f"given (not refined: {ref.reason})"
    else:
        how = f"estimated from the motion, certainty {ax.certainty:.2f}" + (
            "" if ax.identifiable else " (NOT identifiable)"
        )
    return f"axes: axis1 ({a1}) in S1, axis2 ({a2}) in S2 — {how}"


def plot_report(
    result: TrackResult,
    t: FloatArray | None = None,
    truth_quat_rel: FloatArray | None = None,
    title: str = "",
    zero: str = "",
    truth_offset_s: float | None = None,
    truth_middle: FloatArray | None = None,
) -> Figure:
    """The figure of ``magfree track --report``: read at a glance.

    Panels, sharing the time axis: joint angle (with the truth's, if given); for recordings
    longer than ``3 × ZOOM_SECONDS`` a zoom on ``ZOOM_SECONDS`` of it from the middle of the
    estimated samples (marked in the overview); heading offset δ with its rating; the
    constraint residual; with truth, the orientation error of ``q_S1_S2`` and, drawn over it,
    the heading-oracle floor's (grey band and line: what no heading correction can remove),
    each mean as a dashed line.
    Spans where δ is uncertain (rating below :data:`UNCERTAIN_RATING`) are shaded orange,
    spans without an estimate hatched grey; the two never overlap. Panels with more than
    :data:`MAX_POINTS` samples show each pixel column's range and mean rather than a solid
    block. The title holds the inputs, the axes used (given or estimated, with certainty),
    the joint angle's zero and the summary figures (:func:`figures`).

    The rating is 0..1, ``1 / (1 + (σ_δ / 2°)²)``; a fully observed hinge reaches
    :func:`best_rating` (0.71 offline, 0.57 causal with the default settings), never 1, and
    below 0.3 δ counts as uncertain.

    Parameters
    ----------
    result : TrackResult
    t : (N,) array, optional
        Sample times, s (default ``result.t``).
    truth_quat_rel : (N, 4) array, optional
        True ``q_S1_S2``.
    title : str
        First line of the title (e.g. the input files).
    zero : str
        The joint angle's zero in words (default: from ``result.reference_quat_rel``).
    truth_offset_s : float, optional
        Time offset applied to the truth, s, shown with the error figures.
    truth_middle : (N, 4) array, optional
        A two-axis joint's middle segment truth ``q_S1_mid`` (with ``truth_quat_rel``): the
        error of the middle frame ``R(axis1, α)`` is drawn in the error panel and its summary
        is in the title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    t = result.t if t is None else np.asarray(t, dtype=np.float64)
    has_truth = truth_quat_rel is not None
    duration = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    zoom = duration > 3 * ZOOM_SECONDS
    names = ["angle"] + (["zoom"] if zoom else []) + ["delta", "residual"]
    names += ["error"] if has_truth else []
    heights = {"angle": 3, "zoom": 2.4, "delta": 2, "residual": 1.4, "error": 2.2}
    fig = plt.figure(figsize=(11, 2.0 * len(names) + 2.2), layout="constrained")
    grid = fig.add_gridspec(len(names), 1, height_ratios=[heights[n] for n in names])
    axes: dict[str, plt.Axes] = {}
    for k, name in enumerate(names):
        share = None if name == "zoom" or not axes else axes["angle"]
        axes[name] = fig.add_subplot(grid[k], sharex=share)
    summary = figures(result, t, truth_quat_rel, truth_offset_s, truth_middle)
    mode = "causal" if result.causal else "offline"
    best = best_rating(result.rate, result.causal)
    if not zero:
        zero = (
            "default (hinge frames coincide)"
            if result.reference_quat_rel is None
            else "pose q_S1_S2 = " + ", ".join(f"{c:.3f}" for c in result.reference_quat_rel)
        )
    head = [
        f"{title or 'magfree'}  ·  {result.method.upper()} {mode}",
        _axes_line(result),
        f"joint angle zero: {zero}",
        f"mount: {mount_words(result.mount, result.dof)}",
        *summary.lines(),
    ]
    fig.suptitle(
        "\n".join(textwrap.fill(line, 150, subsequent_indent="    ") for line in head),
        fontsize=9,
        x=0.01,
        ha="left",
    )
    missing = ~np.isfinite(result.quat_rel).all(axis=1)
    uncertain = np.isfinite(result.rating) & (result.rating < UNCERTAIN_RATING) & ~missing
    for name, ax in axes.items():
        first = name == "angle"
        shade(
            ax,
            t,
            uncertain,
            UNCERTAIN_STYLE,
            f"δ uncertain (rating < {UNCERTAIN_RATING:g})" if first else None,
        )
        shade(ax, t, missing, MISSING_STYLE, "no estimate" if first else None)
        ax.grid(alpha=0.3)

    angle = np.degrees(result.joint_angle)
    true_angle = true_angles = None
    if has_truth:
        true_angles = np.degrees(_true_angles(result, truth_quat_rel))
        true_angle = true_angles[:, 0]
    ax = axes["angle"]
    if true_angle is not None:
        trace(ax, t, true_angle, _COLORS["truth"], 2.0, "truth", alpha=0.45)
    two = result.joint_angles is not None
    trace(ax, t, angle, _COLORS["kc"], 1.0, "angle1 α (about axis1)" if two else "joint angle")
    if result.joint_angles is not None:  # a two-axis joint: β beside α
        if true_angles is not None:
            trace(ax, t, true_angles[:, 1], _COLORS["truth"], 2.0, None, alpha=0.45)
        beta = np.degrees(result.joint_angles[:, 1])
        trace(ax, t, beta, _COLORS["angle2"], 1.0, "angle2 β (about axis2)")
    ax.set_ylabel("joint angles (deg)" if two else "joint angle (deg)")
    if zoom:
        est = t[np.isfinite(angle)]  # the middle of what was estimated
        mid = float(est[len(est) // 2]) if est.size else t[0] + 0.5 * duration
        a = min(max(mid - 0.5 * ZOOM_SECONDS, t[0]), t[-1] - ZOOM_SECONDS)
        b = a + ZOOM_SECONDS
        ax.axvspan(a, b, facecolor="none", edgecolor="#2ca02c", lw=1.2, label="zoom below")
        z = axes["zoom"]
        part = (t >= a) & (t <= b)
        if true_angle is not None:
            z.plot(t[part], true_angle[part], color=_COLORS["truth"], lw=2.0, alpha=0.45)
        z.plot(t[part], angle[part], color=_COLORS["kc"], lw=1.0)
        if result.joint_angles is not None:
            if true_angles is not None:
                z.plot(t[part], true_angles[part, 1], color=_COLORS["truth"], lw=2.0, alpha=0.45)
            beta = np.degrees(result.joint_angles[part, 1])
            z.plot(t[part], beta, color=_COLORS["angle2"], lw=1.0)
        z.set_xlim(a, b)
        z.set_ylabel(f"joint angle (deg)\nzoom: {ZOOM_SECONDS:g} s")
        z.set_xlabel("time (s)", fontsize=8)
        for side in z.spines.values():
            side.set_edgecolor("#2ca02c")
    ax.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), fontsize=8, ncol=5, frameon=False)

    ax = axes["delta"]
    trace(ax, t, _unwrapped_deg(result.heading_offset), _COLORS["kc"], 1.2)
    ax.set_ylabel("heading offset\nδ (deg)")
    ax_r = ax.twinx()
    trace(ax_r, t, result.rating, "#d62728", 0.8, alpha=0.8)
    ax_r.axhline(best, color="#d62728", lw=0.7, ls="--")
    ax_r.axhline(UNCERTAIN_RATING, color="#d62728", lw=0.7, ls=":")
    ax_r.annotate(
        f"best possible {best:.2f} (fully observed {'joint' if two else 'hinge'}); "
        f"< {UNCERTAIN_RATING:g}: uncertain",
        (0.995, best),
        xycoords=("axes fraction", "data"),
        ha="right",
        va="bottom",
        fontsize=7,
        color="#d62728",
    )
    ax_r.set_ylim(-0.02, 1.05)
    ax_r.set_ylabel("rating (0..1)", color="#d62728")
    ax_r.tick_params(axis="y", colors="#d62728")

    ax = axes["residual"]
    trace(ax, t, np.degrees(result.residual), "#9467bd", 0.7)
    _residual_axis(ax, result)

    if has_truth:
        _error_panel(axes["error"], result, t, truth_quat_rel, summary, truth_middle)
    last = axes[names[-1]]
    last.set_xlabel("time (s)")
    for name, ax in axes.items():
        if name != "zoom" and ax is not last:
            ax.tick_params(labelbottom=False)
    axes["angle"].set_xlim(t[0], t[-1])
    return fig


def _residual_axis(ax, result: TrackResult) -> None:
    """Label the residual panel: a hinge's residual is ≥ 0; a two-axis joint's γ is signed
    (its rotation about the common normal of the axes), so both sides are drawn."""
    if result.joint_angles is None:
        ax.set_ylabel("constraint\nresidual (deg)")
        ax.set_ylim(bottom=0)
    else:
        ax.set_ylabel("residual γ\n(deg, signed)")
        ax.axhline(0.0, color="0.5", lw=0.6)


def _error_panel(
    ax, result: TrackResult, t, truth_quat_rel, summary: Figures, truth_middle=None
) -> None:
    """Orientation error of the estimate, and the heading-oracle floor drawn over it; a
    two-axis joint's middle frame against ``truth_middle`` too, when given."""
    err = evaluate.orientation_error_deg(truth_quat_rel, result.quat_rel_segments)
    mid_err = None
    if truth_middle is not None and summary.middle is not None:
        mid_err = middle_errors(result, truth_quat_rel, truth_middle).estimate
        label = f"middle frame R(axis1, α): mean {summary.middle.mean:.2f}°"
        trace(ax, t, mid_err, _COLORS["middle"], 0.7, label, alpha=0.8)
    q_floor = evaluate.oracle_quat_rel(result.quat1, result.quat2, truth_quat_rel)
    fe = evaluate.orientation_error_deg(truth_quat_rel, q_floor)
    name = "magfree" if result.mount == "rigid" else "magfree, mount soft (on the joint model)"
    trace(ax, t, err, _COLORS["kc"], 0.8, f"{name}: mean {summary.error.mean:.2f}°")
    # the floor on top, opaque enough to be seen where the estimate's error is larger
    area(ax, t, fe, _COLORS["floor"], 0.55, 3)
    trace(
        ax,
        t,
        fe,
        "#444444",
        0.8,
        f"heading-oracle floor: mean {summary.floor.mean:.2f}°",
        zorder=4,
    )
    ax.axhline(summary.error.mean, color=_COLORS["kc"], lw=1.0, ls="--", zorder=5)
    ax.axhline(summary.floor.mean, color="#444444", lw=1.0, ls="--", zorder=5)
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
    parts = [e[np.isfinite(e)] for e in (err, fe) + (() if mid_err is None else (mid_err,))]
    finite = np.concatenate(parts)
    top = float(np.percentile(finite, 99.5)) * 1.15 if finite.size else 1.0
    ax.set_ylim(0, max(top, 2.5 * summary.error.mean, 1e-3))
    ax.legend(loc="upper right", fontsize=8, ncol=2, framealpha=0.9)


def save(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` to ``path`` (PNG or PDF, by extension) and close it."""
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
