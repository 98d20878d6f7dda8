"""``--settings FILE``: the Settings tree from TOML, on every command that tracks."""

from __future__ import annotations

import json

import pytest

import magfree
from magfree.app.settings_file import load_settings
from magfree.io.results import read_metadata

from ..io.files import axis_args, write_pair
from .test_cli import assert_one_line_error, run_cli


def _toml(tmp_path, text, name="settings.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_keys_mirror_the_settings_tree(tmp_path):
    path = _toml(
        tmp_path,
        "heading_drift = 0.05\ngauss_newton_steps = 2\n\n"
        "[fusion]\ntau_acc = 2\nrest_bias_estimation = false\n\n"
        "[axes]\nmax_hinge_residual_deg = 10\nmax_chunks = 32\n",
    )
    s = load_settings(path)
    expected = magfree.Settings(
        heading_drift=0.05,
        gauss_newton_steps=2,
        fusion=magfree.FusionSettings(tau_acc=2.0, rest_bias_estimation=False),
        axes=magfree.AxisSettings(max_hinge_residual_deg=10.0, max_chunks=32),
    )
    assert s == expected
    assert load_settings(_toml(tmp_path, "", "empty.toml")) == magfree.Settings()


@pytest.mark.parametrize(
    ("text", "fragments"),
    [
        ("heading_drfit = 0.05\n", ["unknown key 'heading_drfit'", "heading_drift"]),
        ("[axes]\nmax_residual = 10\n", ["unknown key 'axes.max_residual'"]),
        ("[fusion]\ntau = 3\n", ["unknown key 'fusion.tau'", "fusion.tau_acc"]),
        ("[joint]\nx = 1\n", ["unknown key 'joint'", "[axes]"]),
        ("axes = 3\n", ["'axes' must be a table"]),
        ("heading_drift = 'fast'\n", ["'heading_drift' must be a number"]),
        ("[axes]\nmax_iterations = 2.5\n", ["'axes.max_iterations' must be an integer"]),
        ("[fusion]\nrest_bias_estimation = 1\n", ["'fusion.rest_bias_estimation' must be true"]),
        ("check_units = false\n", ["'check_units' is not a settings-file key", "--no-unit-check"]),
        ("heading_drift = -1\n", ["'heading_drift' must be a positive number, got -1"]),
        ("heading_drift = nan\n", ["'heading_drift' must be a positive number, got nan"]),
        ("axis_refresh_max = 1\n", ["'axis_refresh_max' must be at least axis_refresh"]),
        ("[fusion]\ntau_acc = -2\n", ["'fusion.tau_acc' must be a positive number"]),
        ("[axes]\nmax_chunks = 0\n", ["'axes.max_chunks' must be an integer ≥ 1, got 0"]),
        ("[axes]\nmax_hinge_residual_deg = -3\n", ["'axes.max_hinge_residual_deg' must be"]),
        ("[axes]\nconverged_std_deg = nan\n", ["'axes.converged_std_deg' must be a finite"]),
        ("heading_drift = \n", ["not a valid TOML"]),
    ],
)
def test_a_bad_file_is_one_line_naming_the_file_and_the_key(tmp_path, text, fragments):
    path = _toml(tmp_path, text)
    with pytest.raises(ValueError) as info:
        load_settings(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(str(path))
    for f in fragments:
        assert f in message, message


def test_a_missing_file_is_refused(tmp_path):
    with pytest.raises(ValueError, match="cannot read the settings file"):
        load_settings(tmp_path / "nowhere.toml")


def test_a_binary_file_is_one_line_naming_the_file(tmp_path):
    path = tmp_path / "settings.toml"
    path.write_bytes(b"heading_drift = 0.05\n\xd0\x00\xff\n")
    with pytest.raises(ValueError, match="not UTF-8 text") as info:
        load_settings(path)
    assert str(info.value).startswith(str(path))


def test_whole_numbers_for_float_fields_are_floats(tmp_path):
    s = load_settings(_toml(tmp_path, "heading_drift = 1\n[axes]\nmax_hinge_residual_deg = 10\n"))
    assert type(s.heading_drift) is float and type(s.axes.max_hinge_residual_deg) is float
    assert type(s.axes.max_chunks) is int


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    return write_pair(tmp_path_factory.mktemp("pair"))


def test_track_uses_the_settings_and_records_them(pair, tmp_path, capsys):
    a, b, _ = pair
    out = tmp_path / "out.csv"
    # a fit limit no real motion meets: the given axes are warned of, so the setting arrived
    strict = _toml(tmp_path, "[axes]\nmax_hinge_residual_deg = 0.001\n")
    code, _, err = run_cli(["track", a, b, *axis_args(), "-o", out, "--settings", strict], capsys)
    assert code == 0 and "do not fit the motion" in err, err
    assert read_metadata(out)["settings"] == {"axes.max_hinge_residual_deg": 0.001}
    code, _, err = run_cli(["track", a, b, *axis_args(), "-o", out], capsys)
    assert code == 0 and "do not fit" not in err
    assert read_metadata(out)["settings"] == "magfree.Settings defaults"


def test_evaluate_records_the_settings_in_its_json(pair, tmp_path, capsys):
    a, b, truth = pair
    tuned = _toml(tmp_path, "[fusion]\ntau_acc = 2\n")
    out = tmp_path / "ev.json"
    code, _, err = run_cli(
        ["evaluate", a, b, *axis_args(), "--truth", truth, "--settings", tuned, "--json", out],
        capsys,
    )
    assert code == 0, err
    assert json.loads(out.read_text())["settings"] == {"fusion.tau_acc": 2.0}
    plain = ["evaluate", a, b, *axis_args(), "--truth", truth, "--json", out]
    code, _, err = run_cli(plain, capsys)
    assert code == 0, err
    assert json.loads(out.read_text())["settings"] == "magfree.Settings defaults"


@pytest.mark.parametrize("command", ["track", "evaluate", "batch", "stream"])
def test_every_tracking_command_refuses_an_unknown_key(pair, tmp_path, capsys, command):
    a, b, truth = pair
    bad = _toml(tmp_path, "[axes]\nmax_residual_deg = 10\n")
    args = {
        "track": ["track", a, b, *axis_args(), "-o", tmp_path / "o.csv"],
        "evaluate": ["evaluate", a, b, *axis_args(), "--truth", truth],
        "batch": ["batch", a.parent, *axis_args(), "--out-dir", tmp_path / "r", "--jobs", "1"],
        "stream": ["stream", "--rate", "50", *axis_args()],  # refused before reading stdin
    }[command]
    code, _, err = run_cli([*args, "--settings", bad], capsys)
    assert_one_line_error(code, err, str(bad), "unknown key 'axes.max_residual_deg'")
    assert not (tmp_path / "r").exists()
