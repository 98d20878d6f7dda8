"""What the outputs say: the joint angle's zero, metadata, batch on DIODEM folders (the report:
tests/app/test_report.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import magfree
from magfree.app.demo import EXPORT_AXES, export_demo
from magfree.io.results import read_metadata, read_result
from magfree.io.table import read_table

from .app.test_cli import run_cli
from .io.files import axis_args, recording, write_pair


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    return write_pair(tmp_path_factory.mktemp("pair"))


def test_demo_truth_and_track_output_share_the_zero(tmp_path, capsys):
    export_demo(tmp_path / "d")
    folder = tmp_path / "d" / "mechanical"
    a1, a2 = EXPORT_AXES
    out = tmp_path / "k.csv"
    args = ["track", folder / "imu1.csv", folder / "imu2.csv", "--axis1", a1, "--axis2", a2]
    code, _, err = run_cli([*args, "-o", out], capsys)
    assert code == 0, err
    got = read_result(out)["joint_angle_deg"]
    truth = read_table(folder / "truth.csv").column("joint_angle_deg")
    diff = got - truth
    assert abs(np.mean(diff)) < 0.2 and np.mean(np.abs(diff)) < 1.5  # no constant offset
    # --zero-at: 0 at that time in the output
    code, _, err = run_cli([*args, "-o", out, "--zero-at", "12.5"], capsys)
    assert code == 0, err
    r = read_result(out)
    k = int(np.argmin(np.abs(r["t"] - 12.5)))
    assert abs(r["joint_angle_deg"][k]) < 0.5
    assert "pose at t = 12.5 s" in read_metadata(out)["joint_angle_zero"]


def test_zero_quat_counts_from_the_given_pose(pair, tmp_path, capsys):
    a, b, _ = pair
    rec = recording()
    q0 = rec.quat_rel[100]
    out = tmp_path / "z.csv"
    code, _, err = run_cli(
        ["track", a, b, *axis_args(), "-o", out, "--zero-quat", ",".join(f"{c:.9f}" for c in q0)],
        capsys,
    )
    assert code == 0, err
    expected = np.degrees(magfree.stages.joint.joint_angle(rec.quat_rel, rec.axis1, rec.axis2, q0))
    assert np.median(np.abs(read_result(out)["joint_angle_deg"] - expected)) < 2.0
    code, _, err = run_cli(["track", a, b, *axis_args(), "-o", out, "--zero-at", "999"], capsys)
    assert code == 1 and "outside the recording" in err
    code, _, err = run_cli(
        ["track", a, b, *axis_args(), "-o", out, "--zero-quat", "0,0,0,0"], capsys
    )
    assert code == 2 and "not a quaternion" in err
    # a pose that is no rotation about the hinge (here the identity, axis1 != axis2): warned
    code, _, err = run_cli(
        ["track", a, b, *axis_args(), "-o", out, "--zero-quat", "1,0,0,0"], capsys
    )
    assert code == 0 and "from any rotation about the hinge axes" in err
    code, _, err = run_cli(
        ["track", a, b, *axis_args(), "-o", out, "--zero-quat", ",".join(f"{c:.9f}" for c in q0)],
        capsys,
    )
    assert "rotation about the hinge" not in err and "wraps" not in err
    # a zero 180° from the joint's poses: the angle jumps between ±180°, and that is warned of
    turn = magfree.quat.from_axis_angle(rec.axis2, np.pi)
    q180 = magfree.quat.multiply(q0, turn)  # q0, segment 2 turned by 180° about the hinge
    code, _, err = run_cli(
        ["track", a, b, *axis_args(), "-o", out, "--zero-quat", ",".join(f"{c:.9f}" for c in q180)],
        capsys,
    )
    assert code == 0 and "wraps between +180° and -180°" in err and "--zero-at" in err
    assert "rotation about the hinge" not in err  # a pose of the joint, only far from the rest


def test_library_echoes_given_axes_and_reference():
    rec = recording()
    args = (rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2)
    for causal in (False, True):
        r = magfree.track(*args, causal=causal, reference_quat_rel=rec.quat_rel[0])
        assert r.axes.method == "given" and r.axes.certainty == 1.0
        np.testing.assert_allclose(r.axes.axis1, r.axis1)
        np.testing.assert_allclose(r.reference_quat_rel, rec.quat_rel[0] / 1.0, atol=1e-12)


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_outputs_record_axes_zero_options_units_version(pair, tmp_path, capsys, suffix):
    a, b, truth = pair
    out = tmp_path / f"o{suffix}"
    code, _, err = run_cli(
        ["track", a, b, "-o", out, "--truth", truth, "--no-unit-check", "--zero-at", "3"], capsys
    )
    assert code == 0, err
    meta = read_metadata(out)
    assert meta["magfree_version"] == magfree.__version__
    assert meta["axes_source"].startswith("estimated") and 0 <= meta["axes_certainty"] <= 1
    assert len(meta["axis1_S1"]) == 3 and meta["mode"] == "offline"
    assert meta["options"] == {"no_unit_check": True, "zero_at_s": 3.0}
    assert meta["units"]["joint_angle_deg"] == "deg" and meta["truth"] == str(truth)
    assert "truth_time_offset_s" in meta and "pose at t = 3 s" in meta["joint_angle_zero"]
    assert len(read_result(out)["t"]) == len(recording().t)  # magfree still reads it
    if suffix == ".csv":
        pd = pytest.importorskip("pandas")
        frame = pd.read_csv(out, comment="#")
        assert list(frame.columns)[:2] == ["t", "joint_angle_deg"] and len(frame) == len(
            recording().t
        )


def _write_diodem(folder, rec, segments=3):
    """A DIODEM-layout trial folder: imu_rigid.csv (segments seg1..) and omc.csv (quaternions)."""
    folder.mkdir(parents=True)
    names, cols = [], []
    for k in range(1, segments + 1):
        gyr, acc = (rec.gyr1, rec.acc1) if k % 2 else (rec.gyr2, rec.acc2)
        for q, x in (("acc", acc), ("gyr", gyr)):
            names += [f"seg{k}_{q}_{c}" for c in "xyz"]
            cols.append(x)
    data = np.column_stack(cols)
    head = f"# sampling frequency: {rec.rate:g}\n# units are seconds/meters/radians/a.u.\n"
    body = "\n".join(",".join(f"{v:.9f}" for v in row) for row in data)
    (folder / "imu_rigid.csv").write_text(head + ",".join(names) + "\n" + body + "\n")
    # each segment's truth in one lab frame, following its gyroscope (the truth is synced)
    quats = [rec.sensor_quat1 if k % 2 else rec.sensor_quat2 for k in (1, 2, 3)]
    names = [f"seg{k}_quat_{c}" for k in (1, 2, 3) for c in "wxyz"]
    body = "\n".join(",".join(f"{v:.9f}" for v in row) for row in np.column_stack(quats))
    (folder / "omc.csv").write_text(head + ",".join(names) + "\n" + body + "\n")


def test_batch_on_a_diodem_folder(tmp_path, capsys, monkeypatch):
    rec = recording()
    _write_diodem(tmp_path / "trial1", rec)
    out = tmp_path / "res"
    for seg in ("seg1,seg2", "seg2,seg3"):
        code, stdout, err = run_cli(
            [
                "batch",
                tmp_path / "trial1",
                "--segments",
                seg,
                "--out-dir",
                out,
                "--jobs",
                "1",
                "--no-progress",
                "--report",
            ],
            capsys,
        )
        assert code == 0, err
        assert "omc" not in stdout.split("recording", 1)[1].split("wrote")[0]  # not tracked
    names = sorted(p.name for p in out.iterdir())
    assert "imu_rigid_seg1-seg2.csv" in names and "imu_rigid_seg2-seg3.csv" in names
    saved = json.loads((out / "imu_rigid_seg1-seg2.json").read_text())
    assert saved["truth"].endswith("omc.csv") and saved["row"]["error_mean_deg"] != ""
    assert saved["metadata"]["axes_source"].startswith("estimated")
    assert len(saved["metadata"]["axis1_S1"]) == 3
    summary = (out / "summary.csv").read_text().splitlines()
    assert summary[0].startswith("# magfree ") and "estimated per recording" in summary[1]
    assert summary[4].startswith("# truth_time_offset: estimated per recording")
    assert summary[6].startswith("# mount: rigid (declared)")
    assert summary[7].startswith("recording,status")
    # the simulator's truth and IMU share one clock (its sample convention is VQF's)
    assert abs(saved["row"]["truth_offset_ms"]) < 1.0
    # a failing glob makes no output folder (here, nor in the working folder)
    monkeypatch.chdir(tmp_path)
    code, _, err = run_cli(["batch", tmp_path / "nothing*"], capsys)
    assert code == 1 and not (tmp_path / "magfree_out").exists()


def test_metadata_lists_settings_that_differ_from_the_defaults():
    from magfree.io.results import output_metadata

    rec = recording()
    settings = magfree.Settings(heading_drift=0.1)
    r = magfree.track(
        rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2, settings=settings
    )
    assert output_metadata(r, settings=settings)["settings"] == {"heading_drift": 0.1}
    assert output_metadata(r)["settings"] == "magfree.Settings defaults"
