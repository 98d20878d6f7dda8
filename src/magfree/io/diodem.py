"""Reader of the DIODEM CSV format (IMU and optical-motion-capture files).

Layout (``../shared/data/README.md``): line 1 ``# sampling frequency: <Hz>``, line 2 a comment on
units, line 3 a header with columns ``seg{k}_{acc,gyr,mag}_{x,y,z}`` (IMU files, m/s², rad/s, a.u.)
or ``seg{k}_quat_{w,x,y,z}`` and marker positions (OMC file; ``q_Lab_Seg``, NaN rows while markers
are occluded). Sample 0 of the IMU and OMC files is the same instant, but the optical clock runs
late (28.6 ms in trial1, other recordings differ): :func:`truth_offset` estimates it per
recording. The arm's hinge pairs and their axes: :data:`HINGE_PAIRS`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..evaluation.sync import TruthOffset, estimate_truth_offset

FloatArray = NDArray[np.float64]

HINGE_PAIRS: tuple[tuple[str, str, tuple[float, float, float]], ...] = (
    ("seg2", "seg3", (1.0, 0.0, 0.0)),
    ("seg3", "seg4", (0.0, 1.0, 0.0)),
    ("seg4", "seg5", (0.0, 0.0, 1.0)),
)
"""The DIODEM arm's hinge joints: ``(segment 1, segment 2, axis)``, the axis the same vector in
both sensor frames (the IMU axes are aligned with the segment frames)."""

_RATE_RE = re.compile(r"#\s*sampling frequency\s*:\s*([0-9.eE+-]+)")


@dataclass(frozen=True)
class DiodemFile:
    """Contents of one DIODEM CSV file.

    Attributes
    ----------
    path : Path
        The file read.
    rate : float
        Sampling rate, Hz, from the first line.
    columns : dict of str to (N,) arrays
        Every column by its header name.
    """

    path: Path
    rate: float
    columns: dict[str, FloatArray] = field(repr=False)

    @property
    def n(self) -> int:
        """Number of samples."""
        return len(next(iter(self.columns.values())))

    def segments(self) -> list[str]:
        """Segment names (``seg1``, ``seg2``, ...) present in the file, in order."""
        names = {c.split("_", 1)[0] for c in self.columns if c.startswith("seg")}
        return sorted(names, key=lambda s: int(s[3:]) if s[3:].isdigit() else 0)

    def vector(self, segment: str, kind: str) -> FloatArray:
        """``(N, 3)`` array of ``{segment}_{kind}_{x,y,z}``; ``kind``: ``acc``, ``gyr``, ``mag``."""
        return self._stack(segment, kind, "xyz")

    def quat(self, segment: str) -> FloatArray:
        """``(N, 4)`` orientation ``q_Lab_Seg`` of ``segment`` (OMC file), NaN where occluded."""
        return self._stack(segment, "quat", "wxyz")

    def has(self, segment: str, kind: str) -> bool:
        """Whether the file has the columns of ``segment`` and ``kind``."""
        return f"{segment}_{kind}_x" in self.columns

    def _stack(self, segment: str, kind: str, comps: str) -> FloatArray:
        names = [f"{segment}_{kind}_{c}" for c in comps]
        missing = [n for n in names if n not in self.columns]
        if missing:
            raise ValueError(f"{self.path}: no column {missing[0]!r} (segments: {self.segments()})")
        return np.stack([self.columns[n] for n in names], axis=1)


def read_diodem(path: str | Path) -> DiodemFile:
    """Read a DIODEM IMU or OMC CSV file.

    Raises
    ------
    ValueError
        When the file does not have the DIODEM layout; the message names the file and the line.
    """
    path = Path(path)
    try:
        with path.open("r", encoding="utf-8") as fh:
            first = fh.readline()
            fh.readline()
            header = fh.readline()
    except OSError as exc:
        raise ValueError(f"{path}: cannot read ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a text CSV file") from None
    m = _RATE_RE.match(first.strip())
    if not m:
        raise ValueError(f"{path}: line 1 is not '# sampling frequency: <Hz>' (not a DIODEM file)")
    rate = float(m.group(1))
    if not np.isfinite(rate) or rate <= 0:
        raise ValueError(f"{path}: sampling frequency {rate} Hz in line 1 is not positive")
    names = [h.strip() for h in header.strip().split(",")]
    if not names or not any(n.startswith("seg") for n in names):
        raise ValueError(f"{path}: line 3 is not a header with seg<k>_... columns")
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=3, ndmin=2, dtype=np.float64)
    except ValueError:
        # empty fields (occluded markers) are missing values: read them as NaN
        data = np.genfromtxt(path, delimiter=",", skip_header=3, dtype=np.float64, ndmin=2)
        if data.size == 0 or data.shape[1] != len(names):
            raise ValueError(
                f"{path}: malformed data rows (expected {len(names)} values)"
            ) from None
    if data.shape[1] != len(names):
        raise ValueError(f"{path}: {data.shape[1]} values per row but {len(names)} header names")
    return DiodemFile(path=path, rate=rate, columns={n: data[:, i] for i, n in enumerate(names)})


def truth_offset(imu: DiodemFile, omc: DiodemFile) -> TruthOffset:
    """The OMC truth's time offset against the IMU file, from every segment both files hold.

    Each segment's gyroscope is compared with its OMC orientation
    (:func:`magfree.evaluation.sync.estimate_truth_offset`); ``offset_s``: read the truth for IMU
    time ``t`` at ``t + offset_s``. The soft-tissue IMUs share the rigid ones' clock, and their
    own soft mounting delays their motion, so estimate from the rigid file.
    """
    segs = [s for s in imu.segments() if imu.has(s, "gyr") and omc.has(s, "quat")]
    if not segs:
        raise ValueError(
            f"{imu.path}, {omc.path}: no segment with both gyroscope and OMC quaternion"
        )
    return estimate_truth_offset(
        [imu.vector(s, "gyr") for s in segs],
        [omc.quat(s) for s in segs],
        imu.rate,
        t_truth=np.arange(omc.n) / omc.rate,
    )
