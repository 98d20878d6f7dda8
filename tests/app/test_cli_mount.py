"""``--mount {rigid,soft}`` (and the settings key ``mount``) on the command line."""

from __future__ import annotations

import io
import json
import sys

import numpy as np
import pytest

import magfree
from magfree.io.imu import read_imu_csv
from magfree.io.results import read_metadata, read_result
from magfree.sim.simulate import simulate_hinge

from ..io.files import axis_args, write_pair
from .test_cli import assert_one_line_error, run_cli

QUAT = ("q_w", "q_x", "q_y", "q_z")


@pytest.fixture(scope="module")
def soft(tmp_path_factory):
    """Sensors wobbling on soft tissue, as files (with the segments' truth)."""
    rec = simulate_hinge(duration=30.0, rate=50.0, seed=4, wobble_rms=0.04, magnetometer=True)
    return rec, write_pair(tmp_path_factory.mktemp("soft"), rec)


def _library(files, rec, causal, mount):
    imu1, imu2 = read_imu_csv(files[0]), read_imu_csv(files[1])
    settings = magfree.Settings(mount=mount)
    args = (imu1.gyr, imu1.acc, imu2.gyr, imu2.acc, 50.0, rec.axis1, rec.axis2)
    return magfree.track(*args, causal=causal, settings=settings)


@pytest.mark.parametrize("causal", [False, True])
def test_track_writes_the_declared_mounts_quaternion_and_says_which(soft, tmp_path, capsys, causal):
    rec, files = soft
    extra = ["--causal"] if causal else []
    outs = {}
    for mount in ("rigid", "soft"):
        out = tmp_path / f"{mount}.csv"
        args = ["track", *files[:2], *axis_args(rec), "-o", out, "--mount", mount, *extra]
        code, stdout, err = run_cli(args, capsys)
        assert code == 0, err
        outs[mount] = read_result(out)
        meta = read_metadata(out)
        assert meta["mount"].startswith(f"{mount} (declared)")
        r = _library(files, rec, causal, mount)
        q = np.column_stack([outs[mount][c] for c in QUAT])
        assert np.allclose(q, r.quat_rel_segments, atol=1e-8, equal_nan=True)
        if mount == "soft":
            assert "beyond the joint model" in meta["mount"] and meta["settings"] == {
                "mount": "soft"
            }
            assert "mount soft" in stdout  # the summary names what it scored
        else:
            assert np.allclose(q, r.quat_rel, atol=1e-8, equal_nan=True)
    # the joint angle does not depend on the mount; the quaternion does
    a, b = outs["rigid"], outs["soft"]
    np.testing.assert_array_equal(a["joint_angle_deg"], b["joint_angle_deg"])
    assert np.nanmax(np.abs(a["q_x"] - b["q_x"])) > 1e-3
    # the default is rigid: the same file as --mount rigid
    out = tmp_path / "default.csv"
    args = ["track", *files[:2], *axis_args(rec), "-o", out, *extra]
    assert run_cli(args, capsys)[0] == 0
    np.testing.assert_array_equal(read_result(out)["q_x"], a["q_x"])


def test_mount_from_the_settings_file_and_its_refusals(soft, tmp_path, capsys):
    rec, files = soft
    toml = tmp_path / "s.toml"
    toml.write_text('mount = "soft"\n')
    out = tmp_path / "o.csv"
    base = ["track", *files[:2], *axis_args(rec), "-o", out]
    code, _, err = run_cli([*base, "--settings", toml], capsys)
    assert code == 0, err
    assert read_metadata(out)["mount"].startswith("soft (declared)")
    # the option and the file agreeing is fine; contradicting each other is refused
    assert run_cli([*base, "--settings", toml, "--mount", "soft"], capsys)[0] == 0
    code, _, err = run_cli([*base, "--settings", toml, "--mount", "rigid"], capsys)
    assert_one_line_error(code, err, "--mount rigid contradicts mount = 'soft' in")
    toml.write_text('mount = "rigid"\n')  # said in the file, even if it is the default
    code, _, err = run_cli([*base, "--settings", toml, "--mount", "soft"], capsys)
    assert_one_line_error(code, err, "--mount soft contradicts mount = 'rigid' in")
    toml.write_text("heading_drift = 0.05\n")  # the file silent on the mount: the option's
    assert run_cli([*base, "--settings", toml, "--mount", "soft"], capsys)[0] == 0
    assert read_metadata(out)["mount"].startswith("soft (declared)")
    code, _, err = run_cli([*base, "--mount", "foam"], capsys)
    assert_one_line_error(code, err, "--mount", "'foam'")
    toml.write_text('mount = "foam"\n')
    code, _, err = run_cli([*base, "--settings", toml], capsys)
    assert_one_line_error(code, err, "'mount' must be 'rigid'", "got 'foam'")


def test_evaluate_scores_the_declared_mount_and_keeps_the_other(soft, tmp_path, capsys):
    rec, (a, b, truth) = soft
    js = {}
    for mount in ("rigid", "soft"):
        path = tmp_path / f"{mount}.json"
        args = ["evaluate", a, b, *axis_args(rec), "--truth", truth, "--json", path]
        code, out, err = run_cli([*args, "--mount", mount], capsys)
        assert code == 0, err
        assert f"mount {mount} (declared)" in out
        js[mount] = json.loads(path.read_text())
        assert js[mount]["mount"] == mount
    rows = {m: {r["method"]: r for r in js[m]["rows"]} for m in js}
    other = {m: {r["method"]: r for r in js[m]["other_mount_rows"]} for m in js}
    for method in ("KC", "KC causal"):
        # declared soft = the other of rigid, and the other way round
        soft_kc, rigid_kc = rows["soft"][method], rows["rigid"][method]
        assert soft_kc["mean_deg"] == pytest.approx(
            other["rigid"][f"{method}, mount soft"]["mean_deg"]
        )
        assert rigid_kc["mean_deg"] == pytest.approx(
            other["soft"][f"{method}, mount rigid"]["mean_deg"]
        )
        # on soft tissue the soft mount is nearer the segments, below the heading-oracle floor
        assert soft_kc["mean_deg"] < 0.8 * rigid_kc["mean_deg"]
        assert soft_kc["excess_deg"] < 0 < rigid_kc["excess_deg"]
    assert rows["soft"]["floor"]["mean_deg"] == pytest.approx(rows["rigid"]["floor"]["mean_deg"])


def test_batch_summary_names_the_mount(soft, tmp_path, capsys):
    rec, (a, b, _) = soft
    folder = tmp_path / "in"
    folder.mkdir()
    both = np.column_stack(
        [read_imu_csv(p).t for p in (a,)]
        + [np.column_stack((read_imu_csv(p).gyr, read_imu_csv(p).acc)) for p in (a, b)]
    )
    names = ["t"] + [f"imu{k}_{q}_{c}" for k in (1, 2) for q in ("gyr", "acc") for c in "xyz"]
    np.savetxt(folder / "rec.csv", both, delimiter=",", header=",".join(names), comments="")
    out = tmp_path / "out"
    args = ["batch", folder, *axis_args(rec), "--out-dir", out, "--mount", "soft", "--no-progress"]
    code, _, err = run_cli(args, capsys)
    assert code == 0, err
    summary = (out / "summary.csv").read_text()
    assert "# mount: soft (declared)" in summary
    assert read_metadata(out / "rec.csv")["mount"].startswith("soft (declared)")


def test_stream_writes_the_declared_mounts_quaternion(soft, monkeypatch, capsys):
    from magfree.app.cli import main

    rec = soft[0]
    names = ["t"] + [f"imu{i}_{k}_{c}" for i in (1, 2) for k in ("gyr", "acc") for c in "xyz"]
    rows = np.column_stack((rec.t, rec.gyr1, rec.acc1, rec.gyr2, rec.acc2))
    text = ",".join(names) + "\n" + "\n".join(",".join(map(repr, r)) for r in rows.tolist())
    got = {}
    for mount in ("rigid", "soft"):
        monkeypatch.setattr(sys, "stdin", io.StringIO(text + "\n"))
        code = main(["stream", "--rate", "50", *map(str, axis_args(rec)), "--mount", mount])
        out = capsys.readouterr()
        assert code == 0, out.err
        assert ("mount soft (declared)" in out.err) == (mount == "soft"), out.err  # said once
        assert out.err.count("mount soft") <= 1
        body = out.out.strip().splitlines()[1:]
        got[mount] = np.array([[float(v) for v in ln.split(",")] for ln in body])
    settings = magfree.Settings(mount="soft")
    args = (rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2)
    r = magfree.track(*args, causal=True, settings=settings)
    for mount, q in (("rigid", r.quat_rel), ("soft", r.quat_rel_segments)):
        values = got[mount][:, 4:]
        sign = np.where(np.nansum(values * q, axis=1) < 0, -1.0, 1.0)[:, None]
        assert np.nanmax(np.abs(values * sign - q)) < 1e-6, mount
    np.testing.assert_array_equal(got["rigid"][:, 1], got["soft"][:, 1])  # the joint angle


def test_evaluate_other_mount_is_what_declaring_it_gives_with_online_axes(soft, tmp_path, capsys):
    # axes estimated: the causal tracker projects each sample with the axes in use then, so the
    # other mount's causal figure must be that, not a projection made afterwards with the last
    _, (a, b, truth) = soft
    js = {}
    for mount in ("rigid", "soft"):
        path = tmp_path / f"{mount}.json"
        args = ["evaluate", a, b, "--truth", truth, "--json", path, "--mount", mount]
        code, _, err = run_cli(args, capsys)
        assert code == 0, err
        js[mount] = json.loads(path.read_text())
    rows = {m: {r["method"]: r["mean_deg"] for r in js[m]["rows"]} for m in js}
    other = {m: {r["method"]: r["mean_deg"] for r in js[m]["other_mount_rows"]} for m in js}
    for method in ("KC", "KC causal"):
        assert rows["soft"][method] == pytest.approx(other["rigid"][f"{method}, mount soft"])
        assert rows["rigid"][method] == pytest.approx(other["soft"][f"{method}, mount rigid"])
