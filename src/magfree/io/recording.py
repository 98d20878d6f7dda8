"""A recording as the user names it — files, format, segments, units — loaded onto one time base.

Formats:

- ``csv`` with two files: one generic CSV per sensor (:mod:`magfree.io.imu`);
- ``csv`` with one file: both sensors in one file, columns prefixed ``imu1_`` / ``imu2_``;
- ``diodem``: a DIODEM IMU file and two of its segments (``segments=("seg3", "seg4")``);
- two OpenSim ``.sto`` files: an OpenSense pair of tables, angular velocities and linear
  accelerations, one column per IMU (:mod:`magfree.io.opensense`; ``segments`` names the IMUs).

``auto`` takes ``diodem`` for a file whose first line is ``# sampling frequency: ...`` and whose
header has ``seg<k>_`` columns, ``csv`` otherwise.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..evaluation.sync import SyncedTruth
from ..inputs.frozen import frozen_message, frozen_rows, frozen_runs
from ..inputs.plausibility import as_dropouts, check_gyro_scale
from . import checks, opensense
from .diodem import read_diodem
from .imu import ImuData, Units, has_sensor_prefixes, imu_from_table, read_imu_csv
from .table import read_table
from .timebase import Aligned, align
from .truth import TruthFile, read_truth_csv_file, read_truth_diodem_file

FloatArray = NDArray[np.float64]

FORMATS = ("auto", "csv", "diodem")
_DIODEM_FIRST = re.compile(r"#\s*sampling frequency\s*:", re.IGNORECASE)
_SEGMENT = re.compile(r"^seg\d+_(acc|gyr)_[xyz]$")


@dataclass(frozen=True)
class RecordingSpec:
    """What the user gave to name a recording.

    Attributes
    ----------
    inputs : tuple of Path
        One file (two-sensor CSV or DIODEM) or two files (one per sensor).
    format : {"auto", "csv", "diodem"}
    segments : tuple of 2 str, optional
        DIODEM segments of sensor 1 and sensor 2 (``("seg3", "seg4")``).
    units : Units
        Units of the input columns.
    rate : float, optional
        Sampling rate, Hz, for files without time columns.
    use_time : bool
        Use the files' time columns.
    """

    inputs: tuple[Path, ...]
    format: str = "auto"
    segments: tuple[str, str] | None = None
    units: Units = field(default_factory=Units)
    rate: float | None = None
    use_time: bool = True

    @property
    def name(self) -> str:
        """A short name for tables: the file stem, or the folder of two files."""
        if len(self.inputs) == 2:
            a, b = self.inputs
            return a.parent.name if a.parent == b.parent and a.parent.name else a.stem
        stem = self.inputs[0].stem
        return f"{stem} {self.segments[0]}-{self.segments[1]}" if self.segments else stem


def parse_segments(text: str | None) -> tuple[str, str] | None:
    """``"seg3,seg4"`` → ``("seg3", "seg4")``."""
    if text is None:
        return None
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 2 or not all(parts):
        raise ValueError(f"--segments: give two segment names like seg3,seg4, got {text!r}")
    return parts[0], parts[1]


def _diodem_head(path: Path) -> list[str] | None:
    """The first three lines of ``path`` if the first is DIODEM's (``# sampling frequency``),
    else None (cheap: reads three lines; an unreadable file is None)."""
    try:
        with path.open("r", encoding="utf-8", errors="replace") as fh:
            head = [fh.readline() for _ in range(3)]
    except OSError:
        return None
    return head if _DIODEM_FIRST.match(head[0].strip()) else None


def is_diodem(path: Path) -> bool:
    """Whether ``path`` looks like a DIODEM IMU file (``seg<k>_acc``/``_gyr`` columns)."""
    head = _diodem_head(path)
    return head is not None and any(_SEGMENT.match(n.strip()) for n in head[2].split(","))


def _format_of(spec: RecordingSpec) -> str:
    if spec.format not in FORMATS:
        raise ValueError(f"--format: must be one of {', '.join(FORMATS)}, got {spec.format!r}")
    if spec.format != "auto":
        return spec.format
    if len(spec.inputs) == 1 and is_diodem(spec.inputs[0]):
        return "diodem"
    return "csv"


def _diodem_imus(spec: RecordingSpec) -> tuple[ImuData, ImuData]:
    if len(spec.inputs) != 1:
        raise ValueError("--format diodem: give one DIODEM IMU file and --segments A,B")
    if spec.segments is None:
        raise ValueError(
            f"{spec.inputs[0]}: a DIODEM file holds several sensors: choose two with "
            "--segments A,B (e.g. --segments seg3,seg4)"
        )
    f = read_diodem(spec.inputs[0])
    out = []
    for seg in spec.segments:
        if not f.has(seg, "gyr") or not f.has(seg, "acc"):
            raise ValueError(f"{f.path}: no segment {seg!r} (segments: {', '.join(f.segments())})")
        gyr, acc = f.vector(seg, "gyr"), f.vector(seg, "acc")
        source = f"{f.path} ({seg})"
        bad = checks.screen_imu(
            gyr,
            acc,
            ("rad/s", "m/s^2"),
            source,
            (f"{seg}_gyr_x..z", f"{seg}_acc_x..z"),
            spec.units.check,
            _data_rows,
        )
        gyr, acc = as_dropouts(gyr, acc, bad)
        out.append(
            ImuData(
                source=source,
                t=None,
                gyr=gyr,
                acc=acc,
                mag=f.vector(seg, "mag") if f.has(seg, "mag") else None,
                rate=f.rate,
                names={
                    q: [f"{seg}_{q}_{c}" for c in "xyz"]
                    for q in ("gyr", "acc", "mag")
                    if f.has(seg, q)
                },
                untrusted=bad if bad.any() else None,
            )
        )
    return out[0], out[1]


def _data_rows(rows: NDArray[np.intp]) -> str:
    """Rows of a DIODEM file's data (1-based) for messages."""
    first = int(rows[0]) + 1
    return f"data row {first}" if rows.size == 1 else f"{rows.size} data rows from {first}"


def read_imus(spec: RecordingSpec) -> tuple[ImuData, ImuData]:
    """The two sensors of the recording, each as read from its file (not yet aligned)."""
    if not spec.inputs or len(spec.inputs) > 2:
        raise ValueError(f"give one or two input files, got {len(spec.inputs)}")
    fmt = _format_of(spec)
    if fmt == "diodem":
        return _diodem_imus(spec)
    if opensense.is_pair(spec.inputs):
        return opensense.read_pair(spec.inputs, spec.segments, spec.units)
    if spec.segments is not None:
        raise ValueError("--segments is for DIODEM files and OpenSense .sto pairs")
    if len(spec.inputs) == 2:
        a, b = spec.inputs
        return read_imu_csv(a, spec.units), read_imu_csv(b, spec.units)
    table = read_table(spec.inputs[0])
    if not has_sensor_prefixes(table):
        raise ValueError(
            f"{table.path}: one file needs columns of both sensors prefixed imu1_ and imu2_ "
            "(e.g. imu1_gyr_x, imu2_acc_z); otherwise give two files, one per sensor"
            + (
                " (an OpenSense table of one quantity: give its angular-velocity and its "
                "linear-acceleration .sto files, and --segments IMU1,IMU2)"
                if table.format == "opensim-sto"
                else ""
            )
        )
    return imu_from_table(table, spec.units, 1), imu_from_table(table, spec.units, 2)


def report_data(imu: ImuData) -> None:
    """Warn about rows with NaN values of one sensor, naming its lines (before alignment);
    rows made NaN as untrusted were reported when read."""
    groups = {imu.columns_of(q): getattr(imu, q) for q in ("gyr", "acc")}
    if imu.untrusted is not None:
        groups = {k: np.where(imu.untrusted[:, None], 0.0, v) for k, v in groups.items()}
    checks.report_nan_rows(groups, imu.source, imu.where)


def load(spec: RecordingSpec) -> Aligned:
    """Read, check and align the recording named by ``spec``.

    Raises
    ------
    ValueError
        One line naming the file, column or option and the problem.
    """
    imu1, imu2 = read_imus(spec)
    report_data(imu1)
    report_data(imu2)
    aligned = align(imu1, imu2, spec.rate, spec.use_time, spec.units.check)
    if not spec.units.check:
        return replace(aligned, check_units=False)
    aligned = _frozen_runs(aligned)
    for imu, gyr, acc in (  # the gyroscope against the accelerometer, now the rate is known
        (imu1, aligned.gyr1, aligned.acc1),
        (imu2, aligned.gyr2, aligned.acc2),
    ):
        check_gyro_scale(
            gyr,
            acc,
            aligned.rate,
            f"{imu.source}: gyroscope columns {imu.columns_of('gyr')}",
            unit=imu.gyr_unit,
            strict=True,
            flags=True,
            header=imu.gyr_unit_from_header,
        )
    return aligned


def _frozen_runs(aligned: Aligned) -> Aligned:
    """Step 6 of the plausibility rule on the aligned sensors, named by their files: the
    repeats of long runs of identical rows become NaN (dropouts), with a warning."""
    out = {}
    for i, source in ((1, aligned.source1), (2, aligned.source2)):
        gyr, acc = getattr(aligned, f"gyr{i}"), getattr(aligned, f"acc{i}")
        spans = frozen_runs(gyr, acc, aligned.rate)
        if spans:
            checks.warn(frozen_message(source, spans, aligned.rate, aligned.t))
            out[f"gyr{i}"], out[f"acc{i}"] = as_dropouts(gyr, acc, frozen_rows(spans, len(gyr)))
    return replace(aligned, **out) if out else aligned


def read_truth(path: str | Path, spec: RecordingSpec, aligned: Aligned) -> TruthFile:
    """The truth file of a recording, on its own samples: a CSV of ``q_w..q_z`` or DIODEM OMC."""
    path = Path(path)
    if spec.segments is not None and is_diodem_omc(path):
        return read_truth_diodem_file(path, spec.segments)
    return read_truth_csv_file(path, aligned)


def load_synced_truth(
    path: str | Path, spec: RecordingSpec, aligned: Aligned, sync: str | float = "auto"
) -> SyncedTruth:
    """True ``q_S1_S2`` on ``aligned.t`` after the truth's time offset (``"auto"``, ``"off"``, s).

    Raises
    ------
    ValueError
        For a bad file, or an offset that ``"auto"`` cannot identify or that exceeds 0.5 s.
    """
    return read_truth(path, spec, aligned).synced(aligned, sync)


def load_truth(path: str | Path, spec: RecordingSpec, aligned: Aligned) -> FloatArray:
    """True ``q_S1_S2`` ``(N, 4)`` on ``aligned.t``, as given (no time offset)."""
    return load_synced_truth(path, spec, aligned, "off").quat_rel


def is_diodem_omc(path: Path) -> bool:
    """Whether ``path`` looks like a DIODEM OMC file (``# sampling frequency``, ``seg<k>_quat``)."""
    head = _diodem_head(path)
    return head is not None and "_quat_w" in head[2]


def load_middle_truth(
    middle: str, truth: str | Path, spec: RecordingSpec, aligned: Aligned, offset_s: float
) -> FloatArray:
    """True ``q_S1_mid`` ``(N, 4)`` of a two-axis joint's middle segment on ``aligned.t``.

    ``middle``: a CSV file of ``q_w..q_z`` read as a truth of ``q_S1_S2`` is
    (:func:`read_truth_csv_file`), with any ``truth``; else, with a DIODEM OMC ``truth`` (and
    ``spec.segments``), the middle segment's name (``inverse(q_S1) ⊗ q_mid`` of the same
    file). Either is placed at ``offset_s`` (s, the time offset found for ``truth``: both come
    from the same clock).

    Raises
    ------
    ValueError
        For a bad file, or a segment the OMC file does not have (naming those it has).
    """
    path, mpath = Path(truth), Path(middle)
    if spec.segments is not None and is_diodem_omc(path) and not mpath.is_file():
        if middle in spec.segments:
            raise ValueError(
                f"--truth-middle: {middle!r} is one of the sensors' segments "
                f"({','.join(spec.segments)}), not the middle segment"
            )
        try:
            mid = read_truth_diodem_file(path, (spec.segments[0], middle))
        except ValueError as exc:
            raise ValueError(f"--truth-middle: {exc}") from None
        return mid.synced(aligned, offset_s).quat_rel
    if not mpath.is_file():
        raise ValueError(
            f"--truth-middle: {middle}: no such file (a segment name needs a DIODEM omc.csv "
            "--truth with --segments)"
        )
    try:
        return read_truth_csv_file(mpath, aligned).synced(aligned, offset_s).quat_rel
    except ValueError as exc:  # its words are those of --truth's q_S1_S2
        text = str(exc).replace("sensor 2 relative to sensor 1", "the middle segment in S1")
        raise ValueError(f"--truth-middle: {text}") from None
