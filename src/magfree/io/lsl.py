"""Lab Streaming Layer (LSL) in and out, through ``pylsl`` (optional: ``pip install magfree[lsl]``).

- **In**: one stream of 12 channels (sensor 1 gyr x y z, acc x y z, sensor 2 gyr x y z, acc x
  y z), or channels labelled in the stream's description (``imu1_gyr_x``, ``Gyr_X``, … with a
  ``unit``, any order: the names of :mod:`magfree.io.columns`); or one stream per sensor of 6
  channels, paired by their timestamps (:mod:`magfree.io.lslpair`). Timestamps are taken in this
  machine's LSL clock (``proc_clocksync``). The rate is the stream's nominal rate; an irregular
  stream is refused, or resampled onto a regular ``--rate`` grid by linear interpolation.
  A stream that stops sending is reported lost; the inlet reconnects by itself when it returns,
  and the missing samples are a dropout.
- **Out**: :class:`Outlet`, 7 labelled channels ``joint_angle_deg, heading_offset_deg, rating,
  q_w, q_x, q_y, q_z`` (a two-axis joint's 12: both angles and the middle frame
  ``qmid_w..qmid_z``), each sample stamped with its input sample's timestamp.
- :func:`replay`: a recording published in real time as a live stream.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .columns import canonical_unit
from .imu import ColumnMap, SensorColumns, Units, column_map
from .table import Table

Notify = Callable[[str], None]
Sample = tuple[float, list[float]]

OUT_CHANNELS = (
    ("joint_angle_deg", "degrees", "JointAngle"),
    ("heading_offset_deg", "degrees", "HeadingOffset"),
    ("rating", "1", "Rating"),
    ("q_w", "1", "OrientationW"),
    ("q_x", "1", "OrientationX"),
    ("q_y", "1", "OrientationY"),
    ("q_z", "1", "OrientationZ"),
)
OUT_CHANNELS_2DOF = (
    ("angle1_deg", "degrees", "JointAngle"),
    ("angle2_deg", "degrees", "JointAngle"),
    *OUT_CHANNELS[1:],
    ("qmid_w", "1", "OrientationW"),
    ("qmid_x", "1", "OrientationX"),
    ("qmid_y", "1", "OrientationY"),
    ("qmid_z", "1", "OrientationZ"),
)
"""A two-axis joint's channels (``--dof 2``): α about axis1 and β about axis2 for the angle,
and after the quaternion the middle frame ``q_S1_mid = R(axis1, α)`` (scalar first)."""
IN_LABELS = tuple(f"{q}_{c}" for q in ("gyr", "acc") for c in "xyz")
LOST_AFTER = 1.0  # s without a sample: the stream is reported lost
JITTER_GAP = 2.5  # intervals: a longer one is a gap when resampling (as io.timebase)
_CONFIG_FILES = ("lsl_api.cfg", "~/lsl_api/lsl_api.cfg", "/etc/lsl_api/lsl_api.cfg")


def pylsl():
    """The ``pylsl`` module, quiet unless the user configured LSL.

    Raises
    ------
    ValueError
        When pylsl is not installed, naming the extra to install.
    """
    try:
        import pylsl as lsl
    except ImportError as exc:  # pylsl missing, or its liblsl
        raise ValueError(
            f"LSL needs the optional pylsl ({exc}): pip install 'magfree[lsl]'"
        ) from None
    global _configured
    if not _configured:
        _configured = True
        has_config = os.environ.get("LSLAPICFG") or any(
            Path(p).expanduser().is_file() for p in _CONFIG_FILES
        )
        if not has_config:  # liblsl logs every connection on stderr: fatal errors only
            lsl.set_config_content("[log]\nlevel = -3\n")
    return lsl


_configured = False


def _unit(text: str) -> str | None:
    t = text.strip().lower().replace("degrees", "deg").replace("radians", "rad")
    t = t.replace("per second", "/s").replace("**", "^")
    return canonical_unit(t)


def channel_names(info, name: str) -> list[str]:
    """The channel labels of a stream, each with its unit in brackets (``gyr_x [deg/s]``).

    Raises
    ------
    ValueError
        For a unit magfree does not know.
    """
    ch = info.desc().child("channels").child("channel")
    names = []
    while not ch.empty():
        label, unit = ch.child_value("label").strip(), ch.child_value("unit").strip()
        if unit and _unit(unit) is None and label:
            raise ValueError(
                f"LSL stream {name!r}: channel {label!r} has the unit {unit!r}, which magfree "
                "does not know (rad/s, deg/s, m/s^2, g, mg)"
            )
        names.append(f"{label} [{_unit(unit)}]" if unit and label else label)
        ch = ch.next_sibling()
    return names


def stream_columns(info, name: str, units: Units, sensors: tuple[int, ...]) -> list[ColumnMap]:
    """Where the sensors' values are among a stream's channels, and their units.

    ``sensors`` is ``(1, 2)`` for a stream with both sensors, ``(k,)`` for sensor k's own
    stream. Unlabelled channels are taken in the documented order.

    Raises
    ------
    ValueError
        When the channels do not hold the sensors' gyroscope and accelerometer.
    """
    n = info.channel_count()
    names = channel_names(info, name)
    want = 6 * len(sensors)
    if len(names) != n or not any(names):
        if n != want:
            layout = "gyr x y z, acc x y z" + (" of each sensor" if len(sensors) == 2 else "")
            raise ValueError(
                f"LSL stream {name!r} has {n} channels and no channel labels in its "
                f"description: expected {want} ({layout}), or labels such as imu1_gyr_x"
            )
        prefixes = [f"imu{k}_" for k in sensors] if len(sensors) == 2 else [""]
        unit = {"gyr": units.gyr, "acc": units.acc}
        names = [f"{p}{c}" for p in prefixes for c in IN_LABELS]
        names = [f"{c} [{unit[c.split('_')[-2]]}]" if unit[c.split("_")[-2]] else c for c in names]
    table = Table(
        path=Path(f"LSL stream {name!r}"), names=names, data=np.empty((0, n)), first_line=2
    )
    if len(sensors) == 2:
        return [column_map(table, units, 1), column_map(table, units, 2)]
    try:
        return [column_map(table, units, None)]
    except ValueError:
        return [column_map(table, units, sensors[0])]


def resolve(name: str, timeout: float, notify: Notify):
    """The stream info of the LSL stream ``name``.

    Raises
    ------
    ValueError
        When no such stream appears within ``timeout`` s, listing the streams that are there.
    """
    lsl = pylsl()
    found = lsl.resolve_byprop("name", name, minimum=1, timeout=timeout)
    if not found:
        everything = lsl.ContinuousResolver()  # the streams there, for the message
        time.sleep(0.5)
        seen = everything.results()
        listed = ", ".join(
            f"{s.name()!r} ({s.type()}, {s.channel_count()} channels)" for s in seen[:8]
        )
        raise ValueError(
            f"no LSL stream named {name!r} found within {timeout:g} s (--lsl-timeout); "
            + (f"streams seen: {listed}" if seen else "no LSL streams are visible at all")
        )
    if len(found) > 1:
        notify(
            f"{len(found)} LSL streams are named {name!r}: using the one from "
            f"{found[0].hostname()} (source_id {found[0].source_id()!r})"
        )
    return found[0]


@dataclass
class Inlet:
    """One subscribed stream: its inlet, rate, and which channels are the sensors' values."""

    name: str
    inlet: object
    rate: float
    index: list[int]
    factors: list[float]
    sensors: list[SensorColumns]

    @property
    def source(self) -> str:
        """The stream, for messages."""
        return f"LSL stream {self.name!r}"


def open_inlet(
    name: str, timeout: float, units: Units, sensors: tuple[int, ...], notify: Notify
) -> Inlet:
    """Resolve ``name``, check its channels and subscribe (timestamps in this machine's clock)."""
    lsl = pylsl()
    found = resolve(name, timeout, notify)
    inlet = lsl.StreamInlet(found, max_buflen=60, processing_flags=lsl.proc_clocksync, recover=True)
    info = inlet.info(timeout=timeout)  # with the description (a resolved info has none)
    maps = stream_columns(info, name, units, sensors)
    inlet.time_correction(timeout=timeout)  # the first clock offset now, not at the first sample
    names = channel_names(info, name)
    if len(names) != info.channel_count() or not any(names):
        names = [f"channel {i + 1}" for i in range(info.channel_count())]
    index, factors, cols = [], [], []
    source = f"LSL stream {name!r}"
    for k, m in enumerate(maps):
        index += m.gyr + m.acc
        factors += [m.gyr_factor] * 3 + [m.acc_factor] * 3
        label = source + (f" (imu{k + 1}_ channels)" if len(maps) == 2 else "")
        cols.append(SensorColumns.of(label, m, names, k if len(maps) == 2 else sensors[0] - 1))
    return Inlet(name, inlet, float(info.nominal_srate()), index, factors, cols)


def pull(inlet: Inlet, notify: Notify, end_after: float | None, stop=None) -> Iterator[Sample]:
    """The samples of a stream as they arrive: ``(timestamp s, raw values)``.

    A stream silent for ``LOST_AFTER`` s is reported lost (the inlet reconnects by itself when
    it returns; the timestamps then show the gap); with ``end_after`` the generator ends after
    that many seconds of silence after a sample, and when the event ``stop`` is set.
    """
    lsl = pylsl()
    inlet.inlet.open_stream(timeout=LOST_AFTER)  # subscribed only now: the output is ready
    clock, get, index = lsl.local_clock, inlet.inlet.pull_sample, inlet.index
    last = clock()
    lost = started = False
    while stop is None or not stop.is_set():
        x, ts = get(timeout=0.1)
        if ts is None:
            quiet = clock() - last
            if not lost and quiet > LOST_AFTER:
                lost = True
                notify(
                    f"{inlet.source} lost (no sample for {quiet:.1f} s): waiting for it, it "
                    "reconnects by itself; the missing samples will be a dropout (Ctrl-C ends)"
                )
            if end_after is not None and quiet > end_after and started:
                notify(f"{inlet.source}: no sample for {end_after:g} s: stream ended")
                return
            continue
        if lost:
            lost = False
            notify(f"{inlet.source} is back (t = {ts:.3f} s)")
        last = clock()
        started = True
        yield ts, [x[i] for i in index]


def resample(samples: Iterator[Sample], rate: float) -> Iterator[Sample]:
    """Samples at irregular times, linearly interpolated onto a regular ``rate`` grid.

    The grid starts at the first sample; grid instants in an interval of ``JITTER_GAP`` grid
    intervals or more get no sample (the gap is then a dropout downstream). Each grid sample
    comes as soon as the sample after it has arrived.
    """
    dt = 1.0 / rate
    t0 = None
    k = 0
    prev: Sample | None = None
    for t, x in samples:
        if prev is None:
            t0, prev = t, (t, x)
            k = 1
            yield t, x
            continue
        tp, xp = prev
        assert t0 is not None
        if t <= tp:
            yield t, x  # refused downstream, with its time
            continue
        while t0 + k * dt <= t:
            tg = t0 + k * dt
            k += 1
            if t - tp < JITTER_GAP * dt:
                w = (tg - tp) / (t - tp)
                yield tg, [a + w * (b - a) for a, b in zip(xp, x, strict=True)]
        prev = (t, x)


class Outlet:
    """The output as an LSL stream of 7 labelled channels (see :data:`OUT_CHANNELS`; 12 for a
    two-axis joint, :data:`OUT_CHANNELS_2DOF`).

    Parameters
    ----------
    name : str
        Stream name.
    rate : float
        Nominal rate, Hz (the input's).
    source : str
        The input, written into the description.
    dof : int
        1: a hinge; 2: a two-axis joint (both angles and the middle frame).
    mount : str
        The declared mounting (``Settings.mount``): which ``q_S1_S2`` the quaternion channels
        carry, written into the description (``magfree/mount``).
    """

    def __init__(
        self, name: str, rate: float, source: str, dof: int = 1, mount: str = "rigid"
    ) -> None:
        from .results import mount_words

        lsl = pylsl()
        from .. import __version__

        labels = OUT_CHANNELS_2DOF if dof == 2 else OUT_CHANNELS
        info = lsl.StreamInfo(name, "MoCap", len(labels), rate, lsl.cf_double64, f"magfree:{name}")
        desc = info.desc()
        channels = desc.append_child("channels")
        for label, unit, kind in labels:
            ch = channels.append_child("channel")
            ch.append_child_value("label", label)
            ch.append_child_value("unit", unit)
            ch.append_child_value("type", kind)
        meta = desc.append_child("magfree")
        meta.append_child_value("version", __version__)
        meta.append_child_value("input", source)
        meta.append_child_value("quaternion", "q_S1_S2, scalar first: segment 2 in segment 1")
        meta.append_child_value("mount", mount_words(mount, dof))
        self._outlet = lsl.StreamOutlet(info)
        self._push = self._outlet.push_sample

    def push(self, row, stamp: float) -> None:
        """One output row ``(t, α rad, δ rad, rating, q_w, q_x, q_y, q_z)`` stamped ``stamp``
        (a two-axis joint's: ``(t, α, β, δ, ..., qmid_w..qmid_z)``, :func:`stream.split_row`)."""
        from .stream import split_row

        _, angles, delta, rating, q, middle = split_row(row)
        self._push([*map(math.degrees, angles), math.degrees(delta), rating, *q, *middle], stamp)

    def have_consumers(self) -> bool:
        """Whether an inlet is subscribed."""
        return bool(self._outlet.have_consumers())

    def close(self) -> None:
        """Withdraw the stream."""
        self._outlet = self._push = None  # type: ignore[assignment]


def input_outlet(name: str, rate: float, sensors: tuple[int, ...], source_id: str):
    """An outlet for IMU samples: 6 channels per sensor, labelled with units (rad/s, m/s²)."""
    lsl = pylsl()
    prefixes = [f"imu{k}_" for k in sensors] if len(sensors) == 2 else [""]
    labels = [p + c for p in prefixes for c in IN_LABELS]
    info = lsl.StreamInfo(name, "IMU", len(labels), rate, lsl.cf_double64, source_id)
    channels = info.desc().append_child("channels")
    for label in labels:
        ch = channels.append_child("channel")
        ch.append_child_value("label", label)
        ch.append_child_value("unit", "rad/s" if "gyr" in label else "m/s^2")
    return lsl.StreamOutlet(info)


def replay(aligned, name: str, per_sensor: bool = False, loop: bool = False, wait: float = 0.0):
    """Publish a recording in real time: one 12-channel stream, or two (``NAME_imu1/2``).

    Each sample is stamped with the LSL clock at the start plus its time in the recording;
    samples that are NaN in all values are not sent (a gap in the stream). Returns the number
    of samples sent.
    """
    lsl = pylsl()
    data = np.column_stack((aligned.gyr1, aligned.acc1, aligned.gyr2, aligned.acc2))
    t = aligned.t - aligned.t[0]
    if per_sensor:
        outs = [
            input_outlet(f"{name}_imu{k}", aligned.rate, (k,), f"{name}_imu{k}") for k in (1, 2)
        ]
    else:
        outs = [input_outlet(name, aligned.rate, (1, 2), name)]
    if wait > 0:
        for o in outs:
            o.wait_for_consumers(wait)
        time.sleep(0.2)  # a consumer just connected may not take samples at once
    span = t[-1] + 1.0 / aligned.rate
    sent = 0
    rep = 0
    start = lsl.local_clock()
    while True:
        base = start + rep * span
        for k in range(len(t)):
            stamp = base + t[k]
            delay = stamp - lsl.local_clock()
            if delay > 0:
                time.sleep(delay)
            row = data[k]
            if np.isnan(row).all():
                continue
            if per_sensor:
                outs[0].push_sample(row[:6].tolist(), stamp)
                outs[1].push_sample(row[6:].tolist(), stamp)
            else:
                outs[0].push_sample(row.tolist(), stamp)
            sent += 1
        rep += 1
        if not loop:
            time.sleep(0.5)  # the last samples still on their way when the outlet goes
            return sent
