"""The ``magfree batch`` summary table: its columns, one row per recording, the aligned text
table printed at the end and ``summary.csv`` with the comment lines saying how it was made.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from ..io.results import mount_words
from ..settings import Settings

if TYPE_CHECKING:
    from .batch import BatchOptions

SUMMARY_COLUMNS = (
    "recording",
    "status",
    "samples",
    "duration_s",
    "angle_min_deg",
    "angle_max_deg",
    "certain_pct",
    "residual_median_deg",
    "error_mean_deg",
    "error_max_deg",
    "excess_deg",
    "truth_offset_ms",
)
# --dof 2: the range of the second angle and the angle between the axes the tracker used
# (given, or estimated from the motion: offline, or causally from a time on)
TWO_AXIS_COLUMNS = ("angle2_min_deg", "angle2_max_deg", "axes_angle_deg", "axes_angle_source")
# --dof 2 with a middle segment's truth (truth_middle.csv): the middle frame's error and the
# joint model's own limit (magfree.evaluation.middle), after the other errors
MIDDLE_COLUMNS = ("middle_error_mean_deg", "middle_error_max_deg", "middle_model_mean_deg")
# a hinge with given axes: how far they were refined from the motion, or "kept"
HINGE_COLUMNS = ("axes_refined_deg",)


def summary_columns(dof: int = 1) -> tuple[str, ...]:
    """The summary's columns: :data:`SUMMARY_COLUMNS`, for a hinge with
    :data:`HINGE_COLUMNS` after them, for ``dof=2`` with :data:`TWO_AXIS_COLUMNS` after the
    first angle's range and :data:`MIDDLE_COLUMNS` at the end."""
    if dof == 1:
        return SUMMARY_COLUMNS + HINGE_COLUMNS
    k = SUMMARY_COLUMNS.index("angle_max_deg") + 1
    return SUMMARY_COLUMNS[:k] + TWO_AXIS_COLUMNS + SUMMARY_COLUMNS[k:] + MIDDLE_COLUMNS


def summary_row(
    name: str,
    status: str,
    fig=None,
    truth_offset_s: float | None = None,
    dof: int = 1,
    angle=None,
    refinement=None,
) -> dict:
    row = dict.fromkeys(summary_columns(dof), "")
    row["recording"], row["status"] = name, status
    if refinement is not None:  # the AxesRefinement of a hinge's given axes
        row["axes_refined_deg"] = _refined_words(refinement)
    if fig is not None and fig.angle2_range_deg is not None:
        row.update(
            angle2_min_deg=round(fig.angle2_range_deg[0], 2),
            angle2_max_deg=round(fig.angle2_range_deg[1], 2),
        )
    if angle is not None:  # the AxesAngle of a two-axis joint
        since = "" if math.isnan(angle.since_s) else f" from {angle.since_s:.1f} s"
        row.update(axes_angle_deg=round(angle.angle_deg, 2), axes_angle_source=angle.method + since)
    if fig is not None:
        row.update(
            samples=fig.samples,
            duration_s=round(fig.duration, 3),
            angle_min_deg=round(fig.angle_min_deg, 2),
            angle_max_deg=round(fig.angle_max_deg, 2),
            certain_pct=round(100 * fig.certain_fraction, 1),
            residual_median_deg=round(fig.residual_median_deg, 3),
        )
        if fig.error is not None:
            row.update(
                error_mean_deg=round(fig.error.mean, 3),
                error_max_deg=round(fig.error.max, 2),
                excess_deg=round(fig.excess_deg, 3),
            )
        if fig.middle is not None and fig.middle_model is not None:
            row.update(
                middle_error_mean_deg=round(fig.middle.mean, 3),
                middle_error_max_deg=round(fig.middle.max, 2),
                middle_model_mean_deg=round(fig.middle_model.mean, 3),
            )
    if truth_offset_s is not None:
        row["truth_offset_ms"] = round(1e3 * truth_offset_s, 2)
    return row


def _refined_words(ref) -> str:
    """The ``axes_refined_deg`` cell: how far the given axes were moved (axis1/axis2, deg;
    online: from when), or why they were kept (``off``: switched off)."""
    if ref.refined:
        since = f" from {ref.time_s:.1f} s" if ref.online else ""
        doubt = " (not confirmed later)" if ref.reason else ""
        return f"{ref.moved_deg[0]:.2f}/{ref.moved_deg[1]:.2f}{since}{doubt}"
    if not ref.reason:
        return "off"
    if ref.contradicted:
        return "kept (contradicted: check the axes)"
    if ref.turned:
        return "kept (sensors turned on soft tissue)"
    return "kept (agree)" if ref.agrees else "kept (not identified)"


def _columns_of(rows: list[dict]) -> tuple[str, ...]:
    """The columns of a summary's rows: a two-axis joint's if any row has them."""
    return summary_columns(2 if any(TWO_AXIS_COLUMNS[0] in r for r in rows) else 1)


def format_summary(rows: list[dict]) -> str:
    """The summary rows as an aligned text table."""
    head = list(_columns_of(rows))
    body = [[str(r.get(c, "")) for c in head] for r in rows]
    widths = [max(len(x[i]) for x in [head, *body]) for i in range(len(head))]
    widths[1] = min(widths[1], 40)
    lines = []
    for line in [head, *body]:
        cells = [
            (v if i != 1 else v[:40]).ljust(w) if i < 2 else v.rjust(w)
            for i, (v, w) in enumerate(zip(line, widths, strict=True))
        ]
        lines.append("  ".join(cells).rstrip())
    return "\n".join(lines)


def summary_csv(rows: list[dict], comments: list[str] | None = None) -> str:
    """The summary rows as CSV text (status quoted), after ``# `` comment lines."""
    head = _columns_of(rows)
    lines = [f"# {c}" for c in comments or []] + [",".join(head)]
    for r in rows:
        cells = []
        for c in head:
            v = str(r.get(c, ""))
            cells.append('"' + v.replace('"', "'") + '"' if ("," in v or '"' in v) else v)
        lines.append(",".join(cells))
    return "\n".join(lines) + "\n"


def summary_comments(axis1, axis2, options: BatchOptions) -> list[str]:
    """What ``summary.csv`` says about how it was made (the version, axes, mode, zero, units)."""
    from .. import __version__

    if axis1 is None:
        axes = "estimated per recording from the motion (values and certainty in <name>.json)"
    else:
        axes = f"given: axis1 {list(axis1)} (S1), axis2 {list(axis2)} (S2)"
    zero = "default (hinge frames coincide; docs/conventions.md)"
    if options.dof == 2:
        zero = "default: angle1 = angle2 = 0 where q_S1_S2 = 1 (docs/conventions.md)"
    if options.zero_at is not None:
        zero = f"pose at t = {options.zero_at:g} s of each recording"
    elif options.zero_quat is not None:
        zero = f"given pose q_S1_S2 = {list(options.zero_quat)}"
    return [
        f"magfree {__version__} batch summary",
        f"axes: {axes}",
        f"mode: {'causal' if options.causal else 'offline'}",
        *(
            [
                "joint: two-axis (dof=2); angle_min_deg, angle_max_deg: of angle1 (α), "
                "angle2_min_deg, angle2_max_deg: of angle2 (β); axes_angle_deg: the angle "
                "between the axes tracked with, axes_angle_source: given or estimated from the "
                "motion (causal: from a time on, the given angle before); middle_error_*: the "
                "middle frame R(axis1, angle1) against truth_middle.csv (q_S1_mid), "
                "middle_model_mean_deg: R(axis1, angle1 of the truth), the model's own limit"
            ]
            if options.dof == 2
            else []
        ),
        *(
            [
                "axes_refined_deg: how far the given hinge axes were refined from the motion "
                "(axis1/axis2; causal: from a time on, the given axes before), or why they were "
                "kept (<name>.json: axes_refine_note)"
            ]
            if options.dof == 1 and axis1 is not None
            else []
        ),
        f"joint_angle_zero: {zero}",
        f"truth_time_offset: {_sync_words(options.sync)}",
        "units: duration s; angles, residual and errors deg; certain_pct % of samples with "
        "rating >= 0.3; errors after the first 5 s; truth_offset_ms: the truth for IMU time t "
        "read at t + offset",
        f"mount: {mount_words((options.settings or Settings()).mount, options.dof)}; "
        "error_mean_deg and excess_deg score that quaternion",
    ]


def _sync_words(sync: str | float) -> str:
    if sync == "auto":
        return "estimated per recording from the gyroscopes and the truth (--sync auto)"
    if sync == "off":
        return "none (--sync off)"
    return f"given: {1e3 * float(sync):+.1f} ms"
