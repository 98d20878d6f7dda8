"""``magfree stream`` and ``magfree lsl-replay``: live tracking from standard input or LSL.

The command line of :mod:`magfree.app.live`: where the samples come from (CSV lines on standard
input, one 12-channel LSL stream, or one LSL stream per sensor), where the output goes (standard
output, an LSL outlet, or both), and the one-line messages on standard error.
"""

from __future__ import annotations

import argparse
import itertools
import signal
import sys
import threading
from collections.abc import Callable, Iterable, Iterator
from typing import TYPE_CHECKING

from .live import RATE_INTERVALS, LiveTracker, Row
from .live_units import UnitJudge

if TYPE_CHECKING:
    from ..io.stream import Line

STREAM_HELP = (
    "Reads samples as CSV lines on standard input — a header line first, with both sensors' "
    "columns prefixed imu1_ and imu2_ (imu1_gyr_x, ..., imu2_acc_z; optional time column t) — "
    "or from Lab Streaming Layer (--lsl-in), and writes one line per sample to standard output, "
    "flushed at once: t, joint_angle_deg, heading_offset_deg, rating, q_w, q_x, q_y, q_z; with "
    "--lsl-out also as an LSL stream. Causal: each output uses only the samples so far, the "
    "numbers of 'magfree track --causal'. With timestamps (the t column, or LSL's) the rate is "
    "checked against them (or taken from them), a gap of 1.5 sample intervals or more becomes "
    "NaN samples (a dropout, one output line each, with a warning naming the times), and a "
    "sample whose time does not increase is refused (no output, a warning). Empty fields or a "
    "garbled line are a dropout that keeps its own time: bridged when short (up to 0.1 s), NaN "
    "output beyond. The units are judged as 'track' judges them, on the first 2 s and again on "
    "every later 10 s: a contradiction stops the stream with the flag to give. Standard error "
    "says what the tracker does, one line per event: estimating the axes, axes converged (with "
    "their certainty), long dropouts, phases where the heading offset is not observable. Ends "
    "cleanly at the end of input, on a closed pipe or on Ctrl-C."
)


def add_stream_options(p: argparse.ArgumentParser, rate_type, add_axes, add_units) -> None:
    """The options of ``magfree stream`` (the shared ones come from the CLI's helpers)."""
    p.add_argument(
        "--rate",
        type=rate_type,
        metavar="HZ",
        help="sampling rate in Hz: needed without a time column; with one (or with LSL's "
        "nominal rate) it must agree within 1 %%, else it is taken from there",
    )
    add_axes(p)
    add_units(p)
    p.add_argument(
        "--no-unit-check",
        action="store_true",
        help="do not stop when the values contradict the units, the rate (the time column or "
        "--rate) or one hinge (files out of sync, not one hinge: the checks of the first 30 s)",
    )
    p.add_argument(
        "--no-time",
        action="store_true",
        help="ignore the time column: samples taken as consecutive at --rate Hz",
    )
    lsl = p.add_argument_group("Lab Streaming Layer (needs the optional pylsl: magfree[lsl])")
    lsl.add_argument(
        "--lsl-in",
        metavar="NAME[,NAME2]",
        help="read from the LSL stream NAME (12 channels: sensor 1 gyr x y z, acc x y z, "
        "sensor 2 gyr x y z, acc x y z, or channel labels such as imu1_gyr_x in its "
        "description, any order, with units), or from NAME,NAME2: one stream per sensor "
        "(6 channels each: gyr x y z, acc x y z), paired by their timestamps",
    )
    lsl.add_argument(
        "--lsl-out",
        metavar="NAME",
        help="also publish the output as the LSL stream NAME: 7 channels joint_angle_deg, "
        "heading_offset_deg, rating, q_w, q_x, q_y, q_z (with --dof 2: 12, angle1_deg, "
        "angle2_deg for the angle and the middle frame qmid_w..qmid_z), each sample "
        "stamped with its input sample's timestamp",
    )
    lsl.add_argument(
        "--lsl-timeout",
        type=rate_type,
        default=10.0,
        metavar="S",
        help="give up when the --lsl-in stream is not found within S seconds (default 10)",
    )
    lsl.add_argument(
        "--lsl-end-after",
        type=rate_type,
        metavar="S",
        help="end when the --lsl-in stream has sent nothing for S seconds since its last "
        "sample (default: wait for it to come back until Ctrl-C)",
    )
    lsl.add_argument(
        "--no-stdout",
        action="store_true",
        help="do not write the output lines to standard output (with --lsl-out)",
    )


def _notify(text: str) -> None:
    print(f"magfree: {text}", file=sys.stderr, flush=True)


class Sinks:
    """Standard output and/or an LSL outlet."""

    def __init__(self, stdout: bool, outlet=None, dof: int = 1) -> None:
        from ..io.results import COLUMNS, FILE_COLUMNS_2DOF
        from ..io.stream import format_row

        self._format = format_row
        self.out = sys.stdout if stdout else None
        self.outlet = outlet
        if self.out is not None:
            self.out.write(",".join(FILE_COLUMNS_2DOF if dof == 2 else COLUMNS) + "\n")
            self.out.flush()

    def write(self, rows: list[Row], stamp: Callable[[float], float] | None) -> None:
        """The rows of one input sample; ``stamp`` maps a row's t to its LSL timestamp."""
        if self.out is not None:
            fmt = self._format
            self.out.write("".join(fmt(r) + "\n" for r in rows))
            self.out.flush()
        if self.outlet is not None:
            for r in rows:
                self.outlet.push(r, r[0] if stamp is None else stamp(r[0]))


def _tracker(args: argparse.Namespace, rate: float):
    from dataclasses import replace

    from ..inputs.stream_watch import StreamWatch
    from ..settings import Settings
    from ..tracking.online import HingeTracker

    # --settings FILE, read (and checked) by the command before the stream starts
    settings = getattr(args, "loaded_settings", None) or Settings()
    # the units are judged by the stream's UnitJudge (strict, with the flags; off with
    # --no-unit-check): the tracker's own screen keeps the full-scale and dead-sensor steps only
    dof = getattr(args, "dof", 1)
    tracker = HingeTracker(
        rate, args.axis1, args.axis2, replace(settings, check_units=False), dof=dof
    )
    if not getattr(args, "no_unit_check", False):  # the checks beside the units stay
        axes = None if args.axis1 is None or dof != 1 else (tracker.axis1, tracker.axis2)
        tracker.screen = StreamWatch(rate, check=False, inputs=True, axes=axes, flags=True)
    return tracker


def _terminate_as_interrupt() -> None:
    """SIGTERM (``kill``, ``timeout``) ends a live command as cleanly as Ctrl-C."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, signal.default_int_handler)


def run_stream(args: argparse.Namespace) -> int:
    """``magfree stream``: returns the exit code."""
    _terminate_as_interrupt()
    if args.no_stdout and not args.lsl_out:
        raise ValueError("--no-stdout without --lsl-out leaves no output: give --lsl-out NAME")
    dof = getattr(args, "dof", 1)
    outlet = None
    live = None
    try:
        if args.lsl_in:
            live, samples = lsl_source(args)
        else:
            live, lines = _stdin_source(args)
        if args.lsl_out:
            from ..io import lsl

            outlet = lsl.Outlet(args.lsl_out, live.rate, live.source, dof, live.tr.settings.mount)
        sinks = Sinks(not args.no_stdout, outlet, dof)
        if live.tr.settings.mount == "soft":  # the columns differ from eq. (1): say so once
            _notify(
                "mount soft (declared): the quaternion columns are q_S1_S2 projected onto the "
                "joint model, the sensors' motion beyond it removed"
            )
        if args.lsl_in:  # the rate checked on the first timestamps before any is tracked
            first = list(itertools.islice(samples, RATE_INTERVALS + 1))
            live.check_rate(t for t, _ in first)
            samples = itertools.chain(first, samples)
        else:
            first = list(itertools.islice(lines, RATE_INTERVALS + 1))
            live.check_rate(ln.t for ln in first)
            lines = itertools.chain(first, lines)
        if args.lsl_in:
            for t, raw in samples:
                sinks.write(live.update(t, raw), None)
        else:
            _run_lines(live, lines, sinks)
    except BrokenPipeError:  # the reader went away: a clean end
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        print("magfree: interrupted: stream ended", file=sys.stderr)
    finally:
        if outlet is not None:
            outlet.close()
    if live is not None:
        live.finish()  # the last unit judgement and the summary (an error if no output at all)
    return 0


def lsl_source(args: argparse.Namespace):
    """The LiveTracker and the samples of ``--lsl-in NAME`` or ``--lsl-in NAME1,NAME2``."""
    from ..io import lsl
    from ..io.imu import Units

    units = Units(gyr=args.gyr_unit, acc=args.acc_unit, check=False)
    names = [n.strip() for n in args.lsl_in.split(",")]
    if len(names) > 2 or not all(names):
        raise ValueError(f"--lsl-in {args.lsl_in!r}: give one stream name, or two (NAME1,NAME2)")
    if args.no_time:
        raise ValueError("--no-time: LSL samples carry timestamps; they place the samples")
    end = args.lsl_end_after
    if len(names) == 1:
        inlet = lsl.open_inlet(names[0], args.lsl_timeout, units, (1, 2), _notify)
        inlets = [inlet]
        samples = lsl.pull(inlet, _notify, end)
    else:
        from ..io.lslpair import pull_pair

        inlets = [
            lsl.open_inlet(n, args.lsl_timeout, units, (k,), _notify)
            for k, n in zip((1, 2), names, strict=True)
        ]
        samples = None
    first = inlets[0]
    rate, check = first.rate, None
    if rate <= 0:  # LSL's IRREGULAR_RATE
        if args.rate is None:
            raise ValueError(
                f"{first.source} has an irregular rate (nominal rate 0): magfree needs regular "
                "samples; give --rate HZ to resample it onto a regular grid (linear "
                "interpolation)"
            )
        rate = args.rate
        _notify(f"{first.source}: irregular; resampled onto a regular {rate:g} Hz grid")
    elif args.rate is not None and abs(args.rate / rate - 1.0) > 0.01:
        raise ValueError(
            f"--rate {args.rate:g} Hz contradicts the nominal rate of {first.source} "
            f"({rate:g} Hz): leave out --rate"
        )
    else:
        check = (f"the nominal rate {rate:g} Hz", "check the sender's rate")
    if len(inlets) == 2:
        if inlets[1].rate <= 0:
            raise ValueError(
                f"{inlets[1].source} has an irregular rate (nominal rate 0): give a stream "
                "with a nominal rate for sensor 2"
            )
        samples = pull_pair((inlets[0], inlets[1]), _notify, end)
        sensors = [inlets[0].sensors[0], inlets[1].sensors[0]]
        factors = inlets[0].factors + inlets[1].factors
        source = f"{inlets[0].source} + {inlets[1].source}"
    else:
        sensors, factors, source = first.sensors, first.factors, first.source
    if first.rate <= 0:
        samples = lsl.resample(samples, rate)
    _notify(f"{source}: {rate:g} Hz, subscribed")
    live = LiveTracker(
        _tracker(args, rate),
        factors,
        source,
        timed=not args.no_time,
        judge=None if args.no_unit_check else UnitJudge(rate, sensors),
        notify=_notify,
        rate_check=check,
    )
    return live, samples


def _stdin_source(args: argparse.Namespace):
    from ..io.imu import Units
    from ..io.stream import SOURCE, parse_header, rate_from_lines, read_lines

    units = Units(gyr=args.gyr_unit, acc=args.acc_unit, time=args.time_unit, check=False)
    header = sys.stdin.readline()
    if not header:
        raise ValueError(f"{SOURCE}: no input (expected a header line, then one line per sample)")
    fmt = parse_header(header, units)
    lines = read_lines(sys.stdin, fmt)
    timed = fmt.time is not None and not args.no_time
    rate = args.rate
    if rate is None:
        if not timed:
            why = "--no-time" if fmt.time is not None else "the header has no time column"
            raise ValueError(f"{SOURCE}: {why}: give --rate HZ")
        first = list(itertools.islice(lines, RATE_INTERVALS + 1))
        rate = rate_from_lines(first)
        _notify(f"{SOURCE}: {rate:.6g} Hz from the time column (its first {len(first)} lines)")
        lines = itertools.chain(first, lines)
    live = LiveTracker(
        _tracker(args, rate),
        fmt.factors,
        SOURCE,
        timed=timed,
        judge=None if args.no_unit_check else UnitJudge(rate, fmt.sensors()),
        notify=_notify,
        rate_check=None
        if args.rate is None
        else (
            f"--rate {rate:g} Hz",
            "leave out --rate, or give --no-time to ignore the timestamps",
        ),
    )
    return live, lines


def _track_lines(lines: Iterable[Line], live: LiveTracker) -> Iterator[list[Row]]:
    """For each input line, the output rows it gives (:meth:`LiveTracker.update`).

    The first garbled line is warned about with its number, later ones are counted and warned
    about at the end.
    """
    from ..io.checks import warn
    from ..io.stream import SOURCE

    garbled = 0
    for ln in lines:
        if ln.garbled:
            garbled += 1
            if garbled == 1:
                warn(
                    f"{SOURCE} line {ln.number} is malformed: taken as a dropout (NaN values, "
                    "its own time kept when readable); later ones are counted"
                )
        yield live.update(ln.t, ln.raw, f" line {ln.number}")
    if garbled > 1:
        warn(f"{SOURCE}: {garbled} malformed line(s) taken as dropouts")


def _run_lines(live: LiveTracker, lines, sinks: Sinks) -> None:
    clock = None
    if sinks.outlet is not None:
        from pylsl import local_clock as clock
    for rows in _track_lines(lines, live):
        if clock is None:
            sinks.write(rows, None)
        else:  # stamped with the arrival of the line (rows of a gap before it: earlier)
            now, t_line = clock(), rows[-1][0] if rows else 0.0
            sinks.write(rows, lambda t, now=now, t_line=t_line: now - (t_line - t))


def add_replay_parser(sub, add_input_options) -> None:
    """``magfree lsl-replay``: a recording published as a live LSL stream."""
    p = sub.add_parser(
        "lsl-replay",
        help="publish a recording as a live LSL stream (to try 'stream --lsl-in' without sensors)",
        description="Reads a recording as 'magfree track' does and publishes it in real time as "
        "the LSL stream NAME: 12 channels imu1_gyr_x..imu2_acc_z (rad/s, m/s², labelled in the "
        "stream's description) at the recording's rate, each sample stamped with the LSL clock "
        "at its start plus its time in the recording; with --per-sensor as two streams "
        "NAME_imu1 and NAME_imu2 of 6 channels each. Ctrl-C ends it.",
        epilog="Example: magfree lsl-replay imu1.csv imu2.csv --name knee &  magfree stream "
        "--lsl-in knee --axis1 y --axis2 y",
    )
    add_input_options(p, with_axes=False)
    p.add_argument("--name", default="magfree_replay", help="stream name (default magfree_replay)")
    p.add_argument(
        "--per-sensor", action="store_true", help="one stream per sensor (NAME_imu1, NAME_imu2)"
    )
    p.add_argument("--loop", action="store_true", help="start again at the end, until Ctrl-C")
    p.add_argument(
        "--wait",
        type=float,
        default=0.0,
        metavar="S",
        help="wait up to S seconds for a consumer before the first sample (default 0)",
    )


def run_replay(args: argparse.Namespace, spec) -> int:
    """``magfree lsl-replay``: returns the exit code."""
    from ..io import lsl
    from ..io.recording import load

    aligned = load(spec)
    _terminate_as_interrupt()
    try:
        n = lsl.replay(
            aligned, args.name, per_sensor=args.per_sensor, loop=args.loop, wait=args.wait
        )
    except KeyboardInterrupt:
        print("magfree: interrupted: replay ended", file=sys.stderr)
        return 0
    print(f"published {n} samples at {aligned.rate:g} Hz as LSL stream {args.name!r}")
    return 0
