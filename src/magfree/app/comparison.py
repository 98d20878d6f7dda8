"""The method comparison of one recording (``magfree evaluate``): its rows and their tables.

:func:`compare` tracks a recording with KC offline and causal, the 6D and 9D baselines and the
heading-oracle floors and scores each against the truth (Table-1-style rows,
:class:`magfree.evaluation.evaluate.Row`); :func:`excess_lines`, :func:`rows_csv`,
:func:`rows_json` and :func:`sync_line` write them out. Also importable from
:mod:`magfree.app.runner`, which runs the tracking.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from ..evaluation import evaluate
from ..evaluation.middle import middle_errors
from ..evaluation.sync import SyncedTruth
from ..inputs.quality import MagfreeWarning
from ..io.results import axes_refinement_metadata, settings_changed
from ..io.timebase import Aligned
from ..settings import Settings
from ..stages.axes_refine import AxesRefinement
from ..tracking.results import TrackResult

FloatArray = NDArray[np.float64]


METHODS = ("floor", "KC", "KC causal", "floor causal", "6D + initial pose", "9D")


def compare(
    aligned: Aligned,
    truth: FloatArray,
    axis1,
    axis2,
    name: str,
    settings: Settings | None = None,
    dof: int = 1,
    other: list[evaluate.Row] | None = None,
    refinements: dict[str, AxesRefinement] | None = None,
    truth_middle: FloatArray | None = None,
    middle_rows: list[evaluate.Row] | None = None,
) -> list[evaluate.Row]:
    """Table-1-style rows for one recording: KC offline and causal, 6D with the initial pose
    from the truth, 9D when both sensors have magnetometers, and the heading-oracle floors;
    ``dof=2``: of a two-axis joint (``track(..., dof=2)``).

    Each method is scored by its relative orientation under the declared mounting
    (``settings.mount``, ``TrackResult.quat_rel_segments``); the floors are those of eq. (1)
    with δ from the truth, the bound of corrections of the heading only (a ``"soft"`` mount,
    which also removes the sensors' motion beyond the joint model, can go below them).
    ``other``: a list that receives KC's rows under the other mount, for comparison
    (:func:`other_method`).

    The 6D baseline starts at the first sample with truth (earlier samples count as no
    estimate). Errors are mean / max (deg) after the first 5 s, samples without truth ignored.
    ``refinements``, when given, receives the hinge-axis refinement of the KC rows by method
    (``"KC"``, ``"KC causal"``; :attr:`magfree.TrackResult.axes_refinement`).
    ``truth_middle`` ``(N, 4)``, true ``q_S1_mid`` of a two-axis joint's middle segment, with
    ``middle_rows``: that list receives the middle frame's rows ``"KC"``, ``"KC causal"`` and
    ``"joint model"`` (``R(axis1, α_truth)``, the model's own limit;
    :mod:`magfree.evaluation.middle`).
    """
    from .runner import _track, warn_middle_convention  # runner re-exports this module

    rows: list[evaluate.Row] = []

    def add(method: str, q: FloatArray, to: list[evaluate.Row] = rows) -> None:
        err = evaluate.orientation_error_deg(truth, q)
        to.append(evaluate.Row(name, method, evaluate.summarize(err, aligned.rate)))

    finite = np.isfinite(truth).all(axis=1)
    if not finite.any():
        raise ValueError(f"{name}: the truth has no sample with a value on this time base")
    declared = (settings or Settings()).mount
    # KC tracked under the declared mount: its rows, refinement notes and warnings are those
    # of `track --mount <declared>` (the mount decides whether far-off axes are "check the
    # axes" or sensors turned on soft tissue)
    kc = _track(aligned, axis1, axis2, settings=settings, dof=dof)
    add("floor", evaluate.oracle_quat_rel(kc.quat1, kc.quat2, truth))
    add("KC", _under(kc, declared))
    kcc = _track(aligned, axis1, axis2, causal=True, settings=settings, dof=dof)
    add("KC causal", _under(kcc, declared))
    if other is not None:  # the other mount's relative orientation of the same tracking
        alt = "soft" if declared == "rigid" else "rigid"
        kcc_alt = kcc
        if alt == "soft":  # causal: the tracker projects each sample with the axes in use
            # then, which a projection made afterwards with the last online axes is not
            soft = replace(settings or Settings(), mount="soft")
            with warnings.catch_warnings():  # said by the declared mount's run above
                warnings.simplefilter("ignore", MagfreeWarning)
                kcc_alt = _track(aligned, axis1, axis2, causal=True, settings=soft, dof=dof)
        # offline, one set of axes throughout: the result's own projection is the soft one
        for method, r in (("KC", kc), ("KC causal", kcc_alt)):
            add(other_method(method, declared), _under(r, alt), other)
    if refinements is not None:
        for method, result in (("KC", kc), ("KC causal", kcc)):
            if result.axes_refinement is not None:
                refinements[method] = result.axes_refinement
    add("floor causal", evaluate.oracle_quat_rel(kcc.quat1, kcc.quat2, truth))
    if truth_middle is not None and middle_rows is not None and dof == 2:
        errors = {
            m: middle_errors(r, truth, truth_middle) for m, r in (("KC", kc), ("KC causal", kcc))
        }
        for method, e in errors.items():
            middle_rows.append(
                evaluate.Row(name, method, evaluate.summarize(e.estimate, aligned.rate))
            )
        # the truth's own α about the offline result's first axis (refined, if it was)
        model = evaluate.summarize(errors["KC"].model, aligned.rate)
        middle_rows.append(evaluate.Row(name, "joint model", model))
        warn_middle_convention(kc, truth, truth_middle)
    first = int(np.argmax(finite))
    part = Aligned(
        t=aligned.t[first:],
        rate=aligned.rate,
        gyr1=aligned.gyr1[first:],
        acc1=aligned.acc1[first:],
        gyr2=aligned.gyr2[first:],
        acc2=aligned.acc2[first:],
        mag1=None,
        mag2=None,
        source1=aligned.source1,
        source2=aligned.source2,
        times1=aligned.times1,
    )
    six = _track(
        part,
        axis1,
        axis2,
        method="6d",
        initial_quat_rel=truth[first],
        settings=settings,
        dof=dof,
    )
    q6 = six.quat_rel_segments
    add("6D + initial pose", np.concatenate((np.full((first, 4), np.nan), q6)))
    if aligned.mag1 is not None and aligned.mag2 is not None:
        nine = _track(
            aligned,
            axis1,
            axis2,
            method="9d",
            mag1=aligned.mag1,
            mag2=aligned.mag2,
            settings=settings,
            dof=dof,
        )
        add("9D", nine.quat_rel_segments)
    return rows


def _under(result: TrackResult, mount: str) -> FloatArray:
    """``result``'s segments' relative orientation under ``mount``."""
    return result.quat_rel if mount == "rigid" else result.quat_rel_joint


def other_method(method: str, mount: str) -> str:
    """The name of ``method``'s row under the mount other than the declared ``mount``."""
    return f"{method}, mount {'soft' if mount == 'rigid' else 'rigid'}"


def mount_line(mount: str, rows: list[evaluate.Row], other: list[evaluate.Row]) -> str:
    """One line: the declared mount, what it scores, and KC under the other mount."""
    what = (
        "q_S1_S2 of eq. (1), nothing removed"
        if mount == "rigid"
        else "q_S1_S2 projected onto the joint model, the sensors' motion beyond it removed "
        "(may go below the floor, which bounds corrections of the heading only)"
    )
    by = {(r.recording, r.method): r.summary.mean for r in other}
    alt = "soft" if mount == "rigid" else "rigid"
    figures = "; ".join(
        f"{rec}: KC {by.get((rec, other_method('KC', mount)), np.nan):.2f}° offline, "
        f"{by.get((rec, other_method('KC causal', mount)), np.nan):.2f}° causal"
        for rec in dict.fromkeys(r.recording for r in rows)
    )
    return f"mount {mount} (declared): {what}; with --mount {alt}: {figures}"


def excess_lines(rows: list[evaluate.Row]) -> list[str]:
    """``"<recording>: KC exceeds the floor by x° (offline), y° (causal)"`` per recording (a
    negative x: below the floor)."""
    by = {(r.recording, r.method): r.summary.mean for r in rows}
    out = []
    for rec in dict.fromkeys(r.recording for r in rows):
        off = by.get((rec, "KC"), np.nan) - by.get((rec, "floor"), np.nan)
        cau = by.get((rec, "KC causal"), np.nan) - by.get((rec, "floor causal"), np.nan)
        line = f"{rec}: KC exceeds the floor by {off:.2f}° (offline), {cau:.2f}° (causal)"
        if min(off, cau) < 0:
            line += " — negative: below the floor, which bounds corrections of the heading only"
        out.append(line)
    return out


def _excess(rows: list[evaluate.Row]) -> list[float]:
    """Each row's mean minus its floor's mean (KC causal: the causal floor); NaN for floors."""
    by = {(r.recording, r.method): r.summary.mean for r in rows}
    out = []
    for r in rows:
        floor = _floor_of(r.method)
        out.append(
            np.nan if r.method.startswith("floor") else r.summary.mean - by[(r.recording, floor)]
        )
    return out


def _floor_of(method: str) -> str:
    """The floor a KC row is compared with: the causal floor for the causal tracker."""
    return "floor causal" if method.startswith("KC causal") else "floor"


def _middle_excess(middle_rows: Sequence[evaluate.Row]) -> list[float]:
    """Each middle-frame row's mean minus its recording's ``joint model`` row's; NaN for that
    row itself."""
    model = {r.recording: r.summary.mean for r in middle_rows if r.method == "joint model"}
    return [
        np.nan if r.method == "joint model" else r.summary.mean - model[r.recording]
        for r in middle_rows
    ]


def rows_csv(
    rows: list[evaluate.Row], middle_rows: Sequence[evaluate.Row] = (), mount: str = "rigid"
) -> str:
    """Rows as CSV text: ``recording,method,mean_deg,max_deg,samples,excess_deg,mount``.

    ``middle_rows`` (:func:`compare`'s) follow as methods ``middle KC``, ``middle KC causal``,
    ``middle joint model``, their excess over the joint model's row. ``mount`` is the declared
    mounting the KC rows are scored under (``Settings.mount``); the same in every row, so that a
    CSV read on its own says what it measured.
    """
    lines = ["recording,method,mean_deg,max_deg,samples,excess_deg,mount"]
    middle = [
        (evaluate.Row(r.recording, "middle " + r.method, r.summary), excess)
        for r, excess in zip(middle_rows, _middle_excess(middle_rows), strict=True)
    ]
    for r, excess in [*zip(rows, _excess(rows), strict=True), *middle]:
        name = '"' + r.recording.replace('"', "'") + '"' if "," in r.recording else r.recording
        lines.append(
            f"{name},{r.method},{r.summary.mean:.4f},{r.summary.max:.4f},{r.summary.samples},"
            f"{excess:.4f},{mount}"
        )
    return "\n".join(lines) + "\n"


def rows_json(
    rows: list[evaluate.Row],
    synced: SyncedTruth,
    settings: Settings | None = None,
    other: Sequence[evaluate.Row] = (),
    refinements: dict[str, AxesRefinement] | None = None,
    middle_rows: Sequence[evaluate.Row] = (),
) -> str:
    """Every figure of the table and the truth's time offset as JSON text (NaN → null).

    Keys: ``truth_offset_s`` (applied), ``sync`` (``auto``/``given``/``off``), ``sync_estimate``
    (with ``auto``: ``offset_s``, ``per_segment_s``, ``halves_s``, ``correlation``,
    ``motion_rad_s``, ``samples``, ``from``: ``segments`` or ``relative rate``), ``settings``
    (the estimator settings that differ from the defaults, as in ``magfree track``'s metadata),
    ``rows`` (``recording``, ``method``, ``mean_deg``, ``max_deg``, ``samples``, ``excess_deg``),
    degrees after the first 5 s, each method scored under the declared ``mount``;
    ``other_mount_rows``: KC's rows under the other mount (``other``, from :func:`compare`), for
    comparison; ``axes_refinement`` (with ``refinements``: per KC method the
    keys of the output metadata, :func:`magfree.io.results.axes_refinement_metadata`);
    ``middle_rows``: a two-axis joint's middle frame rows (``KC``, ``KC causal``, ``joint
    model``; ``excess_deg`` over the joint model's), with ``--truth-middle``.
    """
    import json

    def num(x: float) -> float | None:
        return float(x) if np.isfinite(x) else None

    def row(r: evaluate.Row, excess: float) -> dict[str, object]:
        return {
            "recording": r.recording,
            "method": r.method,
            "mean_deg": num(r.summary.mean),
            "max_deg": num(r.summary.max),
            "samples": r.summary.samples,
            "excess_deg": num(excess),
        }

    est = synced.estimate
    doc = {
        "truth_offset_s": num(synced.offset_s),
        "sync": synced.mode,
        "sync_estimate": None
        if est is None
        else {
            "offset_s": num(est.offset_s),
            "per_segment_s": [num(x) for x in est.per_segment_s],
            "halves_s": [num(x) for x in est.halves_s],
            "correlation": num(est.correlation),
            "motion_rad_s": num(est.motion),
            "samples": est.samples,
            "from": "relative rate" if est.relative else "segments",
        },
        "skip_s": evaluate.SKIP_SECONDS,
        "settings": settings_changed(settings) or "magfree.Settings defaults",
        "mount": (settings or Settings()).mount,
        "rows": [row(r, excess) for r, excess in zip(rows, _excess(rows), strict=True)],
    }
    if other:
        by = {(r.recording, r.method): r.summary.mean for r in rows}
        doc["other_mount_rows"] = [
            row(r, r.summary.mean - by[(r.recording, _floor_of(r.method))]) for r in other
        ]
    if middle_rows:
        doc["middle_rows"] = [
            row(r, excess)
            for r, excess in zip(middle_rows, _middle_excess(middle_rows), strict=True)
        ]
    if refinements:
        doc["axes_refinement"] = {m: axes_refinement_metadata(r) for m, r in refinements.items()}
    return json.dumps(doc, indent=2) + "\n"


def sync_line(synced: SyncedTruth) -> str:
    """One line saying which time offset the truth was read with, and how it was found."""
    ms = 1e3 * synced.offset_s
    if synced.mode == "off":
        return "truth time offset: none (--sync off)"
    if synced.mode == "given":
        return f"truth time offset: {ms:+.1f} ms (given)"
    return f"truth time offset: {synced.estimate} (estimated; truth read at IMU time + offset)"
