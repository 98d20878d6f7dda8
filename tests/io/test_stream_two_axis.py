"""``magfree stream --dof 2``: a two-axis joint's rows, the numbers of ``track --causal``."""

from __future__ import annotations

import io
import sys
import warnings

import numpy as np

import magfree
from magfree.app.cli import main
from magfree.io.results import FILE_COLUMNS_2DOF
from magfree.sim.simulate import simulate_hinge

from .test_stream import _axes, _rows, _text


def _causal(rec, gyr1=None):
    """``track(..., causal=True, dof=2)`` of ``rec`` (its gyroscope 1 replaced by ``gyr1``)."""
    gyr1 = rec.gyr1 if gyr1 is None else gyr1
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", magfree.MagfreeWarning)
        return magfree.track(
            gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2, causal=True, dof=2
        )


def test_dof2_lines_give_both_angles_of_track_causal(monkeypatch, capsys):
    rec = simulate_hinge(duration=20.0, rate=50.0, seed=3, dof=2)
    rows = _rows(rec)
    rows[300:340, 1:4] = np.nan  # a dropout of sensor 1's gyroscope
    lines = _text(rows)
    monkeypatch.setattr(sys, "stdin", io.StringIO("\n".join(lines) + "\n"))
    code = main(["stream", "--rate", "50", *_axes(rec), "--dof", "2"])
    out = capsys.readouterr()
    assert code == 0, out.err
    body = out.out.strip().splitlines()
    assert body[0] == ",".join(FILE_COLUMNS_2DOF)  # the columns of track --dof 2's file
    values = np.array([[float(v) for v in ln.split(",")] for ln in body[1:]])
    assert values.shape == (len(rec.t), 13)
    gyr1 = rec.gyr1.copy()
    gyr1[300:340] = np.nan
    r = _causal(rec, gyr1)
    np.testing.assert_allclose(
        values[:, 1:3], np.degrees(r.joint_angles), atol=1e-3, equal_nan=True
    )
    sign = np.sign(np.nansum(values[:, 5:9] * r.quat_rel, axis=1))[:, None]
    np.testing.assert_allclose(values[:, 5:9] * sign, r.quat_rel, atol=1e-6, equal_nan=True)
    # the middle frame R(axis1, α), as track --causal's quat_middle, NaN where α is
    np.testing.assert_allclose(values[:, 9:], r.quat_middle, atol=1e-6, equal_nan=True)
    ok = np.isfinite(values[:, 1])
    assert ok.sum() > 0.6 * len(ok) and np.isfinite(values[ok, 9:]).all()


def test_dof2_time_gaps_give_nan_rows_of_thirteen_columns(monkeypatch, capsys):
    rec = simulate_hinge(duration=20.0, rate=50.0, seed=3, dof=2)
    lines = _text(_rows(rec))
    lines = lines[:401] + lines[461:]  # 60 samples missing: a gap in the time column
    lines = lines[:701] + lines[704:]  # 3 more: a short one
    monkeypatch.setattr(sys, "stdin", io.StringIO("\n".join(lines) + "\n"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", magfree.MagfreeWarning)
        code = main(["stream", *_axes(rec), "--dof", "2"])
    out = capsys.readouterr()
    assert code == 0, out.err
    values = np.array([[float(v) for v in ln.split(",")] for ln in out.out.splitlines()[1:]])
    assert values.shape == (len(rec.t), 13)
    # the first 0.1 s of a gap is bridged (held), then no output; it starts anew after
    assert np.isnan(values[406:460, 1:3]).all() and np.isfinite(values[-1]).all()
    assert np.isnan(values[406:460, 9:]).all()  # the middle frame too (the long gap's rows)
    r = _causal(rec)
    alpha = np.radians(values[:, 1])
    half = 0.5 * alpha[:, None]
    expect = np.column_stack((np.cos(half[:, 0]), np.sin(half) * r.axis1))
    np.testing.assert_allclose(values[:, 9:], expect, atol=1e-4, equal_nan=True)


def test_dof2_events_name_both_axes_near_vertical(monkeypatch, capsys):
    phases = (("motion", 10.0), ("vertical", 15.0), ("motion", 10.0))
    rec = simulate_hinge(rate=50.0, seed=2, dof=2, phases=phases)
    monkeypatch.setattr(sys, "stdin", io.StringIO("\n".join(_text(_rows(rec))) + "\n"))
    code = main(["stream", "--rate", "50", *_axes(rec), "--dof", "2"])
    err = capsys.readouterr().err
    assert code == 0, err
    assert "(both axes near vertical): held" in err and "hinge axis" not in err


def test_dof2_stream_says_once_when_the_axes_do_not_fit(monkeypatch, capsys):
    import dataclasses

    rec = simulate_hinge(duration=60.0, rate=50.0, seed=1, dof=2)
    swapped = dataclasses.replace(rec, axis1=rec.axis2, axis2=rec.axis1)
    monkeypatch.setattr(sys, "stdin", io.StringIO("\n".join(_text(_rows(rec))) + "\n"))
    code = main(["stream", "--rate", "50", *_axes(swapped), "--dof", "2"])
    err = capsys.readouterr().err
    assert code == 0, err
    # one event line with its time (and no second copy as a Python warning)
    assert err.count("the given joint axes do not fit the motion") == 1
    assert "(the median of the output up to t = " in err


def test_dof2_stream_of_a_contradicted_angle_ends_with_an_error(monkeypatch, capsys):
    # a hinge streamed as a two-axis joint whose axes are 90° apart in the coordinates (124°
    # from the real hinge axis): track --causal refuses it; the stream, which has written its
    # rows already, says so as an event and ends with the reason and exit != 0 (exit 0 before)
    import dataclasses

    rec = simulate_hinge(duration=40.0, rate=50.0, seed=2)
    j2 = np.cross(rec.axis1, [0.3, 0.5, 0.8])
    wrong = dataclasses.replace(rec, axis2=j2 / np.linalg.norm(j2))
    monkeypatch.setattr(sys, "stdin", io.StringIO("\n".join(_text(_rows(rec))) + "\n"))
    code = main(["stream", "--rate", "50", *_axes(wrong), "--dof", "2"])
    err = capsys.readouterr().err
    assert code != 0
    assert err.count("does not fit the motion") == 2  # the event, and the final error
    assert "the output is not to be trusted" in err.splitlines()[-1]
