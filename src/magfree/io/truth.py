"""Ground truth of the relative orientation ``q_S1_S2``, placed on a recording's time base.

Two sources:

- a CSV file with columns ``q_w, q_x, q_y, q_z`` (aliases in :mod:`magfree.io.columns`), one row per
  row of sensor 1's file, or with its own time column ``t`` (s);
- a DIODEM OMC file and the two segments: ``q_truth = inverse(q_a) ⊗ q_b`` of the segment
  orientations, slerped from the OMC rate onto the IMU samples (sample 0 is the same instant).

Quaternions are interpolated by slerp; samples without truth (occlusions, outside the truth's time
span) are NaN. The truth's clock may be offset against the IMUs' (optical motion capture): the
offset is estimated, given or left off (:mod:`magfree.evaluation.sync`) and applied to the times at
which the
truth is read, before the slerp. A truth time column whose median interval gives less than 5 Hz
or more than 20 kHz (e.g. ms or µs read as s), or that has no time in common with the recording,
is refused, naming the unit it would fit in; a truth with no value on the recording's times is
refused, one that covers less than half of the recording is warned about.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..evaluation.sync import SyncedTruth, sync_truth
from . import columns
from .checks import warn
from .diodem import read_diodem
from .imu import TIME_UNITS
from .table import read_table
from .timebase import PLAUSIBLE_RATE, Aligned, time_unit_for

FloatArray = NDArray[np.float64]

NORM_TOLERANCE = 1e-3
TRUTH_MIN_RATE = 5.0  # Hz: a truth sampled more slowly cannot follow a joint (ms read as s)
MIN_COVERAGE = 0.5  # fraction of the recording's samples with truth below which a warning says so


def _overlap(t_truth: FloatArray, aligned: Aligned) -> bool:
    """Whether at least two truth samples fall within the recording's time span."""
    eps = 0.5 / aligned.rate
    inside = (t_truth >= aligned.t[0] - eps) & (t_truth <= aligned.t[-1] + eps)
    return int(inside.sum()) >= 2


def _check_time_overlap(t_truth: FloatArray, unit: str, name: str, path: Path, aligned) -> None:
    """Refuse a truth time column (s, read in ``unit``) whose median interval is implausible
    or that has no time in common with the recording, naming the unit that would fit."""
    dt = float(np.median(np.diff(t_truth)))
    if not TRUTH_MIN_RATE <= 1.0 / dt <= PLAUSIBLE_RATE[1]:
        fit = time_unit_for(dt, unit)
        hint = f": the times look like {fit}: write it in the header (e.g. '{name} [{fit}]')"
        raise ValueError(
            f"{path}: time column {name!r} read in {unit} has a median interval of {dt:.4g} s "
            f"({1.0 / dt:.6g} Hz), implausible for a truth{hint if fit else ''}"
        )
    if _overlap(t_truth, aligned):
        return
    raw = t_truth / TIME_UNITS[unit]
    fits = [u for u, f in TIME_UNITS.items() if u != unit and _overlap(raw * f, aligned)]
    hint = (
        f"; the times fit it in {fits[0]}: name the unit in the header (e.g. '{name} [{fits[0]}]')"
        if fits
        else ""
    )
    raise ValueError(
        f"{path}: time column {name!r} read in {unit} (t = {t_truth[0]:.6g}–{t_truth[-1]:.6g} s)"
        f" has no time in common with the recording (fewer than 2 samples within its t = "
        f"{aligned.t[0]:.6g}–"
        f"{aligned.t[-1]:.6g} s){hint}"
    )


def _checked(q: FloatArray, path: Path) -> FloatArray:
    """The truth on the recording's time base ``(N, 4)``: refused without any sample, warned
    about when it covers less than ``MIN_COVERAGE`` of the recording."""
    has = np.isfinite(q).all(axis=1)
    if not has.any():
        raise ValueError(f"{path}: the truth has no sample with a value on the recording's times")
    if has.mean() < MIN_COVERAGE:
        warn(
            f"{path}: truth on only {int(has.sum())} of {len(q)} samples "
            f"({100 * has.mean():.0f} %) of the recording; errors are over those samples only"
        )
    return q


def _unit_rows(q: FloatArray, path: Path, where) -> FloatArray:
    finite = np.isfinite(q).all(axis=1)
    small = np.where((np.abs(q) <= 2.0).all(axis=1, keepdims=True), q, 2.0)  # no overflow
    norms = np.linalg.norm(small, axis=1)
    off = np.flatnonzero(finite & (np.abs(norms - 1.0) > NORM_TOLERANCE))
    if off.size:
        row = q[off[0]]
        peak = float(np.abs(row).max())
        what = f"norm {float(np.linalg.norm(row)):.4g}" if peak <= 2.0 else f"a value {peak:.4g}"
        raise ValueError(
            f"{path}: the quaternion columns are not unit quaternions at {where(off[:1])} "
            f"({what}); {off.size} row(s) in all"
        )
    return q / np.where(finite, norms, 1.0)[:, None]


@dataclass(frozen=True)
class TruthFile:
    """A truth as read, on its own samples: times on the IMU clock (before any offset).

    Attributes
    ----------
    path : Path
    t : (M,) array
        Times of the truth samples, s, on the IMU time base before the time offset.
    quat_rel : (M, 4) array or None
        True ``q_S1_S2`` (a CSV truth).
    segments : tuple of 2 (M, 4) arrays or None
        True segment orientations ``q_R_S1``, ``q_R_S2`` (a DIODEM OMC file).
    """

    path: Path
    t: FloatArray
    quat_rel: FloatArray | None = None
    segments: tuple[FloatArray, FloatArray] | None = None

    def synced(self, aligned: Aligned, sync: str | float = "auto") -> SyncedTruth:
        """The truth on ``aligned.t`` after its time offset (``"auto"``, ``"off"`` or s).

        Raises
        ------
        ValueError
            When ``"auto"`` cannot identify the offset, or it is implausibly large (> 0.5 s),
            or when the truth has no value on ``aligned.t``.
        """
        try:
            out = sync_truth(
                aligned.t,
                aligned.rate,
                aligned.gyr1,
                aligned.gyr2,
                self.t,
                quat_rel=self.quat_rel,
                segments=self.segments,
                sync=sync,
            )
        except ValueError as exc:
            raise ValueError(f"{self.path}: {exc}") from None
        _checked(out.quat_rel, self.path)
        return out


def read_truth_csv(path: str | Path, aligned: Aligned) -> FloatArray:
    """True ``q_S1_S2`` ``(N, 4)`` from a CSV file, on ``aligned.t``; NaN without truth.

    No time offset (see :func:`read_truth_csv_file` and :meth:`TruthFile.synced`).
    """
    return read_truth_csv_file(path, aligned).synced(aligned, "off").quat_rel


def read_truth_csv_file(path: str | Path, aligned: Aligned) -> TruthFile:
    """The truth of a CSV file on its own samples (rows matched to sensor 1's without ``t``).

    Raises
    ------
    ValueError
        For a missing, malformed file or one without ``q_w..q_z`` columns.
    """
    table = read_table(path)
    idx: list[int | None] = [None] * 4
    t_col = None
    t_unit = "s"
    for i, name in enumerate(table.names):
        parsed = columns.parse_name(name)
        k = columns.quat_component(parsed.key)
        if k is not None:
            if idx[k] is not None:
                raise ValueError(
                    f"{table.path}: columns {table.names[idx[k]]!r} and {name!r} are both q_"
                    + "wxyz"[k]
                )
            idx[k] = i
            continue
        tu = columns.time_column(parsed.key)
        if tu is not None and t_col is None:
            t_col, t_unit = i, parsed.unit or tu
    if any(i is None for i in idx):
        missing = "wxyz"[idx.index(None)]
        raise ValueError(
            f"{table.path}: no truth column q_{missing} (needs q_w, q_x, q_y, q_z: the true "
            "orientation of sensor 2 relative to sensor 1)"
        )
    q = _unit_rows(table.data[:, idx], table.path, table.where)
    if t_col is not None:
        if t_unit not in TIME_UNITS:
            raise ValueError(f"{table.path}: unit {t_unit!r} is not a time unit")
        t_truth = table.data[:, t_col] * TIME_UNITS[t_unit]
        if not np.all(np.diff(t_truth) > 0):  # NaN fails too
            raise ValueError(f"{table.path}: time column {table.names[t_col]!r} is not increasing")
        _check_time_overlap(t_truth, t_unit, table.names[t_col], table.path, aligned)
    else:
        n = min(len(q), len(aligned.times1))
        if len(q) != len(aligned.times1):
            warn(
                f"{table.path}: {len(q)} truth rows but {len(aligned.times1)} rows in "
                f"{aligned.source1}; rows are matched from the first (truth is NaN where absent)"
            )
        q, t_truth = q[:n], aligned.times1[:n]
    if len(q) < 2:
        raise ValueError(f"{table.path}: needs at least 2 truth rows")
    return TruthFile(path=table.path, t=np.asarray(t_truth, dtype=np.float64), quat_rel=q)


def read_truth_diodem(path: str | Path, segments: tuple[str, str], aligned: Aligned) -> FloatArray:
    """True ``q_S1_S2 = inverse(q_a) ⊗ q_b`` ``(N, 4)`` from a DIODEM OMC file, on ``aligned.t``.

    ``aligned.t`` must count from the IMU file's sample 0 (DIODEM files have no time column).
    No time offset (see :func:`read_truth_diodem_file` and :meth:`TruthFile.synced`).
    """
    return read_truth_diodem_file(path, segments).synced(aligned, "off").quat_rel


def read_truth_diodem_file(path: str | Path, segments: tuple[str, str]) -> TruthFile:
    """The segment orientations of a DIODEM OMC file, at its rate from the IMU's sample 0."""
    omc = read_diodem(path)
    a, b = segments
    for s in (a, b):
        if not omc.has(s, "quat"):
            raise ValueError(f"{path}: no {s}_quat_w..z columns (segments: {omc.segments()})")
    return TruthFile(
        path=Path(path), t=np.arange(omc.n) / omc.rate, segments=(omc.quat(a), omc.quat(b))
    )
