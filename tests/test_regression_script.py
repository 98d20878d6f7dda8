"""benchmarks/regression.py: a saved run compares clean; a changed file fails (tiny case)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "regression.py"


@pytest.fixture(scope="module")
def script():
    spec = importlib.util.spec_from_file_location("magfree_regression_script", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def saved(script, tmp_path_factory):
    path = tmp_path_factory.mktemp("regression") / "ref.npz"
    assert script.main(["--save", str(path), "--quick"]) == 0
    with np.load(path) as f:
        return path, {k: f[k] for k in f.files}


def rewrite(path: Path, arrays: dict, name: str) -> Path:
    out = path.with_name(name)
    np.savez(out, **arrays)
    return out


def test_covers_every_path(saved):
    _, ref = saved
    paths = {k.split("/")[1] for k in ref if k.startswith("tiny/")}
    expected = {"offline", "causal", "update", "update_noaxes", "axes_offline", "axes_causal"}
    expected |= {"offline_noaxes", "causal_noaxes", "batch_1", "batch_7", "batch_mixed"}
    expected |= {"batch_all", "batch_noaxes_all", "6d", "6d_causal", "9d", "9d_causal"}
    assert expected <= paths
    assert not [k for k in ref if k.endswith("__error__")]
    assert ref["tiny/offline/quat_rel"].shape == (800, 4)
    assert "tiny/offline/axes.certainty" in ref  # nested result fields, by introspection
    assert "tiny/batch_7/last_chunk.heading_variance" in ref
    assert "tiny/offline/eval.kc.mean" in ref


def test_compare_with_itself_passes(script, saved, capsys):
    path, _ = saved
    assert script.main(["--compare", str(path), "--quick"]) == 0
    assert "no differences" in capsys.readouterr().out


def test_a_change_fails_unless_allowed(script, saved, capsys):
    path, ref = saved
    changed = dict(ref)
    changed["tiny/causal/joint_angle"] = ref["tiny/causal/joint_angle"] + 1e-9
    bad = rewrite(path, changed, "changed.npz")
    assert script.main(["--compare", str(bad), "--quick"]) == 1
    out = capsys.readouterr().out
    assert "tiny/causal" in out and "FAIL" in out and "joint_angle" in out
    assert script.main(["--compare", str(bad), "--quick", "--allow", "causal/joint_angle"]) == 0
    assert "allowed" in capsys.readouterr().out


def test_nan_pattern_and_missing_fields_fail(script, saved, capsys):
    path, ref = saved
    changed = dict(ref)
    q = ref["tiny/offline/heading_offset"].copy()
    q[10] = np.nan
    changed["tiny/offline/heading_offset"] = q
    del changed["tiny/update/rating"]  # the new run has it: a new field
    bad = rewrite(path, changed, "nan.npz")
    assert script.main(["--compare", str(bad), "--quick"]) == 1
    out = capsys.readouterr().out
    assert "NaN/inf pattern differs at 1 values" in out
    assert "new (not in the reference)" in out


def test_quaternions_compare_up_to_sign(script, saved):
    path, ref = saved
    flipped = dict(ref)
    q = ref["tiny/offline/quat_rel"].copy()
    q[::2] *= -1.0  # the same rotations
    flipped["tiny/offline/quat_rel"] = q
    same = rewrite(path, flipped, "flipped.npz")
    assert script.main(["--compare", str(same), "--quick"]) == 0
