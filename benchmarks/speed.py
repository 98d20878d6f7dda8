"""Speed and memory of magfree against the 6D fusion it builds on and against qmt.

Usage: ``python benchmarks/speed.py [--shared PATH] [--no-qmt] [--quick]``

Prints
- on 1 h recordings (real motion from ../shared/data tiled; simulated at 100 Hz and 1000 Hz): the
  time of the 6D fusion of both sensors alone (VQF offline), of ``track()`` offline and causal,
  of magfree's heading stage alone on the fusion's orientations, and of qmt's
  ``headingCorrection`` (euler_1d, the paper's cost; ``pip install '.[bench]'``) on the same
  orientations, in the same run; and each run's peak memory (its own process);
- a scaling table at 100 Hz: 1 min, 10 min, 1 h, 10 h — time and peak memory;
- streaming: µs per sample through ``HingeTracker.update()`` and samples/s through
  ``update_batch()``;
- the simulator: seconds for ``simulate_hinge()`` of 10 min at 100 Hz;
- the refinement of given axes (``Settings.axes_refine``, on by default): its cost on 1 h of
  ``track()`` offline and causal and in ``update_batch()`` at 100 Hz, with and without it
  alternated in one process, medians of the CPU time of 3 (5) runs, against the targets
  (:data:`REFINE_TARGET`, :data:`BATCH_TARGET`).

Every case runs in a fresh Python process, so the peak resident memory (``ru_maxrss``) is its own;
times are the best of 3 runs (1 for qmt and for the 10 h case).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REFINE_TARGET = 0.25  # the refinement adds at most this share to given-axes tracking
BATCH_TARGET = 0.5e6  # update_batch() with the refinement, samples/s at 100 Hz, at least


# --- inputs ------------------------------------------------------------------------------------


def _tile(arrays, n):
    return [np.ascontiguousarray(np.resize(a, (n, a.shape[1]))) for a in arrays]


def load_input(source: str, minutes: float, shared: Path):
    """(gyr1, acc1, gyr2, acc2, rate, axis1, axis2) of ``minutes`` of ``source`` motion."""
    if source.startswith("sim"):
        from magfree.sim.simulate import simulate_hinge

        rate = float(source[3:])
        base = simulate_hinge(duration=min(600.0, minutes * 60), rate=rate, seed=3)
        n = int(minutes * 60 * rate)
        arrays = _tile((base.gyr1, base.acc1, base.gyr2, base.acc2), n)
        return (*arrays, rate, base.axis1, base.axis2)
    if source == "diodem":
        from magfree.io.diodem import read_diodem

        imu = read_diodem(shared / "data" / "diodem" / "trial1" / "imu_rigid.csv")
        parts = [imu.vector(s, k) for s in ("seg3", "seg4") for k in ("gyr", "acc")]
        n = int(minutes * 60 * imu.rate)
        return (*_tile(parts, n), imu.rate, (0.0, 1.0, 0.0), (0.0, 1.0, 0.0))
    if source == "openaxes":
        root = shared / "data" / "openaxes" / "circle-100"
        cols = []
        for name in ("imu_carpus.csv", "imu_radius.csv"):
            data = np.loadtxt(root / name, delimiter=",", skiprows=1)[:, 1:]
            cols += [data[:, 3:6], data[:, 0:3]]
        n = int(minutes * 60 * 125.0)
        # axes for timing only (the mounting is unknown; accuracy is benchmarks/axes.py's job)
        return (*_tile(cols, n), 125.0, (0.0, 0.0, 1.0), (0.0, 0.0, 1.0))
    raise ValueError(f"unknown source {source!r}")


# --- one case, in its own process ---------------------------------------------------------


def run_case(what: str, source: str, minutes: float, shared: str) -> dict:
    import vqf

    import magfree
    from magfree.stages import heading, joint
    from magfree.stages.hinge import Hinge

    warnings.simplefilter("ignore")
    g1, a1, g2, a2, rate, ax1, ax2 = load_input(source, minutes, Path(shared))
    n = len(g1)
    out = {"what": what, "source": source, "minutes": minutes, "samples": n}
    Ts = 1.0 / rate
    repeats = 1 if what == "qmt" or n > 2_000_000 else 3

    def best_of(job) -> float:  # the least disturbed of a few runs
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            job()
            times.append(time.perf_counter() - t0)
        return min(times)

    if what == "fusion":
        out["seconds"] = best_of(
            lambda: (vqf.offlineVQF(g1, a1, None, Ts), vqf.offlineVQF(g2, a2, None, Ts))
        )
    elif what == "track":
        out["seconds"] = best_of(lambda: magfree.track(g1, a1, g2, a2, rate, ax1, ax2))
    elif what == "track_causal":
        out["seconds"] = best_of(lambda: magfree.track(g1, a1, g2, a2, rate, ax1, ax2, causal=True))
    elif what in ("heading", "qmt"):
        q1 = vqf.offlineVQF(g1, a1, None, Ts)["quat6D"]
        q2 = vqf.offlineVQF(g2, a2, None, Ts)["quat6D"]
        j1 = np.asarray(ax1, float) / np.linalg.norm(ax1)
        j2 = np.asarray(ax2, float) / np.linalg.norm(ax2)
        if what == "heading":
            params = magfree.Settings().heading_params(rate)

            def stage():
                est = heading.estimate_heading(q1, q2, Hinge(j1, j2), params)
                joint.relative_orientation(q1, q2, est.delta)

            out["seconds"] = best_of(stage)
        else:
            import qmt

            t = np.arange(n) / rate
            out["seconds"] = best_of(
                lambda: qmt.headingCorrection(
                    g1, g2, q1, q2, t, j1, None, estSettings={"constraint": "euler_1d"}
                )
            )
    elif what == "refine":
        out.update(_refine_cost(g1, a1, g2, a2, rate, ax1, ax2))
    out["peak_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return out


def _refine_cost(g1, a1, g2, a2, rate, ax1, ax2, repeats: int = 3) -> dict:
    """Median CPU seconds of ``track()`` offline and causal with the refinement of the given
    axes and without (``Settings(axes_refine=False)``), the four alternated in each round."""
    import magfree

    off = magfree.Settings(axes_refine=False)
    times: dict[str, list[float]] = {}
    for _ in range(repeats):
        for causal in (False, True):
            for name, settings in (("with", None), ("without", off)):
                t0 = time.process_time()
                magfree.track(g1, a1, g2, a2, rate, ax1, ax2, causal=causal, settings=settings)
                key = f"{'causal' if causal else 'offline'}_{name}"
                times.setdefault(key, []).append(time.process_time() - t0)
    return {k: float(np.median(v)) for k, v in times.items()}


def _refine_stream(rec, chunk: int, repeats: int = 5) -> tuple[float, float]:
    """Samples per CPU second through ``update_batch()`` in chunks, with the refinement and
    without, alternated; medians of ``repeats``."""
    import magfree

    n = len(rec.t)
    out = []
    for settings in (None, magfree.Settings(axes_refine=False)) * repeats:
        tr = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2, settings)
        t0 = time.process_time()
        for a in range(0, n, chunk):
            b = min(n, a + chunk)
            tr.update_batch(rec.gyr1[a:b], rec.acc1[a:b], rec.gyr2[a:b], rec.acc2[a:b])
        out.append(n / (time.process_time() - t0))
    return float(np.median(out[0::2])), float(np.median(out[1::2]))


def in_subprocess(what: str, source: str, minutes: float, shared: Path) -> dict:
    cmd = [sys.executable, __file__, "--case", what, source, str(minutes), "--shared", str(shared)]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        return {"what": what, "source": source, "error": done.stderr.strip().splitlines()[-1:]}
    return json.loads(done.stdout.strip().splitlines()[-1])


# --- the report ---------------------------------------------------------------------------------


def _fmt(r: dict) -> str:
    if "error" in r:
        return f"{'failed':>10}"
    return f"{r['seconds']:>8.2f} s"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", type=Path, default=HERE.parents[0].parent / "shared")
    ap.add_argument(
        "--no-qmt", action="store_true", help="skip qmt (it takes about a minute per hour)"
    )
    ap.add_argument("--quick", action="store_true", help="10 min instead of 1 h, no 10 h case")
    ap.add_argument(
        "--case", nargs=3, metavar=("WHAT", "SOURCE", "MINUTES"), help=argparse.SUPPRESS
    )
    args = ap.parse_args(argv)
    if args.case:
        what, source, minutes = args.case
        print(json.dumps(run_case(what, source, float(minutes), str(args.shared))))
        return 0

    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, numpy {np.__version__}"
    )
    hour = 10.0 if args.quick else 60.0
    try:
        import qmt  # noqa: F401

        have_qmt = not args.no_qmt
    except ImportError:
        have_qmt = False
    sources = ["sim100", "sim1000"]
    if (args.shared / "data" / "diodem").is_dir():
        sources = ["diodem", "openaxes", *sources]

    print(f"\n## {hour:g} min recordings: seconds (peak memory of the process)")
    head = f"{'input':<10}{'6D fusion':>12}{'track()':>12}{'ratio':>7}{'causal':>12}{'heading':>11}"
    head += f"{'qmt euler_1d':>14}{'qmt/heading':>12}" if have_qmt else ""
    print(head)
    for source in sources:
        r = {
            w: in_subprocess(w, source, hour, args.shared)
            for w in ("fusion", "track", "track_causal", "heading")
        }
        line = f"{source:<10}{_fmt(r['fusion']):>12}{_fmt(r['track']):>12}"
        ok = all("error" not in v for v in r.values())
        line += f"{r['track']['seconds'] / r['fusion']['seconds']:>6.2f}x" if ok else f"{'':>7}"
        line += f"{_fmt(r['track_causal']):>12}{_fmt(r['heading']):>11}"
        if have_qmt and source != "sim1000":
            q = in_subprocess("qmt", source, hour, args.shared)
            line += f"{_fmt(q):>14}"
            if "error" not in q and ok:
                line += f"{q['seconds'] / r['heading']['seconds']:>11.0f}x"
        elif have_qmt:
            line += f"{'(skipped)':>14}"
        print(line + f"   peak {r['track']['peak_mb']:.0f} MB" if ok else line)
    if have_qmt:
        print(
            "heading: magfree's heading stage alone (eq. 2-3, filter, eq. 1) on the fusion's "
            "orientations, the same input qmt gets; sim1000 skips qmt (about 10 min per hour)"
        )

    print("\n## scaling at 100 Hz (simulated motion), offline track()")
    print(f"{'length':<10}{'samples':>12}{'seconds':>10}{'µs/sample':>11}{'peak MB':>10}")
    lengths = [1.0, 10.0] if args.quick else [1.0, 10.0, 60.0, 600.0]
    for minutes in lengths:
        r = in_subprocess("track", "sim100", minutes, args.shared)
        if "error" in r:
            print(f"{minutes:g} min: failed {r['error']}")
            continue
        label = f"{minutes:g} min" if minutes < 60 else f"{minutes / 60:g} h"
        print(
            f"{label:<10}{r['samples']:>12}{r['seconds']:>10.2f}"
            f"{r['seconds'] / r['samples'] * 1e6:>11.2f}{r['peak_mb']:>10.0f}"
        )

    print("\n## streaming (HingeTracker), simulated 100 Hz")
    sys.path.insert(0, str(HERE))
    import streaming
    from magfree.sim.simulate import simulate_hinge

    t0 = time.perf_counter()
    rec = simulate_hinge(duration=600.0, rate=100.0, seed=3)
    sim_s = time.perf_counter() - t0
    amort, p999, worst = streaming.per_sample_speed(rec, 60_000)
    print(
        f"update(): {amort:.1f} µs/sample amortised, 99.9th percentile {p999:.1f} µs, "
        f"worst {worst:.0f} µs"
    )
    for chunk in (1_000, 60_000):
        rate, filters = streaming.batch_throughput(rec, chunk)
        print(
            f"update_batch() in chunks of {chunk}: {rate / 1e6:.2f} M samples/s "
            f"(the two VQF filters alone: {filters / 1e6:.2f} M/s)"
        )
    print(
        f"\n## simulator\nsimulate_hinge(): 10 min at 100 Hz in {sim_s:.2f} s "
        "(vectorised; the test data of every test come from it)"
    )

    print(
        f"\n## the refinement of given axes: {hour:g} min, CPU seconds, medians of 3 "
        f"alternated runs (target: it adds at most {100 * REFINE_TARGET:.0f} %)"
    )
    print(
        f"{'input':<10}{'offline':>10}{'without':>10}{'adds':>8}{'causal':>10}{'without':>10}{'adds':>8}"
    )
    for source in sources[:-1]:  # not 1000 Hz (a minute per round)
        r = in_subprocess("refine", source, hour, args.shared)
        if "error" in r:
            print(f"{source:<10} failed {r['error']}")
            continue
        line = f"{source:<10}"
        for mode in ("offline", "causal"):
            w, wo = r[f"{mode}_with"], r[f"{mode}_without"]
            ok = "" if w / wo - 1 <= REFINE_TARGET else " (!)"
            line += f"{w:>9.2f}s{wo:>9.2f}s{100 * (w / wo - 1):>6.0f}%{ok:<2}"
        print(line)
    for chunk in (1_000, 60_000):
        with_r, without = _refine_stream(rec, chunk)
        met = "met" if with_r >= BATCH_TARGET else "not met"
        print(
            f"update_batch() in chunks of {chunk}, CPU: {with_r / 1e6:.2f} M samples/s with "
            f"the refinement, {without / 1e6:.2f} without (target with it "
            f"≥ {BATCH_TARGET / 1e6:g}: {met})"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
