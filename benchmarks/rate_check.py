"""Two input checks of issue 13: the sampling rate (``magfree.inputs.timescale``) and "not a
hinge pair" with given axes (``magfree.inputs.hinge_match``): false alarms and detection.

Usage: ``python benchmarks/rate_check.py [--shared PATH] [--seeds N]``

For every pair — DIODEM trial1 (rigid and soft-tissue IMUs, the three hinge pairs),
the OpenAXES circles and circle-200, simulated hinges (default, soft tissue, robot-like;
40 / 100 / 1000 Hz; short ones; with dropouts) — the data are judged at the right rate and at
a claimed rate off by ×2, ×0.5, ×1.25, ×0.8 (the claimed rate = the true one times that
factor; the check should find the scale ``s*`` = the factor). Prints ``s*``, the evidence
``ρ = J(1)/J(s*)`` and the verdict of :func:`magfree.inputs.timescale.judge` per factor, and
the cost per hour of data.

Then, for pairs with hinge axes given (DIODEM with the nominal axes, OpenAXES with (z, z),
simulated hinges with their axes, soft tissue up to twice the usual wobble) and pairs that are
not one hinge (the radius of one OpenAXES circle with the carpus of another, circle-200, two
simulated recordings), the mismatch ``D`` of :func:`magfree.inputs.hinge_match.hinge_match`,
the scalars' RMS, ``D`` with each gyroscope's constant bias fitted (``HingeMatch.debiased``;
simulated robot-like hinges with uncalibrated gyroscopes among the pairs) and whether the pair
is refused.
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

import numpy as np

from magfree.inputs import timescale
from magfree.inputs.hinge_match import hinge_match
from magfree.io.diodem import HINGE_PAIRS
from magfree.io.recording import RecordingSpec, load
from magfree.sim import simulate
from magfree.sim.simulate import simulate_hinge

FACTORS = (1.0, 2.0, 0.5, 1.25, 0.8)


def real_pairs(shared: Path):
    root = shared / "diodem" / "trial1"
    if root.is_dir():
        for kind in ("rigid", "nonrigid"):
            for a, b, _ in HINGE_PAIRS:
                rec = load(RecordingSpec(inputs=(root / f"imu_{kind}.csv",), segments=(a, b)))
                yield f"DIODEM {kind} {a}-{b}", rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate
    for group in ("openaxes", "openaxes-unsynced"):
        for d in sorted((shared / group).glob("circle-*")):
            spec = RecordingSpec(inputs=(d / "imu_radius.csv", d / "imu_carpus.csv"), rate=125.0)
            rec = load(spec)
            yield f"OpenAXES {d.name}", rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate


def _dropouts(x: np.ndarray, rate: float, seed: int) -> np.ndarray:
    """``x`` with ten 0.5-s spans NaN."""
    rng = np.random.default_rng(seed)
    y = x.copy()
    for start in rng.integers(0, len(x) - int(rate), 10):
        y[start : start + int(0.5 * rate)] = np.nan
    return y


SIMS = {
    "default 100 Hz": ({}, 100.0, 60.0),
    "soft tissue": ({"wobble_rms": 0.03}, 100.0, 60.0),
    "robot-like": (dict(simulate.ROBOT_MOTION), 125.0, 37.0),
    "40 Hz": ({}, 40.0, 60.0),
    "1000 Hz": ({}, 1000.0, 30.0),
    "short 15 s": ({}, 100.0, 15.0),
    "seated: base nearly still, soft tissue": (
        {
            "tilt_amplitude": 0.0,
            "heading_amplitude": 0.1,
            "translation_amplitude": 0.0,
            "wobble_rms": 0.03,
        },
        100.0,
        60.0,
    ),
}


def sim_pairs(seeds: int):
    for name, (over, rate, duration) in SIMS.items():
        for seed in range(seeds):
            r = simulate_hinge(duration=duration, rate=rate, seed=seed, **over)
            yield f"sim {name} s{seed}", r.gyr1, r.acc1, r.gyr2, r.acc2, rate
    for seed in range(seeds):
        r = simulate_hinge(duration=60.0, rate=100.0, seed=seed)
        g1, a1 = _dropouts(r.gyr1, 100.0, seed), _dropouts(r.acc1, 100.0, seed)
        yield f"sim dropouts s{seed}", g1, a1, r.gyr2, r.acc2, 100.0


Z = np.array([0.0, 0.0, 1.0])


def axis_pairs(shared: Path, seeds: int):
    """``(name, gyr1, gyr2, axis1, axis2, rate, is a hinge)`` for the hinge-match table."""
    root = shared / "diodem" / "trial1"
    if root.is_dir():
        for kind in ("rigid", "nonrigid"):
            for a, b, axis in HINGE_PAIRS:
                rec = load(RecordingSpec(inputs=(root / f"imu_{kind}.csv",), segments=(a, b)))
                j = np.asarray(axis, dtype=np.float64)
                yield f"DIODEM {kind} {a}-{b}", rec.gyr1, rec.gyr2, j, j, rec.rate, True
    circles = {}
    for group in ("openaxes", "openaxes-unsynced"):
        for d in sorted((shared / group).glob("circle-*")):
            spec = RecordingSpec(inputs=(d / "imu_radius.csv", d / "imu_carpus.csv"), rate=125.0)
            circles[d.name] = load(spec)
    for name, rec in circles.items():
        yield f"OpenAXES {name} (z, z)", rec.gyr1, rec.gyr2, Z, Z, 125.0, name != "circle-200"
    hinges = [n for n in circles if n != "circle-200"]
    for a in hinges:
        for b in hinges:
            if a != b:
                g1, g2 = circles[a].gyr1, circles[b].gyr2
                n = min(len(g1), len(g2))
                yield f"OpenAXES {a} radius + {b} carpus", g1[:n], g2[:n], Z, Z, 125.0, False
    sims = dict(SIMS)
    sims["soft tissue ×2"] = ({"wobble_rms": 0.06}, 100.0, 60.0)
    for name, (over, rate, duration) in sims.items():
        for seed in range(seeds):
            r = simulate_hinge(duration=duration, rate=rate, seed=seed, **over)
            yield f"sim {name} s{seed}", r.gyr1, r.gyr2, r.axis1, r.axis2, rate, True
    seated = {"heading_amplitude": 0.1, "translation_amplitude": 0.0}  # segment 1 nearly still
    for tilt, wobble in ((0.3, 0.06), (0.5, 0.06)):  # (0.0, 0.03): "seated" above
        for seed in range(seeds):
            r = simulate_hinge(
                duration=60.0, rate=100.0, seed=seed, tilt_amplitude=tilt, wobble_rms=wobble,
                **seated,
            )  # fmt: skip
            label = f"sim base nearly still (tilt {tilt}), wobble {wobble} s{seed}"
            yield label, r.gyr1, r.gyr2, r.axis1, r.axis2, 100.0, True
    for seed in (2, 19):  # an uncalibrated gyroscope (about 3 °/s): refused before the bias fit
        over = dict(simulate.ROBOT_MOTION, gyr_bias_std=0.03)
        r = simulate_hinge(duration=37.0, rate=125.0, seed=seed, **over)
        label = f"sim robot-like, gyroscope bias 0.03 s{seed}"
        yield label, r.gyr1, r.gyr2, r.axis1, r.axis2, 125.0, True
    for seed in range(seeds):  # a hinge with wrong axes: not "not a hinge" (other warnings)
        r = simulate_hinge(duration=60.0, rate=100.0, seed=seed)
        yield f"sim axis1 given for both s{seed}", r.gyr1, r.gyr2, r.axis1, r.axis1, 100.0, True
    for seed in range(seeds):
        for name, over, rate, duration in (
            ("default", {}, 100.0, 60.0),
            ("soft-tissue", {"wobble_rms": 0.03}, 100.0, 60.0),
            ("robot-like", dict(simulate.ROBOT_MOTION), 125.0, 37.0),
        ):
            a = simulate_hinge(duration=duration, rate=rate, seed=seed, **over)
            b = simulate_hinge(duration=duration, rate=rate, seed=seed + 100, **over)
            label = f"sim two {name} recordings s{seed}"
            yield label, a.gyr1, b.gyr2, a.axis1, b.axis2, rate, False


def hinge_table(shared: Path, seeds: int) -> None:
    print(
        "\n| pair (axes given) | a hinge | D | D any axes | RMS (rad/s) | steady | D bias fitted "
        "| refused |"
    )
    print("|---|---|---|---|---|---|---|---|")
    spent = seconds = 0.0
    for name, g1, g2, j1, j2, rate, hinge in axis_pairs(shared, seeds):
        t0 = time.perf_counter()
        m = hinge_match(g1, g2, j1, j2, rate)
        spent += time.perf_counter() - t0
        seconds += len(g1) / rate
        if m is None:
            print(f"| {name} | {'yes' if hinge else 'no'} | — | — | — | — | — | not judged |")
            continue
        rms = f"{m.rms[0]:.2f} / {m.rms[1]:.2f}"
        refused = "**yes**" if m.not_a_hinge else "no"
        steady = f"{m.steady[0]:.2f} / {m.steady[1]:.2f}"
        cells = f"{m.mismatch:.2f} | {m.best:.2f} | {rms} | {steady} | {m.debiased:.2f} | {refused}"
        print(f"| {name} | {'yes' if hinge else 'no'} | {cells} |")
    print(f"\ncost: {spent / (seconds / 3600):.2f} s per hour of data (mean over the above)")
    r = simulate_hinge(duration=300.0, rate=100.0, seed=0)
    g1, g2 = np.tile(r.gyr1, (12, 1)), np.tile(r.gyr2, (12, 1))
    t0 = time.perf_counter()
    hinge_match(g1, g2, r.axis1, r.axis2, 100.0)
    print(f"one 1-h hinge recording at 100 Hz: {time.perf_counter() - t0:.2f} s")
    g2 = np.tile(simulate_hinge(duration=300.0, rate=100.0, seed=1).gyr2, (12, 1))
    t0 = time.perf_counter()
    hinge_match(g1, g2, r.axis1, r.axis2, 100.0)
    print(f"... two recordings (the search over any axes): {time.perf_counter() - t0:.2f} s")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--shared", type=Path, default=Path(__file__).parents[1] / "../shared/data")
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    pairs = list(sim_pairs(args.seeds))
    if args.shared.is_dir():
        pairs = list(real_pairs(args.shared)) + pairs
    else:
        print(f"({args.shared} absent: simulated recordings only)")
    head = " | ".join(f"×{f:g}: s* ρ verdict" for f in FACTORS)
    print(f"| recording | {head} |")
    print("|---" * (len(FACTORS) + 1) + "|")
    seconds = spent = 0.0
    for name, g1, a1, g2, a2, rate in pairs:
        cells = []
        for f in FACTORS:
            t0 = time.perf_counter()
            fit = timescale.rate_scale(g1, a1, g2, a2, rate * f)
            spent += time.perf_counter() - t0
            seconds += len(g1) / rate
            if fit is None:
                cells.append("— (not judged)")
                continue
            verdict = timescale.judge(fit)
            cells.append(f"{fit.scale:.2f} {fit.evidence:.2f} {verdict}")
        print(f"| {name} | " + " | ".join(cells) + " |")
    print(f"\ncost: {spent / (seconds / 3600):.2f} s per hour of data (mean over the above)")
    r = simulate_hinge(duration=300.0, rate=100.0, seed=0)
    hour = [np.tile(x, (12, 1)) for x in (r.gyr1, r.acc1, r.gyr2, r.acc2)]
    t0 = time.perf_counter()
    timescale.rate_scale(*hour, 100.0)
    print(f"one 1-h recording at 100 Hz: {time.perf_counter() - t0:.2f} s")
    hinge_table(args.shared, args.seeds)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
