"""``--truth-middle``: a two-axis joint's middle frame against its truth in ``evaluate`` and the
report of ``track``."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

import magfree
from magfree.evaluation.middle import middle_errors
from magfree.io.table import write_table

from ..conftest import require_diodem
from ..evaluation.test_middle import middle_chain
from ..io.files import axis_args, write_pair
from .test_cli import assert_one_line_error, run_cli


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    """Two hinges in series (the middle one without a sensor), zero pose q_S1_S2 = 1, and the
    middle segment's truth as a CSV of q_S1_mid."""
    rec = middle_chain(magnetometer=True)
    folder = tmp_path_factory.mktemp("chain")
    a, b, truth = write_pair(folder, rec)
    names = ["t", "q_w", "q_x", "q_y", "q_z"]
    middle = write_table(
        folder / "middle.csv", names, np.column_stack((rec.t, rec.quat_middle)), [6, 9, 9, 9, 9]
    )
    return rec, a, b, truth, middle


def _library(rec, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", magfree.MagfreeWarning)
        return magfree.track(
            rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2, dof=2, **kw
        )


def test_evaluate_scores_the_middle_frame_offline_and_causal(chain, tmp_path, capsys):
    rec, a, b, truth, middle = chain
    js, csv = tmp_path / "e.json", tmp_path / "e.csv"
    args = ["evaluate", a, b, *axis_args(rec), "--truth", truth, "--dof", "2", "--sync", "off"]
    code, stdout, err = run_cli(
        [*args, "--truth-middle", middle, "--json", js, "--csv", csv], capsys
    )
    assert code == 0, err
    assert "middle frame q_S1_mid" in stdout and "joint model" in stdout
    doc = json.loads(js.read_text(encoding="utf-8"))
    rows = {r["method"]: r for r in doc["middle_rows"]}
    assert set(rows) == {"KC", "KC causal", "joint model"}
    assert rows["joint model"]["mean_deg"] < 1e-3  # the simulated chain is the model
    for method, causal in (("KC", False), ("KC causal", True)):
        r = _library(rec, causal=causal)
        want = middle_errors(r, rec.quat_rel, rec.quat_middle).summaries(rec.rate)[0]
        assert rows[method]["mean_deg"] == pytest.approx(want.mean, abs=2e-3)
        assert rows[method]["excess_deg"] == pytest.approx(want.mean, abs=2e-3)
    assert rows["KC"]["mean_deg"] < 0.5 and rows["KC causal"]["mean_deg"] < 1.5
    lines = csv.read_text(encoding="utf-8").splitlines()
    assert any(ln.split(",")[1] == "middle KC causal" for ln in lines)
    # without --truth-middle: no middle rows
    code, stdout, err = run_cli([*args, "--json", js], capsys)
    assert code == 0, err
    assert "middle_rows" not in json.loads(js.read_text(encoding="utf-8"))
    assert "joint model" not in stdout


def test_track_report_names_the_middle_frame_and_its_error(chain, tmp_path, capsys):
    rec, a, b, truth, middle = chain
    png = tmp_path / "r.png"
    args = ["track", a, b, *axis_args(rec), "--dof", "2", "--report", png, "--truth", truth]
    code, stdout, err = run_cli([*args, "--sync", "off", "--truth-middle", middle], capsys)
    assert code == 0, err
    assert png.stat().st_size > 10_000
    (line,) = [ln for ln in stdout.splitlines() if ln.startswith("middle frame q_S1_mid")]
    want = middle_errors(_library(rec), rec.quat_rel, rec.quat_middle).summaries(rec.rate)[0]
    assert f"mean {want.mean:.2f}°" in line and "joint model's limit" in line
    code, stdout, err = run_cli([*args, "--sync", "off"], capsys)  # no middle truth
    assert code == 0, err
    (line,) = [ln for ln in stdout.splitlines() if ln.startswith("middle frame q_S1_mid")]
    assert "truth" not in line


def test_truth_middle_without_truth_or_for_a_hinge_is_a_one_line_error(chain, capsys):
    rec, a, b, truth, middle = chain
    base = ["track", a, b, *axis_args(rec), "-o", "-", "--truth-middle", middle]
    code, _, err = run_cli([*base, "--dof", "2"], capsys)
    assert_one_line_error(code, err, "--truth-middle needs --truth")
    code, _, err = run_cli([*base, "--truth", truth], capsys)
    assert_one_line_error(code, err, "--truth-middle needs --dof 2")
    ev = ["evaluate", a, b, *axis_args(rec), "--truth", truth, "--dof", "2", "--sync", "off"]
    code, _, err = run_cli([*ev, "--truth-middle", "seg3"], capsys)  # a name, but a CSV truth
    assert_one_line_error(code, err, "--truth-middle: seg3: no such file", "DIODEM")
    code, _, err = run_cli([*ev, "--truth-middle", a], capsys)  # a CSV, but not a truth
    assert_one_line_error(code, err, "--truth-middle: ", "no truth column q_w", "middle segment")


def test_evaluate_diodem_middle_segment_from_the_omc_file(capsys):
    root = require_diodem()
    imu, omc = root / "imu_rigid.csv", root / "omc.csv"
    args = ["evaluate", imu, "--format", "diodem", "--segments", "seg3,seg5", "--dof", "2"]
    args += ["--axis1", "0,1,0", "--axis2", "0,0,1", "--truth", omc]
    code, stdout, err = run_cli([*args, "--truth-middle", "seg4"], capsys)
    assert code == 0, err
    table = stdout[stdout.index("joint model") :].splitlines()[1].split()
    # the truth's own α about the nominal axis leaves ~1.0° (issue 15); KC within 2.7°
    model, offline = float(table[-3]), float(table[-7])
    assert 0.5 < model < 1.5 and offline < 2.7
    code, _, err = run_cli([*args, "--truth-middle", "seg9"], capsys)
    assert_one_line_error(code, err, "--truth-middle", "no seg9_quat_w..z")
    code, _, err = run_cli([*args, "--truth-middle", "seg5"], capsys)
    assert_one_line_error(code, err, "one of the sensors' segments")


def test_evaluate_diodem_middle_segment_from_a_csv(tmp_path, capsys):
    # a CSV of q_S1_mid beside a DIODEM omc.csv truth (README: "its name ... or a CSV"): it was
    # taken for a segment name ("no .../mid.csv_quat_w..z columns"); the same figures as seg4
    from magfree import quat
    from magfree.io.truth import read_truth_diodem_file

    root = require_diodem()
    imu, omc = root / "imu_rigid.csv", root / "omc.csv"
    mid = read_truth_diodem_file(omc, ("seg3", "seg4"))
    q = quat.multiply(quat.conj(mid.segments[0]), mid.segments[1])
    path = write_table(
        tmp_path / "mid.csv",
        ["t", "q_w", "q_x", "q_y", "q_z"],
        np.column_stack((mid.t, q)),
        [6, 9, 9, 9, 9],
    )
    args = ["evaluate", imu, "--format", "diodem", "--segments", "seg3,seg5", "--dof", "2"]
    args += ["--axis1", "0,1,0", "--axis2", "0,0,1", "--truth", omc]
    tables = []
    for middle in ("seg4", path):
        code, stdout, err = run_cli([*args, "--truth-middle", middle], capsys)
        assert code == 0, err
        tables.append(stdout[stdout.index("joint model") :].splitlines()[1])
    assert tables[0] == tables[1]


def test_batch_scores_truth_middle_csv_beside_the_truth(chain, tmp_path, capsys):
    import shutil

    rec, a, b, truth, middle = chain
    data = tmp_path / "data"
    for name in ("one", "two", "three"):
        folder = data / name
        folder.mkdir(parents=True)
        for f in (a, b, truth) if name != "three" else (a, b):
            shutil.copy(f, folder / f.name)
        if name != "two":  # the second has no middle segment's truth, the third no truth
            shutil.copy(middle, folder / "truth_middle.csv")
    out = tmp_path / "results"
    args = ["batch", data, *axis_args(rec), "--dof", "2", "--out-dir", out, "--jobs", "1"]
    code, stdout, err = run_cli([*args, "--no-progress", "--sync", "off"], capsys)
    assert code == 0, err
    assert "truth_middle" not in stdout.split("recording")[0]  # not taken for a recording
    lines = [ln for ln in (out / "summary.csv").read_text().splitlines() if ln[0] != "#"]
    rows = {
        r["recording"]: r
        for r in (dict(zip(lines[0].split(","), ln.split(","), strict=True)) for ln in lines[1:])
    }
    assert set(rows) == {"one", "two", "three"}
    # a middle truth without the truth of q_S1_S2 is said, not silently left out
    assert "[three]" in err and "not scored without the truth of q_S1_S2" in err, err
    assert rows["three"]["middle_error_mean_deg"] == "" and rows["three"]["status"] == "ok"
    want = middle_errors(_library(rec), rec.quat_rel, rec.quat_middle).summaries(rec.rate)
    assert float(rows["one"]["middle_error_mean_deg"]) == pytest.approx(want[0].mean, abs=2e-3)
    assert float(rows["one"]["middle_model_mean_deg"]) < 1e-3
    assert rows["two"]["middle_error_mean_deg"] == ""  # no middle truth: no figure
    assert rows["two"]["error_mean_deg"] != ""


def test_a_middle_truth_in_another_convention_is_warned_about(chain, tmp_path, capsys):
    # q_mid_S1 given for q_S1_mid: every middle figure is garbage (~2|α|), exit 0 and no word
    # before; now a warning names the likely cause (evaluate and track alike)
    rec, a, b, truth, middle = chain
    q = rec.quat_middle * np.array([1.0, -1.0, -1.0, -1.0])
    names = ["t", "q_w", "q_x", "q_y", "q_z"]
    inverted = write_table(
        tmp_path / "inverted.csv", names, np.column_stack((rec.t, q)), [6, 9, 9, 9, 9]
    )
    ev = ["evaluate", a, b, *axis_args(rec), "--truth", truth, "--dof", "2", "--sync", "off"]
    tr = ["track", a, b, *axis_args(rec), "--truth", truth, "--dof", "2", "--sync", "off"]
    for args in (ev, [*tr, "-o", tmp_path / "out.csv"]):
        code, _, err = run_cli([*args, "--truth-middle", inverted], capsys)
        assert code == 0, err
        assert err.count("is it q_mid_S1 rather than q_S1_mid?") == 1, err
        code, _, err = run_cli([*args, "--truth-middle", middle], capsys)
        assert code == 0 and "the middle segment's truth is" not in err, err
