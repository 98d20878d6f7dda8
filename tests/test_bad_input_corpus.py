"""A corpus of bad inputs through ``magfree track``: each is refused with one line and its reason,
or handled with a warning and an output within 0.2° of the clean recording's outside the samples
it flags. The files are simulated and written with the CSV writer in temporary folders."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from magfree import quat
from magfree.io.results import read_metadata, read_result
from magfree.io.table import write_table

from .app.test_cli import assert_one_line_error, run_cli
from .io.files import IMU_DECIMALS, IMU_NAMES, axis_args, imu_table, recording, write_pair

GYR, ACC = slice(1, 4), slice(4, 7)  # columns of imu_table
FIRST_LINE = 2  # the header is line 1


@dataclass
class Case:
    """One crafted recording: how to spoil it and what ``magfree track`` must say."""

    name: str
    spoil: object  # (table1, table2) -> None, changes the (N, 10) tables in place
    fragments: tuple[str, ...] = ()  # in the one error line, or in a warning
    options: tuple[str, ...] = ()
    flagged: tuple[int, ...] = ()  # sample indices that may differ from the clean output
    truth: object = None  # (t, quat) -> (names, data) of a spoilt truth file
    names: tuple[str, ...] = tuple(IMU_NAMES)  # the IMU files' header


def _set(sensor: int, row: int, cols: slice, value: float):
    def spoil(t1, t2):
        (t1 if sensor == 1 else t2)[row, cols.start] = value

    return spoil


def _scale(sensor: int, cols: slice, factor: float):
    def spoil(t1, t2):
        (t1 if sensor == 1 else t2)[:, cols] *= factor

    return spoil


def _both(*spoils):
    def spoil(t1, t2):
        for s in spoils:
            s(t1, t2)

    return spoil


def _dead(value_gyr, value_acc):
    def spoil(t1, t2):
        t2[:, GYR] = value_gyr
        t2[:, ACC] = value_acc

    return spoil


def _time(factor: float):
    def spoil(t1, t2):
        t1[:, 0] *= factor
        t2[:, 0] *= factor

    return spoil


def _swap_xy(t1, t2):
    t2[:, [1, 2, 4, 5]] = t2[:, [2, 1, 5, 4]]  # a mirror image: a left-handed frame


def _late(seconds: float):
    def spoil(t1, t2):  # sensor 2's data recorded `seconds` later than its time column says
        t2[:, 1:] = np.roll(t2[:, 1:], round(seconds * 50.0), axis=0)

    return spoil


def _copy(t1, t2):
    t2[:, 1:] = t1[:, 1:]


def _other_session(t1, t2):  # imu2.csv from another recording of the same kind
    t2[:, 1:] = imu_table(recording(seed=9), 2)[:, 1:]


REFUSED = [
    Case("sensor 2's x and y swapped", _swap_xy, ("imu2.csv", "left-handed frame")),
    Case("imu2 2 s late", _late(2.0), ("imu2.csv runs 2.00 s late against", "not synchronised")),
    Case("imu1 1 s late", _late(-1.0), ("imu1.csv runs 1.0", "s late against", "imu2.csv")),
    Case("the same data twice", _copy, ("imu1.csv and", "imu2.csv hold the same data")),
    Case(
        "imu2 from another session",
        _other_session,
        ("imu1.csv and", "imu2.csv do not move like the two sides of a hinge", "any other axes"),
    ),
    Case(
        "a gyroscope of zeros",
        lambda t1, t2: t2[:, GYR].fill(0.0),
        ("imu2.csv: the gyroscope is constant in all", "a dead gyroscope"),
    ),
    Case(
        "an accelerometer column of zeros",
        lambda t1, t2: t1[:, 6].fill(0.0),
        ("imu1.csv: the accelerometer's z axis is 0 in all", "a column not filled"),
    ),
    Case("gyroscope in deg/s", _scale(1, GYR, 180 / np.pi), ("deg/s", "add --gyr-unit deg/s")),
    Case(  # the other file in rad/s: the flag alone would spoil it, its header is the way
        "one file's gyroscope in deg/s",
        _scale(2, GYR, 180 / np.pi),
        ("imu2.csv", "the flag applies to both sensors", "in its header instead (gyr_x [deg/s])"),
    ),
    Case("accelerometer in g", _scale(2, ACC, 1 / 9.80665), ("is g, not m/s^2", "--acc-unit g")),
    Case(
        "slow motion in deg/s",  # magnitudes like rad/s: the accelerometer tells
        _both(_time(10.0), _scale(1, GYR, 0.1 * 180 / np.pi), _scale(2, GYR, 0.1)),
        (
            "imu1.csv",
            "say the sensor turns 5",
            "as fast as the accelerometer's gravity",
            "is deg/s, not rad/s",
            "add --gyr-unit deg/s",
        ),
    ),
    Case(
        "rad/s given as deg/s",
        lambda t1, t2: None,
        ("imu1.csv", "is rad/s, not deg/s", "add --gyr-unit rad/s"),
        options=("--gyr-unit", "deg/s"),
    ),
    Case(
        "deg/s under a header saying rad/s",
        _scale(1, GYR, 180 / np.pi),
        ("is deg/s, not rad/s", "the header says rad/s: correct it"),
        names=tuple(f"{n} [rad/s]" if n.startswith("gyr") else n for n in IMU_NAMES),
    ),
    Case("accelerometer in mg", _scale(1, ACC, 1000 / 9.80665), ("--acc-unit mg",)),
    Case(
        "m/s² declared g",
        lambda t1, t2: None,
        ("is m/s^2, not g", "--acc-unit m/s^2"),
        options=("--acc-unit", "g"),
    ),
    Case("dead sensor: all zero", _dead(0.0, 0.0), ("imu2.csv", "dead or disconnected sensor")),
    Case("dead sensor: constant", _dead(0.01, [0.0, 0.0, 9.81]), ("imu2.csv", "constant in all")),
    Case("accelerometer near 0", _scale(1, ACC, 1e-3), ("imu1.csv", "far below gravity")),
    Case(
        "every gyroscope sample 1e200",
        lambda t1, t2: t1[:, GYR].fill(1e200),
        ("no sample within the full scale",),
    ),
    Case(
        "gyroscope all NaN",
        lambda t1, t2: t2[:, GYR].fill(np.nan),
        ("imu2.csv: gyroscope columns gyr_x..gyr_z: every sample is missing (NaN)",),
    ),
    Case(
        "a time stamp of 1e300",
        lambda t1, t2: t1.__setitem__((400, 0), 1e300),
        ("imu1.csv", "goes backwards at line 403"),
    ),
    Case(  # the data sampled at 50 Hz, the time columns saying 25 Hz (issue 13's "rate ×2")
        "time columns at half the rate",
        _time(2.0),
        (
            "imu1.csv and",
            "imu2.csv: the gyroscope, integrated at the rate given (25 Hz)",
            "is the time column / the rate right?",
        ),
    ),
    Case(  # one file's time column at half the rate: resampled, then its sensor contradicts it
        "imu2's time column at half the rate",
        lambda t1, t2: t2[:, 0].__imul__(2.0),
        ("imu2.csv: the gyroscope, integrated at the rate given", "is the time column"),
    ),
    Case(
        "time columns at twice the rate",
        _time(0.5),
        ("at the rate given (100 Hz), turns gravity by 0.5", "is the time column / the rate"),
    ),
    Case("time in ms, no flag", _time(1000.0), ("0.05 Hz", "add --time-unit ms")),
    Case("time in ns, no flag", _time(1e9), ("add --time-unit ns",)),
    Case(
        "time in ms and --rate",
        _time(1000.0),
        ("--rate 50 Hz contradicts", "add --time-unit ms"),
        options=("--rate", "50"),
    ),
    Case(
        "truth time in µs",
        lambda t1, t2: None,
        ("truth.csv", "implausible for a truth", "look like us", "'t [us]'"),
        truth=lambda t, q: (["t", "q_w", "q_x", "q_y", "q_z"], np.column_stack((t * 1e6, q))),
    ),
    Case(
        "truth time in ms",
        lambda t1, t2: None,
        ("truth.csv", "(0.05 Hz), implausible for a truth", "look like ms", "'t [ms]'"),
        truth=lambda t, q: (["t", "q_w", "q_x", "q_y", "q_z"], np.column_stack((t * 1e3, q))),
    ),
    Case(
        "truth with a value of 1e300",
        lambda t1, t2: None,
        ("truth.csv", "not unit quaternions at line 12", "a value 1e+300"),
        truth=lambda t, q: (
            ["t", "q_w", "q_x", "q_y", "q_z"],
            np.column_stack((t, np.where(np.arange(len(t))[:, None] == 10, 1e300, q))),
        ),
    ),
    Case(
        "truth from another session",
        lambda t1, t2: None,
        ("truth.csv", "no time in common"),
        truth=lambda t, q: (["t", "q_w", "q_x", "q_y", "q_z"], np.column_stack((t + 500, q))),
    ),
]


def _one(name: str, sensor: int, row: int, cols: slice, value: float, *fragments: str) -> Case:
    """One bad sample: a warning naming it, the output intact elsewhere."""
    return Case(name, _set(sensor, row, cols, value), fragments, flagged=(row,))


WARNED = [
    _one("acc 1e300", 1, 300, ACC, 1e300, "beyond the full scale", "line 302"),
    _one("gyr 1e200", 2, 450, GYR, 1e200, "beyond the full scale", "line 452"),
    _one("acc 1e20", 2, 100, ACC, 1e20, "beyond the full scale", "line 102"),
    _one("gyr -1e308", 1, 10, GYR, -1e308, "beyond the full scale", "line 12"),
    _one("gyr inf", 2, 70, GYR, np.inf, "beyond the full scale", "line 72"),
    _one("one 100 rad/s glitch", 1, 500, GYR, 100.0, "glitches", "line 502"),
    _one("acc glitch of 100 g", 2, 333, ACC, -980.0, "beyond 160 m/s² (16 g)", "line 335"),
    Case(
        "three glitches",
        _both(_set(2, 200, GYR, 60.0), _set(2, 640, GYR, -90.0), _set(1, 801, GYR, 45.0)),
        ("isolated sample(s) beyond 35 rad/s (2000 °/s)",),
        flagged=(200, 640, 801),
    ),
]


def _write(folder: Path, case: Case) -> list[str]:
    rec = recording()
    a, b, truth = write_pair(folder, rec)
    t1, t2 = imu_table(rec, 1), imu_table(rec, 2)
    case.spoil(t1, t2)
    write_table(a, case.names, t1, IMU_DECIMALS)
    write_table(b, case.names, t2, IMU_DECIMALS)
    if case.truth is not None:
        names, data = case.truth(rec.t, rec.quat_rel)
        write_table(truth, names, data, [6, 9, 9, 9, 9])
        return [str(a), str(b), "--truth", str(truth)]
    return [str(a), str(b)]


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    folder = tmp_path_factory.mktemp("clean")
    a, b, _ = write_pair(folder)
    out = folder / "out.csv"
    from magfree.app.cli import main

    assert main(["track", str(a), str(b), *axis_args(), "-o", str(out)]) == 0
    return read_result(out)


@pytest.mark.parametrize("case", REFUSED, ids=[c.name for c in REFUSED])
def test_refused_with_one_line(case, tmp_path, capsys):
    files = _write(tmp_path, case)
    out = tmp_path / "out.csv"
    code, _, err = run_cli(["track", *files, *axis_args(), *case.options, "-o", out], capsys)
    assert code == 1, err
    assert_one_line_error(code, err, *case.fragments)
    assert not out.exists()


def _q(result):
    return np.column_stack([result[c] for c in ("q_w", "q_x", "q_y", "q_z")])


@pytest.mark.parametrize("case", WARNED, ids=[c.name for c in WARNED])
def test_warned_and_accurate_elsewhere(case, tmp_path, capsys, clean):
    files = _write(tmp_path, case)
    out = tmp_path / "out.csv"
    code, _, err = run_cli(["track", *files, *axis_args(), "-o", out], capsys)
    assert code == 0, err
    assert "Traceback" not in err
    warning = [line for line in err.splitlines() if line.startswith("magfree: warning:")]
    assert any(all(f in w for f in case.fragments) for w in warning), err
    noted = read_metadata(out)["warnings"]  # the output records it too
    assert any(all(f in w for f in case.fragments) for w in noted), noted
    got = read_result(out)
    keep = np.ones(len(got["t"]), dtype=bool)
    keep[list(case.flagged)] = False
    diff = np.degrees(quat.relative_angle(_q(got)[keep], _q(clean)[keep]))
    assert np.isfinite(diff).all()
    assert diff.max() < 0.2, diff.max()


def test_track_without_output_says_so_before_reading(tmp_path, capsys):
    missing = tmp_path / "nowhere.csv"
    code, _, err = run_cli(["track", missing, missing, *axis_args()], capsys)
    assert code == 2
    assert_one_line_error(code, err, "nothing to write")
    assert "no such file" not in err


def test_batch_jobs_zero_is_a_usage_error(tmp_path, capsys):
    code, _, err = run_cli(["batch", str(tmp_path), "--jobs", "0", "--out-dir", tmp_path], capsys)
    assert code == 2
    assert_one_line_error(code, err, "--jobs", "at least 1")
