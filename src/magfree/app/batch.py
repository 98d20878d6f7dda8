"""``magfree batch``: many recordings in parallel, one output each, a summary table.

Recordings are found from folders, files and glob patterns:

- a folder holding ``imu1.csv`` and ``imu2.csv`` is one recording (``truth.csv`` beside them is its
  truth), named after the folder;
- any other ``.csv`` file is a one-file recording (``imu1_``/``imu2_`` columns, or DIODEM with
  ``--segments``), named after the file; ``<stem>_truth.csv`` beside it is its truth;
- a DIODEM folder (IMU files beside an ``omc.csv``): each IMU file is a recording and
  ``omc.csv``, the optical truth, is the truth of all of them;
- other folders are searched one level deep; ``truth.csv``, ``*_truth.csv``, ``summary.csv``
  and DIODEM OMC files are never recordings.

Each recording gets ``OUT_DIR/<name>.csv`` (and ``<name>.png`` with ``--report``) and
``<name>.json`` with its summary figures and the output's metadata (the axes used — given, or
estimated with their certainty —, the zero, the options). With ``--segments`` the name carries
the pair (``imu_rigid_seg3-seg4``), so runs of several pairs into one folder keep apart. A
recording is skipped when its output is newer than its inputs and was made with the same axes,
mode, segments and zero, unless ``force``. The output folder is created only once recordings
were found.
"""

from __future__ import annotations

import glob
import json
import math
import os
import sys
import time
import warnings
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, replace
from pathlib import Path

from ..io.recording import RecordingSpec, is_diodem_omc
from ..io.results import mount_words, settings_changed
from ..settings import Settings
from .runner import Job, run, title_of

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
# a hinge with given axes: how far they were refined from the motion, or "kept"
HINGE_COLUMNS = ("axes_refined_deg",)
_NOT_RECORDINGS = ("truth.csv", "summary.csv")


def summary_columns(dof: int = 1) -> tuple[str, ...]:
    """The summary's columns: :data:`SUMMARY_COLUMNS`, for a hinge with
    :data:`HINGE_COLUMNS` after them, for ``dof=2`` with :data:`TWO_AXIS_COLUMNS` after the
    first angle's range."""
    if dof == 1:
        return SUMMARY_COLUMNS + HINGE_COLUMNS
    k = SUMMARY_COLUMNS.index("angle_max_deg") + 1
    return SUMMARY_COLUMNS[:k] + TWO_AXIS_COLUMNS + SUMMARY_COLUMNS[k:]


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
    """One recording found: its name, input files and truth file (if any)."""

    name: str
    inputs: tuple[Path, ...]
    truth: Path | None


def _is_candidate(path: Path) -> bool:
    name = path.name.lower()
    return (
        path.suffix.lower() == ".csv"
        and name not in _NOT_RECORDINGS
        and not name.endswith("_truth.csv")
        and not is_diodem_omc(path)
    )


def _pair_folder(folder: Path) -> Found | None:
    a, b = folder / "imu1.csv", folder / "imu2.csv"
    if a.is_file() and b.is_file():
        truth = folder / "truth.csv"
        return Found(folder.resolve().name, (a, b), truth if truth.is_file() else None)
    return None


def _single(path: Path) -> Found:
    truth = path.with_name(f"{path.stem}_truth.csv")
    if not truth.is_file():  # a DIODEM folder: the optical truth of every IMU file beside it
        truth = path.with_name("omc.csv")
        if not (truth.is_file() and is_diodem_omc(truth)):
            truth = None
    return Found(path.stem, (path,), truth)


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
    changed = settings_changed(job.settings)
    if changed:  # estimator settings from --settings FILE (none: the key of earlier versions)
        key["estimator"] = changed
    return key


def _is_done(job: Job, summary_file: Path) -> bool:
    out = job.output
    if out is None or not out.is_file() or not summary_file.is_file():
        return False
    newest_input = max(p.stat().st_mtime for p in (*job.spec.inputs, *filter(None, [job.truth])))
    if out.stat().st_mtime < newest_input:
        return False
    try:
        saved = json.loads(summary_file.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return saved.get("settings") == _settings_key(job) and saved.get("status") == "ok"


def _row(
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
    return "kept (agree)" if ref.agrees else "kept (not identified)"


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
            fig = report.figures(out.result, out.aligned.t, out.truth, offset)
            row = _row(
                name,
                "ok",
                fig,
                offset,
                job.dof,
                out.result.axes_angle,
                out.result.axes_refinement,
            )
        except (ValueError, OSError) as exc:
            row = _row(name, "error: " + " ".join(str(exc).split()), dof=job.dof)
        except Exception as exc:  # a bug: report it in the table, keep the batch going
            row = _row(name, f"internal error: {type(exc).__name__}: {exc}", dof=job.dof)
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


def _summary_comments(axis1, axis2, options: BatchOptions) -> list[str]:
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
                "motion (causal: from a time on, the given angle before)"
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
            summary_csv(ordered, _summary_comments(axis1, axis2, options)), encoding="utf-8"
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
