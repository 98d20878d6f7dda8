"""Live CSV lines: the numbers of ``track --causal``, and what ``track`` checks, line by line."""

from __future__ import annotations

import io
import math
import subprocess
import sys
from contextlib import nullcontext

import numpy as np
import pytest

import magfree
from magfree.app.cli import main
from magfree.inputs.quality import MagfreeWarning
from magfree.io.imu import Units
from magfree.io.results import read_result
from magfree.io.stream import parse_header, rate_from_lines, read_line, read_lines
from magfree.sim.simulate import simulate_hinge

from .files import recording

NAMES = ["t"] + [f"imu{i}_{k}_{c}" for i in (1, 2) for k in ("gyr", "acc") for c in "xyz"]


def _rows(rec, gyr_scale=1.0, acc_scale=1.0):
    g, a = gyr_scale, acc_scale
    return np.column_stack((rec.t, rec.gyr1 * g, rec.acc1 * a, rec.gyr2 * g, rec.acc2 * a))


def _text(rows, header=None) -> list[str]:
    return [header or ",".join(NAMES)] + [",".join(repr(float(v)) for v in r) for r in rows]


def _axes(rec) -> list[str]:
    return ["--axis1", ",".join(map(str, rec.axis1)), "--axis2", ",".join(map(str, rec.axis2))]


def stream(lines, args, monkeypatch, capsys):
    """``magfree stream ARGS`` in-process on ``lines``: exit code, output array, stderr."""
    monkeypatch.setattr(sys, "stdin", io.StringIO("\n".join(lines) + "\n"))
    code = main(["stream", *args])
    out = capsys.readouterr()
    body = out.out.strip().splitlines()
    values = np.array([[float(v) for v in ln.split(",")] for ln in body[1:]]).reshape(-1, 8)
    return code, values, out.err


def _causal(rec, missing=None):
    """track(causal=True) on ``rec``, with NaN samples where ``missing`` (a slice) says."""
    arrays = [x.copy() for x in (rec.gyr1, rec.acc1, rec.gyr2, rec.acc2)]
    if missing is not None:
        for x in arrays:
            x[missing] = np.nan
    # the reference's own dropouts are warned of, as they must be
    said = pytest.warns(MagfreeWarning, match="dropout") if missing is not None else nullcontext()
    with said:
        return magfree.track(*arrays, rec.rate, rec.axis1, rec.axis2, causal=True)


def assert_equals_track(values, t, r):
    """The output lines are track(causal=True) up to the printed precision, NaN alike."""
    assert np.allclose(values[:, 0], t, atol=1e-6)
    assert np.array_equal(np.isnan(values[:, 4]), np.isnan(r.quat_rel[:, 0]))
    sign = np.sign(np.nansum(values[:, 4:] * r.quat_rel, axis=1))[:, None]
    assert np.allclose(values[:, 4:] * sign, r.quat_rel, atol=1e-8, equal_nan=True)
    assert np.allclose(values[:, 1], np.degrees(r.joint_angle), atol=1e-4, equal_nan=True)


def test_lines_give_the_numbers_of_track_causal(monkeypatch, capsys):
    rec = recording(duration=20.0, rate=50.0)
    code, values, err = stream(
        _text(_rows(rec)), ["--rate", "50", *_axes(rec)], monkeypatch, capsys
    )
    assert code == 0, err
    assert_equals_track(values, rec.t, _causal(rec))
    assert "warning" not in err


def test_the_rate_comes_from_the_time_column_or_is_checked_against_it(monkeypatch, capsys):
    rec = recording(duration=6.0, rate=50.0)
    lines = _text(_rows(rec))
    code, values, err = stream(lines, _axes(rec), monkeypatch, capsys)
    assert code == 0 and "50 Hz from the time column" in err
    assert_equals_track(values, rec.t, _causal(rec))
    code, values, err = stream(lines, ["--rate", "100", *_axes(rec)], monkeypatch, capsys)
    assert code == 1 and "--rate 100 Hz contradicts the timestamps of <stdin> (50 Hz" in err
    assert len(err.splitlines()) == 1 and not values.size  # one line, no gap warnings before
    no_t = [",".join(NAMES[1:])] + [ln.split(",", 1)[1] for ln in lines[1:]]
    code, _, err = stream(no_t, _axes(rec), monkeypatch, capsys)
    assert code == 1 and "no time column: give --rate HZ" in err
    ms = [lines[0]] + [
        f"{float(ln.split(',')[0]) * 1e3!r}," + ln.split(",", 1)[1] for ln in lines[1:]
    ]
    code, _, err = stream(ms, _axes(rec), monkeypatch, capsys)
    assert code == 1 and "--time-unit ms" in err
    code, values, err = stream(ms, ["--time-unit", "ms", *_axes(rec)], monkeypatch, capsys)
    assert code == 0 and np.allclose(values[:, 0], rec.t)


def test_a_gap_in_the_time_column_is_a_dropout_like_track(monkeypatch, capsys, tmp_path):
    rec = recording(duration=20.0, rate=50.0)
    rows = _rows(rec)
    kept = np.r_[0:300, 350 : len(rows)]  # 1 s missing: t = 6.00–6.98 s
    code, values, err = stream(
        _text(rows[kept]), ["--rate", "50", *_axes(rec)], monkeypatch, capsys
    )
    assert code == 0, err
    assert "line 302: no samples from t = 5.98 s to 7 s (50 missing at 50 Hz)" in err
    assert len(values) == len(rec.t)  # one line per instant, as track's NaN rows
    assert_equals_track(values, rec.t, _causal(rec, slice(300, 350)))
    assert np.isnan(values[310:350, 4]).all()
    assert "dropout t =" not in err  # one line for the event: the gap's warning
    # and track itself on the same lines: the same rows
    path = tmp_path / "gap.csv"
    path.write_text("\n".join(_text(rows[kept])) + "\n")
    assert main(["track", str(path), *_axes(rec), "--causal", "-o", str(tmp_path / "t.csv")]) == 0
    ref = read_result(tmp_path / "t.csv")
    assert np.array_equal(np.isnan(ref["q_w"]), np.isnan(values[:, 4]))
    assert np.allclose(ref["joint_angle_deg"], values[:, 1], atol=2e-4, equal_nan=True)


def test_time_going_backwards_is_refused_line_by_line(monkeypatch, capsys):
    rec = recording(duration=6.0, rate=50.0)
    lines = _text(_rows(rec))
    lines[101] = lines[100]  # line 102 repeats line 101's time
    lines[150] = lines[120]  # line 151 goes back
    code, values, err = stream(lines, ["--rate", "50", *_axes(rec)], monkeypatch, capsys)
    assert code == 0
    assert "line 102: time repeats" in err and "2 samples refused in all" in err
    # a refused line gives no output; its instant is then missing: a NaN sample (a dropout,
    # bridged as short), as in a gap
    assert len(values) == len(rec.t) and np.allclose(values[:, 0], rec.t)
    assert "no samples from t = 1.98 s to 2.02 s (1 missing" in err
    assert np.all(np.diff(values[:, 0]) > 0)
    # a constant time column (or one beyond float resolution): refused with its reason, not
    # as 'no output'
    const = [lines[0]] + ["5.0," + ln.split(",", 1)[1] for ln in lines[1:]]
    code, _, err = stream(const, ["--rate", "50", *_axes(rec)], monkeypatch, capsys)
    assert code == 1 and "the time column does not increase (299 of 300 samples" in err, err


def test_garbled_lines_keep_their_own_time():
    fmt = parse_header(",".join(NAMES), Units())
    ln = read_line(fmt, "1.25,garbage,x", 7)
    assert ln.garbled and ln.t == 1.25 and all(math.isnan(v) for v in ln.raw)
    assert math.isnan(read_line(fmt, "what,is,this", 8).t)
    ok = read_line(fmt, ",".join(["0.5"] + ["1"] * 12), 9)
    assert not ok.garbled and ok.t == 0.5 and ok.raw == [1.0] * 12


def test_garbled_and_empty_lines_in_the_command(monkeypatch, capsys):
    rec = recording(duration=6.0, rate=50.0)
    lines = _text(_rows(rec))
    lines[100] = lines[100].split(",")[0] + ",garbage,line"
    lines[101] = ",".join(lines[101].split(",")[:5])
    code, values, err = stream(lines, ["--rate", "50", *_axes(rec)], monkeypatch, capsys)
    assert code == 0
    assert "line 101 is malformed" in err and "2 malformed line(s)" in err
    assert np.allclose(values[:, 0], rec.t)  # their own times, not NaN
    assert not np.isnan(values[99:101, 4]).any()  # a short dropout: bridged
    assert "dropout t =" not in err
    for k in range(200, 220):  # 0.4 s of garbage: a long dropout, one line for it
        lines[k] = "?"
    code, values, err = stream(lines, ["--rate", "50", *_axes(rec)], monkeypatch, capsys)
    assert code == 0 and err.count("dropout t = 3.980–4.380 s (20 samples): no output") == 1
    assert np.isnan(values[205:219, 4]).all() and np.allclose(values[:, 0], rec.t)


@pytest.mark.parametrize(
    ("gyr", "acc", "flag"),
    [(180 / np.pi, 1.0, "--gyr-unit deg/s"), (1.0, 1 / 9.81, "--acc-unit g")],
)
def test_units_are_judged_as_track_judges_them(monkeypatch, capsys, tmp_path, gyr, acc, flag):
    rec = recording(duration=10.0, rate=50.0)
    lines = _text(_rows(rec, gyr, acc))
    code, values, err = stream(lines, ["--rate", "50", *_axes(rec)], monkeypatch, capsys)
    assert code == 1 and flag in err and "t = 0.000–1.980 s" in err
    assert len(values) <= 100  # stopped after the first 2 s
    path = tmp_path / "x.csv"
    path.write_text("\n".join(lines) + "\n")
    code = main(["track", str(path), *_axes(rec), "-o", str(tmp_path / "o.csv")])
    assert code == 1 and flag in capsys.readouterr().err  # track says the same
    unit = flag.split()[1]
    code, values, err = stream(
        lines, ["--rate", "50", flag.split()[0], unit, *_axes(rec)], monkeypatch, capsys
    )
    assert code == 0, err
    assert_equals_track(values, rec.t, _causal(rec))


def test_units_are_re_judged_when_later_data_contradict_them(monkeypatch, capsys):
    rec = recording(duration=20.0, rate=50.0)
    rows = _rows(rec, 180 / np.pi)
    rows[:200, 1:4] = rows[:200, 7:10] = 0.01  # still at first: deg/s does not show
    code, values, err = stream(_text(rows), ["--rate", "50", *_axes(rec)], monkeypatch, capsys)
    assert code == 1 and "--gyr-unit deg/s" in err and "t = 2.000–" in err
    assert 100 < len(values) <= 600


def test_header_without_a_sensor_is_refused():
    with pytest.raises(ValueError, match="no gyroscope column for x"):
        parse_header("t,imu1_gyr_x,imu1_gyr_y,imu1_gyr_z,imu1_acc_x,imu1_acc_y,imu1_acc_z", Units())
    with pytest.raises(ValueError, match="header"):
        parse_header("   ", Units())


def test_rate_from_lines_needs_two_times():
    fmt = parse_header(",".join(NAMES), Units())
    lines = list(read_lines(["0.0," + ",".join(["1"] * 12), "x"], fmt))
    with pytest.raises(ValueError, match="give --rate HZ"):
        rate_from_lines(lines)


def test_without_axes_stderr_says_what_the_tracker_does(monkeypatch, capsys):
    rec = simulate_hinge(duration=60.0, rate=50.0, seed=3)  # converges after about 50 s
    code, values, err = stream(_text(_rows(rec)), ["--rate", "50"], monkeypatch, capsys)
    lines = err.splitlines()
    assert "estimating the hinge axes from the motion" in lines[0]
    converged = [ln for ln in lines if "hinge axes converged" in ln]
    if code == 0:
        assert len(converged) == 1 and "certainty" in converged[0]
        t_conv = float(converged[0].split("t = ")[1].split(" s")[0])
        first = values[np.isfinite(values[:, 4]), 0][0]
        # output from the provisional axes, if there were such, else from the converged ones
        provisional = [ln for ln in lines if "provisional hinge axes (not converged" in ln]
        assert len(provisional) <= 1
        t_first = float(provisional[0].split("t = ")[1].split(" s")[0]) if provisional else t_conv
        assert t_first <= t_conv and abs(first - t_first) < 0.05
    else:  # never converged: refused, not an all-NaN output with exit 0
        assert "no output in" in err and not converged
    assert len(lines) < 10  # events, not samples


def test_magfree_stream_command_pipes_and_ends_cleanly():
    rec = recording(duration=6.0, rate=50.0)
    text = "\n".join(_text(_rows(rec))) + "\n"
    args = [sys.executable, "-m", "magfree.app.cli", "stream", "--rate", "50", *_axes(rec)]
    done = subprocess.run(args, input=text, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    out = done.stdout.strip().splitlines()
    assert len(out) == len(rec.t) + 1 and out[0].startswith("t,joint_angle_deg")
    head = subprocess.run(
        " ".join([*args[:2], "magfree.app.cli", *args[3:]]) + " | head -3",
        input=text,
        capture_output=True,
        text=True,
        timeout=120,
        shell=True,
    )
    assert head.returncode == 0 and len(head.stdout.splitlines()) == 3
    assert "Traceback" not in head.stderr and "error" not in head.stderr
    empty = subprocess.run(args, input="", capture_output=True, text=True, timeout=120)
    assert empty.returncode == 1 and empty.stderr.startswith("magfree: error: <stdin>: no input")
    assert "Traceback" not in empty.stderr


def test_slow_motion_in_deg_per_s_is_refused_as_track_refuses_it(monkeypatch, capsys, tmp_path):
    # 5 times slower motion in deg/s: its magnitudes look like rad/s (median |ω| below 10);
    # only the gyroscope against the accelerometer's gravity direction tells (step 4 of the rule)
    rec = recording(duration=20.0, rate=50.0)
    slow = 5.0
    t = np.arange(0.0, 20.0, 1 / 50.0)
    cols = [
        np.interp(t, rec.t * slow, x[:, c])
        for x in (rec.gyr1, rec.acc1, rec.gyr2, rec.acc2)
        for c in range(3)
    ]
    rows = np.column_stack([t, *cols])
    rows[:, [1, 2, 3, 7, 8, 9]] *= 180 / np.pi / slow
    assert np.median(np.linalg.norm(rows[:, 1:4], axis=1)) < 10
    lines = _text(rows)
    code, _, err = stream(lines, _axes(rec), monkeypatch, capsys)
    assert code == 1 and "--gyr-unit deg/s" in err and "gravity direction" in err, err
    path = tmp_path / "x.csv"
    path.write_text("\n".join(lines) + "\n")
    code = main(["track", str(path), *_axes(rec), "-o", str(tmp_path / "o.csv")])
    assert code == 1 and "--gyr-unit deg/s" in capsys.readouterr().err  # track says the same


def test_no_unit_check_turns_the_whole_unit_rule_off(monkeypatch, capsys):
    # one rule in a stream: the tracker does not judge the units a second time, in the
    # library's words, after --no-unit-check (or before the stream's own judgement)
    rec = recording(duration=20.0, rate=50.0)
    rows = _rows(rec)
    rows[:, [7, 8, 10, 11]] = rows[:, [8, 7, 11, 10]]  # sensor 2 mirrored: x and y swapped
    lines = _text(rows)
    code, _, err = stream(lines, ["--no-unit-check", *_axes(rec)], monkeypatch, capsys)
    assert code == 0 and "left-handed" not in err, err
    code, _, err = stream(lines, _axes(rec), monkeypatch, capsys)
    assert code == 1 and err.count("left-handed") == 1 and "--no-unit-check" in err, err


def test_a_sensor_frozen_only_at_the_start_is_not_dead(monkeypatch, capsys):
    # track judges a dead sensor on the whole file; a stream waits one block before refusing
    rec = recording(duration=20.0, rate=50.0)
    rows = _rows(rec)
    rows[:150, 1:7] = rows[0, 1:7]  # sensor 1 sends one value for its first 3 s
    code, values, err = stream(_text(rows), _axes(rec), monkeypatch, capsys)
    assert code == 0 and "constant" not in err and len(values) == len(rows), err
    rows[:, 1:7] = rows[0, 1:7]  # ... and for good: refused
    code, values, err = stream(_text(rows), _axes(rec), monkeypatch, capsys)
    assert code == 1 and "constant in all" in err and "dead or disconnected" in err, err


def test_an_isolated_glitch_is_a_dropout_as_in_track(monkeypatch, capsys):
    # one gyroscope sample of 100 rad/s (below full scale, above any common range): track takes
    # it as a dropout; the stream said so too but tracked it (heading offset off by up to 37°)
    rec = recording(duration=20.0, rate=50.0)
    rows = _rows(rec)
    rows[600, 1] = 100.0
    code, values, err = stream(_text(rows), _axes(rec), monkeypatch, capsys)
    assert code == 0 and "1 isolated sample(s) beyond 35 rad/s" in err, err
    gyr1 = rec.gyr1.copy()
    gyr1[600, 0] = 100.0
    with pytest.warns(MagfreeWarning, match="isolated sample|dropout"):
        r = magfree.track(
            gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2, causal=True
        )
    assert_equals_track(values, rec.t, r)
    assert np.allclose(values[:, 2], np.degrees(r.heading_offset), atol=1e-4, equal_nan=True)


def test_files_out_of_sync_stop_the_stream_on_its_first_30_s(monkeypatch, capsys):
    rec = recording(duration=40.0, rate=50.0)
    rows = _rows(rec)
    rows[:, 7:13] = np.roll(rows[:, 7:13], 100, axis=0)  # sensor 2 recorded 2 s late
    code, values, err = stream(_text(rows), _axes(rec), monkeypatch, capsys)
    assert code == 1 and "sensor 2 (gyr2, acc2) runs 2.00 s late" in err, err
    assert len(values) < len(rows)
    code, values, err = stream(_text(rows), ["--no-unit-check", *_axes(rec)], monkeypatch, capsys)
    assert code == 0 and "late" not in err and len(values) == len(rows), err


def test_the_same_data_twice_stops_the_stream(monkeypatch, capsys):
    rec = recording(duration=20.0, rate=50.0)
    rows = _rows(rec)
    rows[:, 7:13] = rows[:, 1:7]
    code, _, err = stream(_text(rows), _axes(rec), monkeypatch, capsys)
    assert code == 1 and "hold the same data" in err, err


def test_a_sensor_that_freezes_is_a_dropout_not_dead(monkeypatch, capsys):
    rec = recording(duration=40.0, rate=50.0)
    rows = _rows(rec)
    rows[500:, 7:13] = rows[500, 7:13]  # sensor 2 stuck from 10 s on, for 30 s
    code, values, err = stream(_text(rows), _axes(rec), monkeypatch, capsys)
    assert code == 0 and "dead" not in err and len(values) == len(rows), err
    assert err.count("have repeated one reading for 0.25 s") == 1
    limit = 13  # 0.25 s at 50 Hz
    start = 500 + limit - 1 + 5  # the run is known, then the 0.1 s bridge
    assert np.isfinite(values[1:start, 4]).all() and np.isnan(values[start:, 4]).all()


def test_a_time_column_at_half_the_rate_stops_the_stream(monkeypatch, capsys):
    rec = recording(duration=80.0, rate=50.0)
    rows = _rows(rec)
    rows[:, 0] *= 2.0  # the time column says 25 Hz, the data are 50 Hz (inputs.timescale)
    code, values, err = stream(_text(rows), _axes(rec), monkeypatch, capsys)
    assert code == 1 and "is the time column / the rate right" in err, err
    assert len(values) < len(rows)


def test_a_pair_from_two_recordings_stops_the_stream(monkeypatch, capsys):
    rec = recording(duration=40.0, rate=50.0)
    other = recording(duration=40.0, rate=50.0, seed=9)
    rows = _rows(rec)
    rows[:, 7:13] = _rows(other)[:, 7:13]  # sensor 2 from another recording
    code, _, err = stream(_text(rows), _axes(rec), monkeypatch, capsys)
    assert code == 1 and "do not move like the two sides of a hinge" in err, err


def test_no_unit_check_leaves_the_rate_and_pair_checks_out_of_the_stream(monkeypatch, capsys):
    # the refusal names --no-unit-check as the way out: it must lead there in the stream too
    rec = recording(duration=80.0, rate=50.0)
    rows = _rows(rec)
    rows[:, 0] *= 2.0
    code, values, err = stream(_text(rows), [*_axes(rec), "--no-unit-check"], monkeypatch, capsys)
    assert code == 0 and "is the time column" not in err, err
    assert len(values) == len(rows)
