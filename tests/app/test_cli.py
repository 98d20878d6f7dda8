"""The command line: files in, files out, and one clear line for every user mistake."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import magfree
from magfree.app.cli import build_parser, main
from magfree.io.imu import read_imu_csv
from magfree.io.results import COLUMNS, read_metadata, read_result

from ..conftest import require_diodem
from ..io.files import IMU_NAMES as IMU_NAMES_MAG
from ..io.files import axis_args, imu_table, recording, write_csv, write_pair

IMU_NAMES = ["t", "gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z"]


def run_cli(args, capsys):
    """Run ``magfree`` in-process; return exit code, stdout, stderr."""
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


def assert_one_line_error(code, err, *fragments):
    assert code != 0
    assert "Traceback" not in err
    errors = [line for line in err.splitlines() if line.startswith("magfree: error:")]
    assert len(errors) == 1, err
    for f in fragments:
        assert f in errors[0], errors[0]


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    return write_pair(tmp_path_factory.mktemp("pair"))


@pytest.mark.parametrize("causal", [False, True])
def test_track_output_equals_the_library(pair, tmp_path, capsys, causal):
    a, b, _ = pair
    out = tmp_path / "out.csv"
    args = ["track", a, b, *axis_args(), "-o", out] + (["--causal"] if causal else [])
    code, stdout, err = run_cli(args, capsys)
    assert code == 0, err
    assert "wrote" in stdout and "samples at 50 Hz" in stdout
    got = read_result(out)
    assert list(got) == list(COLUMNS)
    imu1, imu2 = read_imu_csv(a), read_imu_csv(b)
    rec = recording()
    r = magfree.track(
        imu1.gyr, imu1.acc, imu2.gyr, imu2.acc, 50.0, rec.axis1, rec.axis2, causal=causal
    )
    assert np.array_equal(got["t"], np.round(imu1.t, 6))
    assert np.allclose(got["joint_angle_deg"], np.degrees(r.joint_angle), atol=1e-6, equal_nan=True)
    assert np.allclose(
        got["heading_offset_deg"], np.degrees(r.heading_offset), atol=1e-6, equal_nan=True
    )
    assert np.allclose(got["rating"], r.rating, atol=1e-4)
    q = np.column_stack([got[c] for c in ("q_w", "q_x", "q_y", "q_z")])
    assert np.allclose(q, r.quat_rel, atol=1e-9, equal_nan=True)
    # and the same as tracking the simulated arrays themselves (written with 9 decimals)
    r0 = magfree.track(
        rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, 50.0, rec.axis1, rec.axis2, causal=causal
    )
    assert np.nanmax(np.abs(got["joint_angle_deg"] - np.degrees(r0.joint_angle))) < 1e-3


def test_track_to_stdout_and_nothing_to_write(pair, capsys):
    a, b, _ = pair
    code, stdout, err = run_cli(["track", a, b, *axis_args(), "-o", "-"], capsys)
    assert code == 0
    lines = [line for line in stdout.splitlines() if not line.startswith("# ")]
    assert stdout.startswith("# magfree ") and "# axes_source: given" in stdout
    assert lines[0] == ",".join(COLUMNS)
    assert len(lines) == 1 + len(recording().t)
    assert "samples at 50 Hz" in err
    code, _, err = run_cli(["track", a, b, *axis_args()], capsys)
    assert_one_line_error(code, err, "nothing to write")


def test_single_file_with_prefixes(tmp_path, capsys):
    rec = recording()
    names = ["t"] + [f"imu{s}_{q}_{c}" for s in (1, 2) for q in ("gyr", "acc") for c in "xyz"]
    p = write_csv(
        tmp_path / "both.csv",
        names,
        np.column_stack((rec.t, rec.gyr1, rec.acc1, rec.gyr2, rec.acc2)),
    )
    code, _, err = run_cli(["track", p, *axis_args(), "-o", tmp_path / "o.csv"], capsys)
    assert code == 0, err
    assert len(read_result(tmp_path / "o.csv")["t"]) == len(rec.t)


def _bad_files(tmp_path):
    """Crafted user mistakes: name → (args, expected fragment of the error, or None if exit 0)."""
    rec = recording()
    good1 = write_csv(tmp_path / "good1.csv", IMU_NAMES, imu_table(rec, 1)[:, :7])
    good2 = write_csv(tmp_path / "good2.csv", IMU_NAMES, imu_table(rec, 2)[:, :7])
    garbage = tmp_path / "garbage.csv"
    garbage.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00garbage")
    text_garbage = tmp_path / "text_garbage.csv"
    text_garbage.write_text("hello world\nthis is not, a csv, file\n")
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    missing_cols = write_csv(tmp_path / "missing.csv", IMU_NAMES[:6], imu_table(rec, 1)[:, :6])
    degrees = imu_table(rec, 1)[:, :7].copy()
    degrees[:, 1:4] = np.degrees(degrees[:, 1:4])
    deg = write_csv(tmp_path / "deg.csv", IMU_NAMES, degrees)
    short = write_csv(tmp_path / "short.csv", IMU_NAMES, imu_table(rec, 2)[:700, :7])
    out = tmp_path / "o.csv"
    axes = axis_args()
    return {
        "binary garbage": (["track", garbage, good2, *axes, "-o", out], "not a text CSV file"),
        "text garbage": (["track", text_garbage, good2, *axes, "-o", out], "no data rows"),
        "empty": (["track", empty, good2, *axes, "-o", out], "empty"),
        "missing columns": (
            ["track", missing_cols, good2, *axes, "-o", out],
            "no accelerometer column for z",
        ),
        "missing file": (["track", tmp_path / "nope.csv", good2, *axes, "-o", out], "no such file"),
        "zero axis": (
            ["track", good1, good2, "--axis1", "0,0,0", "--axis2", "1,0,0", "-o", out],
            "must not be zero",
        ),
        "malformed axis": (
            ["track", good1, good2, "--axis1", "1,0", "--axis2", "1,0,0", "-o", out],
            "not an axis",
        ),
        "letters in axis": (
            ["track", good1, good2, "--axis1", "a,b,c", "--axis2", "1,0,0", "-o", out],
            "not an axis",
        ),
        "deg/s without flag": (["track", deg, good2, *axes, "-o", out], "--gyr-unit deg/s"),
        "bad rate": (["track", good1, good2, *axes, "--rate", "-5", "-o", out], "positive"),
        "unknown option": (
            ["track", good1, good2, *axes, "--frobnicate", "-o", out],
            "unrecognized",
        ),
        "three files": (["track", good1, good2, good2, *axes, "-o", out], "one or two input files"),
        "output folder missing": (
            ["track", good1, good2, *axes, "-o", tmp_path / "no" / "o.csv"],
            "does not exist",
        ),
        "bad report suffix": (
            ["track", good1, good2, *axes, "--report", tmp_path / "r.txt"],
            ".png",
        ),
        "one file shorter": (["track", good1, short, *axes, "-o", out], None),
    }


BAD_CASES = [
    "binary garbage",
    "text garbage",
    "empty",
    "missing columns",
    "missing file",
    "zero axis",
    "malformed axis",
    "letters in axis",
    "deg/s without flag",
    "bad rate",
    "unknown option",
    "three files",
    "output folder missing",
    "bad report suffix",
    "one file shorter",
]


@pytest.mark.parametrize("case", BAD_CASES)
def test_user_mistakes_end_in_one_line(tmp_path, capsys, case):
    args, fragment = _bad_files(tmp_path)[case]
    code, _, err = run_cli(args, capsys)
    if fragment is None:  # handled: a warning and a correct output
        assert code == 0, err
        assert "magfree: warning:" in err and "Traceback" not in err
        assert len(read_result(tmp_path / "o.csv")["t"]) == 700
    else:
        assert_one_line_error(code, err, fragment)


def test_a_one_second_dropout_is_reported_by_line(tmp_path, capsys):
    rec = recording()
    data = imu_table(rec, 1)[:, :7].copy()
    data[200:250, 1:4] = np.nan  # 1 s at 50 Hz
    text = tmp_path / "drop.csv"
    write_csv(text, IMU_NAMES, data)
    other = write_csv(tmp_path / "b.csv", IMU_NAMES, imu_table(rec, 2)[:, :7])
    out = tmp_path / "o.csv"
    code, _, err = run_cli(["track", text, other, *axis_args(), "-o", out], capsys)
    assert "Traceback" not in err
    assert "50 sample(s) missing or NaN in gyr_x..gyr_z (lines 202–251" in err
    if code == 0:  # the library bridges or skips the dropout
        got = read_result(out)
        assert len(got["t"]) == len(rec.t)
        assert np.isfinite(got["joint_angle_deg"][:190]).all()
    else:  # a library that cannot track across NaN says so in one line
        assert_one_line_error(code, err, "tracking")


def test_subprocess_error_and_version():
    bad = subprocess.run(
        [
            sys.executable,
            "-m",
            "magfree.app.cli",
            "track",
            "nope1.csv",
            "nope2.csv",
            "--axis1",
            "x",
            "--axis2",
            "x",
            "-o",
            "o.csv",
        ],
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 1
    assert bad.stderr.strip().splitlines() == ["magfree: error: nope1.csv: no such file"]
    ver = subprocess.run(
        [sys.executable, "-m", "magfree.app.cli", "--version"], capture_output=True, text=True
    )
    assert ver.returncode == 0 and ver.stdout.strip() == f"magfree {magfree.__version__}"


def test_every_option_is_documented_with_its_unit():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    for name, cmd in sub.choices.items():
        for action in cmd._actions:
            assert action.help, f"{name} {action.option_strings} has no help"
        text = cmd.format_help()
        if name in ("track", "evaluate", "batch"):
            for unit in ("Hz", "rad/s", "m/s^2", "deg/s"):
                assert unit in text, f"{name} --help does not mention {unit}"
    assert "deg" in sub.choices["track"].format_help()


def test_evaluate_prints_and_writes_the_table(pair, tmp_path, capsys):
    a, b, truth = pair
    md, csv = tmp_path / "t.md", tmp_path / "t.csv"
    code, out, err = run_cli(
        ["evaluate", a, b, *axis_args(), "--truth", truth, "--markdown", md, "--csv", csv], capsys
    )
    assert code == 0, err
    for method in ("floor", "KC", "KC causal", "6D + initial pose", "9D"):
        assert method in out
    assert "exceeds the floor by" in out
    assert md.read_text().startswith("| recording | floor | KC |")
    assert "mount rigid (declared)" in md.read_text()
    lines = csv.read_text().splitlines()
    head = "recording,method,mean_deg,max_deg,samples,excess_deg,mount"
    assert lines[0] == head and len(lines) == 7
    kc = next(line for line in lines if ",KC," in line).split(",")
    assert float(kc[2]) < 3.0  # a simulated rigid hinge: a few degrees at most
    assert all(line.endswith(",rigid") for line in lines[1:])


def test_evaluate_files_name_the_declared_mount(pair, tmp_path, capsys):
    a, b, truth = pair
    md, csv = tmp_path / "t.md", tmp_path / "t.csv"
    args = ["evaluate", a, b, *axis_args(), "--truth", truth, "--mount", "soft"]
    code, _, err = run_cli([*args, "--markdown", md, "--csv", csv], capsys)
    assert code == 0, err
    assert "mount soft (declared)" in md.read_text()
    assert all(line.endswith(",soft") for line in csv.read_text().splitlines()[1:])


def test_batch_runs_skips_and_forces(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the failing glob below must leave no magfree_out anywhere
    rec = recording(duration=10.0, rate=50.0, seed=9)
    data = tmp_path / "data"
    write_pair(data / "one", rec)
    write_pair(data / "two", rec)
    (data / "notes.txt").write_text("not a recording")
    out = tmp_path / "results"
    args = ["batch", data, *axis_args(rec), "--out-dir", out, "--jobs", "2"]
    code, stdout, err = run_cli(args, capsys)
    assert code == 0, err
    assert (out / "one.csv").is_file() and (out / "two.csv").is_file()
    text = (out / "summary.csv").read_text()
    summary = [line for line in text.splitlines() if not line.startswith("# ")]
    assert text.startswith("# magfree ") and "# axes: given" in text
    assert summary[0].startswith("recording,status,samples") and len(summary) == 3
    assert ",ok," in summary[1] and "[2/2]" in err
    code, stdout, err = run_cli(args, capsys)
    assert code == 0 and stdout.count("skipped (done)") == 2
    code, stdout, err = run_cli([*args, "--force", "--jobs", "1"], capsys)
    assert code == 0 and "skipped" not in stdout
    code, _, err = run_cli(["batch", tmp_path / "nothing*", *axis_args(rec)], capsys)
    assert_one_line_error(code, err, "no such file or folder")
    assert not (tmp_path / "magfree_out").exists()


def test_batch_reports_failed_recordings_and_goes_on(tmp_path, capsys):
    rec = recording(duration=10.0, rate=50.0, seed=9)
    data = tmp_path / "data"
    write_pair(data / "good", rec)
    (data / "bad").mkdir()
    (data / "bad" / "imu1.csv").write_text("t,x\n1,2\n")
    (data / "bad" / "imu2.csv").write_text("t,x\n1,2\n")
    code, stdout, err = run_cli(
        ["batch", data, *axis_args(rec), "--out-dir", tmp_path / "r", "--jobs", "1"], capsys
    )
    assert code == 1 and "Traceback" not in err
    assert "error: " in stdout and "1 of 2 recordings failed" in err
    # the reason in full on stderr (the table cuts it), naming the recording and the column
    (reason,) = [line for line in err.splitlines() if line.startswith("magfree: [bad] error:")]
    assert "imu1.csv" in reason and "gyroscope" in reason


def test_batch_jobs_below_one_is_a_command_line_error(tmp_path, capsys):
    code, _, err = run_cli(["batch", tmp_path, "--jobs", "0"], capsys)
    assert code == 2 and "--jobs" in err and "at least 1" in err


def test_parquet_output_needs_pyarrow(pair, tmp_path, capsys):
    a, b, _ = pair
    code, _, err = run_cli(["track", a, b, *axis_args(), "-o", tmp_path / "o.parquet"], capsys)
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        assert_one_line_error(code, err, "needs pyarrow")
    else:
        assert code == 0 and len(read_result(tmp_path / "o.parquet")["t"]) == len(recording().t)


def test_demo_export_then_track(tmp_path, capsys):
    code, out, _ = run_cli(["demo", "--export", tmp_path / "demo"], capsys)
    assert code == 0
    folder = tmp_path / "demo" / "mechanical"
    assert {p.name for p in folder.iterdir()} == {"imu1.csv", "imu2.csv", "truth.csv"}
    assert (tmp_path / "demo" / "README.txt").read_text().strip() == out.strip()
    line = next(x for x in out.splitlines() if "magfree track" in x).split()
    args = line[1:]
    args[args.index("-o") + 1] = str(tmp_path / "knee.csv")
    args[args.index("--report") + 1] = str(tmp_path / "knee.png")
    code, stdout, err = run_cli(args, capsys)
    assert code == 0, err
    assert (tmp_path / "knee.png").stat().st_size > 10_000
    assert "error vs truth" in stdout


def test_diodem_recording(tmp_path, capsys):
    root = require_diodem()
    code, stdout, err = run_cli(
        [
            "track",
            root / "imu_rigid.csv",
            "--segments",
            "seg3,seg4",
            "--axis1",
            "0,1,0",
            "--axis2",
            "0,1,0",
            "--truth",
            root / "omc.csv",
            "-o",
            tmp_path / "o.csv",
        ],
        capsys,
    )
    assert code == 0, err
    assert "2650 samples at 40 Hz" in stdout
    mean = float(stdout.split("error vs truth after 5 s: mean ")[1].split("°")[0])
    assert mean < 3.0
    code, _, err = run_cli(
        ["track", root / "imu_rigid.csv", "--axis1", "y", "--axis2", "y", "-o", tmp_path / "o.csv"],
        capsys,
    )
    assert_one_line_error(code, err, "--segments")


def test_track_without_axes_estimates_them(pair, tmp_path, capsys):
    a, b, _ = pair
    out = tmp_path / "out.csv"
    code, stdout, err = run_cli(["track", a, b, "-o", out], capsys)
    assert code == 0, err
    assert "hinge axes estimated from the motion: axis1" in stdout
    code, _, err = run_cli(["track", a, b, "--axis1", "1,0,0", "-o", out], capsys)
    assert_one_line_error(code, err, "give both --axis1 and --axis2, or neither")


def test_evaluate_sync_and_json(pair, tmp_path, capsys):
    import json

    a, b, truth = pair
    js = tmp_path / "t.json"
    code, out, err = run_cli(
        ["evaluate", a, b, *axis_args(), "--truth", truth, "--json", js], capsys
    )
    assert code == 0, err
    assert "truth time offset: " in out and "(estimated" in out
    doc = json.loads(js.read_text())
    # the simulator's truth is on the IMU samples' instants (docs/conventions.md): offset 0
    assert abs(doc["truth_offset_s"]) < 1e-3 and doc["sync"] == "auto"
    assert {r["method"] for r in doc["rows"]} >= {"floor", "KC", "KC causal", "9D"}
    kc = next(r for r in doc["rows"] if r["method"] == "KC")
    assert kc["excess_deg"] == pytest.approx(
        kc["mean_deg"] - next(r for r in doc["rows"] if r["method"] == "floor")["mean_deg"]
    )
    code, out, err = run_cli(
        ["evaluate", a, b, *axis_args(), "--truth", truth, "--sync", "-5", "--json", js], capsys
    )
    assert code == 0, err
    assert "truth time offset: -5.0 ms (given)" in out
    assert json.loads(js.read_text())["truth_offset_s"] == pytest.approx(-0.005)
    code, out, err = run_cli(
        ["evaluate", a, b, *axis_args(), "--truth", truth, "--sync", "off"], capsys
    )
    assert code == 0 and "truth time offset: none" in out
    code, _, err = run_cli(
        ["evaluate", a, b, *axis_args(), "--truth", truth, "--sync", "800"], capsys
    )
    assert code == 2 and "implausibly large" in err
    code, _, err = run_cli(
        ["evaluate", a, b, *axis_args(), "--truth", truth, "--sync", "x"], capsys
    )
    assert code == 2 and "auto, off" in err


def test_track_report_states_the_truth_offset(pair, tmp_path, capsys):
    a, b, truth = pair
    code, out, err = run_cli(
        ["track", a, b, *axis_args(), "--truth", truth, "--report", tmp_path / "r.png"], capsys
    )
    assert code == 0, err
    offset = float(out.split("truth time offset ")[1].split(" ms")[0])
    assert abs(offset) < 1.0  # the simulator's truth is on the IMU instants (see above)


def test_evaluate_refuses_an_unidentifiable_offset(tmp_path, capsys):
    from magfree.sim.simulate import simulate_hinge

    rec = simulate_hinge(
        duration=20.0, rate=50.0, seed=4, magnetometer=True, phases=(("rest", 20.0),)
    )
    a, b, truth = write_pair(tmp_path, rec)
    args = ["evaluate", a, b, *axis_args(rec), "--truth", truth]
    code, _, err = run_cli(args, capsys)
    assert_one_line_error(code, err, "truth.csv", "too little motion", "--sync off")
    code, _, err = run_cli([*args, "--sync", "off"], capsys)
    assert code == 0, err


def test_batch_syncs_each_truth_as_evaluate_does(tmp_path, capsys):
    from magfree.io.results import read_metadata

    rec = recording(duration=20.0, rate=50.0, seed=9)
    data = tmp_path / "data"
    write_pair(data / "one", rec)
    out = tmp_path / "r"
    args = ["batch", data, *axis_args(rec), "--out-dir", out, "--jobs", "1"]
    code, stdout, err = run_cli(args, capsys)
    assert code == 0, err
    text = (out / "summary.csv").read_text()
    assert "# truth_time_offset: estimated per recording" in text
    names, row = [line.split(",") for line in text.splitlines() if not line.startswith("#")]
    offset_ms = float(row[names.index("truth_offset_ms")])
    # the simulator's truth and IMU share one clock (its sample convention is VQF's)
    assert abs(offset_ms) < 1.0
    meta = read_metadata(out / "one.csv")
    assert meta["truth_time_offset_s"] == pytest.approx(offset_ms / 1e3, abs=1e-4)
    # another sync is another setting: the recording is redone, not skipped
    code, stdout, err = run_cli([*args, "--sync", "off"], capsys)
    assert code == 0 and "skipped" not in stdout
    names, row = [
        line.split(",")
        for line in (out / "summary.csv").read_text().splitlines()
        if not line.startswith("#")
    ]
    assert float(row[names.index("truth_offset_ms")]) == 0.0
    assert read_metadata(out / "one.csv")["options"]["sync"] == "off"


def test_given_axes_that_do_not_fit_the_motion_are_warned_of(tmp_path, capsys):
    # sensor 2 upside down (turned 180° about x): a real frame, but the given axis2 is now wrong
    rec = recording()
    t1, t2 = imu_table(rec, 1), imu_table(rec, 2)
    t2[:, [2, 3, 5, 6, 8, 9]] *= -1
    f1 = write_csv(tmp_path / "imu1.csv", IMU_NAMES_MAG, t1)
    f2 = write_csv(tmp_path / "imu2.csv", IMU_NAMES_MAG, t2)
    out = tmp_path / "out.csv"
    code, _, err = run_cli(["track", f1, f2, *axis_args(rec), "-o", out], capsys)
    assert code == 0 and "the given hinge axes do not fit the motion" in err, err
    assert any("do not fit" in w for w in read_metadata(out)["warnings"])
    good = write_csv(tmp_path / "imu2_ok.csv", IMU_NAMES_MAG, imu_table(rec, 2))
    code, _, err = run_cli(["track", f1, good, *axis_args(rec), "-o", out], capsys)
    assert code == 0 and "do not fit" not in err, err


def test_files_out_of_sync_are_refused_and_no_unit_check_lets_them_through(tmp_path, capsys):
    rec = recording()
    t1, t2 = imu_table(rec, 1), imu_table(rec, 2)
    t2[:, 1:] = np.roll(t2[:, 1:], 100, axis=0)  # imu2 recorded 2 s late (50 Hz)
    f1 = write_csv(tmp_path / "imu1.csv", IMU_NAMES_MAG, t1)
    f2 = write_csv(tmp_path / "imu2.csv", IMU_NAMES_MAG, t2)
    _, _, truth = write_pair(tmp_path / "clean", rec)
    out = tmp_path / "out.csv"
    for command in (["track"], ["track", "--causal"], ["evaluate"]):
        args = [*command, f1, f2, *axis_args(rec)]
        args += ["-o", out] if command[0] == "track" else ["--truth", truth, "--sync", "off"]
        code, _, err = run_cli(args, capsys)
        assert_one_line_error(code, err, f"{f2} runs 2.00 s late against {f1}")
    assert not out.exists()
    code, _, err = run_cli(["track", f1, f2, *axis_args(rec), "-o", out, "--no-unit-check"], capsys)
    assert code == 0 and "late" not in err, err


def test_batch_refuses_the_same_file_twice(tmp_path, capsys):
    rec = recording()
    folder = tmp_path / "rec" / "same"
    folder.mkdir(parents=True)
    write_csv(folder / "imu1.csv", IMU_NAMES_MAG, imu_table(rec, 1))
    write_csv(folder / "imu2.csv", IMU_NAMES_MAG, imu_table(rec, 1))
    code, _, err = run_cli(
        ["batch", tmp_path / "rec", *axis_args(rec), "--out-dir", tmp_path / "out"], capsys
    )
    assert code == 1 and "hold the same data" in err and "imu1.csv and" in err, err


def test_a_frozen_sensor_is_warned_of_by_file_and_time(tmp_path, capsys):
    rec = recording()
    t1, t2 = imu_table(rec, 1), imu_table(rec, 2)
    t2[500:, 1:7] = t2[500, 1:7]  # stuck from 10 s on (magnetometer columns left alive)
    f1 = write_csv(tmp_path / "imu1.csv", IMU_NAMES_MAG, t1)
    f2 = write_csv(tmp_path / "imu2.csv", IMU_NAMES_MAG, t2)
    out = tmp_path / "out.csv"
    code, _, err = run_cli(["track", f1, f2, *axis_args(rec), "-o", out], capsys)
    assert code == 0, err
    said = [w for w in read_metadata(out)["warnings"] if "repeat one reading" in w]
    assert len(said) == 1 and said[0].startswith(str(f2)) and "10.02–19.98 s" in said[0]
    got = read_result(out)
    assert np.isnan(got["q_w"][501:]).all() and np.isfinite(got["q_w"][:501]).all()


def test_an_accelerometer_turned_against_its_gyroscope_is_refused(tmp_path, capsys):
    rec = recording(duration=40.0)
    t1, t2 = imu_table(rec, 1), imu_table(rec, 2)
    t2[:, 4], t2[:, 5] = -t2[:, 5].copy(), t2[:, 4].copy()  # acc turned 90° about z
    f1 = write_csv(tmp_path / "imu1.csv", IMU_NAMES_MAG, t1)
    f2 = write_csv(tmp_path / "imu2.csv", IMU_NAMES_MAG, t2)
    code, _, err = run_cli(["track", f1, f2, *axis_args(rec), "-o", tmp_path / "o.csv"], capsys)
    assert_one_line_error(code, err, f"{f2}: gyroscope columns", "do not share their axes")
