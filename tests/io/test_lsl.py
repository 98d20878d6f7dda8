"""Lab Streaming Layer through real local outlets and inlets (no mock): the output stream is
``track(causal=True)`` on the same samples, timestamps go through, gaps are dropouts.

LSL is kept to this machine and to a session of its own (an ``lsl_api.cfg`` through
``LSLAPICFG``), so that tests running at the same time on the machine do not see each other.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from contextlib import nullcontext
from pathlib import Path

import numpy as np
import pytest

_CFG = Path(tempfile.mkdtemp(prefix="magfree-lsl-")) / "lsl_api.cfg"
_CFG.write_text(
    "[ports]\nIPv6 = disable\n[multicast]\nResolveScope = machine\n"
    f"[lab]\nSessionID = magfree-tests-{uuid.uuid4().hex}\n[log]\nlevel = -3\n"
)
os.environ["LSLAPICFG"] = str(_CFG)  # before liblsl reads its configuration
pylsl = pytest.importorskip("pylsl")

import magfree  # noqa: E402
from magfree.app.cli import main  # noqa: E402
from magfree.inputs.quality import MagfreeWarning  # noqa: E402
from magfree.io import lsl  # noqa: E402
from magfree.io.imu import Units  # noqa: E402

from .files import recording  # noqa: E402

LABELS = [f"{q}_{c}" for q in ("gyr", "acc") for c in "xyz"]


def _name(what: str) -> str:
    return f"{what}-{uuid.uuid4().hex[:8]}"


def _outlet(name, rate, labels, units):
    info = pylsl.StreamInfo(name, "IMU", len(labels), rate, pylsl.cf_double64, name)
    chans = info.desc().append_child("channels")
    for label, unit in zip(labels, units, strict=True):
        ch = chans.append_child("channel")
        ch.append_child_value("label", label)
        ch.append_child_value("unit", unit)
    return pylsl.StreamOutlet(info)


def _axes(rec):
    return ["--axis1", ",".join(map(str, rec.axis1)), "--axis2", ",".join(map(str, rec.axis2))]


class _Stream(threading.Thread):
    """``magfree stream ARGS`` in-process, in a thread (its exit code in ``.code``)."""

    def __init__(self, args):
        super().__init__(daemon=True)
        self.args, self.code = args, None

    def run(self):
        self.code = main(["stream", *self.args])


def _subscribe(name, timeout=10.0):
    found = pylsl.resolve_byprop("name", name, timeout=timeout)
    assert found, f"output stream {name} not found"
    inlet = pylsl.StreamInlet(found[0], max_buflen=60)
    inlet.open_stream(timeout=timeout)
    return inlet


def _unsubscribe(inlet):
    """Close the test's inlet while the command's outlet still exists: liblsl can crash when an
    outlet is destroyed in the same process while an inlet of it is pulling."""
    inlet.close_stream()
    del inlet


def _collect(inlet, n, timeout=15.0, channels=7):
    values, stamps = [], []
    end = time.monotonic() + timeout
    while len(stamps) < n and time.monotonic() < end:
        chunk, ts = inlet.pull_chunk(timeout=0.2)
        values += chunk
        stamps += ts
    return np.array(values).reshape(-1, channels), np.array(stamps)


def _signals(rec):
    return rec.gyr1, rec.acc1, rec.gyr2, rec.acc2


def _reference(rec, missing1=(), missing2=()):
    arrays = [x.copy() for x in _signals(rec)]
    for k in missing1:
        arrays[0][k] = arrays[1][k] = np.nan
    for k in missing2:
        arrays[2][k] = arrays[3][k] = np.nan
    # the reference's own dropouts are warned of, as they must be
    said = pytest.warns(MagfreeWarning, match="dropout") if missing1 or missing2 else nullcontext()
    with said:
        return magfree.track(*arrays, rec.rate, rec.axis1, rec.axis2, causal=True)


def _assert_equal_to_track(values, r):
    q = values[:, 3:]
    assert np.array_equal(np.isnan(q[:, 0]), np.isnan(r.quat_rel[:, 0]))
    sign = np.where(np.nansum(q * r.quat_rel, axis=1) < 0, -1.0, 1.0)[:, None]
    assert np.nanmax(np.abs(q * sign - r.quat_rel)) <= 1e-6
    ok = np.isfinite(r.joint_angle)
    assert np.allclose(values[ok, 0], np.degrees(r.joint_angle[ok]), atol=1e-6)
    assert np.allclose(values[:, 2], r.rating, atol=1e-9, equal_nan=True)


def test_lsl_in_and_out_equal_track_causal_with_a_gap(capsys):
    rec = recording(duration=20.0, rate=50.0)
    name_in, name_out = _name("in"), _name("out")
    # labelled channels in another order, the gyroscopes in deg/s
    order = [f"imu{k}_{c}" for k in (2, 1) for c in reversed(LABELS)]
    units = ["deg/s" if "gyr" in c else "m/s^2" for c in order]
    outlet = _outlet(name_in, rec.rate, order, units)
    data = {
        f"imu{k}_{q}_{c}": getattr(rec, f"{q}{k}")[:, i] * (180 / np.pi if q == "gyr" else 1.0)
        for k in (1, 2)
        for q in ("gyr", "acc")
        for i, c in enumerate("xyz")
    }
    table = np.column_stack([data[c] for c in order])
    args = ["--lsl-in", name_in, "--lsl-out", name_out, "--no-stdout", *_axes(rec)]
    runner = _Stream([*args, "--lsl-end-after", "1.5"])
    runner.start()
    inlet = _subscribe(name_out)
    assert outlet.wait_for_consumers(10.0)
    t0 = pylsl.local_clock()
    gap = range(400, 450)  # 1 s of the stream missing
    for k in range(len(rec.t)):
        if k not in gap:
            outlet.push_sample(table[k].tolist(), t0 + rec.t[k])
    values, stamps = _collect(inlet, len(rec.t))
    _unsubscribe(inlet)
    runner.join(timeout=20.0)
    err = capsys.readouterr().err
    assert runner.code == 0, err
    assert len(stamps) == len(rec.t)  # one per instant, NaN rows in the gap
    assert np.max(np.abs(stamps - (t0 + rec.t))) < 5e-3  # through LSL's clock sync
    assert np.ptp(stamps - (t0 + rec.t)) < 1e-3
    _assert_equal_to_track(values, _reference(rec, missing1=gap, missing2=gap))
    assert "no samples from t = " in err and "(50 missing at 50 Hz)" in err
    assert np.isnan(values[410:450, 3]).all() and np.isfinite(values[600:, 3]).all()


def test_one_stream_per_sensor_paired_by_timestamps(capsys):
    rec = recording(duration=20.0, rate=50.0)
    a, b, name_out = _name("s1"), _name("s2"), _name("out")
    units = ["rad/s"] * 3 + ["m/s^2"] * 3
    out1, out2 = _outlet(a, rec.rate, LABELS, units), _outlet(b, rec.rate, LABELS, units)
    runner = _Stream(["--lsl-in", f"{a},{b}", "--lsl-out", name_out, "--no-stdout", *_axes(rec)])
    runner.args += ["--lsl-end-after", "1.5"]
    runner.start()
    inlet = _subscribe(name_out)
    assert out1.wait_for_consumers(10.0) and out2.wait_for_consumers(10.0)
    t0 = pylsl.local_clock()
    lost2 = range(300, 310)  # sensor 2 sends nothing there
    for k in range(len(rec.t)):
        out1.push_sample(np.r_[rec.gyr1[k], rec.acc1[k]].tolist(), t0 + rec.t[k])
        if k not in lost2:  # 3 ms after sensor 1
            out2.push_sample(np.r_[rec.gyr2[k], rec.acc2[k]].tolist(), t0 + rec.t[k] + 0.003)
    values, stamps = _collect(inlet, len(rec.t))
    _unsubscribe(inlet)
    runner.join(timeout=20.0)
    err = capsys.readouterr().err
    assert runner.code == 0, err
    assert len(stamps) == len(rec.t)
    assert "ms from" in err and "paired with the nearest" in err
    assert "10 sample(s) of" in err  # sensor 1 samples without sensor 2
    _assert_equal_to_track(values, _reference(rec, missing2=lost2))


def test_a_stream_that_does_not_exist_ends_after_the_timeout(capsys):
    t = time.monotonic()
    code = main(["stream", "--lsl-in", _name("nothing"), "--lsl-timeout", "0.3", "--rate", "50"])
    err = capsys.readouterr().err
    assert code == 1 and "no LSL stream named" in err and "within 0.3 s" in err
    assert time.monotonic() - t < 10.0  # the timeout, the list of streams, a loaded machine


def test_an_irregular_stream_is_refused_with_the_reason(capsys):
    name = _name("irr")
    outlet = _outlet(
        name,
        pylsl.IRREGULAR_RATE,
        [f"imu{k}_{c}" for k in (1, 2) for c in LABELS],
        ["rad/s", "rad/s", "rad/s", "m/s^2", "m/s^2", "m/s^2"] * 2,
    )
    code = main(["stream", "--lsl-in", name, "--lsl-timeout", "5"])
    err = capsys.readouterr().err
    assert code == 1 and "irregular rate" in err and "--rate HZ" in err
    # with --rate: resampled onto a regular grid
    rec = recording(duration=6.0, rate=50.0)
    name_out = _name("out")
    args = ["--lsl-in", name, "--rate", "50", "--lsl-out", name_out, "--no-stdout", *_axes(rec)]
    runner = _Stream([*args, "--lsl-end-after", "1.5"])
    runner.start()
    inlet = _subscribe(name_out)
    assert outlet.wait_for_consumers(10.0)
    jitter = np.random.default_rng(2).uniform(-0.006, 0.006, len(rec.t))
    jitter[0] = 0.0
    t0 = pylsl.local_clock()
    for k in range(len(rec.t)):  # the recording's values at jittered instants
        row = np.r_[rec.gyr1[k], rec.acc1[k], rec.gyr2[k], rec.acc2[k]]
        outlet.push_sample(row.tolist(), t0 + rec.t[k] + jitter[k])
    values, stamps = _collect(inlet, len(rec.t) - 1)
    runner.join(timeout=20.0)
    err = capsys.readouterr().err
    assert runner.code == 0, err
    assert "resampled onto a regular 50 Hz grid" in err
    assert len(stamps) >= len(rec.t) - 2 and np.allclose(np.diff(stamps), 0.02, atol=1e-6)
    assert np.isfinite(values[-100:, 3]).all()


def test_channels_from_labels_units_and_their_errors():
    info = pylsl.StreamInfo("x", "IMU", 7, 100.0, pylsl.cf_float32, "x")
    chans = info.desc().append_child("channels")
    for label, unit in [
        ("Acc_Z", "g"),
        ("Gyr_X", "degrees/s"),
        ("Acc_X", "g"),
        ("temp", "C"),
        ("Gyr_Z", "deg/s"),
        ("Acc_Y", "g"),
        ("Gyr_Y", "deg/s"),
    ][:7]:
        ch = chans.append_child("channel")
        ch.append_child_value("label", label)
        ch.append_child_value("unit", unit if label != "temp" else "")
    (m,) = lsl.stream_columns(info, "x", Units(), (1,))
    assert m.gyr == [1, 6, 4] and m.acc == [2, 5, 0]
    assert m.gyr_unit == "deg/s" and m.acc_unit == "g"
    bare = pylsl.StreamInfo("y", "IMU", 9, 100.0, pylsl.cf_float32, "y")
    with pytest.raises(
        ValueError, match="9 channels and no channel labels in its description: expected 12"
    ):
        lsl.stream_columns(bare, "y", Units(), (1, 2))
    odd = pylsl.StreamInfo("z", "IMU", 6, 100.0, pylsl.cf_float32, "z")
    ch = odd.desc().append_child("channels").append_child("channel")
    ch.append_child_value("label", "gyr_x")
    ch.append_child_value("unit", "furlongs")
    with pytest.raises(ValueError, match="unit 'furlongs'"):
        lsl.channel_names(odd, "z")


def test_replay_lost_stream_reconnects_as_a_dropout_and_ctrl_c_ends_cleanly(tmp_path):
    rec = recording(duration=1.0, rate=50.0)
    names = ["t"] + [f"imu{k}_{q}" for k in (1, 2) for q in LABELS]
    rows = np.column_stack((rec.t, rec.gyr1, rec.acc1, rec.gyr2, rec.acc2))
    path = tmp_path / "rec.csv"
    path.write_text(
        ",".join(names) + "\n" + "\n".join(",".join(map(repr, r)) for r in rows.tolist())
    )
    name = _name("replay")
    cmd = [sys.executable, "-m", "magfree.app.cli"]
    stream = subprocess.Popen(
        [*cmd, "stream", "--lsl-in", name, *_axes(rec)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    replay = [*cmd, "lsl-replay", str(path), "--name", name, "--wait", "30"]
    done = subprocess.run(replay, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert f"published {len(rec.t)} samples at 50 Hz" in done.stdout
    # the stream is gone; it comes back (the same source): the inlet finds it by itself
    back = _outlet(
        name, rec.rate, names[1:], ["rad/s"] * 3 + ["m/s^2"] * 3 + ["rad/s"] * 3 + ["m/s^2"] * 3
    )
    assert back.wait_for_consumers(20.0)
    time.sleep(0.2)
    t0 = pylsl.local_clock()
    for k in range(len(rec.t)):
        back.push_sample(rows[k, 1:].tolist(), t0 + rec.t[k])
    time.sleep(2.0)  # time for the stream to take them all, also on a loaded machine
    stream.send_signal(signal.SIGINT)
    out, err = stream.communicate(timeout=20)
    assert stream.returncode == 0, err
    assert "Traceback" not in err and "interrupted" in err
    assert "lost (no sample for" in err and "is back" in err and "no samples from t = " in err
    lines = out.strip().splitlines()
    assert lines[0].startswith("t,joint_angle_deg")
    got = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    n = len(rec.t)
    assert len(got) > 2 * n  # the first replay, NaN samples while away, the second one
    # LSL's timestamps at 50 Hz; the NaN samples on the old grid, the new stream on its own
    d = np.diff(got[:, 0])
    assert np.sum(np.abs(d - 0.02) > 1e-4) <= 1 and np.all((d > 0.01) & (d < 0.03))
    r = _reference(rec)  # before the stream went away: track(causal=True)
    first = got[:n, 4:]
    assert np.array_equal(np.isnan(first[:, 0]), np.isnan(r.quat_rel[:, 0]))
    sign = np.where(np.nansum(first * r.quat_rel, axis=1) < 0, -1.0, 1.0)[:, None]
    assert np.allclose(first * sign, r.quat_rel, atol=1e-8, equal_nan=True)
    assert np.isnan(got[n + 5 : n + 50, 4]).all()  # a dropout: held 0.1 s, then NaN
    assert np.isfinite(got[-1, 4])  # and tracking again


def _stdin_to_lsl(monkeypatch, rec, extra=(), channels=7):
    """``magfree stream --lsl-out`` on ``rec``'s rows from standard input: the values, stamps and
    stream info the test's inlet received, and the command's exit code."""
    import io

    names = ["t"] + [f"imu{k}_{q}" for k in (1, 2) for q in LABELS]
    rows = np.column_stack((rec.t, rec.gyr1, rec.acc1, rec.gyr2, rec.acc2))
    text = ",".join(names) + "\n" + "\n".join(",".join(map(repr, r)) for r in rows.tolist())
    name_out = _name("out")
    gate, collected = threading.Event(), threading.Event()

    class Lines(io.StringIO):  # the header at once, the samples once the test has subscribed
        def __iter__(self):  # and the end once it has collected them (see _unsubscribe)
            gate.wait(20.0)
            yield from iter(self.readline, "")
            collected.wait(20.0)

    monkeypatch.setattr(sys, "stdin", Lines(text + "\n"))
    runner = _Stream(["--rate", "50", "--lsl-out", name_out, *_axes(rec), *extra])
    runner.start()
    inlet = _subscribe(name_out)
    gate.set()
    values, stamps = _collect(inlet, len(rec.t), channels=channels)
    info = inlet.info()
    _unsubscribe(inlet)
    collected.set()
    runner.join(timeout=20.0)
    return values, stamps, info, runner.code


def _labels(info):
    desc = info.desc().child("channels").child("channel")
    labels = []
    while not desc.empty():
        labels.append(desc.child_value("label"))
        desc = desc.next_sibling()
    return labels


def test_stdin_to_lsl_out_alongside_stdout(monkeypatch, capsys):
    rec = recording(duration=6.0, rate=50.0)
    values, stamps, info, code = _stdin_to_lsl(monkeypatch, rec)
    out = capsys.readouterr()
    assert code == 0, out.err
    assert len(out.out.strip().splitlines()) == len(rec.t) + 1  # stdout as well
    _assert_equal_to_track(values, _reference(rec))
    assert np.all(np.diff(stamps) >= 0)  # stamped with the lines' arrival
    assert _labels(info) == [c for c, _, _ in lsl.OUT_CHANNELS]


# 20 s of motion does not identify the angle between the axes: the given one kept, said
@pytest.mark.filterwarnings("ignore:angle between the joint axes")
def test_dof2_stdin_to_lsl_out_has_both_angles(monkeypatch, capsys):
    from magfree.sim.simulate import simulate_hinge

    rec = simulate_hinge(duration=20.0, rate=50.0, seed=3, dof=2)
    values, _, info, code = _stdin_to_lsl(monkeypatch, rec, ("--dof", "2"), channels=12)
    out = capsys.readouterr()
    assert code == 0, out.err
    assert values.shape == (len(rec.t), 12)
    with pytest.warns(MagfreeWarning, match="found by the global search"):
        r = magfree.track(*_signals(rec), rec.rate, rec.axis1, rec.axis2, causal=True, dof=2)
    ok = np.isfinite(r.joint_angles[:, 0])
    assert ok[-100:].all()
    np.testing.assert_allclose(values[ok, :2], np.degrees(r.joint_angles[ok]), atol=1e-6)
    # per sample (the stream) and per chunk (track) the 2-DoF filters are twins to 1e-6 rad
    np.testing.assert_allclose(values[:, 3], r.rating, atol=1e-5, equal_nan=True)
    # the middle frame R(axis1, α) after the quaternion, as track's quat_middle
    np.testing.assert_allclose(values[ok, 8:], r.quat_middle[ok], atol=1e-6)
    assert _labels(info) == [c for c, _, _ in lsl.OUT_CHANNELS_2DOF]
    assert _labels(info)[8:] == ["qmid_w", "qmid_x", "qmid_y", "qmid_z"]


def test_lsl_out_carries_the_declared_mounts_quaternion(monkeypatch, capsys):
    from magfree.sim.simulate import simulate_hinge

    rec = simulate_hinge(duration=8.0, rate=50.0, seed=4, wobble_rms=0.04)
    values, _, info, code = _stdin_to_lsl(monkeypatch, rec, ("--mount", "soft"))
    out = capsys.readouterr()
    assert code == 0, out.err
    assert info.desc().child("magfree").child_value("mount").startswith("soft (declared)")
    settings = magfree.Settings(mount="soft")
    r = magfree.track(
        *_signals(rec), rec.rate, rec.axis1, rec.axis2, causal=True, settings=settings
    )
    q, ref = values[:, 3:], r.quat_rel_segments
    assert np.array_equal(np.isnan(q[:, 0]), np.isnan(ref[:, 0]))
    sign = np.where(np.nansum(q * ref, axis=1) < 0, -1.0, 1.0)[:, None]
    assert np.nanmax(np.abs(q * sign - ref)) <= 1e-6
    # not eq. (1)'s: the wobble is removed
    assert np.nanmax(np.abs(np.abs(np.nansum(q * r.quat_rel, axis=1)) - 1)) > 1e-5
