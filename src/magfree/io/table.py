"""Numeric CSV tables with a header row: reading (fast, NaN-preserving) and writing.

Reading: a preamble before the header — comment lines (``#``, ``//``, ``%``), ``key: value``
lines, a ``sep=`` line, an OpenSim header up to ``endheader`` — and blank lines are skipped and
reported (:mod:`magfree.io.exports`, which also knows the Xsens MT Manager, Movella DOT and
OpenSim ``.sto`` layouts); an unnamed first column (a pandas index) is dropped and reported. The
first other line is the header, the delimiter is the one of ``,``, ``;``, tab found in the header
(whitespace otherwise).
Data are parsed by numpy's C reader, or by pyarrow's when the optional ``pyarrow`` is installed
(several times faster; same values). Missing values — empty fields, ``nan``, ``NA``, ``N/A``,
``null``, ``none``, ``-`` — are read as NaN, never dropped, so that every row of the file stays a
row of the table. With ``;`` as delimiter, decimal commas are read as decimal points. Anything
else that is not a number ends in a ``ValueError`` naming the file, line and column.

Writing: :func:`write_table` with a fixed number of decimals per column
(:mod:`magfree.io.csvformat`).
"""

from __future__ import annotations

import io
import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..inputs.quality import MagfreeWarning
from . import exports
from .csvformat import format_rows

FloatArray = NDArray[np.float64]

_DELIMITERS = (",", ";", "\t")
_RATE_COMMENT = re.compile(
    r"#\s*(?:sampling\s*(?:frequency|rate)|sample\s*rate|rate)\s*[:=]\s*([0-9.eE+-]+)\s*(?:hz)?\s*$",
    re.IGNORECASE,
)
_MISSING_WORDS = ("na", "n/a", "null", "none", "-", "nan")


@dataclass(frozen=True)
class Table:
    """A numeric table read from a CSV file.

    Attributes
    ----------
    path : Path
        The file.
    names : list of str
        Header names as written (stripped of surrounding spaces and quotes).
    data : (N, C) array
        The values, float64; NaN where the file had a missing value.
    first_line : int
        Line number (1-based) of data row 0 in the file.
    comments : list of str
        The ``#`` comment lines before the header.
    body_offset : int
        Byte offset of the first data line in the file.
    rate : float or None
        A rate stated in the preamble (``// Update Rate: 100Hz``, ``DataRate=100``), Hz.
    format : str or None
        The vendor layout recognised (:mod:`magfree.io.exports`), None for a plain table.
    notes : list of str
        What was skipped or converted while reading (also issued as a warning).
    """

    path: Path
    names: list[str]
    data: FloatArray = field(repr=False)
    first_line: int
    comments: list[str] = field(default_factory=list, repr=False)
    body_offset: int = 0
    rate: float | None = None
    format: str | None = None
    notes: list[str] = field(default_factory=list, repr=False)

    @cached_property
    def lines_exact(self) -> bool:
        """Whether data row ``i`` is line ``first_line + i`` (no blank or comment lines among the
        data): messages then name lines, else data rows. Counted when first needed."""
        try:
            raw = self.path.read_bytes()
        except OSError:
            return False
        return _count_lines(raw, self.body_offset) == self.n

    @property
    def n(self) -> int:
        """Number of data rows."""
        return int(self.data.shape[0])

    def column(self, name: str) -> FloatArray:
        """The ``(N,)`` column of header name ``name`` (as written)."""
        return self.data[:, self.names.index(name)]

    def rate_comment(self) -> float | None:
        """The rate of a ``# sampling frequency: <Hz>`` (or ``# rate = <Hz>``) comment, or of a
        vendor's preamble (``// Update Rate: 100.0Hz``, ``DataRate=100``), if any."""
        if self.rate is not None:
            return self.rate
        for c in self.comments:
            m = _RATE_COMMENT.match(c.strip())
            if m:
                try:
                    return float(m.group(1))
                except ValueError:
                    return None
        return None

    def where(self, rows: NDArray[np.intp]) -> str:
        """Human description of data rows ``rows`` (sorted): ``"line 12"``, ``"lines 12–40"``."""
        rows = np.asarray(rows)
        if rows.size == 0:
            return "no rows"
        lo, hi = int(rows[0]), int(rows[-1])
        if self.lines_exact:
            lo, hi = lo + self.first_line, hi + self.first_line
            kind = "line"
        else:
            lo, hi = lo + 1, hi + 1
            kind = "data row"
        if lo == hi:
            return f"{kind} {lo}"
        contiguous = rows.size == hi - lo + 1
        return f"{kind}s {lo}–{hi}" + ("" if contiguous else f" ({rows.size} in all)")


_HEAD_BYTES = 1 << 18  # the header is looked for in the first 256 KiB


def _read_bytes(path: Path, limit: int | None = None) -> bytes:
    """The file's bytes (the first ``limit`` only, if given), checked to be text."""
    if not path.exists():
        raise ValueError(f"{path}: no such file")
    if path.is_dir():
        raise ValueError(f"{path}: is a folder, not a file")
    try:
        with path.open("rb") as fh:
            raw = fh.read() if limit is None else fh.read(limit)
    except OSError as exc:
        raise ValueError(f"{path}: cannot read ({exc.strerror})") from None
    if b"\0" in raw[:65536]:
        raise ValueError(f"{path}: not a text CSV file (binary data)")
    return raw


def _count_lines(raw: bytes, start: int) -> int:
    """Lines from byte ``start`` to the last non-blank character."""
    end = len(raw)
    while end > start and raw[end - 1] in b" \t\r\n":  # only the trailing blanks
        end -= 1
    return raw.count(b"\n", start, end) + 1 if end > start else 0


def _decode(raw: bytes) -> str:
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


def _read_with_pyarrow(
    path: Path, n_cols: int, delimiter: str | None, skip: int
) -> FloatArray | None:
    """The data by pyarrow's CSV reader (several times faster) if it is installed, or None.

    Only for plain files: any problem (comments among the data, decimal commas, a field that is
    not a number, another number of fields) returns None and the numpy reader takes over, with
    the same result and messages as without pyarrow.
    """
    if delimiter is None:
        return None
    try:
        import pyarrow as pa
        import pyarrow.csv as pacsv
    except ImportError:
        return None
    names = [f"c{i}" for i in range(n_cols)]
    try:
        table = pacsv.read_csv(
            path,
            read_options=pacsv.ReadOptions(skip_rows=skip, column_names=names),
            parse_options=pacsv.ParseOptions(delimiter=delimiter, ignore_empty_lines=True),
            convert_options=pacsv.ConvertOptions(
                column_types=dict.fromkeys(names, pa.float64()),
                null_values=["", *_MISSING_WORDS, *(w.upper() for w in _MISSING_WORDS), "NaN"],
                strings_can_be_null=False,
            ),
        )
    except (pa.ArrowException, OSError, ValueError):
        return None
    if table.num_rows == 0:
        return None
    return np.column_stack(
        [c.to_numpy(zero_copy_only=False).astype(np.float64, copy=False) for c in table.columns]
    )


def _loadtxt(source, **kwargs) -> FloatArray:
    """``numpy.loadtxt`` without its warning for no data (an error here, reported as such)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="loadtxt: input contained no data")
        return np.loadtxt(source, **kwargs)


def _has_header(raw: bytes) -> bool:
    """Whether ``raw`` holds a complete line that is neither blank nor a comment."""
    for line in raw.split(b"\n")[:-1]:
        s = line.strip()
        if s and not s.startswith(b"#"):
            return True
    return False


def _split(line: str, delimiter: str | None) -> list[str]:
    return [f.strip().strip("\"'").strip() for f in line.split(delimiter)]


def _delimiter_of(header: str) -> str | None:
    counts = {d: header.count(d) for d in _DELIMITERS}
    best = max(counts, key=lambda d: counts[d])
    if counts[best]:
        return best
    return None if len(header.split()) > 1 else ","


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _normalise_missing(body: str, delimiter: str | None) -> str:
    """Missing values → ``nan``; decimal commas → points when ``;`` separates the fields."""
    if delimiter is None:
        return body
    if delimiter == ";" and "," in body:
        body = body.replace(",", ".")
    d = re.escape(delimiter)
    words = "|".join(re.escape(w) for w in _MISSING_WORDS)
    field = rf"[ \t]*(?:{words})?[ \t]*"
    body = re.sub(rf"(?<={d}){field}(?={d}|\r?$)", "nan", body, flags=re.MULTILINE | re.IGNORECASE)
    return re.sub(rf"^{field}(?={d})", "nan", body, flags=re.MULTILINE | re.IGNORECASE)


def _diagnose(path: Path, lines: list[str], first_line: int, names: list[str], delim) -> str:
    """The first problem in the data lines, as ``"<file>: line k: ..."`` (error path only)."""
    n_cols = len(names)
    for i, line in enumerate(lines):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        fields = _split(line, delim)
        if len(fields) == n_cols + 1 and fields[-1] == "":
            fields = fields[:-1]
        if len(fields) != n_cols:
            return (
                f"{path}: line {first_line + i} has {len(fields)} values, the header has "
                f"{n_cols} columns"
            )
        for name, value in zip(names, fields, strict=True):
            if value.lower() in _MISSING_WORDS or value == "":
                continue
            if not _is_number(value.replace(",", ".") if delim == ";" else value):
                shown = value if len(value) <= 20 else value[:17] + "..."
                return (
                    f"{path}: line {first_line + i}: {shown!r} in column {name!r} is not a number"
                )
    return f"{path}: the data rows could not be read as numbers"


def read_table(path: str | Path) -> Table:
    """Read a numeric CSV file with a header row.

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    Table

    Raises
    ------
    ValueError
        One line naming the file (and line, column) for a missing, empty, binary or malformed
        file.
    """
    path = Path(path)
    raw = _read_bytes(path, _HEAD_BYTES)
    if len(raw) == _HEAD_BYTES:  # a long file: the whole of it only if the header is not here
        size = path.stat().st_size
        if raw.find(b"\n") < 0 or not _has_header(raw):
            raw = _read_bytes(path)
    else:
        size = len(raw)
    head_lines = raw.split(b"\n", _PREAMBLE_LINES)[:_PREAMBLE_LINES]
    decoded = [_decode(b).strip() for b in head_lines]
    index, pre = exports.find_header(decoded, path.suffix.lower() == ".sto")
    comments = pre.comments
    if index >= len(decoded):
        if pre.skipped:
            raise ValueError(f"{path}: no header row (only comments, preamble or blank lines)")
        raise ValueError(f"{path}: the file is empty")
    header = decoded[index]
    line_no = index + 1
    pos = sum(len(b) + 1 for b in head_lines[: index + 1])
    body_start = min(pos, len(raw))
    delimiter = pre.delimiter or _delimiter_of(header)
    names = _split(header, delimiter)
    if len(names) > 1 and names[-1] == "":
        names = names[:-1]  # a trailing delimiter after the last name
    if all(_is_number(n) for n in names if n):
        raise ValueError(
            f"{path}: line {line_no} holds numbers, not column names: the file needs a header "
            "row (e.g. t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z)"
        )
    index_column = len(names) > 1 and _is_index_name(names[0])
    if any(n == "" for n in names[index_column:]):
        k = names.index("", int(index_column)) + 1
        raise ValueError(
            f"{path}: line {line_no}: the header has an empty column name (column {k}; header: "
            f"{', '.join(repr(n) for n in names[:8])}{', ...' if len(names) > 8 else ''})"
        )
    if size == len(raw) and _count_lines(raw, body_start) == 0:
        raise ValueError(f"{path}: no data rows after the header (line {line_no})")
    notes = []
    if pre.vendor is not None or (pre.skipped and not _own_comments(pre)):
        notes.append(exports.describe_skipped(pre))
    if index_column:
        notes.append(f"skipped the first column {names[0]!r} (an unnamed index, e.g. pandas')")
    data = None
    if pre.vendor == "opensim-sto" and delimiter == "\t":
        data, names = _read_sto(path, raw, size, body_start, names, notes)
    # numpy's reader, on the file and (missing values normalised) on its decoded text
    numbers = {
        "delimiter": delimiter,
        "ndmin": 2,
        "dtype": np.float64,
        "comments": "#",
        "quotechar": '"',
        "usecols": range(len(names)),
    }
    if data is None:
        data = _read_with_pyarrow(path, len(names), delimiter, line_no)
    try:
        data = (
            data
            if data is not None
            else _loadtxt(path, skiprows=line_no, encoding="utf-8-sig", **numbers)
        )
    except (ValueError, UnicodeDecodeError):
        data = None
    if data is not None and data.shape[1] != len(names):
        data = None
    if data is None:
        if len(raw) < size:
            raw = _read_bytes(path)
        body = _decode(raw[body_start:])
        try:
            data = _loadtxt(io.StringIO(_normalise_missing(body, delimiter)), **numbers)
        except ValueError:
            raise ValueError(
                _diagnose(path, body.splitlines(), line_no + 1, names, delimiter)
            ) from None
        if data.shape[1] != len(names):
            raise ValueError(_diagnose(path, body.splitlines(), line_no + 1, names, delimiter))
    if data.shape[0] == 0:
        raise ValueError(f"{path}: no data rows after the header (line {line_no})")
    if index_column:
        names, data = names[1:], data[:, 1:]
    vendor = exports.recognise(pre, names, data)
    if vendor in ("xsens-mt", "movella-dot"):
        names, data, done = exports.convert(vendor, names, data)
        notes += done
    notes = [n for n in notes if n]
    if notes:
        what = f"read as {exports.NAMES[vendor]}: " if vendor else ""
        warnings.warn(f"{path}: {what}{'; '.join(notes)}", MagfreeWarning, stacklevel=2)
    return Table(
        path=path,
        names=names,
        data=np.ascontiguousarray(data),
        first_line=line_no + 1,
        comments=comments,
        body_offset=body_start,
        rate=pre.rate,
        format=vendor,
        notes=notes,
    )


_PREAMBLE_LINES = 400  # the header is looked for in the first lines


def _is_index_name(name: str) -> bool:
    """An unnamed first column: empty, or pandas' ``Unnamed: 0``."""
    return name == "" or re.fullmatch(r"unnamed:\s*0", name.strip().lower()) is not None


def _own_comments(pre: exports.Preamble) -> bool:
    """Whether the preamble is only ``#`` comment lines: the plain CSV convention (magfree's own
    metadata, a rate comment), read silently; other preambles are reported."""
    return len(pre.comments) == len(pre.skipped)


def _read_sto(path, raw, size, body_start, names, notes):
    """An OpenSim table with vector cells (``x,y,z``): expanded names and the data, or None."""
    if len(raw) < size:
        raw = _read_bytes(path)
    body = _decode(raw[body_start:])
    first_row = next((line.strip() for line in body.splitlines() if line.strip()), "")
    expanded = exports.sto_names(names, first_row)
    if expanded is None:
        return None, names
    notes.append(f"vector cells split into columns {', '.join(expanded[:7])}, ...")
    try:
        data = _loadtxt(
            io.StringIO(body.replace("\t", ",")), delimiter=",", ndmin=2, dtype=np.float64
        )
    except ValueError:
        raise ValueError(
            f"{path}: the rows do not all have the layout of the first ({len(expanded)} values)"
        ) from None
    return data, expanded


def write_table(
    path: str | Path,
    names: Sequence[str],
    data: FloatArray,
    decimals: Sequence[int],
    comments: Sequence[str] = (),
) -> Path:
    """Write a CSV file: optional ``# `` comment lines, a header, rows with fixed decimals.

    Parameters
    ----------
    path : str or Path
        The file to write (replaced if it exists).
    names : sequence of C str
        Header names.
    data : (N, C) array
        Values; NaN is written ``nan``.
    decimals : sequence of C int
        Digits after the decimal point per column.
    comments : sequence of str
        Lines written before the header, each prefixed ``# ``.

    Returns
    -------
    Path
    """
    path = Path(path)
    data = np.asarray(data, dtype=np.float64)
    if data.ndim != 2 or data.shape[1] != len(names):
        raise ValueError(f"write_table: {len(names)} names for data of shape {data.shape}")
    head = "".join(f"# {c}\n" for c in comments) + ",".join(names) + "\n"
    try:
        with path.open("wb") as fh:
            fh.write(head.encode("utf-8"))
            fh.write(format_rows(data, decimals))
    except OSError as exc:
        raise ValueError(f"{path}: cannot write ({exc.strerror})") from None
    return path
