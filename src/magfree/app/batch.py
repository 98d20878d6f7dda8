"""``magfree batch``: many recordings in parallel, one output each, a summary table.

Recordings are found from folders, files and glob patterns:

- a folder holding ``imu1.csv`` and ``imu2.csv`` is one recording (``truth.csv`` beside them is its
  truth; with ``--dof 2`` ``truth_middle.csv`` its middle segment's, ``q_S1_mid``), named after
  the folder;
- any other ``.csv`` file is a one-file recording (``imu1_``/``imu2_`` columns, or DIODEM with
  ``--segments``), named after the file; ``<stem>_truth.csv`` beside it is its truth
  (``<stem>_truth_middle.csv`` its middle segment's);
- a DIODEM folder (IMU files beside an ``omc.csv``): each IMU file is a recording and
  ``omc.csv``, the optical truth, is the truth of all of them;
- other folders are searched one level deep; ``truth.csv``, ``*_truth.csv``,
  ``truth_middle.csv``, ``*_truth_middle.csv``, ``summary.csv`` and DIODEM OMC files are never
  recordings.

Each recording gets ``OUT_DIR/<name>.csv`` (and ``<name>.png`` with ``--report``) and
``<name>.json`` with its summary figures and the output's metadata (the axes used — given, or
estimated with their certainty —, the zero, the options). With ``--segments`` the name carries
the pair (``imu_rigid_seg3-seg4``), so runs of several pairs into one folder keep apart. A
recording is skipped when its output is newer than its inputs and was made with the same axes,
mode, segments and zero, unless ``force``. The output folder is created only once recordings
were found. The summary table (its columns, rows, text and CSV) is
:mod:`magfree.app.batch_summary`; its names are re-exported here.
"""

from __future__ import annotations

import glob
import json
import os
import sys
import time
import warnings
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, replace
from pathlib import Path

from ..io.recording import RecordingSpec, is_diodem_omc
from ..io.results import settings_changed
from ..settings import Settings
from .batch_summary import (  # re-exported: the summary table
    HINGE_COLUMNS,
    SUMMARY_COLUMNS,
    TWO_AXIS_COLUMNS,
    format_summary,
    summary_columns,
    summary_comments,
    summary_csv,
    summary_row,
)
from .runner import Job, run, title_of

__all__ = [
    "HINGE_COLUMNS",
    "SUMMARY_COLUMNS",
    "TWO_AXIS_COLUMNS",
    "BatchOptions",
    "Found",
    "Progress",
    "find_recordings",
    "format_summary",
    "run_batch",
    "summary_columns",
    "summary_csv",
    "work",
]

_NOT_RECORDINGS = ("truth.csv", "truth_middle.csv", "summary.csv")


@dataclass(frozen=True)
class BatchOptions:
    """How to run a batch.

    Attributes
    ----------
    out_dir : Path
        Folder for the outputs (created if needed).
    report : bool
        Also write a PNG report per recording.
    force : bool
        Redo recordings that are already done.
    jobs : int
        Worker processes (1: run in this process).
    causal : bool
        Causal (online) tracking.
    progress : bool
        Show a progress bar on standard error.
    zero_at : float, optional
        Count each joint angle from the pose at this time, s (``--zero-at``).
    zero_quat : (4,) tuple of float, optional
        Count each joint angle from this pose ``q_S1_S2`` (``--zero-quat``).
    sync : "auto", "off" or float
        The time offset of each recording's truth (``--sync``), as ``evaluate`` and ``track``:
        estimated per recording (default; a recording whose offset the motion does not
        identify fails with the reason), none, or this one (s).
    settings : Settings, optional
        The estimator settings of every recording (``--settings FILE``); defaults when None.
    dof : int
        1: hinges; 2: two-axis joints (``--dof 2``, axes given).
    """

    out_dir: Path = Path("magfree_out")
    report: bool = False
    force: bool = False
    jobs: int = os.cpu_count() or 1
    causal: bool = False
    progress: bool = True
    zero_at: float | None = None
    zero_quat: tuple[float, float, float, float] | None = None
    sync: str | float = "auto"
    settings: Settings | None = None
    dof: int = 1


@dataclass(frozen=True)
class Found:
    """One recording found: its name, input files and truth file (if any), and the truth of a
    two-axis joint's middle segment (``truth_middle.csv``, if any, with a CSV truth)."""

    name: str
    inputs: tuple[Path, ...]
    truth: Path | None
    truth_middle: Path | None = None


def _is_candidate(path: Path) -> bool:
    name = path.name.lower()
    return (
        path.suffix.lower() == ".csv"
        and name not in _NOT_RECORDINGS
        and not name.endswith(("_truth.csv", "_truth_middle.csv"))
        and not is_diodem_omc(path)
    )


def _pair_folder(folder: Path) -> Found | None:
    a, b = folder / "imu1.csv", folder / "imu2.csv"
    if a.is_file() and b.is_file():
        truth, middle = folder / "truth.csv", folder / "truth_middle.csv"
        return Found(
            folder.resolve().name,
            (a, b),
            truth if truth.is_file() else None,
            middle if middle.is_file() else None,  # without a truth: warned about, not scored
        )
    return None


def _single(path: Path) -> Found:
    truth = path.with_name(f"{path.stem}_truth.csv")
    if not truth.is_file():  # a DIODEM folder: the optical truth of every IMU file beside it
        truth = path.with_name("omc.csv")
        if not (truth.is_file() and is_diodem_omc(truth)):
            truth = None
        return Found(path.stem, (path,), truth)
    middle = path.with_name(f"{path.stem}_truth_middle.csv")
    return Found(path.stem, (path,), truth, middle if middle.is_file() else None)


def _from_path(path: Path, exclude: Path | None) -> list[Found]:
    if exclude is not None and path.resolve().is_relative_to(exclude):
        return []
    if path.is_dir():
        pair = _pair_folder(path)
        if pair is not None:
            return [pair]
        out: list[Found] = []
        for child in sorted(path.iterdir()):
            if exclude is not None and child.resolve().is_relative_to(exclude):
                continue
            if child.is_dir():
                pair = _pair_folder(child)
                if pair is not None:
                    out.append(pair)
            elif _is_candidate(child):
                out.append(_single(child))
        return out
    if path.is_file():
        if path.name.lower() in ("imu1.csv", "imu2.csv"):
            pair = _pair_folder(path.parent)
            if pair is not None:
                return [pair]
        return [_single(path)] if _is_candidate(path) else []
    return []


def find_recordings(patterns: Iterable[str], exclude: Path | None = None) -> list[Found]:
    """The recordings named by folders, files and glob patterns (see the module docstring).

    Raises
    ------
    ValueError
        When a pattern matches nothing or no recording is found at all.
    """
    exclude = exclude.resolve() if exclude is not None else None
    found: list[Found] = []
    seen: set[tuple[Path, ...]] = set()
    for pattern in patterns:
        if any(c in pattern for c in "*?["):
            paths = [Path(p) for p in sorted(glob.glob(pattern, recursive=True))]
        else:
            paths = [Path(pattern)]
        if not paths or not any(p.exists() for p in paths):
            raise ValueError(f"{pattern}: no such file or folder")
        for p in paths:
            for rec in _from_path(p, exclude):
                key = tuple(x.resolve() for x in rec.inputs)
                if key not in seen:
                    seen.add(key)
                    found.append(rec)
    if not found:
        raise ValueError(
            "no recordings found (a folder with imu1.csv and imu2.csv, or CSV files with "
            "imu1_/imu2_ columns)"
        )
    return _unique_names(found)


def _unique_names(found: list[Found]) -> list[Found]:
    names: dict[str, int] = {}
    out = []
    for rec in found:
        name = rec.name
        if name in names:
            names[name] += 1
            name = f"{name}_{names[name]}"
        names.setdefault(name, 0)
        out.append(replace(rec, name=name))
    return out


def _settings_key(job: Job) -> dict:
    key = {
        "axis1": None if job.axis1 is None else list(job.axis1),
        "axis2": None if job.axis2 is None else list(job.axis2),
        "causal": job.causal,
        "segments": list(job.spec.segments) if job.spec.segments else None,
        "zero_at": job.zero_at,
        "zero_quat": None if job.zero_quat is None else list(job.zero_quat),
        "sync": job.sync if job.truth is not None else None,
    }
    if job.dof != 1:  # a two-axis joint's outputs are not a hinge's (none: earlier keys)
        key["dof"] = job.dof
    if job.truth_middle is not None:  # its middle segment scored (none: earlier keys)
        key["truth_middle"] = job.truth_middle
    changed = settings_changed(job.settings)
    if changed:  # estimator settings from --settings FILE (none: the key of earlier versions)
        key["estimator"] = changed
    return key


def _is_done(job: Job, summary_file: Path) -> bool:
    out = job.output
    if out is None or not out.is_file() or not summary_file.is_file():
        return False
    truths = filter(None, [job.truth, job.truth_middle and Path(job.truth_middle)])
    newest_input = max(p.stat().st_mtime for p in (*job.spec.inputs, *truths))
    if out.stat().st_mtime < newest_input:
        return False
    try:
        saved = json.loads(summary_file.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return saved.get("settings") == _settings_key(job) and saved.get("status") == "ok"


def work(name: str, job: Job, summary_file: Path) -> tuple[dict, list[str]]:
    """Run one recording (in a worker process); return its summary row and warnings."""
    from . import report

    caught: list[str] = []
    metadata = None
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("ignore")
        warnings.simplefilter("always", UserWarning)
        try:
            out = run(job)
            metadata = out.metadata
            offset = out.synced.offset_s if out.synced is not None else None
            fig = report.figures(out.result, out.aligned.t, out.truth, offset, out.truth_middle)
            row = summary_row(
                name,
                "ok",
                fig,
                offset,
                job.dof,
                out.result.axes_angle,
                out.result.axes_refinement,
            )
        except (ValueError, OSError) as exc:
            row = summary_row(name, "error: " + " ".join(str(exc).split()), dof=job.dof)
        except Exception as exc:  # a bug: report it in the table, keep the batch going
            row = summary_row(name, f"internal error: {type(exc).__name__}: {exc}", dof=job.dof)
        caught = [" ".join(str(w.message).split()) for w in record]
    saved = {
        "settings": _settings_key(job),
        "status": row["status"],
        "row": row,
        "inputs": [str(p) for p in job.spec.inputs],
        "truth": None if job.truth is None else str(job.truth),
        "metadata": metadata,
    }
    try:
        summary_file.write_text(json.dumps(saved, indent=1), encoding="utf-8")
    except OSError:
        pass
    return row, caught


class Progress:
    """A one-line progress bar on a terminal, one line per item otherwise."""

    def __init__(self, total: int, enabled: bool, stream=None) -> None:
        self.total = total
        self.done = 0
        self.enabled = enabled
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.perf_counter()

    def step(self, name: str, status: str) -> None:
        """Count one item as finished."""
        self.done += 1
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.t0
        if self.tty:
            width = 30
            filled = round(width * self.done / max(self.total, 1))
            bar = "#" * filled + "-" * (width - filled)
            eta = elapsed / self.done * (self.total - self.done)
            end = "\n" if self.done == self.total else ""
            self.stream.write(
                f"\r[{bar}] {self.done}/{self.total} recordings, {elapsed:.0f} s, "
                f"about {eta:.0f} s left {end}"
            )
        else:
            self.stream.write(f"magfree: [{self.done}/{self.total}] {name}: {status}\n")
        self.stream.flush()


def run_batch(
    patterns: list[str],
    make_spec: Callable[[list[Path]], RecordingSpec],
    axis1: tuple[float, float, float] | None,
    axis2: tuple[float, float, float] | None,
    options: BatchOptions,
) -> int:
    """Track every recording found; print the summary; return the exit code (1 if any failed).

    Raises
    ------
    ValueError
        When nothing is found or the output folder cannot be made.
    """
    if options.jobs < 1:
        raise ValueError(f"--jobs: must be at least 1, got {options.jobs}")
    out_dir = options.out_dir
    found = find_recordings(patterns, exclude=out_dir)  # before the folder: a typo makes none
    specs = [make_spec(list(rec.inputs)) for rec in found]
    found = _unique_names(
        [
            replace(rec, name=f"{rec.name}_{spec.segments[0]}-{spec.segments[1]}")
            if spec.segments
            else rec
            for rec, spec in zip(found, specs, strict=True)
        ]
    )
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"{out_dir}: cannot create the output folder ({exc.strerror})") from None
    todo: list[tuple[str, Job, Path]] = []
    rows: dict[str, dict] = {}
    for rec, spec in zip(found, specs, strict=True):
        job = Job(
            spec=spec,
            axis1=axis1,
            axis2=axis2,
            causal=options.causal,
            output=out_dir / f"{rec.name}.csv",
            report=out_dir / f"{rec.name}.png" if options.report else None,
            truth=rec.truth,
            truth_middle=(
                str(rec.truth_middle) if rec.truth_middle is not None and options.dof == 2 else None
            ),
            zero_at=options.zero_at,
            zero_quat=options.zero_quat,
            title=f"{rec.name}: {title_of(spec)}",
            sync=options.sync,
            settings=options.settings,
            dof=options.dof,
        )
        summary_file = out_dir / f"{rec.name}.json"
        if not options.force and _is_done(job, summary_file):
            saved = json.loads(summary_file.read_text(encoding="utf-8"))["row"]
            rows[rec.name] = {**saved, "status": "skipped (done)"}
            continue
        todo.append((rec.name, job, summary_file))
    progress = Progress(len(todo), options.progress and bool(todo))
    if todo:
        print(
            f"magfree: {len(todo)} recording(s) to track, {len(found) - len(todo)} already done",
            file=sys.stderr,
        )

    def finish(name: str, row: dict, caught: list[str]) -> None:
        rows[name] = row
        for message in caught:
            print(f"magfree: warning: [{name}] {message}", file=sys.stderr)
        progress.step(name, row["status"])

    if options.jobs == 1 or len(todo) <= 1:
        for name, job, summary_file in todo:
            finish(name, *work(name, job, summary_file))
    else:
        with ProcessPoolExecutor(max_workers=min(options.jobs, len(todo))) as pool:
            futures = {pool.submit(work, *item): item[0] for item in todo}
            for future in as_completed(futures):
                finish(futures[future], *future.result())
    ordered = [rows[rec.name] for rec in found]
    print(format_summary(ordered))
    summary_path = out_dir / "summary.csv"
    try:
        summary_path.write_text(
            summary_csv(ordered, summary_comments(axis1, axis2, options)), encoding="utf-8"
        )
    except OSError as exc:
        raise ValueError(f"{summary_path}: cannot write ({exc.strerror})") from None
    print(f"wrote {summary_path}")
    failed = [r for r in ordered if r["status"].startswith(("error", "internal"))]
    for r in failed:  # in full: the table cuts the status to 40 characters
        print(f"magfree: [{r['recording']}] {r['status']}", file=sys.stderr)
    if failed:
        print(f"magfree: error: {len(failed)} of {len(ordered)} recordings failed", file=sys.stderr)
        return 1
    return 0
