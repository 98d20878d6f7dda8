"""The ``magfree`` command line: a thin shell over the library.

Commands: ``track`` (files in, joint angle file and report out), ``evaluate`` (a Table-1-style
comparison against truth), ``batch`` (many recordings in parallel), ``stream`` (live: CSV lines
in, one line per sample out), ``lsl-replay`` (a recording as a live LSL stream), ``demo``.

Every user mistake ends in one line ``magfree: error: ...`` and a non-zero exit, never a
traceback; warnings are printed as ``magfree: warning: ...`` on standard error.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from pathlib import Path

from .. import __version__
from .cli_options import (
    FILES_HELP,
    UNIT_RULE,
    Parser,
    UsageError,
    add_axis_options,
    add_dof_option,
    add_input_options,
    add_middle_option,
    add_mount_option,
    add_settings_option,
    add_sync_option,
    add_unit_options,
    add_zero_options,
    check_axes,
    check_inputs,
    check_middle_option,
    jobs_option,
    positive_rate,
    recording_spec,
    settings_of,
)

EXIT_ERROR = 1
EXIT_USAGE = 2
EXIT_INTERNAL = 3


def _cmd_track(args: argparse.Namespace) -> int:
    from . import report
    from .runner import Job, run

    check_axes(args)
    check_inputs(args.inputs)
    check_middle_option(args)
    if args.output is None and args.report is None:
        raise UsageError(
            "nothing to write: give -o OUT.csv (or -o - for standard output) "
            "and/or --report FILE.png"
        )
    to_stdout = args.output is not None and str(args.output) == "-"
    output = None if to_stdout else args.output
    job = Job(
        spec=recording_spec(args),
        axis1=args.axis1,
        axis2=args.axis2,
        causal=args.causal,
        output=output,
        report=args.report,
        truth=args.truth,
        truth_middle=args.truth_middle,
        zero_at=args.zero_at,
        zero_quat=args.zero_quat,
        sync=args.sync,
        settings=settings_of(args),
        dof=args.dof,
    )
    if args.report is not None and args.report.suffix.lower() not in (".png", ".pdf", ".svg"):
        raise UsageError(f"--report: {args.report} must end in .png, .pdf or .svg")
    out = run(job)
    if to_stdout:
        from ..io.csvformat import format_rows
        from ..io.results import columns, metadata_lines, result_table

        names, decimals = columns(out.result)
        sys.stdout.write("".join(f"# {line}\n" for line in metadata_lines(out.metadata or {})))
        sys.stdout.write(",".join(names) + "\n")
        sys.stdout.flush()
        sys.stdout.buffer.write(format_rows(result_table(out.aligned.t, out.result), decimals))
        sys.stdout.flush()
    info = sys.stderr if to_stdout else sys.stdout
    if out.result.axes is not None and out.result.axes.method != "given":
        ax = out.result.axes
        print(
            f"hinge axes estimated from the motion: axis1 {_vec(out.result.axis1)} (S1), "
            f"axis2 {_vec(out.result.axis2)} (S2), certainty {ax.certainty:.2f}",
            file=info,
        )
    refinement = out.result.axes_refinement
    if refinement is not None and (refinement.refined or refinement.reason):
        print(refinement.summary(), file=info)  # what was used, how far it moved them
    angle = out.result.axes_angle
    if angle is not None and angle.estimated:
        print(
            f"angle between the joint axes estimated from the motion: {angle.angle_deg:.2f}° "
            f"± {angle.std_deg:.2f}° (given {angle.given_deg:.1f}°)",
            file=info,
        )
    if args.zero_at is not None or args.zero_quat is not None:
        print(f"joint angle zero: {out.zero}", file=info)
    offset = out.synced.offset_s if out.synced is not None else None
    summary = report.figures(out.result, out.aligned.t, out.truth, offset, out.truth_middle)
    for line in summary.lines():
        print(line, file=info)
    for path in (output, args.report):
        if path is not None:
            print(f"wrote {path}", file=info)
    return 0


def _vec(v) -> str:
    return ",".join(f"{c:.4f}" for c in v)


def _cmd_stream(args: argparse.Namespace) -> int:
    from .livecmd import run_stream

    check_axes(args)
    args.loaded_settings = settings_of(args)  # refused before the stream starts
    return run_stream(args)


def _cmd_lsl_replay(args: argparse.Namespace) -> int:
    from .livecmd import run_replay

    check_inputs(args.inputs)
    return run_replay(args, recording_spec(args))


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from ..evaluation.evaluate import format_table
    from ..io.recording import load, load_middle_truth, load_synced_truth
    from ..settings import Settings
    from .comparison import compare, excess_lines, mount_line, rows_csv, rows_json, sync_line

    check_axes(args)
    check_inputs(args.inputs)
    check_middle_option(args)
    settings = settings_of(args)
    spec = recording_spec(args)
    aligned = load(spec)
    synced = load_synced_truth(args.truth, spec, aligned, args.sync)
    truth_middle = None
    if args.truth_middle is not None:
        truth_middle = load_middle_truth(
            args.truth_middle, args.truth, spec, aligned, synced.offset_s
        )
    middle_rows: list = []  # the middle frame's rows (--truth-middle)
    name = args.name or spec.name
    other: list = []  # KC under the other mount, for comparison
    refined: dict = {}  # the hinge-axis refinement of the KC rows
    truth = synced.quat_rel
    rows = compare(
        aligned,
        truth,
        args.axis1,
        args.axis2,
        name,
        settings,
        args.dof,
        other,
        refined,
        truth_middle,
        middle_rows,
    )
    print(format_table(rows))
    print()
    print("mean / max error of q_S1_S2 (deg) after the first 5 s; floor: δ from the truth")
    if middle_rows:
        print()
        print(format_table(middle_rows))
        print(
            "middle segment: mean / max error of the middle frame q_S1_mid = R(axis1, angle1) "
            "(deg) against the middle segment's truth; joint model: R(axis1, angle1 of the "
            "truth), the model's own limit"
        )
    print(sync_line(synced))
    mount = (settings or Settings()).mount
    print(mount_line(mount, rows, other))
    for line in excess_lines(rows):
        print(line)
    for method, refinement in refined.items():  # how far the given axes were moved, or why not
        print(f"{method}: {refinement.summary()}")
    if args.json is not None:
        _write_text(args.json, rows_json(rows, synced, settings, other, refined, middle_rows))
        print(f"wrote {args.json}")
    if args.csv is not None:
        _write_text(args.csv, rows_csv(rows, middle_rows, mount))
        print(f"wrote {args.csv}")
    if args.markdown is not None:
        text = format_table(rows, markdown=True) + "\n"
        if middle_rows:
            text += (
                "\nmiddle segment (q_S1_mid):\n\n" + format_table(middle_rows, markdown=True) + "\n"
            )
        _write_text(args.markdown, f"{text}\n{mount_line(mount, rows, other)}\n")
        print(f"wrote {args.markdown}")
    return 0


def _write_text(path: Path, text: str) -> None:
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"{path}: cannot write ({exc.strerror})") from None


def _cmd_batch(args: argparse.Namespace) -> int:
    from .batch import BatchOptions, run_batch

    check_axes(args)
    options = BatchOptions(
        out_dir=args.out_dir,
        report=args.report,
        force=args.force,
        jobs=args.jobs,
        causal=args.causal,
        progress=not args.no_progress,
        zero_at=args.zero_at,
        zero_quat=args.zero_quat,
        sync=args.sync,
        settings=settings_of(args),
        dof=args.dof,
    )
    return run_batch(
        args.inputs, lambda files: recording_spec(args, files), args.axis1, args.axis2, options
    )


def _cmd_demo(args: argparse.Namespace) -> int:
    from .demo import export_demo, main_text, run_demo

    t0 = time.perf_counter()
    if args.export is not None:
        print(export_demo(Path(args.export)))
        return 0
    table, path = run_demo(Path(args.out))
    print(main_text(table, path))
    print(f"({time.perf_counter() - t0:.1f} s)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``magfree`` and its commands."""
    parser = Parser(
        prog="magfree",
        description="Magnetometer-free tracking of hinge joints with two IMUs (gyroscope + "
        "accelerometer each): the hinge constraint fixes the heading offset between the "
        "sensors, so the joint angle is drift-free without magnetometers.",
    )
    parser.add_argument("--version", action="version", version=f"magfree {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)

    track = sub.add_parser(
        "track",
        help="joint angle, heading offset and q_S1_S2 from two IMUs' CSV files",
        description="Track a hinge from two IMUs. " + FILES_HELP + " " + UNIT_RULE,
        epilog="Output columns: t (s), joint_angle_deg, heading_offset_deg (δ), rating (0..1, "
        "certainty of δ), q_w, q_x, q_y, q_z (q_S1_S2: segment 2 relative to segment 1). "
        "Example: magfree track imu1.csv imu2.csv --axis1 0,1,0 --axis2 0,1,0 -o knee.csv "
        "--report knee.png",
    )
    add_input_options(track)
    track.add_argument(
        "--causal",
        action="store_true",
        help="use only past samples at each sample (online), instead of the whole recording",
    )
    track.add_argument(
        "-o",
        "--output",
        type=Path,
        metavar="OUT",
        help="output file: .csv (with '# key: value' metadata lines before the header: axes, "
        "zero, options, units, version), or .parquet (metadata in the schema); - for standard "
        "output",
    )
    track.add_argument(
        "--report",
        type=Path,
        metavar="FILE",
        help="figure to write, .png or .pdf: joint angle (deg), heading offset (deg) with its "
        "rating, constraint residual (deg); with --truth also the error (deg)",
    )
    track.add_argument(
        "--truth",
        type=Path,
        metavar="FILE",
        help="ground truth for the report: CSV with q_w,q_x,q_y,q_z (q_S1_S2, optional time "
        "column t in s, else one row per row of sensor 1), or a DIODEM omc.csv with --segments",
    )
    add_middle_option(track)
    add_sync_option(track)
    add_settings_option(track)
    add_mount_option(track)
    add_dof_option(track)
    add_zero_options(track)
    track.set_defaults(func=_cmd_track)

    ev = sub.add_parser(
        "evaluate",
        help="compare KC, 6D, 9D and the heading-oracle floor against truth (Table 1)",
        description="For a recording with ground truth: mean / max error (deg, after the "
        "first 5 s) of the kinematic-constraint method offline and causal, 6D fusion with the "
        "initial pose taken from the truth, 9D fusion when both sensors have magnetometers, and "
        "the heading-oracle floors (δ taken from the truth). " + FILES_HELP + " " + UNIT_RULE,
    )
    add_input_options(ev)
    ev.add_argument(
        "--truth",
        type=Path,
        metavar="FILE",
        required=True,
        help="ground truth: CSV with q_w,q_x,q_y,q_z (q_S1_S2), or a DIODEM omc.csv",
    )
    ev.add_argument("--name", help="name of the recording in the table (default: the file's)")
    ev.add_argument("--csv", type=Path, metavar="FILE", help="also write the table as CSV")
    ev.add_argument("--markdown", type=Path, metavar="FILE", help="also write it as Markdown")
    add_middle_option(ev)
    add_sync_option(ev)
    add_settings_option(ev)
    add_mount_option(ev)
    ev.add_argument(
        "--json",
        type=Path,
        metavar="FILE",
        help="also write every figure of the table and the truth's time offset "
        "(truth_offset_s, s) as JSON",
    )
    add_dof_option(ev, zero=False)
    ev.set_defaults(func=_cmd_evaluate)

    batch = sub.add_parser(
        "batch",
        help="track many recordings in parallel, one output each and a summary table",
        description="Track every recording found: a folder holding imu1.csv and imu2.csv (and "
        "optionally truth.csv) is one recording; any other CSV file is a one-file recording "
        "(imu1_/imu2_ columns, or DIODEM with --segments); other folders are searched one "
        "level deep. Globs are expanded. Each recording gets OUT_DIR/<name>.csv (and "
        "<name>.png with --report); recordings whose output is newer than their inputs are "
        "skipped unless --force. Prints a summary table and writes OUT_DIR/summary.csv. "
        + UNIT_RULE,
    )
    batch.add_argument(
        "inputs", nargs="+", metavar="DIR_OR_GLOB", help="folders, files or glob patterns"
    )
    add_input_options(batch, with_files=False)
    batch.add_argument("--causal", action="store_true", help="causal (online) tracking")
    batch.add_argument(
        "--out-dir",
        type=Path,
        default=Path("magfree_out"),
        metavar="DIR",
        help="folder for the outputs (default: magfree_out, created if needed)",
    )
    batch.add_argument("--report", action="store_true", help="also write a PNG report each")
    batch.add_argument("--force", action="store_true", help="redo recordings already done")
    batch.add_argument(
        "--jobs",
        type=jobs_option,
        default=os.cpu_count() or 1,
        metavar="N",
        help=f"worker processes (default: the number of cores, {os.cpu_count() or 1})",
    )
    batch.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_zero_options(batch)
    add_sync_option(batch)
    add_settings_option(batch)
    add_mount_option(batch)
    add_dof_option(batch)
    batch.set_defaults(func=_cmd_batch)

    from .livecmd import STREAM_HELP, add_replay_parser, add_stream_options

    stream = sub.add_parser(
        "stream",
        help="live tracking: CSV lines on standard input or LSL, one output line per sample",
        description=STREAM_HELP + " " + UNIT_RULE,
        epilog="Examples: my_sensor_bridge | magfree stream --rate 100 --axis1 0,1,0 --axis2 "
        "0,1,0;  magfree stream --lsl-in imu --lsl-out knee --axis1 y --axis2 y",
    )
    add_stream_options(stream, positive_rate, add_axis_options, add_unit_options)
    add_settings_option(stream)
    add_mount_option(stream)
    add_dof_option(stream, live=True)
    stream.set_defaults(func=_cmd_stream)
    add_replay_parser(sub, add_input_options)
    sub.choices["lsl-replay"].set_defaults(func=_cmd_lsl_replay)

    demo = sub.add_parser(
        "demo",
        help="simulate a mechanical and a soft-tissue hinge, compare KC with 6D and 9D",
        description=(
            "Simulates two recordings (rigid and soft-tissue sensor mounting, disturbed "
            "magnetometers, 100 Hz, 180 s), tracks them with the kinematic-constraint method "
            "(offline and causal), 6D fusion with a known initial pose and 9D fusion, prints "
            "a table like the paper's Table 1 and writes a figure. With --export DIR it only "
            "writes the two recordings as CSV files (and the commands to try on them)."
        ),
    )
    demo.add_argument(
        "--out",
        default="magfree_demo.png",
        metavar="FILE",
        help="figure to write, .png or .pdf (default: magfree_demo.png in the working folder)",
    )
    demo.add_argument(
        "--export",
        metavar="DIR",
        help="write the simulated recordings as CSV files into DIR (imu1.csv, imu2.csv, "
        "truth.csv per recording; rad/s, m/s², s) instead of running the demo",
    )
    demo.set_defaults(func=_cmd_demo)
    return parser


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    text = " ".join(str(message).split())
    print(f"magfree: warning: {text}", file=sys.stderr)


_VECTOR_OPTIONS = ("--axis1", "--axis2", "--zero-quat", "--zero-at")


def _join_vector_values(argv: list[str]) -> list[str]:
    """``--axis2 -0.5,0,1`` → ``--axis2=-0.5,0,1``: argparse takes a value starting with ``-``
    for an option."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        if tok in _VECTOR_OPTIONS and i + 1 < len(argv):
            out.append(f"{tok}={argv[i + 1]}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``magfree`` command; returns the exit code."""
    argv = _join_vector_values(list(sys.argv[1:] if argv is None else argv))
    parser = build_parser()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        warnings.simplefilter("always", UserWarning)
        warnings.showwarning = _show_warning
        try:
            args = parser.parse_args(argv)
            if not getattr(args, "func", None):
                parser.print_help()
                return EXIT_USAGE
            return int(args.func(args))
        except UsageError as exc:
            print(f"magfree: error: {_one_line(exc)}", file=sys.stderr)
            return EXIT_USAGE
        except (ValueError, OSError) as exc:
            print(f"magfree: error: {_one_line(exc)}", file=sys.stderr)
            return EXIT_ERROR
        except KeyboardInterrupt:
            print("magfree: interrupted", file=sys.stderr)
            return 130
        except Exception as exc:  # a bug, not a user mistake: still one line unless debugging
            if os.environ.get("MAGFREE_DEBUG"):
                raise
            print(
                f"magfree: error: internal error ({type(exc).__name__}: {_one_line(exc)}); "
                "please report it (MAGFREE_DEBUG=1 shows the traceback)",
                file=sys.stderr,
            )
            return EXIT_INTERNAL


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


if __name__ == "__main__":
    raise SystemExit(main())
