"""Latency of live tracking: from an input sample's arrival to its output, at 100 and 1000 Hz.

Usage: ``python benchmarks/stream_latency.py [--seconds 30] [--rates 100,1000] [--no-stdin]``

- **LSL**: ``magfree lsl-replay`` (its own process) publishes a simulated recording in real time;
  this process runs what ``magfree stream --lsl-in NAME --lsl-out OUT`` runs (the same
  functions) and times each sample from its arrival (the inlet hands it over) to the end of its
  push to the output outlet (formatting of the stdout line included), and from the replay's
  push (the sample's LSL timestamp) to the output push (LSL transport included).
- **stdin**: the functions ``magfree stream`` runs on a line, timed from the line read to its
  output line formatted; and ``magfree stream`` in its own process, fed one CSV line at a time
  at the rate, timed until the output line for it is back (both pipes and two processes'
  scheduling included).

Known axes (the flow that runs once tracking), and axes estimated online (their estimates are
spread over the samples after each refresh instant). Target: median ≤ 1 ms, 99th percentile
≤ 5 ms. LSL stays on this machine in a session of its own.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from pathlib import Path

import numpy as np

NAMES = ["t"] + [f"imu{i}_{k}_{c}" for i in (1, 2) for k in ("gyr", "acc") for c in "xyz"]


def _recording(rate: float, seconds: float):
    from magfree.sim.simulate import simulate_hinge

    return simulate_hinge(duration=seconds, rate=rate, seed=3)


def _write_csv(rec, path: Path) -> None:
    rows = np.column_stack((rec.t, rec.gyr1, rec.acc1, rec.gyr2, rec.acc2))
    np.savetxt(path, rows, delimiter=",", header=",".join(NAMES), comments="", fmt="%.9g")


def _lsl_config() -> None:
    cfg = Path(tempfile.mkdtemp(prefix="magfree-bench-")) / "lsl_api.cfg"
    cfg.write_text(
        "[ports]\nIPv6 = disable\n[multicast]\nResolveScope = machine\n"
        f"[lab]\nSessionID = magfree-bench-{uuid.uuid4().hex}\n[log]\nlevel = -3\n"
    )
    os.environ["LSLAPICFG"] = str(cfg)


def _percentiles(ms: np.ndarray) -> str:
    return (
        f"median {np.median(ms):.3f} ms, 99th {np.percentile(ms, 99):.3f} ms, "
        f"max {ms.max():.2f} ms ({ms.size} samples)"
    )


def lsl_latency(rec, csv: Path, axes: bool) -> tuple[np.ndarray, np.ndarray]:
    """Per sample: arrival → output push, and source push → output push (ms)."""
    import pylsl

    from magfree.app.cli import build_parser
    from magfree.app.livecmd import Sinks, lsl_source
    from magfree.io import lsl

    name = f"bench-{uuid.uuid4().hex[:8]}"
    replay = subprocess.Popen(
        [sys.executable, "-m", "magfree.app.cli", "lsl-replay", str(csv), "--name", name,
         "--wait", "30"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    argv = ["stream", "--lsl-in", name, "--lsl-end-after", "1", "--lsl-out", name + "-out"]
    if axes:
        argv += [
            f"--axis1={','.join(map(str, rec.axis1))}",
            f"--axis2={','.join(map(str, rec.axis2))}",
        ]
    args = build_parser().parse_args(argv)
    quiet = lambda s: None  # noqa: E731
    import magfree.app.livecmd as cmd

    cmd._notify = quiet  # the benchmark's output is its figures
    live, samples = lsl_source(args)
    outlet = lsl.Outlet(args.lsl_out, live.rate, live.source)
    with open(os.devnull, "w") as devnull:
        sys_stdout, sys.stdout = sys.stdout, devnull
        try:
            sinks = Sinks(True, outlet)
            clock = pylsl.local_clock
            arrival, source, done = [], [], []
            for t, raw in samples:
                a = clock()
                sinks.write(live.update(t, raw), None)
                d = clock()
                arrival.append(a)
                source.append(t)
                done.append(d)
        finally:
            sys.stdout = sys_stdout
    replay.wait(timeout=60)
    outlet.close()
    a, s, d = (np.array(x) for x in (arrival, source, done))
    return (d - a) * 1e3, (d - s) * 1e3


def stdin_processing(rec, axes: bool) -> np.ndarray:
    """Per line, in this process: a line read → its output line formatted (ms), the functions
    ``magfree stream`` runs on standard input (no pipes)."""
    import warnings

    from magfree.app.live import LiveTracker, UnitJudge
    from magfree.io.imu import Units
    from magfree.io.stream import format_row, parse_header, read_line
    from magfree.tracking.online import HingeTracker

    fmt = parse_header(",".join(NAMES), Units())
    tracker = HingeTracker(rec.rate, *((rec.axis1, rec.axis2) if axes else ()))
    live = LiveTracker(
        tracker, fmt.factors, "<stdin>", True, UnitJudge(rec.rate, fmt.sensors()), lambda s: None
    )
    rows = np.column_stack((rec.t, rec.gyr1, rec.acc1, rec.gyr2, rec.acc2))
    lines = [",".join(f"{v:.9g}" for v in r) for r in rows.tolist()]
    ms = np.empty(len(lines))
    clock = time.perf_counter
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for k, text in enumerate(lines):
            t0 = clock()
            out = "".join(
                format_row(r) + "\n" for r in live.update(*_fields(read_line(fmt, text, k)))
            )
            ms[k] = clock() - t0
    assert out
    return ms * 1e3


def _fields(line):
    return line.t, line.raw


def stdin_latency(rec, axes: bool) -> np.ndarray:
    """Per line: written → its output line read back (ms), lines paced at the rate."""
    cmd = [sys.executable, "-m", "magfree.app.cli", "stream", "--rate", f"{rec.rate:g}"]
    if axes:
        cmd += ["--axis1", ",".join(map(str, rec.axis1)), "--axis2", ",".join(map(str, rec.axis2))]
    proc = subprocess.Popen(
        cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
        text=True, bufsize=1,
    )  # fmt: skip
    rows = np.column_stack((rec.t, rec.gyr1, rec.acc1, rec.gyr2, rec.acc2))
    lines = [",".join(f"{v:.9g}" for v in r) + "\n" for r in rows.tolist()]
    sent = np.empty(len(lines))
    back = np.empty(len(lines))
    assert proc.stdin is not None and proc.stdout is not None
    proc.stdin.write(",".join(NAMES) + "\n")
    proc.stdout.readline()  # the output header

    def reader():
        for k in range(len(lines)):
            proc.stdout.readline()
            back[k] = time.perf_counter()

    th = threading.Thread(target=reader)
    th.start()
    start = time.perf_counter()
    for k, line in enumerate(lines):
        delay = start + k / rec.rate - time.perf_counter()
        if delay > 0:
            time.sleep(delay)  # no busy wait: the reader thread needs the GIL
        sent[k] = time.perf_counter()
        proc.stdin.write(line)
        proc.stdin.flush()
    th.join()
    proc.stdin.close()
    proc.wait(timeout=30)
    return (back - sent) * 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--rates", default="100,1000")
    ap.add_argument("--no-stdin", action="store_true")
    ap.add_argument("--no-lsl", action="store_true")
    opts = ap.parse_args()
    _lsl_config()
    folder = Path(tempfile.mkdtemp(prefix="magfree-bench-"))
    print("latency (ms): median, 99th percentile, max — target median ≤ 1, 99th ≤ 5")
    for rate in (float(r) for r in opts.rates.split(",")):
        rec = _recording(rate, opts.seconds)
        csv = folder / f"rec{rate:g}.csv"
        _write_csv(rec, csv)
        for axes in (True, False):
            what = "known axes" if axes else "axes estimated online"
            if not opts.no_lsl:
                proc, total = lsl_latency(rec, csv, axes)
                print(f"{rate:g} Hz, {what}, LSL arrival → output push: {_percentiles(proc)}")
                print(f"{rate:g} Hz, {what}, LSL source push → output push: {_percentiles(total)}")
            if not opts.no_stdin:
                ms = stdin_processing(rec, axes)
                print(f"{rate:g} Hz, {what}, stdin line read → output line: {_percentiles(ms)}")
                ms = stdin_latency(rec, axes)
                print(f"{rate:g} Hz, {what}, stdin round trip (pipes): {_percentiles(ms)}")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
