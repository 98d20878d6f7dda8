"""The options of the ``magfree`` commands: their value types, help texts and checks.

Every value is checked where it is parsed, so that a mistake ends in one line naming the option
(``argparse`` errors become :class:`UsageError`).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

_AXIS_NAMES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}

UNIT_RULE = (
    "Units: gyroscopes are read in rad/s and accelerometers in m/s² unless a flag or the header "
    "(e.g. 'gyr_x [deg/s]') says otherwise. When the bulk of the numbers plainly contradicts the "
    "unit — an accelerometer whose median norm is near 1 (g), a gyroscope with a median above "
    "10 rad/s or many samples beyond 35 rad/s (2000 °/s) or turning 57 times faster than the "
    "accelerometer's gravity direction (deg/s), time stamps giving a rate outside "
    "1 Hz–20 kHz (e.g. ms read as s) — magfree stops and names the flag to give; it never "
    "converts silently. A few isolated gyroscope samples beyond 35 rad/s, and any sample beyond "
    "the full scale of any real IMU (1000 rad/s, 10000 m/s²), are no measurements: dropouts, "
    "reported by line. A dead sensor (accelerometer near 0, or gyroscope and accelerometer both "
    "constant) is refused. Then the data are checked against the rate (the gyroscope must turn "
    "gravity as the accelerometer shows) and the two sensors together (the same data, files out "
    "of sync, not one hinge, the accelerometer's frame). --no-unit-check turns the unit "
    "judgement and these checks off."
)
FILES_HELP = (
    "Input: two CSV files, one per sensor, with a header row and columns gyr_x,gyr_y,gyr_z, "
    "acc_x,acc_y,acc_z (case-insensitive; aliases like Gyr_X, gyro_x, accel_x, Acc_X, gx, ax), "
    "optionally mag_x..mag_z and a time column t (aliases time, timestamp; seconds). Or one CSV "
    "with both sensors, columns prefixed imu1_ and imu2_. Or a DIODEM file with --segments. "
    "With time columns in both files sensor 2 is resampled onto sensor 1's time base over their "
    "overlap (a warning says so); missing values stay NaN and are reported by line."
)


class UsageError(Exception):
    """A mistake in the command line (argparse's errors end here)."""


class Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{message} (see '{self.prog} --help')")


def parse_axis(text: str) -> tuple[float, float, float]:
    """``"1,0,0"`` or ``"x"`` / ``"-y"`` → a non-zero 3-vector (not normalised here)."""
    s = text.strip().lower()
    sign = -1.0 if s.startswith("-") and s[1:] in _AXIS_NAMES else 1.0
    if s.lstrip("+-") in _AXIS_NAMES:
        return tuple(sign * c for c in _AXIS_NAMES[s.lstrip("+-")])  # type: ignore[return-value]
    parts = [p for p in s.replace(";", ",").replace(" ", ",").split(",") if p]
    try:
        v = tuple(float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not an axis: give three numbers X,Y,Z (e.g. 1,0,0) or x, y, z"
        ) from None
    if len(v) != 3 or not all(math.isfinite(c) for c in v):
        raise argparse.ArgumentTypeError(
            f"{text!r} is not an axis: give three finite numbers X,Y,Z (e.g. 0,1,0)"
        )
    if math.sqrt(sum(c * c for c in v)) < 1e-9:
        raise argparse.ArgumentTypeError(f"{text!r}: the axis must not be zero")
    return v  # type: ignore[return-value]


def number_option(text: str, cast, what: str, ok, must: str):
    """``cast(text)`` for an option's value, or an ``argparse`` error: ``"'x' is not <what>"``
    when it does not parse, ``"'x': <must>"`` when ``ok`` refuses it."""
    try:
        v = cast(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not {what}") from None
    if not ok(v):
        raise argparse.ArgumentTypeError(f"{text!r}: {must}")
    return v


def positive_rate(text: str) -> float:
    must = "the rate must be a positive number of Hz"
    return number_option(text, float, "a rate in Hz", lambda r: math.isfinite(r) and r > 0, must)


def jobs_option(text: str) -> int:
    must = "give at least 1 worker process"
    return number_option(text, int, "a number of worker processes", lambda n: n >= 1, must)


def add_input_options(
    p: argparse.ArgumentParser, with_files: bool = True, with_axes: bool = True
) -> None:
    if with_files:
        p.add_argument(
            "inputs",
            nargs="+",
            metavar="FILE",
            type=Path,
            help="IMU1.csv IMU2.csv (one file per sensor), or one file with both sensors "
            "(imu1_/imu2_ columns, or DIODEM with --segments)",
        )
    if with_axes:
        add_axis_options(p)
    p.add_argument(
        "--rate",
        type=positive_rate,
        metavar="HZ",
        help="sampling rate in Hz; needed when the files have no time column (optional with "
        "one: it must agree within 1 %%)",
    )
    p.add_argument(
        "--format",
        choices=("auto", "csv", "diodem"),
        default="auto",
        help="input format (default auto: DIODEM if the file starts with '# sampling frequency' "
        "and has seg<k>_ columns, else CSV)",
    )
    p.add_argument(
        "--segments",
        metavar="A,B",
        help="DIODEM: the segments of sensor 1 and sensor 2, e.g. seg3,seg4; OpenSense .sto "
        "pair: the IMU columns of sensor 1 and 2, e.g. femur_imu,tibia_imu",
    )
    add_unit_options(p)
    p.add_argument(
        "--no-unit-check",
        action="store_true",
        help="do not judge the units from the values (e.g. for a gyroscope that really turns "
        "beyond 35 rad/s), nor the rate against the data or the two sensors together (out of "
        "sync, not one hinge, frames); the full-scale bound and the dead-sensor check still apply",
    )
    p.add_argument(
        "--no-time",
        action="store_true",
        help="ignore the time columns: both sensors sampled at the same instants at --rate Hz",
    )


def parse_quat(text: str) -> tuple[float, float, float, float]:
    parts = [p for p in text.replace(";", ",").replace(" ", ",").split(",") if p]
    try:
        q = tuple(float(p) for p in parts)
    except ValueError:
        q = ()
    if len(q) != 4 or not all(math.isfinite(c) for c in q) or math.hypot(*q) < 1e-9:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a quaternion: give four finite numbers w,x,y,z, not all zero"
        )
    return q  # type: ignore[return-value]


def seconds_option(text: str) -> float:
    return number_option(text, float, "a time in s", math.isfinite, "the time must be finite")


def add_zero_options(p: argparse.ArgumentParser) -> None:
    zero = p.add_mutually_exclusive_group()
    zero.add_argument(
        "--zero-at",
        type=seconds_option,
        metavar="SECONDS",
        help="count the joint angle from the pose at this time (s, on the output's t axis; "
        "the mean estimated pose over ±0.1 s), e.g. a moment the joint was straight",
    )
    zero.add_argument(
        "--zero-quat",
        type=parse_quat,
        metavar="W,X,Y,Z",
        help="count the joint angle from this pose q_S1_S2 (scalar first; normalised). "
        "Default zero (neither option): where the hinge frames coincide, see docs/conventions.md",
    )


def add_unit_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--gyr-unit",
        choices=("rad/s", "deg/s"),
        help="unit of the gyroscope columns (default: the header's, else rad/s)",
    )
    p.add_argument(
        "--acc-unit",
        choices=("m/s^2", "g", "mg"),
        help="unit of the accelerometer columns (default: the header's, else m/s^2)",
    )
    p.add_argument(
        "--time-unit",
        choices=("s", "ms", "us", "ns"),
        help="unit of the time columns (default: the header's, else s)",
    )


def add_axis_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--axis1",
        type=parse_axis,
        metavar="X,Y,Z",
        help="hinge axis in sensor 1's frame S1 (unitless direction, normalised; or x, y, z). "
        "Omit both axes to estimate them from the motion",
    )
    p.add_argument(
        "--axis2",
        type=parse_axis,
        metavar="X,Y,Z",
        help="hinge axis in sensor 2's frame S2; its sign must agree with --axis1",
    )


def check_axes(args: argparse.Namespace) -> None:
    if (args.axis1 is None) != (args.axis2 is None):
        raise UsageError("give both --axis1 and --axis2, or neither to estimate them")
    if getattr(args, "dof", 1) == 2 and args.axis1 is None:
        raise UsageError(
            "--dof 2: give --axis1 and --axis2 (the axes of a two-axis joint are not estimated "
            "from the motion)"
        )


def add_dof_option(p: argparse.ArgumentParser, live: bool = False, zero: bool = True) -> None:
    """``--dof``; ``live``: for ``stream`` (rows on standard output, no zero options, the
    angle between the axes estimated causally); ``zero``: the command has the zero options."""
    if live:
        rest = (
            "rows with angle1_deg, angle2_deg instead of joint_angle_deg and the middle frame "
            "qmid_w..qmid_z, R(axis1, angle1), after the quaternion; the angle between "
            "the axes is estimated from the motion so far and taken over once it passes its "
            "checks, as by track --causal (settings axes_angle_*; docs/conventions.md)"
        )
    else:
        rest = (
            "output columns angle1_deg, angle2_deg instead of joint_angle_deg (files also "
            "qmid_w..qmid_z, the middle frame R(axis1, angle1)); offline the angle between "
            "the axes is estimated from the motion (settings axes_angle_*)"
        )
        rest += (
            "; a zero pose (--zero-at, --zero-quat) is where both angles are 0 "
            "(docs/conventions.md)"
            if zero
            else " (docs/conventions.md)"
        )
    p.add_argument(
        "--dof",
        type=int,
        choices=(1, 2),
        default=1,
        help="1 (default): a hinge; 2: a two-axis joint (wrist, ankle, two hinges in series) "
        "q_S1_S2 = R(axis1, angle1) ⊗ R(axis2, angle2), --axis1 fixed in S1 and --axis2 in S2, "
        "both needed; " + rest,
    )


def recording_spec(args: argparse.Namespace, inputs: list[Path] | None = None):
    from ..io.imu import Units
    from ..io.recording import RecordingSpec, parse_segments

    return RecordingSpec(
        inputs=tuple(inputs if inputs is not None else args.inputs),
        format=args.format,
        segments=parse_segments(args.segments),
        units=Units(
            gyr=args.gyr_unit,
            acc=args.acc_unit,
            time=args.time_unit,
            check=not args.no_unit_check,
        ),
        rate=args.rate,
        use_time=not args.no_time,
    )


def sync_option(text: str) -> str | float:
    """``--sync``: ``auto``, ``off`` or an offset in ms → ``"auto"``, ``"off"`` or s."""
    from ..evaluation.sync import MAX_PLAUSIBLE_S

    if text in ("auto", "off"):
        return text
    try:
        ms = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r}: give auto, off or the truth's time offset in ms (e.g. 28.6)"
        ) from None
    if not math.isfinite(ms) or abs(ms) > 1e3 * MAX_PLAUSIBLE_S:
        raise argparse.ArgumentTypeError(
            f"{text!r}: implausibly large time offset (more than {1e3 * MAX_PLAUSIBLE_S:g} ms)"
        )
    return ms / 1e3


SYNC_HELP = (
    "time offset of the truth against the IMUs: auto (default) estimates it from the "
    "gyroscopes and the truth's rotation (refusing when the motion does not identify it or it "
    "exceeds 500 ms), off uses none, a number is the offset in ms (the truth for IMU time t is "
    "read at t + offset; > 0: the truth runs late); applied before the truth is slerped onto "
    "the IMU time base"
)


def add_sync_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--sync", type=sync_option, default="auto", metavar="auto|off|MS", help=SYNC_HELP
    )


def add_middle_option(p: argparse.ArgumentParser) -> None:
    """``--truth-middle``: the truth of a two-axis joint's middle segment (``--dof 2``)."""
    p.add_argument(
        "--truth-middle",
        metavar="SEG|FILE",
        help="with --dof 2 and --truth: the middle segment's truth, scored against the middle "
        "frame R(axis1, angle1) (two hinges in series, the middle one without a sensor): "
        "its segment name in a DIODEM omc.csv --truth (e.g. seg3 with --segments seg2,seg4), "
        "or a CSV of q_w,q_x,q_y,q_z (q_S1_mid, as --truth); placed at --truth's time offset",
    )


def check_middle_option(args: argparse.Namespace) -> None:
    """``--truth-middle`` needs ``--truth`` and ``--dof 2``."""
    if getattr(args, "truth_middle", None) is None:
        return
    if args.truth is None:
        raise UsageError("--truth-middle needs --truth (the truth of q_S1_S2 and its clock)")
    if args.dof != 2:
        raise UsageError("--truth-middle needs --dof 2: a hinge has no middle segment")


def add_settings_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--settings",
        type=Path,
        metavar="FILE",
        help="estimator settings from a TOML file whose keys mirror magfree.Settings: "
        "top-level keys for its fields, tables [fusion] and [axes] for Settings.fusion and "
        "Settings.axes (e.g. '[axes]' then 'max_hinge_residual_deg = 10'); keys left out "
        "keep their defaults, an unknown key or a value out of range is refused (the unit "
        "check is --no-unit-check, not a key); the changed ones are recorded in the output",
    )


MOUNT_HELP = (
    "how the sensors sit on the segments: rigid (default; fixed rigidly to a machine or rigid "
    "body: the quaternion columns are q_S1_S2 of eq. (1), nothing removed, right for any "
    "joint) or soft (strapped onto body segments, soft tissue: q_S1_S2 projected onto the "
    "joint model, the sensors' wobble and mounting offset beyond it removed); the joint "
    "angles are the same under either; the settings key mount"
)


def add_mount_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--mount", choices=("rigid", "soft"), help=MOUNT_HELP)


def settings_of(args: argparse.Namespace):
    """The :class:`magfree.Settings` of ``--settings FILE`` and ``--mount``, or None (the
    defaults). A ``--mount`` that contradicts the file's ``mount`` is refused."""
    from dataclasses import replace

    from ..settings import Settings
    from .settings_file import file_gives, load_settings

    settings = load_settings(args.settings) if args.settings is not None else None
    mount = getattr(args, "mount", None)
    if mount is None:
        return settings
    if settings is None:
        return Settings(mount=mount)
    if settings.mount != mount and file_gives(args.settings, "mount"):
        raise UsageError(
            f"--mount {mount} contradicts mount = '{settings.mount}' in {args.settings}: "
            "give one of them"
        )
    return replace(settings, mount=mount)


def check_inputs(inputs: list[Path]) -> None:
    if len(inputs) > 2:
        raise UsageError(
            f"give one or two input files, got {len(inputs)} (for many recordings use "
            "'magfree batch')"
        )
