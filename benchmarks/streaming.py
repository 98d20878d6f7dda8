"""Real-time figures of HingeTracker: speed per sample, throughput, memory, convergence.

Usage: ``python benchmarks/streaming.py [--shared PATH] [--minutes 60]``

- µs per sample through ``update()`` in a Python loop (amortised, 99.9th percentile, worst);
- samples per second through ``update_batch()`` for several chunk sizes;
- traced memory of a tracker while it streams ``--minutes`` of 100 Hz data (flat = bounded);
- causal accuracy and convergence from an unknown start on DIODEM and on simulated recordings:
  seconds of motion until the error (1-s average) stays below 5°, for the relative orientation
  and, on DIODEM, for δ against the heading-oracle δ.
"""

from __future__ import annotations

import argparse
import time
import tracemalloc
import warnings
from pathlib import Path

import numpy as np

import magfree
from magfree.evaluation import evaluate
from magfree.inputs.quality import MagfreeWarning
from magfree.io.diodem import HINGE_PAIRS
from magfree.sim.simulate import simulate_hinge

HERE = Path(__file__).resolve().parent


def per_sample_speed(
    rec, n: int, repeats: int = 3, online_axes: bool = False, settings=None
) -> tuple[float, float, float]:
    """µs per ``update()``: amortised (best of ``repeats`` loops), 99.9th percentile, worst.

    ``online_axes``: the tracker estimates the axes (an estimate every 2 s, then every 4, 8, 16,
    32, 60 s once converged, each spread over the samples after it). ``settings``: the
    tracker's (e.g. ``Settings(mount="soft")``: each sample also projected onto the hinge).
    """
    g1, a1, g2, a2 = (list(x[:n]) for x in (rec.gyr1, rec.acc1, rec.gyr2, rec.acc2))
    axes = () if online_axes else (rec.axis1, rec.axis2)
    best = np.inf
    times = np.empty(n)
    for _ in range(repeats):
        tr = magfree.HingeTracker(rec.rate, *axes, settings)
        up = tr.update
        t_all = time.perf_counter()
        for k in range(n):
            up(g1[k], a1[k], g2[k], a2[k])
        best = min(best, (time.perf_counter() - t_all) / n * 1e6)
    tr = magfree.HingeTracker(rec.rate, *axes, settings)
    up = tr.update
    clock = time.perf_counter_ns
    for k in range(n):  # one more pass, timing each call
        t0 = clock()
        up(g1[k], a1[k], g2[k], a2[k])
        times[k] = clock() - t0
    return best, float(np.percentile(times, 99.9)) / 1e3, float(times.max()) / 1e3


def batch_throughput(rec, chunk: int, repeats: int = 5, settings=None) -> tuple[float, float]:
    """Samples per second through ``update_batch()`` in chunks, and of the two online VQF
    filters alone in the same chunks (the floor under it), best of ``repeats`` each
    (``settings``: the tracker's).

    The two are timed in turns, so that a slow spell of the machine does not fall on one of
    them only.
    """
    import vqf

    n = len(rec.t)
    params = magfree.Settings().fusion.vqf_params()
    best_tracker = best_filters = 0.0
    for _ in range(repeats):
        tr = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2, settings)
        t0 = time.perf_counter()
        for a in range(0, n, chunk):
            b = min(n, a + chunk)
            tr.update_batch(rec.gyr1[a:b], rec.acc1[a:b], rec.gyr2[a:b], rec.acc2[a:b])
        best_tracker = max(best_tracker, n / (time.perf_counter() - t0))
        f1, f2 = vqf.VQF(1.0 / rec.rate, **params), vqf.VQF(1.0 / rec.rate, **params)
        t0 = time.perf_counter()
        for a in range(0, n, chunk):
            b = min(n, a + chunk)
            f1.updateBatch(rec.gyr1[a:b], rec.acc1[a:b])
            f2.updateBatch(rec.gyr2[a:b], rec.acc2[a:b])
        best_filters = max(best_filters, n / (time.perf_counter() - t0))
    return best_tracker, best_filters


def memory_over_stream(minutes: float) -> list[tuple[float, float]]:
    """Traced memory (KiB) of the tracker after each 10 % of a long 100 Hz stream."""
    rec = simulate_hinge(duration=60.0, rate=100.0, seed=1)  # one minute, replayed
    tr = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2)
    n_total = int(minutes * 60 * rec.rate)
    chunk = 100
    tracemalloc.start()
    marks = []
    done = 0
    step = n_total // 10
    while done < n_total:
        a = done % len(rec.t)
        b = min(a + chunk, len(rec.t))
        tr.update_batch(rec.gyr1[a:b], rec.acc1[a:b], rec.gyr2[a:b], rec.acc2[a:b])
        done += b - a
        if done % step < chunk:
            current, _ = tracemalloc.get_traced_memory()
            marks.append((done / rec.rate / 60.0, current / 1024))
    tracemalloc.stop()
    return marks


def convergence_seconds(
    err_deg: np.ndarray, moving: np.ndarray, rate: float, limit: float = 5.0, first: bool = False
) -> float:
    """Seconds of motion until the error, averaged over 1 s, stays below ``limit`` (deg).

    The 1-s average keeps single spikes (which the heading-oracle floor has as well) from
    deciding; samples without truth are left out of the average. With ``first``: until it
    first drops below ``limit``.
    """
    k = max(1, round(float(rate)))
    ok = np.isfinite(err_deg)
    num = np.convolve(np.where(ok, err_deg, 0.0), np.ones(k), "same")
    den = np.convolve(ok.astype(float), np.ones(k), "same")
    smooth = np.divide(num, den, out=np.full(len(num), np.nan), where=den > 0)
    if first:
        good = np.flatnonzero(smooth < limit)
        return float(moving[: good[0]].sum() / rate) if good.size else float("inf")
    bad = np.flatnonzero(smooth >= limit)
    if bad.size == 0:
        return 0.0
    return float(moving[: bad[-1] + 1].sum() / rate)


def diodem_convergence(shared: Path) -> list[tuple[str, str, float, float]]:
    import sys

    sys.path.insert(0, str(HERE))
    import accuracy
    from magfree.io.diodem import read_diodem

    root = shared / "data" / "diodem" / "trial1"
    if not root.is_dir():
        return []
    out = []
    omc = read_diodem(root / "omc.csv")
    for kind in ("rigid", "nonrigid"):
        imu = read_diodem(root / f"imu_{kind}.csv")
        for a, b, axis in HINGE_PAIRS:
            g1, a1 = imu.vector(a, "gyr"), imu.vector(a, "acc")
            g2, a2 = imu.vector(b, "gyr"), imu.vector(b, "acc")
            qt = accuracy.truth_on_imu_timebase(omc, a, b, imu.rate, imu.n)
            r = magfree.track(g1, a1, g2, a2, imu.rate, axis, axis, causal=True)
            err = evaluate.orientation_error_deg(qt, r.quat_rel)
            oracle = evaluate.oracle_heading(r.quat1, r.quat2, qt)
            delta_err = np.degrees(np.abs(np.angle(np.exp(1j * (r.heading_offset - oracle)))))
            moving = (np.linalg.norm(g1, axis=1) + np.linalg.norm(g2, axis=1)) > 0.2
            out.append(
                (
                    kind,
                    f"{a}-{b}",
                    convergence_seconds(err, moving, imu.rate),
                    convergence_seconds(delta_err, moving, imu.rate),
                    convergence_seconds(err, moving, imu.rate, first=True),
                    evaluate.summarize(err, imu.rate).mean,
                )
            )
    return out


def main(argv: list[str] | None = None) -> int:
    warnings.simplefilter("ignore", MagfreeWarning)  # the tables say what matters here
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", type=Path, default=HERE.parents[0].parent / "shared")
    ap.add_argument("--minutes", type=float, default=60.0, help="length of the memory test, min")
    args = ap.parse_args(argv)

    rec = simulate_hinge(duration=600.0, rate=100.0, seed=3)
    print("## HingeTracker.update() in a Python loop (100 Hz data)")
    amort, p999, worst = per_sample_speed(rec, 60_000)
    print(f"amortised {amort:.1f} µs/sample, 99.9th percentile {p999:.1f} µs, worst {worst:.1f} µs")
    soft = magfree.Settings(mount="soft")
    amort, p999, worst = per_sample_speed(rec, 60_000, settings=soft)
    print(
        f"mount soft (each sample projected onto the hinge): amortised {amort:.1f} µs/sample, "
        f"99.9th percentile {p999:.1f} µs, worst {worst:.1f} µs"
    )
    amort, p999, worst = per_sample_speed(rec, 60_000, repeats=1, online_axes=True)
    print(
        f"axes estimated online: amortised {amort:.1f} µs/sample, 99.9th percentile "
        f"{p999:.1f} µs, worst {worst / 1e3:.2f} ms (one step of an axis estimate)"
    )

    print("\n## HingeTracker.update_batch() throughput, 10 min at 100 Hz")
    for chunk in (100, 1_000, 10_000, 60_000):
        tracker, filters = batch_throughput(rec, chunk)
        print(
            f"chunks of {chunk:>6} samples: {tracker / 1e6:.2f} M samples/s "
            f"(the two VQF filters alone: {filters / 1e6:.2f} M/s; tracker's own stages "
            f"{(1 / tracker - 1 / filters) * 1e9:.0f} ns/sample)"
        )
    tracker, filters = batch_throughput(rec, 1_000, settings=magfree.Settings(mount="soft"))
    print(f"mount soft, chunks of   1000 samples: {tracker / 1e6:.2f} M samples/s")

    print(f"\n## traced memory while streaming {args.minutes:g} min at 100 Hz (chunks of 1 s)")
    marks = memory_over_stream(args.minutes)
    print("  ".join(f"{m:.0f} min: {kib:.0f} KiB" for m, kib in marks))

    print("\n## convergence from an unknown start (causal): seconds of motion until the error")
    print("(1-s average) stays below 5°, and the mean error after the first 5 s")
    for seed in range(3):
        sim = simulate_hinge(duration=120.0, rate=100.0, seed=10 + seed)
        r = magfree.track(
            sim.gyr1, sim.acc1, sim.gyr2, sim.acc2, sim.rate, sim.axis1, sim.axis2, causal=True
        )
        err = evaluate.orientation_error_deg(sim.quat_rel, r.quat_rel)
        moving = np.ones(len(err), bool)
        print(
            f"simulated seed {10 + seed}: {convergence_seconds(err, moving, sim.rate):.2f} s, "
            f"mean {evaluate.summarize(err, sim.rate).mean:.2f}°"
        )
    print("DIODEM: the same, and for the heading offset's error against the oracle δ")
    print("(later excursions above 5° are unobservable phases, not the start; 'first' is the")
    print("motion until the orientation error first falls below 5°)")
    for kind, pair, secs, secs_delta, secs_first, mean in diodem_convergence(args.shared):
        print(
            f"DIODEM {kind:<8} {pair}: orientation {secs:.2f} s, δ {secs_delta:.2f} s, "
            f"first {secs_first:.2f} s, mean {mean:.2f}°"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
