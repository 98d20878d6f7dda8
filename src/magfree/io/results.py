"""Output files of ``magfree track``: one row per sample of the recording's time base.

Columns: ``t`` (s), ``joint_angle_deg``, ``heading_offset_deg`` (δ), ``rating`` (0..1, certainty of
δ; NaN for the baselines), ``q_w, q_x, q_y, q_z`` (``q_S1_S2``: segment 2 relative to segment 1,
scalar first; under the declared mounting, ``TrackResult.quat_rel_segments``: eq. (1) for
``mount="rigid"``, projected onto the joint model for ``"soft"``, the metadata key ``mount`` says
which). A two-axis joint (``--dof 2``) has ``angle1_deg, angle2_deg`` (α about axis1, β
about axis2) in place of ``joint_angle_deg`` and, after the quaternion, the middle frame
``qmid_w, qmid_x, qmid_y, qmid_z`` (``q_S1_mid = R(axis1, α)``: the frame that turns with the
first axis only, the sensorless middle segment of a hinge–hinge chain, relative to segment 1).
CSV by default; Parquet (with pyarrow, a dependency) when the file name ends in ``.parquet``.

Every file says how it was made (:func:`output_metadata`): in CSV as ``# key: value`` comment lines
before the header — magfree's readers skip them, and so does ``pandas.read_csv(path,
comment="#")`` — and in Parquet as the schema metadata key ``magfree`` (JSON). Recorded: the magfree
version, the inputs, the hinge axes used (given, or estimated with their certainty), the joint
angle's zero, the declared mounting, the options that differ from the defaults, the units of the
columns and, when a truth was used, its file and time offset.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import fields
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..settings import Settings
from ..stages.axes_refine import AxesRefinement, zero_pose
from ..stages.two_axis_angle import AxesAngle
from ..tracking.results import TrackResult
from .table import read_table, write_table

FloatArray = NDArray[np.float64]

COLUMNS = ("t", "joint_angle_deg", "heading_offset_deg", "rating", "q_w", "q_x", "q_y", "q_z")
DECIMALS = (6, 6, 6, 4, 9, 9, 9, 9)
UNITS = {
    "t": "s",
    "joint_angle_deg": "deg",
    "heading_offset_deg": "deg",
    "rating": "1 (0..1)",
    "q_w..q_z": "1 (unit quaternion q_S1_S2, scalar first)",
}
METADATA_KEY = "magfree"
COLUMNS_2DOF = ("t", "angle1_deg", "angle2_deg", *COLUMNS[2:])
"""The columns of a two-axis joint's stream (``magfree stream --dof 2``): α about axis1 and β
about axis2 for the angle."""
DECIMALS_2DOF = (6, 6, *DECIMALS[1:])
MIDDLE_COLUMNS = ("qmid_w", "qmid_x", "qmid_y", "qmid_z")
"""The middle frame ``q_S1_mid = R(axis1, α)`` (``TrackResult.quat_middle``), scalar first."""
FILE_COLUMNS_2DOF = (*COLUMNS_2DOF, *MIDDLE_COLUMNS)
"""The columns of a two-axis joint's output file (``magfree track --dof 2``)."""
FILE_DECIMALS_2DOF = (*DECIMALS_2DOF, 9, 9, 9, 9)


def columns(result: TrackResult) -> tuple[tuple[str, ...], tuple[int, ...]]:
    """The output file's columns of ``result`` and their decimals (the two-axis joint's, with
    the middle frame, for dof 2)."""
    return (FILE_COLUMNS_2DOF, FILE_DECIMALS_2DOF) if result.dof == 2 else (COLUMNS, DECIMALS)


def _vector(v) -> list[float]:
    return [round(float(c), 6) for c in np.asarray(v, dtype=np.float64)]


def axes_metadata(result: TrackResult) -> dict[str, object]:
    """The hinge axes used by ``result``: values, where they came from, how certain."""
    ax = result.axes
    out: dict[str, object] = {"axis1_S1": _vector(result.axis1), "axis2_S2": _vector(result.axis2)}
    if ax is None or ax.method == "given":
        ref = result.axes_refinement
        refined = ref is not None and ref.refined
        out["axes_source"] = (
            "given, refined from the motion" + (" (online)" if ref.online else "")
            if refined and ref is not None
            else "given"
        )
        return out
    out["axes_source"] = "estimated from the motion" + (" (online)" if result.causal else "")
    out["axes_certainty"] = round(float(ax.certainty), 3)
    out["axes_identifiable"] = bool(ax.identifiable)
    out["axes_std_deg"] = [round(float(x), 3) for x in ax.axis_std_deg]
    if ax.message:
        out["axes_note"] = ax.message
    return out


def axes_refinement_metadata(ref: AxesRefinement) -> dict[str, object]:
    """A hinge's (or two-axis joint's) given axes and their refinement from the motion: which
    were used, how far the refinement moved them, why not used."""
    out: dict[str, object] = {"axes_refined": bool(ref.refined)}
    if ref.refined or np.isfinite(ref.moved_deg).all():
        out["axes_given"] = {"axis1_S1": _vector(ref.given1), "axis2_S2": _vector(ref.given2)}
        out["axes_refine_moved_deg"] = [round(float(x), 3) for x in ref.moved_deg]
        out["axes_refine_std_deg"] = [round(float(x), 3) for x in ref.std_deg]
    if ref.refined and ref.online:
        out["axes_refined_from_s"] = round(float(ref.time_s), 3)
    if ref.reason:
        out["axes_refine_note"] = ref.reason
    return out


def axes_angle_metadata(angle: AxesAngle) -> dict[str, object]:
    """A two-axis joint's angle between the axes: the one used, where it came from."""
    out: dict[str, object] = {"axes_angle_deg": round(angle.angle_deg, 3)}
    if angle.estimated:
        out["axes_angle_source"] = (
            f"estimated from the motion, ± {angle.std_deg:.2f}° (given {angle.given_deg:.2f}°)"
        )
    elif angle.angle_deg != angle.given_deg:
        out["axes_angle_source"] = f"Settings.axes_angle_deg (the axes give {angle.given_deg:.2f}°)"
    else:
        out["axes_angle_source"] = "given (the axes and zero pose)"
        if angle.reason:
            out["axes_angle_note"] = angle.reason
    return out


def output_metadata(
    result: TrackResult,
    *,
    inputs: Sequence[str] = (),
    zero: str = "",
    options: Mapping[str, object] | None = None,
    truth: str | None = None,
    truth_time_offset: float | None = None,
    settings: Settings | None = None,
    notes: Sequence[str] = (),
) -> dict[str, object]:
    """What an output file records about how it was made (JSON-able, insertion-ordered).

    Parameters
    ----------
    result : TrackResult
    inputs : sequence of str
        The input files.
    zero : str
        The joint angle's zero in words (default: the hinge frames' zero).
    options : mapping, optional
        Options that differ from the defaults (command-line names).
    truth : str, optional
        The truth file, when one was used.
    truth_time_offset : float, optional
        Time offset applied to the truth, s (``truth_t + offset`` = recording time).
    settings : Settings, optional
        The estimator settings used; the fields that differ from the defaults are recorded.
    notes : sequence of str
        Warnings about the input (reading it: samples not trusted, by line), recorded under
        ``warnings`` before ``result.warnings``.
    """
    from .. import __version__

    meta: dict[str, object] = {
        "magfree_version": __version__,
        "inputs": list(inputs),
        "method": result.method,
        "mode": "causal" if result.causal else "offline",
        "rate_hz": result.rate,
        "samples": result.n,
    }
    meta.update(axes_metadata(result))
    if result.axes_refinement is not None:
        meta.update(axes_refinement_metadata(result.axes_refinement))
    if result.reference_quat_rel is not None and not zero:
        q = ",".join(f"{c:.6f}" for c in result.reference_quat_rel)
        ref = result.axes_refinement
        given_zero = (
            ref is not None
            and ref.refined
            and np.allclose(result.reference_quat_rel, zero_pose(ref.given1, ref.given2))
        )
        zero = (
            "default: 0 where the hinge frames of the given axes coincide, kept for the axes "
            f"refined from the motion (docs/conventions.md): q_S1_S2 = {q}"
            if given_zero
            else "given pose q_S1_S2 = " + q
        )
    if result.dof == 2:
        meta["joint"] = (
            "two-axis (dof=2): q_S1_S2 = R(axis1, angle1) ⊗ q_zero ⊗ R(axis2, angle2) "
            "(docs/conventions.md)"
        )
        if result.axes_angle is not None:
            meta.update(axes_angle_metadata(result.axes_angle))
    meta["joint_angle_zero"] = zero or (
        "default: 0 where the hinge frames coincide (docs/conventions.md)"
        if result.dof == 1
        else "default: angle1 = angle2 = 0 where q_S1_S2 = 1 (docs/conventions.md)"
    )
    meta["options"] = dict(options or {}) or "defaults"
    meta["settings"] = settings_changed(settings) or "magfree.Settings defaults"
    meta["units"] = dict(UNITS)
    if result.dof == 2:
        del meta["units"]["joint_angle_deg"]
        meta["units"] = {"angle1_deg": "deg", "angle2_deg": "deg", **meta["units"]}
        meta["units"]["qmid_w..qmid_z"] = "1 (unit quaternion q_S1_mid = R(axis1, angle1))"
    meta["quaternion"] = "q_S1_S2: segment 2 relative to segment 1, w x y z (docs/conventions.md)"
    meta["mount"] = mount_words(result.mount, result.dof)
    if truth is not None:
        meta["truth"] = truth
        meta["truth_time_offset_s"] = (
            0.0 if truth_time_offset is None else round(float(truth_time_offset), 6)
        )
    if notes or result.warnings:  # what was not trusted or changed, as on standard error
        meta["warnings"] = [*notes, *result.warnings]
    return meta


def mount_words(mount: str, dof: int = 1) -> str:
    """What the quaternion columns are under the declared mounting, in words."""
    if mount == "rigid":
        return (
            "rigid (declared): the quaternion is q_S1_S2 of eq. (1), the sensors' relative "
            "orientation, nothing removed"
        )
    model = "the hinge" if dof == 1 else "the model R(axis1, angle1) ⊗ q_zero ⊗ R(axis2, angle2)"
    return (
        f"soft (declared): the quaternion is q_S1_S2 projected onto {model} — the sensors' "
        "motion beyond the joint model (soft-tissue wobble, mounting offset) removed; the joint "
        "angles are those of eq. (1)'s q_S1_S2"
    )


def settings_changed(settings: Settings | None) -> dict[str, object]:
    """The fields of ``settings`` (nested: ``fusion.<field>``, ``axes.<field>``) that differ from
    the defaults."""
    if settings is None:
        return {}
    out: dict[str, object] = {}
    for obj, default, prefix in (
        (settings, Settings(), ""),
        (settings.fusion, Settings().fusion, "fusion."),
        (settings.axes, Settings().axes, "axes."),
    ):
        for f in fields(obj):
            value = getattr(obj, f.name)
            if f.name not in ("fusion", "axes") and value != getattr(default, f.name):
                out[prefix + f.name] = value
    return out


def metadata_lines(meta: Mapping[str, object]) -> list[str]:
    """``key: value`` lines (values as compact JSON unless plain text) for a CSV header."""
    lines = [f"magfree {meta.get('magfree_version', '')} output"]
    for key, value in meta.items():
        text = value if isinstance(value, str) else json.dumps(value, ensure_ascii=False)
        lines.append(f"{key}: {' '.join(str(text).split())}")
    return lines


def read_metadata(path: str | Path) -> dict[str, object]:
    """The metadata of an output file of ``magfree track`` (CSV comments or Parquet schema).

    Parameters
    ----------
    path : str or Path
        A ``.csv`` or ``.parquet`` file written by :func:`write_result`.

    Returns
    -------
    dict
        The keys of :func:`output_metadata` (``magfree_version``, ``axis1_S1``,
        ``axes_source``, ``joint_angle_zero``, ``units``, ...); values that were JSON (lists,
        numbers, objects) come back as such, the rest as text. Empty for a file without
        metadata.
    """
    path = Path(path)
    if path.suffix.lower() == ".parquet":
        import pyarrow.parquet as pq

        raw = (pq.read_schema(path).metadata or {}).get(METADATA_KEY.encode())
        return json.loads(raw) if raw else {}
    meta: dict[str, object] = {}
    with path.open("r", encoding="utf-8") as fh:
        for line in fh:
            if not line.startswith("#"):
                break
            key, sep, text = line[1:].strip().partition(": ")
            if not sep:
                continue
            try:
                meta[key] = json.loads(text)
            except ValueError:
                meta[key] = text
    return meta


def result_table(t: FloatArray, result: TrackResult) -> FloatArray:
    """The output columns ``(N, 8)`` of ``result`` at times ``t`` ``(N,)`` s, in degrees.

    ``(N, 13)`` for a two-axis joint: both angles and the middle frame
    (:data:`FILE_COLUMNS_2DOF`).
    """
    t = np.asarray(t, dtype=np.float64)
    if len(t) != result.n:
        raise ValueError(f"result_table: {len(t)} times for {result.n} samples")
    angles = result.joint_angle if result.joint_angles is None else result.joint_angles
    parts = [t, np.degrees(angles), np.degrees(result.heading_offset), result.rating]
    parts.append(result.quat_rel_segments)  # the declared mounting's (Settings.mount)
    if result.dof == 2 and result.quat_middle is not None:
        parts.append(result.quat_middle)
    return np.column_stack(parts)


def write_result(
    path: str | Path,
    t: FloatArray,
    result: TrackResult,
    metadata: Mapping[str, object] | None = None,
) -> Path:
    """Write ``result`` at times ``t`` to ``path`` (``.csv``, or ``.parquet``).

    ``metadata`` (default :func:`output_metadata` of ``result``) goes into the CSV's comment
    lines or the Parquet schema.

    Raises
    ------
    ValueError
        When the folder does not exist, the file cannot be written, or Parquet is asked for
        when pyarrow is missing.
    """
    path = Path(path)
    if not path.parent.exists():
        raise ValueError(f"{path}: folder {path.parent} does not exist")
    data = result_table(t, result)
    meta = dict(metadata) if metadata is not None else output_metadata(result)
    names, decimals = columns(result)
    if path.suffix.lower() == ".parquet":
        return write_parquet(path, names, data, meta)
    return write_table(path, names, data, decimals, comments=metadata_lines(meta))


def write_parquet(
    path: Path,
    names: Sequence[str],
    data: FloatArray,
    metadata: Mapping[str, object] | None = None,
) -> Path:
    """Write float columns to a Parquet file with pyarrow, ``metadata`` as JSON in the schema."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ValueError(
            f"{path}: writing Parquet needs pyarrow, a dependency of magfree (pip install "
            "pyarrow); or write .csv"
        ) from None
    table = pa.table({n: data[:, j] for j, n in enumerate(names)})
    if metadata is not None:
        table = table.replace_schema_metadata(
            {METADATA_KEY: json.dumps(dict(metadata), ensure_ascii=False)}
        )
    try:
        pq.write_table(table, path)
    except OSError as exc:
        raise ValueError(f"{path}: cannot write ({exc})") from None
    return path


def read_result(path: str | Path) -> dict[str, FloatArray]:
    """Read an output file of ``magfree track`` back: column name → ``(N,)`` array."""
    path = Path(path)
    if path.suffix.lower() == ".parquet":
        try:
            import pyarrow.parquet as pq
        except ImportError:
            raise ValueError(f"{path}: reading Parquet needs pyarrow") from None
        table = pq.read_table(path)
        return {n: table.column(n).to_numpy() for n in table.column_names}
    table = read_table(path)
    return {n: table.data[:, j] for j, n in enumerate(table.names)}
