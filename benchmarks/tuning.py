"""The figures behind magfree's tuning constants (the source says why; this says how fast).

Usage: ``python benchmarks/tuning.py``

- ``stages._blocks.SIZE``: eq. (1) (``joint.relative_orientation``) on 60 000 samples in one
  piece and in blocks of 1024 … 16384 samples;
- ``stages._scan.BLOCK``: the offline heading filter (``heading.estimate_heading``, 1 h at
  100 Hz) with doubling-scan blocks of 32 … 512 steps;
- ``tracking.online._FEW_SAMPLES``: µs per sample of ``HingeTracker.update_batch`` on chunks of
  1 … 64 samples against ``update`` per sample;
- ``stages._threads.one_blas_thread``: wall and CPU time of an axis estimate over a full store
  with one BLAS thread and with the library's default;
- ``HingeAxisEstimator.update`` (µs per sample, orientations given) and the time of one step of
  an estimate in progress (``Stepwise.step``), which ``HingeTracker.update`` adds to a sample.

Times are the best of several runs on this machine; compare within one run.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

import magfree
from io_speed import best_of  # benchmarks/ is on the path when run as a script
from magfree.inputs.quality import MagfreeWarning
from magfree.sim.simulate import simulate_hinge
from magfree.stages import _blocks, _scan, fusion, heading, joint
from magfree.stages._threads import one_blas_thread
from magfree.stages.axes import HingeAxisEstimator
from magfree.stages.hinge import Hinge


def best(fn, repeats: int = 5) -> float:
    """Best wall time of ``repeats`` calls of ``fn``, s."""
    return best_of(repeats, fn)


def block_sizes(rec) -> None:
    n = 60_000
    q1 = np.tile(rec.quat1, (n // len(rec.quat1) + 1, 1))[:n]
    q2 = np.tile(rec.quat2, (n // len(rec.quat2) + 1, 1))[:n]
    delta = np.linspace(0.0, 1.0, n)
    print("\n## eq. (1) on 60 000 samples by block size (stages._blocks.SIZE)")
    print("| block | ms |")
    print("|---:|---:|")
    default = _blocks.slices.__defaults__
    try:
        for size in (n, 1024, 2048, 4096, 8192, 16384):
            _blocks.slices.__defaults__ = (size,)
            ms = 1e3 * best(lambda: joint.relative_orientation(q1, q2, delta), 7)
            print(f"| {'one piece' if size == n else size} | {ms:.2f} |")
    finally:
        _blocks.slices.__defaults__ = default
    print(f"(in use: {_blocks.SIZE})")


def scan_blocks(rec) -> None:
    q1, q2 = rec.quat1, rec.quat2
    params = magfree.Settings().heading_params(rec.rate)
    hinge = Hinge(rec.axis1, rec.axis2)
    print("\n## offline heading filter, 1 h at 100 Hz, by scan block (stages._scan.BLOCK)")
    print("| block | ms |")
    print("|---:|---:|")
    default = _scan.BLOCK
    try:
        for size in (32, 64, 128, 256, 512):
            _scan.BLOCK = size
            ms = 1e3 * best(lambda: heading.estimate_heading(q1, q2, hinge, params), 3)
            print(f"| {size} | {ms:.1f} |")
    finally:
        _scan.BLOCK = default
    print(f"(in use: {_scan.BLOCK})")


def few_samples(rec) -> None:
    from magfree.tracking import online

    print("\n## µs per sample: update_batch on small chunks against update (_FEW_SAMPLES)")
    print("| chunk | update_batch | update |")
    print("|---:|---:|---:|")
    n = 2048
    g1, a1, g2, a2 = (x[:n] for x in (rec.gyr1, rec.acc1, rec.gyr2, rec.acc2))
    default = online._FEW_SAMPLES
    try:
        online._FEW_SAMPLES = 0  # the vectorised flow for every chunk size
        for size in (1, 4, 8, 16, 32, 64):

            def batched(size=size):
                tr = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2)
                for a in range(0, n, size):
                    tr.update_batch(
                        g1[a : a + size], a1[a : a + size], g2[a : a + size], a2[a : a + size]
                    )

            def single():
                tr = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2)
                for k in range(n):
                    tr.update(g1[k], a1[k], g2[k], a2[k])

            us_b = 1e6 * best(batched, 3) / n
            us_s = 1e6 * best(single, 3) / n
            print(f"| {size} | {us_b:.1f} | {us_s:.1f} |")
    finally:
        online._FEW_SAMPLES = default
    print(f"(in use: update_batch loops over update below {online._FEW_SAMPLES} samples)")


def axis_estimate(rec) -> None:
    est = HingeAxisEstimator(rec.rate)
    q1 = fusion.fuse(rec.gyr1, rec.acc1, rec.rate, causal=True).quat
    q2 = fusion.fuse(rec.gyr2, rec.acc2, rec.rate, causal=True).quat
    est.update_batch(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, q1, q2)

    def run(context):
        steps = est.estimate_steps()
        steps._context = context  # the step context under test
        steps.run()

    print("\n## one axis estimate over a full store: BLAS threads (stages._threads)")
    print("| BLAS threads | wall ms | CPU ms |")
    print("|---|---:|---:|")
    from contextlib import nullcontext

    for label, context in (("one (in use)", one_blas_thread), ("library default", nullcontext)):
        walls, cpus = [], []
        for _ in range(5):
            w0, c0 = time.perf_counter(), time.process_time()
            run(context)
            walls.append(time.perf_counter() - w0)
            cpus.append(time.process_time() - c0)
        print(f"| {label} | {1e3 * min(walls):.1f} | {1e3 * min(cpus):.1f} |")
    steps = est.estimate_steps()
    worst = 0.0
    while True:
        t0 = time.perf_counter()
        done = steps.step()
        worst = max(worst, time.perf_counter() - t0)
        if done:
            break
    print(f"longest single step of an estimate: {1e3 * worst:.2f} ms")
    fresh = HingeAxisEstimator(rec.rate)
    n = 5000
    rows = [tuple(x[k] for x in (rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, q1, q2)) for k in range(n)]

    def feed():
        for r in rows:
            fresh.update(*r)

    print(f"HingeAxisEstimator.update with orientations: {1e6 * best(feed, 1) / n:.1f} µs/sample")


def main() -> None:
    warnings.simplefilter("ignore", MagfreeWarning)
    rec = simulate_hinge(duration=3600.0, rate=100.0, seed=1)
    short = simulate_hinge(duration=120.0, rate=100.0, seed=1)
    block_sizes(short)
    scan_blocks(rec)
    few_samples(short)
    axis_estimate(short)


if __name__ == "__main__":
    main()
