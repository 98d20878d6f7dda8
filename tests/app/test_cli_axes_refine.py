"""The refinement of given hinge axes on the command line: printed, in the output file's
metadata, in ``evaluate``'s output and JSON, switched off by a ``--settings`` file."""

from __future__ import annotations

import json

import numpy as np
import pytest

import magfree
from magfree.app.settings_file import load_settings
from magfree.io.results import read_metadata
from magfree.sim.simulate import simulate_hinge

from ..io.files import write_pair
from ..stages.test_axes_refine import tilted
from .test_cli import run_cli


@pytest.fixture(scope="module")
def off_pair(tmp_path_factory):
    """A simulated minute, and axes 2° off its hinge."""
    rec = simulate_hinge(duration=60.0, rate=50.0, seed=3, magnetometer=True)
    a, b, truth = write_pair(tmp_path_factory.mktemp("off"), rec)
    g1, g2 = tilted(rec.axis1, 2.0, 1), tilted(rec.axis2, 2.0, 2)
    axes = [
        "--axis1",
        ",".join(f"{v:.9f}" for v in g1),
        "--axis2",
        ",".join(f"{v:.9f}" for v in g2),
    ]
    return a, b, truth, axes, g1


def test_track_says_it_and_records_it(off_pair, tmp_path, capsys):
    a, b, _, axes, g1 = off_pair
    out = tmp_path / "out.csv"
    png = tmp_path / "report.png"
    code, stdout, err = run_cli(["track", a, b, *axes, "-o", out, "--report", png], capsys)
    assert code == 0 and png.stat().st_size > 0, err
    assert "hinge axes refined from the motion: axis1 moved" in stdout
    meta = read_metadata(out)
    assert meta["axes_source"] == "given, refined from the motion" and meta["axes_refined"]
    assert meta["axes_given"]["axis1_S1"] == pytest.approx(list(g1), abs=1e-6)
    assert all(1.5 < m < 2.5 for m in meta["axes_refine_moved_deg"])
    assert "given axes" in meta["joint_angle_zero"]
    # switched off by a settings file: the given axes, as before
    plain = tmp_path / "plain.toml"
    plain.write_text("axes_refine = false\n", encoding="utf-8")
    assert load_settings(plain) == magfree.Settings(axes_refine=False)
    code, stdout, err = run_cli(["track", a, b, *axes, "-o", out, "--settings", plain], capsys)
    assert code == 0 and "refined" not in stdout, err
    meta = read_metadata(out)
    assert meta["axes_source"] == "given" and not meta["axes_refined"]
    assert meta["settings"] == {"axes_refine": False}
    np.testing.assert_allclose(meta["axis1_S1"], g1, atol=1e-6)


def test_evaluate_prints_it_and_writes_it_to_its_json(off_pair, tmp_path, capsys):
    a, b, truth, axes, _ = off_pair
    js = tmp_path / "ev.json"
    code, stdout, err = run_cli(["evaluate", a, b, *axes, "--truth", truth, "--json", js], capsys)
    assert code == 0, err
    assert "KC: hinge axes refined from the motion" in stdout
    doc = json.loads(js.read_text())["axes_refinement"]
    assert doc["KC"]["axes_refined"] and len(doc["KC"]["axes_refine_moved_deg"]) == 2
    assert "KC causal" in doc


def test_batch_summary_says_how_far_the_given_axes_were_refined(off_pair, tmp_path, capsys):
    import csv
    import shutil

    a, b, _, axes, _ = off_pair
    data = tmp_path / "data" / "off"  # a folder of its own: the batch takes every recording
    data.mkdir(parents=True)
    for f in (a, b):
        shutil.copy(f, data / f.name)
    out = tmp_path / "r"
    args = ["batch", data.parent, *axes, "--out-dir", out, "--jobs", "1"]
    code, _, err = run_cli(args, capsys)
    assert code == 0, err
    text = (out / "summary.csv").read_text()
    assert "# axes_refined_deg: how far the given hinge axes were refined" in text
    rows = list(csv.DictReader(line for line in text.splitlines() if not line.startswith("#")))
    moved = [float(x) for x in rows[0]["axes_refined_deg"].split("/")]
    assert len(rows) == 1 and all(1.5 < m < 2.5 for m in moved)
    code, _, err = run_cli([*args, "--causal", "--force"], capsys)
    assert code == 0, err
    text = (out / "summary.csv").read_text()
    rows = list(csv.DictReader(line for line in text.splitlines() if not line.startswith("#")))
    cell = rows[0]["axes_refined_deg"]
    assert " from " in cell or cell.startswith("kept ("), cell


@pytest.fixture(scope="module")
def turned_pair(tmp_path_factory):
    """A simulated minute, and given axes 12° off its hinge (beyond the refinement's 5°)."""
    rec = simulate_hinge(duration=60.0, rate=100.0, seed=5, magnetometer=True)
    a, b, truth = write_pair(tmp_path_factory.mktemp("turned"), rec)
    g1, g2 = tilted(rec.axis1, 12.0, 15), tilted(rec.axis2, 12.0, 25)
    axes = ["--axis1", ",".join(f"{v:.9f}" for v in g1)]
    axes += ["--axis2", ",".join(f"{v:.9f}" for v in g2)]
    return a, b, truth, axes


@pytest.mark.parametrize("mount", ["rigid", "soft"])
def test_evaluate_says_what_the_declared_mount_says_of_axes_far_off(
    turned_pair, tmp_path, capsys, mount
):
    # evaluate scores both mounts; its refinement lines, JSON and warnings must be the declared
    # mount's, as track's: declared rigid (the default), axes 12° off are "check the axes" (it
    # said "with the soft mount declared, read as sensors that sit turned" and did not warn)
    a, b, truth, axes = turned_pair
    js = tmp_path / "ev.json"
    args = ["evaluate", a, b, *axes, "--truth", truth, "--json", js, "--mount", mount]
    code, stdout, err = run_cli(args, capsys)
    assert code == 0, err
    notes = json.loads(js.read_text())["axes_refinement"]
    for method in ("KC", "KC causal"):
        line = next(s for s in stdout.splitlines() if s.startswith(f"{method}: hinge axes"))
        note = notes[method]["axes_refine_note"]
        if mount == "rigid":
            assert "soft mount" not in line and "check the axes" in line, line
            assert "soft mount" not in note and "check the axes" in note, note
        else:
            assert "turned on the segments" in line and "check the axes" not in line, line
            assert "turned on the segments" in note, note
    warned = "check the axes" in err
    assert warned == (mount == "rigid"), err
