"""One recording from files to files: load, track, write, report.

Shared by ``magfree track``, ``magfree evaluate`` and ``magfree batch``. The method comparison
of ``magfree evaluate`` (:func:`compare` and its tables) is in :mod:`magfree.app.comparison`;
its names are re-exported here.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..evaluation.middle import convention_note
from ..evaluation.sync import SyncedTruth
from ..inputs.pairing import SENSOR_NAMES
from ..inputs.quality import MagfreeWarning
from ..io.recording import RecordingSpec, load, load_middle_truth, load_synced_truth
from ..io.results import output_metadata, write_result
from ..io.timebase import Aligned
from ..settings import Settings
from ..stages import joint
from ..tracking.results import TrackResult
from ..tracking.track import track
from .comparison import (  # re-exported: the method comparison of magfree evaluate
    METHODS,
    compare,
    excess_lines,
    rows_csv,
    rows_json,
    sync_line,
)

__all__ = [
    "DEFAULT_ZERO",
    "METHODS",
    "ZERO_QUAT_MAX_RESIDUAL",
    "ZERO_WINDOW",
    "Job",
    "Outcome",
    "compare",
    "excess_lines",
    "job_options",
    "pose_at",
    "rows_csv",
    "rows_json",
    "run",
    "sync_line",
    "title_of",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Job:
    """What to do with one recording.

    Attributes
    ----------
    spec : RecordingSpec
        The input files and how to read them.
    axis1, axis2 : (3,) tuple of float
        Hinge axis in S1 and S2 (any non-zero length).
    causal : bool
        Causal (online) instead of offline tracking.
    output : Path, optional
        Output file (.csv or .parquet).
    report : Path, optional
        Report figure (.png or .pdf).
    truth : Path, optional
        Truth file (CSV of q_w..q_z, or a DIODEM OMC file with ``spec.segments``).
    truth_middle : str, optional
        ``dof=2`` with ``truth``: the middle segment's truth, a segment of the DIODEM OMC
        ``truth`` or a CSV of ``q_S1_mid`` (:func:`magfree.io.recording.load_middle_truth`).
    zero_at : float, optional
        Count the joint angle from the estimated pose at this time, s on the output's time
        axis (the mean pose over ±:data:`ZERO_WINDOW` s).
    zero_quat : (4,) tuple of float, optional
        Count the joint angle from this pose ``q_S1_S2`` (w, x, y, z).
    title : str, optional
        First line of the report's title (default: the input files, :func:`title_of`).
    sync : "auto", "off" or float
        The truth's time offset: estimated (default, as ``evaluate``), none, or this one (s);
        see :mod:`magfree.evaluation.sync`.
    settings : Settings, optional
        The estimator settings (``--settings FILE``); defaults when None.
    dof : int
        1: a hinge; 2: a two-axis joint (``track(..., dof=2)``), whose zero pose is part of
        its model: ``zero_at`` tracks twice, the second time with the pose found the first.
    """

    spec: RecordingSpec
    axis1: tuple[float, float, float]
    axis2: tuple[float, float, float]
    causal: bool = False
    output: Path | None = None
    report: Path | None = None
    truth: Path | None = None
    truth_middle: str | None = None
    zero_at: float | None = None
    zero_quat: tuple[float, float, float, float] | None = None
    title: str | None = None
    sync: str | float = "auto"
    settings: Settings | None = None
    dof: int = 1


@dataclass(frozen=True)
class Outcome:
    """What :func:`run` produced.

    Attributes
    ----------
    aligned : Aligned
        The recording on one time base.
    result : TrackResult
        The tracking result (joint angle counted from the zero asked for).
    truth : (N, 4) array or None
        True ``q_S1_S2`` on ``aligned.t``.
    zero : str
        The joint angle's zero in words (for metadata and messages).
    metadata : dict
        What the output files record (:func:`magfree.io.results.output_metadata`).
    synced : SyncedTruth or None
        The truth with its time offset (:mod:`magfree.evaluation.sync`), when a truth was given.
    truth_middle : (N, 4) array or None
        True ``q_S1_mid`` on ``aligned.t`` (``Job.truth_middle``).
    """

    aligned: Aligned
    result: TrackResult
    truth: FloatArray | None
    zero: str = ""
    metadata: dict | None = None
    synced: SyncedTruth | None = None
    truth_middle: FloatArray | None = None


ZERO_WINDOW = 0.1
"""Half width of the window (s) over which ``--zero-at`` averages the estimated pose."""

ZERO_QUAT_MAX_RESIDUAL = 20.0
"""A ``--zero-quat`` pose farther than this (deg) from any rotation about the hinge is warned of."""

DEFAULT_ZERO = (
    "default: 0 where the hinge frames coincide (each sensor frame turned by the smallest "
    "rotation taking its x axis onto its hinge axis); with axis1 == axis2, where q_S1_S2 = 1"
)


def pose_at(t: FloatArray, quat_rel: FloatArray, time: float) -> FloatArray:
    """The mean pose ``q_S1_S2`` ``(4,)`` over ``|t - time| <= ZERO_WINDOW`` (finite samples).

    Raises
    ------
    ValueError
        When ``time`` is outside the recording or there is no estimate near it.
    """
    t = np.asarray(t, dtype=np.float64)
    if not (t[0] - ZERO_WINDOW <= time <= t[-1] + ZERO_WINDOW):
        raise ValueError(f"--zero-at {time:g}: outside the recording ({t[0]:.3f} … {t[-1]:.3f} s)")
    near = np.abs(t - time) <= ZERO_WINDOW
    if not near.any():
        near[int(np.argmin(np.abs(t - time)))] = True
    q = quat_rel[near]
    q = q[np.isfinite(q).all(axis=1)]
    if not len(q):
        ok = np.flatnonzero(np.isfinite(quat_rel).all(axis=1))
        when = f"estimates from {t[ok[0]]:.2f} s to {t[ok[-1]]:.2f} s" if ok.size else "no estimate"
        raise ValueError(
            f"--zero-at {time:g}: no estimate within {ZERO_WINDOW:g} s of that time (a dropout, "
            f"or the axes or the 2-DoF heading not yet found; {when}): choose another time"
        )
    q = q * np.sign(q @ q[0])[:, None]  # one hemisphere, then the normalised mean
    m = q.mean(axis=0)
    return m / np.linalg.norm(m)


def _pose_words(time: float | None, ref: FloatArray) -> str:
    """The zero in words: the pose at ``time`` (s; None: a given pose) ``ref`` ``(4,)``."""
    q = ",".join(f"{c:.6f}" for c in ref)
    if time is None:
        return "given pose q_S1_S2 = " + q
    return f"pose at t = {time:g} s (mean over ±{ZERO_WINDOW:g} s): q_S1_S2 = " + q


def _apply_zero(job: Job, aligned: Aligned, result: TrackResult) -> tuple[TrackResult, str]:
    """The result with its joint angle counted from the zero ``job`` asks for, and its words."""
    if job.zero_at is not None:
        ref = pose_at(aligned.t, result.quat_rel, job.zero_at)
        angle = joint.joint_angle(result.quat_rel, result.axis1, result.axis2, ref)
        words = _pose_words(job.zero_at, ref)
        return replace(result, joint_angle=angle, reference_quat_rel=ref), words
    if job.zero_quat is not None:
        ref = result.reference_quat_rel
        off = float(np.degrees(joint.residual(ref[None, :], result.axis1, result.axis2)[0]))
        if off > ZERO_QUAT_MAX_RESIDUAL:
            warnings.warn(
                f"--zero-quat {','.join(f'{c:g}' for c in job.zero_quat)}: that pose is "
                f"{off:.0f}° from any rotation about the hinge axes, so it is not a pose of this "
                "joint (is it q_S1_S2 — segment 2 in segment 1 — scalar first?); the angle is "
                "counted from its rotation about the hinge",
                MagfreeWarning,
                stacklevel=2,
            )
        return result, _pose_words(None, ref)
    if result.reference_quat_rel is not None:  # refined axes keep the given axes' zero pose
        q = ",".join(f"{c:.6f}" for c in result.reference_quat_rel)
        return result, f"{DEFAULT_ZERO}; those of the given axes, kept when refined: q_S1_S2 = {q}"
    return result, DEFAULT_ZERO


def _two_axis_zero(
    job: Job, aligned: Aligned, result: TrackResult, kw: dict
) -> tuple[TrackResult, str]:
    """A two-axis joint's result with the zero ``job`` asks for, and its words: the zero pose is
    part of the model (it fixes the angle between the axes), so ``--zero-at`` tracks again
    with the pose found at that time."""
    if job.zero_at is not None:
        ref = pose_at(aligned.t, result.quat_rel, job.zero_at)
        result = _track(aligned, job.axis1, job.axis2, reference_quat_rel=ref, **kw)
        words = _pose_words(job.zero_at, ref)
        return result, words
    if job.zero_quat is not None:
        ref = result.reference_quat_rel
        return result, _pose_words(None, ref)
    return result, "default: angle1 = angle2 = 0 where q_S1_S2 = 1 (docs/conventions.md)"


def _warn_wraps(t: FloatArray, angle: FloatArray) -> None:
    """Warn when the joint angle jumps between +180° and -180° (its range is (-180°, 180°]):
    the zero is then far from the poses of the joint, and a plot of the column shows jumps."""
    a = np.asarray(angle)
    jumps = np.flatnonzero(np.abs(np.diff(a)) > np.pi)  # NaN compares False
    if jumps.size:
        warnings.warn(
            f"the joint angle wraps between +180° and -180° {jumps.size} time(s), first at "
            f"t = {t[jumps[0] + 1]:.2f} s: its zero is far from the joint's poses; count it "
            "from a pose of the joint with --zero-at SECONDS (or --zero-quat)",
            MagfreeWarning,
            stacklevel=3,
        )


def warn_middle_convention(
    result: TrackResult, truth: FloatArray, truth_middle: FloatArray
) -> None:
    """Warn when the middle segment's truth is far from the joint model
    (:func:`magfree.evaluation.middle.convention_note`): its figures would be garbage."""
    note = convention_note(result, truth, truth_middle)
    if note:
        warnings.warn(note, MagfreeWarning, stacklevel=3)


def _track(aligned: Aligned, axis1, axis2, **kwargs) -> TrackResult:
    if not aligned.check_units:  # --no-unit-check: the library's judgement is left out too
        kwargs["settings"] = replace(kwargs.get("settings") or Settings(), check_units=False)

    def files(text: str) -> str:  # the library names the sensors by their arguments: files here
        for name, source in zip(SENSOR_NAMES, (aligned.source1, aligned.source2), strict=True):
            text = text.replace(name, source)
        return text

    caught: list[warnings.WarningMessage] = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            return track(
                aligned.gyr1,
                aligned.acc1,
                aligned.gyr2,
                aligned.acc2,
                aligned.rate,
                axis1,
                axis2,
                **kwargs,
            )
    except ValueError as exc:
        text = files(str(exc))
        raise ValueError(f"tracking {aligned.source1} + {aligned.source2}: {text}") from None
    finally:  # the warnings on, their sensors named by the files (e.g. the rate's)
        for w in caught:
            message = w.message
            if issubclass(w.category, MagfreeWarning):
                message = w.category(files(str(w.message)))
            warnings.warn_explicit(message, w.category, w.filename, w.lineno)


def title_of(spec: RecordingSpec) -> str:
    """The inputs as one short line for titles: the files with their folder."""
    paths = spec.inputs
    seg = f" [{spec.segments[0]}, {spec.segments[1]}]" if spec.segments else ""
    if len(paths) == 2 and paths[0].parent == paths[1].parent and paths[0].parent.name:
        return f"{paths[0].parent.name}/{paths[0].name} + {paths[1].name}" + seg
    return " + ".join(f"{p.parent.name}/{p.name}" if p.parent.name else p.name for p in paths) + seg


@contextmanager
def _noted() -> Iterator[list[str]]:
    """Collect the messages of the MagfreeWarnings issued inside, and issue them on."""
    notes: list[str] = []
    caught: list[warnings.WarningMessage] = []
    try:
        with warnings.catch_warnings(record=True) as record:
            warnings.simplefilter("always")
            try:
                yield notes
            finally:
                caught = list(record)
    finally:  # also when reading fails: its warnings still come before the error
        for w in caught:
            if issubclass(w.category, MagfreeWarning):
                notes.append(str(w.message))
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


def run(job: Job) -> Outcome:
    """Load, track and write one recording as ``job`` says.

    Raises
    ------
    ValueError
        For any problem with the inputs, one line naming the file, column or option.
    """
    with _noted() as notes:  # the readers' warnings: shown as they come, and kept
        aligned = load(job.spec)
        if job.truth_middle is not None and job.truth is None:  # batch: truth_middle.csv alone
            warnings.warn(
                f"{job.truth_middle}: the middle segment's truth is not scored without the "
                "truth of q_S1_S2 (truth.csv beside it): its clock and angle1 come from there",
                MagfreeWarning,
                stacklevel=2,
            )
        synced = (
            load_synced_truth(job.truth, job.spec, aligned, job.sync)
            if job.truth is not None
            else None
        )
        truth_middle = (
            load_middle_truth(job.truth_middle, job.truth, job.spec, aligned, synced.offset_s)
            if synced is not None and job.truth is not None and job.truth_middle is not None
            else None
        )
    truth = synced.quat_rel if synced is not None else None
    kw = {"causal": job.causal, "dof": job.dof, "settings": job.settings}
    result = _track(aligned, job.axis1, job.axis2, reference_quat_rel=job.zero_quat, **kw)
    if job.dof == 2:
        result, zero = _two_axis_zero(job, aligned, result, kw)
    else:
        result, zero = _apply_zero(job, aligned, result)
    with _noted() as late:  # in the output's metadata too
        _warn_wraps(aligned.t, result.joint_angle)
        if truth is not None and truth_middle is not None and result.dof == 2:
            warn_middle_convention(result, truth, truth_middle)
    notes = [*notes, *late]
    metadata = output_metadata(
        result,
        inputs=[str(p) for p in job.spec.inputs],
        zero=zero,
        options=job_options(job),
        truth=None if job.truth is None else str(job.truth),
        truth_time_offset=synced.offset_s if synced is not None else None,
        notes=notes,
        settings=job.settings,
    )
    if job.output is not None:
        write_result(job.output, aligned.t, result, metadata)
    if job.report is not None:
        from . import report

        fig = report.plot_report(
            result,
            aligned.t,
            truth,
            title=job.title or title_of(job.spec),
            zero=zero,
            truth_offset_s=synced.offset_s if synced is not None else None,
            truth_middle=truth_middle,
        )
        report.save(fig, job.report)
    return Outcome(
        aligned=aligned,
        result=result,
        truth=truth,
        zero=zero,
        metadata=metadata,
        synced=synced,
        truth_middle=truth_middle,
    )


def job_options(job: Job) -> dict[str, object]:
    """The options of ``job`` that differ from the defaults, by their command-line names."""
    spec = job.spec
    out: dict[str, object] = {}
    if job.causal:
        out["causal"] = True
    if spec.format != "auto":
        out["format"] = spec.format
    if spec.segments:
        out["segments"] = ",".join(spec.segments)
    if spec.rate is not None:
        out["rate_hz"] = spec.rate
    if not spec.use_time:
        out["no_time"] = True
    for key, value in (
        ("gyr_unit", spec.units.gyr),
        ("acc_unit", spec.units.acc),
        ("time_unit", spec.units.time),
    ):
        if value is not None:
            out[key] = value
    if not spec.units.check:
        out["no_unit_check"] = True
    if job.dof != 1:
        out["dof"] = job.dof
    if job.zero_at is not None:
        out["zero_at_s"] = job.zero_at
    if job.zero_quat is not None:
        out["zero_quat"] = list(job.zero_quat)
    if job.truth_middle is not None:
        out["truth_middle"] = job.truth_middle
    if job.truth is not None and job.sync == "off":
        out["sync"] = "off"
    elif job.truth is not None and job.sync != "auto":
        out["sync_ms"] = 1e3 * float(job.sync)
    return out
