"""``magfree track --dof 2``: a two-axis joint on the command line."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import magfree
from magfree.io.imu import read_imu_csv
from magfree.io.results import FILE_COLUMNS_2DOF, read_metadata, read_result
from magfree.sim.simulate import simulate_hinge

from ..io.files import axis_args, write_pair
from .test_cli import assert_one_line_error, run_cli


def _library(gyr1, acc1, gyr2, acc2, rate, rec, **kw):
    """``magfree.track(..., dof=2)`` with the recording's axes, its warnings not shown."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", magfree.MagfreeWarning)
        return magfree.track(gyr1, acc1, gyr2, acc2, rate, rec.axis1, rec.axis2, dof=2, **kw)


@pytest.fixture(scope="module")
def two(tmp_path_factory):
    rec = simulate_hinge(duration=20.0, rate=50.0, seed=4, dof=2, magnetometer=True)
    return rec, write_pair(tmp_path_factory.mktemp("two"), rec)


@pytest.mark.parametrize("causal", [False, True])
def test_dof2_writes_both_angles_as_the_library_has_them(two, tmp_path, capsys, causal):
    rec, (a, b, _) = two
    out = tmp_path / "out.csv"
    args = ["track", a, b, *axis_args(rec), "--dof", "2", "-o", out]
    code, _, err = run_cli(args + (["--causal"] if causal else []), capsys)
    assert code == 0, err
    got = read_result(out)
    assert tuple(got) == FILE_COLUMNS_2DOF
    imu1, imu2 = read_imu_csv(a), read_imu_csv(b)
    r = _library(imu1.gyr, imu1.acc, imu2.gyr, imu2.acc, 50.0, rec, causal=causal)
    for j, name in enumerate(("angle1_deg", "angle2_deg")):
        np.testing.assert_allclose(
            got[name], np.degrees(r.joint_angles[:, j]), atol=1e-6, equal_nan=True
        )
    q = np.column_stack([got[c] for c in ("q_w", "q_x", "q_y", "q_z")])
    np.testing.assert_allclose(q, r.quat_rel, atol=1e-9, equal_nan=True)
    mid = np.column_stack([got[c] for c in ("qmid_w", "qmid_x", "qmid_y", "qmid_z")])
    np.testing.assert_allclose(mid, r.quat_middle, atol=1e-9, equal_nan=True)
    meta = read_metadata(out)
    assert meta["axes_angle_deg"] == pytest.approx(r.axes_angle.angle_deg, abs=1e-3)
    assert ("estimated" in meta["axes_angle_source"]) == r.axes_angle.estimated
    assert "qmid_w..qmid_z" in meta["units"]
    assert "two-axis" in meta["joint"] and meta["options"]["dof"] == 2
    assert "angle1_deg" in meta["units"] and "joint_angle_deg" not in meta["units"]


def test_dof2_zero_at_counts_both_angles_from_that_pose(two, capsys):
    rec, (a, b, _) = two
    code, stdout, err = run_cli(
        ["track", a, b, *axis_args(rec), "--dof", "2", "--zero-at", "10", "-o", "-"], capsys
    )
    assert code == 0, err
    rows = [line for line in stdout.splitlines() if not line.startswith("#")]
    assert rows[0] == ",".join(FILE_COLUMNS_2DOF)
    data = np.array([[float(x) for x in line.split(",")] for line in rows[1:]])
    k = int(np.argmin(np.abs(data[:, 0] - 10.0)))
    assert np.abs(data[k, 1:3]).max() < 1.0  # both angles ~0 at the zero pose (mean over ±0.1 s)
    assert "joint_angle_zero: pose at t = 10 s" in stdout


def test_dof2_without_axes_is_a_one_line_error(two, capsys):
    _, (a, b, _) = two
    code, _, err = run_cli(["track", a, b, "--dof", "2", "-o", "-"], capsys)
    assert_one_line_error(code, err, "--dof 2", "--axis1 and --axis2")
    code, _, err = run_cli(["track", a, b, *axis_args(), "--dof", "3", "-o", "-"], capsys)
    assert code != 0 and "invalid choice" in err


def test_evaluate_dof2_compares_the_methods_on_a_two_axis_joint(two, capsys):
    rec, (a, b, truth) = two
    code, stdout, err = run_cli(
        ["evaluate", a, b, *axis_args(rec), "--truth", truth, "--dof", "2", "--sync", "off"],
        capsys,
    )
    assert code == 0, err
    for method in ("floor", "KC", "KC causal", "6D + initial pose", "9D"):
        assert method in stdout
    (excess,) = [line for line in stdout.splitlines() if "KC exceeds the floor" in line]
    offline = float(excess.split("by ")[1].split("°")[0])
    assert offline < 0.2  # the two-axis joint's constraint, not the hinge's (which would fail)


def test_batch_dof2_writes_both_angles(two, tmp_path, capsys):
    rec, _ = two
    data = tmp_path / "data"
    write_pair(data / "one", rec)
    out = tmp_path / "results"
    hinge = ["batch", data, *axis_args(rec), "--out-dir", out, "--jobs", "1", "--no-progress"]
    code, _, err = run_cli(hinge, capsys)  # as a hinge: refused, it moves like none
    assert code == 1 and "do not move like the two sides of a hinge" in err
    # a hinge run first, into the same folder (the input checks off to get one)
    code, _, err = run_cli([*hinge, "--no-unit-check"], capsys)
    assert code == 0, err
    assert "joint_angle_deg" in read_result(out / "one.csv")
    args = ["batch", data, *axis_args(rec), "--dof", "2", "--out-dir", out, "--jobs", "1"]
    code, stdout, err = run_cli(args + ["--no-progress"], capsys)
    assert code == 0, err
    assert "skipped" not in stdout  # the hinge's outputs are not those of --dof 2
    assert tuple(read_result(out / "one.csv")) == FILE_COLUMNS_2DOF
    summary = (out / "summary.csv").read_text(encoding="utf-8")
    assert "# joint: two-axis (dof=2)" in summary and "angle1 = angle2 = 0" in summary
    # β's range and the angle between the axes the tracker used, beside α's range
    lines = [ln for ln in summary.splitlines() if not ln.startswith("#")]
    row = dict(zip(lines[0].split(","), lines[1].split(","), strict=True))
    r = _library(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec)
    beta = np.degrees(r.joint_angles[:, 1])
    assert float(row["angle2_min_deg"]) == pytest.approx(np.nanmin(beta), abs=0.01)
    assert float(row["angle2_max_deg"]) == pytest.approx(np.nanmax(beta), abs=0.01)
    assert float(row["axes_angle_deg"]) == pytest.approx(r.axes_angle.angle_deg, abs=0.01)
    assert row["axes_angle_source"] == r.axes_angle.method
    assert "axes_angle_source" in stdout  # the printed table has them too
    code, stdout, err = run_cli(args + ["--no-progress"], capsys)
    assert code == 0 and "skipped (done)" in stdout, err  # the same run again is done
    code, _, err = run_cli(["batch", data, "--dof", "2", "--out-dir", out], capsys)
    assert_one_line_error(code, err, "--dof 2")


def test_report_dof2_draws_both_angles_against_the_truths(two, tmp_path, capsys):
    from magfree.app import report

    rec, (a, b, truth) = two
    png = tmp_path / "r.png"
    args = ["track", a, b, *axis_args(rec), "--dof", "2", "--report", png, "--truth", truth]
    code, _, err = run_cli([*args, "--sync", "off"], capsys)
    assert code == 0, err
    assert png.stat().st_size > 10_000
    r = _library(
        rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec, reference_quat_rel=rec.quat_rel_zero
    )
    np.testing.assert_allclose(report._true_angles(r, rec.quat_rel), rec.joint_angles, atol=1e-9)


@pytest.mark.parametrize("command", ["track", "batch", "evaluate", "stream"])
def test_dof_help_names_only_options_the_command_has(command, capsys):
    from magfree.app.cli import main

    with pytest.raises(SystemExit):
        main([command, "--help"])
    text = " ".join(capsys.readouterr().out.split())
    dof = text[text.index("--dof {1,2} 1 (default)") :]
    dof = dof[: dof.index("conventions.md)")]
    assert ("--zero-at" in dof) == (command in ("track", "batch")) == ("--zero-at" in text)
    assert ("as by track --causal" in dof) == (command == "stream")
