"""Regression check: every tracking path on fixed inputs, saved or compared with a reference.

Usage::

    python benchmarks/regression.py --save REF.npz     # record this checkout's outputs
    python benchmarks/regression.py --compare REF.npz  # recompute, compare; exit 1 on a change
    python benchmarks/regression.py --compare REF.npz --allow 'causal/rating' --allow-file ok.txt

Paths run on each input (``case/path/field`` keys in the file): offline ``track()``,
``track(causal=True)``, ``HingeTracker.update()`` per sample, ``update_batch()`` in chunks of
1, 7, 16, 250, mixed sizes and the whole recording, the axes estimated offline
(``estimate_hinge_axes`` offline and causal, ``track()`` without axes, offline and causal) and
online (``HingeTracker`` without axes, per sample and in chunks), the 6D and 9D baselines
(offline and causal), a ``reference_quat_rel`` zero, and ``magfree.evaluation.evaluate`` figures
(mean /
max error against the truth, the heading-oracle floor) of each. Every field of each result
object is found by introspection (dataclass fields, public properties, public attributes of a
tracker after each sample), so a field a version adds or drops shows up as new / missing. A
function or attribute that one version lacks is recorded as an error entry instead of a crash.

Inputs: simulated recordings (mechanical hinge with magnetometers, soft tissue, dropouts,
rest / vertical-axis phases, 40, 100 and 1000 Hz) and, when ``../shared/data`` exists beside the
project root, DIODEM trial1 (rigid and soft-tissue sensors, three hinge pairs) and OpenAXES
circle-100 (axes unknown); skipped with a message otherwise.

Comparing two commits (e.g. before and after a redesign), from the newer checkout::

    # 1. the reference: this script, run on the older commit's package
    git worktree add /tmp/old <old-commit>
    PYTHONPATH=/tmp/old/src python benchmarks/regression.py --save /tmp/ref_old.npz
    # 2. the newer code against it
    python benchmarks/regression.py --compare /tmp/ref_old.npz [--allow PATTERN ...]

The script prints which ``magfree`` it imported. Compare reports, per path and field, the
largest absolute difference (quaternions up to sign, row by row), NaN / inf pattern mismatches,
shape or text changes and missing / new fields; anything above ``--tol`` (default 1e-12) fails
(exit 1) unless its key matches an ``--allow`` pattern (fnmatch on ``case/path/field``,
``path/field`` or ``field``; ``--allow-file``: one pattern a line, ``#`` comments): then it is
reported as allowed. ``-v`` prints every field, not only those that differ.
"""

from __future__ import annotations

import argparse
import dataclasses
import fnmatch
import subprocess
import sys
import time
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

import magfree

ROOT = Path(__file__).resolve().parents[1]
CHUNKS: dict[str, object] = {"1": 1, "7": 7, "16": 16, "250": 250, "mixed": (3, 50, 17, 400, 1)}
NONE = "<None>"  # how a None value is stored
ERROR = "__error__"  # field holding the error of a path that could not run


# --- recording the outputs -------------------------------------------------------------------


def flatten(obj: object, prefix: str = "") -> dict[str, np.ndarray]:
    """Every field of a result object as arrays, by introspection; nested results dotted."""
    out: dict[str, np.ndarray] = {}
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        names = [f.name for f in dataclasses.fields(obj)]
        names += [
            n
            for n, v in vars(type(obj)).items()
            if isinstance(v, property) and not n.startswith("_") and n not in names
        ]
        for name in names:
            try:
                value = getattr(obj, name)
            except Exception as e:  # a property that fails is recorded, not fatal
                out[prefix + name + "." + ERROR] = np.array(f"{type(e).__name__}: {e}")
                continue
            out.update(flatten(value, prefix + name + "."))
        return out
    key = prefix[:-1] if prefix.endswith(".") else prefix
    out[key] = as_array(obj)
    return out


def as_array(value: object) -> np.ndarray:
    """A value as a numpy array numpy can save without pickling (text for the rest)."""
    if value is None:
        return np.array(NONE)
    if isinstance(value, str):
        return np.array(value)
    if isinstance(value, (tuple, list)) and all(isinstance(v, str) for v in value):
        return np.array(list(value), dtype=str) if value else np.zeros(0, dtype="<U1")
    try:
        a = np.asarray(value)
    except Exception:
        return np.array(repr(value))
    if a.dtype == object:
        return np.array(repr(value))
    return a


def tracker_state(tr: object) -> dict[str, object]:
    """Public non-callable attributes of a tracker (numbers, arrays, results)."""
    state = {}
    for name, value in vars(tr).items():
        if name.startswith("_") or callable(value):
            continue
        state[name] = value
    for name, v in vars(type(tr)).items():
        if isinstance(v, property) and not name.startswith("_"):
            try:
                state[name] = getattr(tr, name)
            except Exception as e:
                state[name] = f"{type(e).__name__}: {e}"
    return state


def run_update(rec: dict, axes: bool) -> dict[str, np.ndarray]:
    """HingeTracker.update() per sample: the returned q and the public attributes per sample."""
    tr = new_tracker(rec, axes)
    per_sample: dict[str, list] = {}
    returned = []
    g1, a1, g2, a2 = rec["gyr1"], rec["acc1"], rec["gyr2"], rec["acc2"]
    for k in range(len(g1)):
        returned.append(np.array(tr.update(g1[k], a1[k], g2[k], a2[k]), dtype=float))
        for name, value in tracker_state(tr).items():
            if isinstance(value, (int, float, bool, np.number, np.bool_, np.ndarray)):
                per_sample.setdefault(name, []).append(np.array(value))
    out = {"returned_quat": np.array(returned)}
    for name, values in per_sample.items():
        out[name] = stack(values)
    out.update(final_state(tr))
    return out


def stack(values: list) -> np.ndarray:
    try:
        return np.stack(values)
    except ValueError:  # shapes changed along the way (e.g. an attribute set later)
        return np.array([repr(v) for v in values])


def final_state(tr: object) -> dict[str, np.ndarray]:
    """Non-scalar end state of a tracker (axis estimate, ...), under ``final.``."""
    out = {}
    for name, value in tracker_state(tr).items():
        if name == "last_chunk":
            continue
        if value is None or dataclasses.is_dataclass(value):
            out.update(flatten(value, f"final.{name}."))
    return out


def run_batch(rec: dict, axes: bool, sizes: object) -> dict[str, np.ndarray]:
    """HingeTracker.update_batch() in chunks: returned q, last_chunk fields, end state."""
    tr = new_tracker(rec, axes)
    n = len(rec["gyr1"])
    cycle = sizes if isinstance(sizes, tuple) else (sizes,)
    parts: dict[str, list] = {}
    a, i = 0, 0
    while a < n:
        b = min(n, a + (cycle[i % len(cycle)] or n))
        i += 1
        q = tr.update_batch(*(rec[k][a:b] for k in ("gyr1", "acc1", "gyr2", "acc2")))
        parts.setdefault("returned_quat", []).append(np.asarray(q, dtype=float))
        for name, value in flatten(getattr(tr, "last_chunk", None), "last_chunk.").items():
            parts.setdefault(name, []).append(value)
        a = b
    out = {}
    for name, values in parts.items():
        try:
            out[name] = np.concatenate(values)
        except ValueError:
            out[name] = np.array([repr(v) for v in values])
    out.update(final_state(tr))
    for name, value in tracker_state(tr).items():  # scalar end state
        if isinstance(value, (int, float, bool, np.number, np.ndarray)):
            out[f"final.{name}"] = np.asarray(value)
    return out


def new_tracker(rec: dict, axes: bool):
    if axes:
        return magfree.HingeTracker(rec["rate"], axis1=rec["axis1"], axis2=rec["axis2"])
    return magfree.HingeTracker(rec["rate"])


def imu(rec: dict) -> tuple:
    return rec["gyr1"], rec["acc1"], rec["gyr2"], rec["acc2"], rec["rate"]


def paths(rec: dict, full: bool) -> Iterator[tuple[str, Callable[[], object]]]:
    """(name, thunk) of every tracking path for a recording."""
    ax = {"axis1": rec["axis1"], "axis2": rec["axis2"]}
    yield "offline", lambda: magfree.track(*imu(rec), **ax)
    yield "causal", lambda: magfree.track(*imu(rec), causal=True, **ax)
    yield "update", lambda: run_update(rec, axes=True)
    batch_sizes = {**CHUNKS, "all": 0} if full else {"7": 7, "250": 250, "all": 0}
    for label, size in batch_sizes.items():
        yield f"batch_{label}", lambda size=size: run_batch(rec, True, size)
    if rec.get("q_ref") is not None:
        yield (
            "offline_zero",
            lambda: magfree.track(*imu(rec), reference_quat_rel=rec["q_ref"], **ax),
        )
    yield "axes_offline", lambda: magfree.estimate_hinge_axes(*imu(rec), warn=False)
    yield "axes_causal", lambda: magfree.estimate_hinge_axes(*imu(rec), causal=True, warn=False)
    yield "offline_noaxes", lambda: magfree.track(*imu(rec))
    yield "causal_noaxes", lambda: magfree.track(*imu(rec), causal=True)
    if full:
        yield "update_noaxes", lambda: run_update(rec, axes=False)
    yield "batch_noaxes_250", lambda: run_batch(rec, False, 250)
    yield "batch_noaxes_all", lambda: run_batch(rec, False, 0)
    if rec.get("q0") is not None:
        for causal in (False, True):
            yield (
                f"6d{'_causal' * causal}",
                lambda c=causal: magfree.track(
                    *imu(rec), method="6d", initial_quat_rel=rec["q0"], causal=c, **ax
                ),
            )
    yield from rec.get("extra", ())
    if rec.get("mag1") is not None:
        for causal in (False, True):
            yield (
                f"9d{'_causal' * causal}",
                lambda c=causal: magfree.track(
                    *imu(rec), method="9d", mag1=rec["mag1"], mag2=rec["mag2"], causal=c, **ax
                ),
            )


def figures(out: dict[str, np.ndarray], truth: np.ndarray | None, rate: float) -> dict:
    """``magfree.evaluation.evaluate`` figures of a path's q_S1_S2 against the truth and floor."""
    if truth is None:
        return {}
    ev = magfree.evaluation.evaluate
    res = {}
    q = out.get("quat_rel", out.get("returned_quat"))
    if q is None or q.shape != truth.shape:
        return res
    for name, qe in (("kc", q), ("floor", oracle(out, truth))):
        if qe is None:
            continue
        s = ev.summarize(ev.orientation_error_deg(truth, qe), rate)
        res.update(flatten(s, f"eval.{name}."))
    s = ev.summarize(ev.magnitude_error_deg(truth, q), rate)
    res.update(flatten(s, "eval.magnitude."))
    return res


def oracle(out: dict[str, np.ndarray], truth: np.ndarray) -> np.ndarray | None:
    q1 = out.get("quat1", out.get("last_chunk.quat1"))
    q2 = out.get("quat2", out.get("last_chunk.quat2"))
    if q1 is None or q2 is None or q1.shape != truth.shape:
        return None
    return magfree.evaluation.evaluate.oracle_quat_rel(q1, q2, truth)


def run_case(name: str, rec: dict, full: bool) -> dict[str, np.ndarray]:
    """All paths of one recording, as ``case/path/field`` arrays."""
    out: dict[str, np.ndarray] = {}
    for path, thunk in paths(rec, full):
        key = f"{name}/{path}/"
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                value = thunk()
            except Exception as e:  # API drift or a refusal: recorded, compared like a field
                out[key + ERROR] = np.array(f"{type(e).__name__}: {e}")
                continue
        fields = value if isinstance(value, dict) else flatten(value)
        try:
            fields.update(figures(fields, rec.get("truth"), rec["rate"]))
        except Exception as e:
            fields["eval." + ERROR] = np.array(f"{type(e).__name__}: {e}")
        fields["issued_warnings"] = as_array(
            [f"{w.category.__name__}: {w.message}" for w in caught]
        )
        out.update({key + k: v for k, v in fields.items()})
    return out


# --- inputs ----------------------------------------------------------------------------------


def simulated(quick: bool) -> Iterator[tuple[str, dict, bool]]:
    """(name, recording, full) of the simulated inputs; ``quick``: one tiny one."""
    from magfree.sim.simulate import simulate_hinge

    def pack(r, **extra) -> dict:
        d = {k: getattr(r, k) for k in ("gyr1", "acc1", "gyr2", "acc2", "rate", "axis1", "axis2")}
        d.update(truth=r.quat_rel, q0=r.quat_rel[0], q_ref=r.quat_rel[len(r.t) // 2])
        d.update(mag1=r.mag1, mag2=r.mag2)
        d.update(extra)
        return d

    if quick:
        yield "tiny", pack(simulate_hinge(16.0, rate=50.0, seed=3, magnetometer=True)), True
        return
    yield "mech100", pack(simulate_hinge(60.0, rate=100.0, seed=1, magnetometer=True)), True
    yield "soft100", pack(simulate_hinge(60.0, rate=100.0, seed=2, wobble_rms=0.03)), False
    r = simulate_hinge(30.0, rate=100.0, seed=4)
    g1, g2, a2 = r.gyr1.copy(), r.gyr2.copy(), r.acc2.copy()
    g1[500:505] = np.nan  # 0.05 s: bridged
    g2[1200:1260] = np.nan  # 0.6 s: a gap, restart
    a2[2000:2003, 1] = np.nan  # one component only
    g1[2600:2700] = np.nan  # 1 s in sensor 1
    yield "dropout100", pack(r, gyr1=g1, gyr2=g2, acc2=a2), True
    phases = (("motion", 12.0), ("rest", 6.0), ("vertical", 8.0), ("motion", 14.0))
    yield "phases40", pack(simulate_hinge(rate=40.0, seed=5, phases=phases)), True
    yield "hz1000", pack(simulate_hinge(6.0, rate=1000.0, seed=6)), False


def shared(data: Path) -> Iterator[tuple[str, dict, bool]]:
    """DIODEM trial1 (rigid, soft) hinge pairs and OpenAXES circle-100, when present."""
    trial = data / "diodem" / "trial1"
    if (trial / "imu_rigid.csv").is_file():
        from magfree.io.diodem import read_diodem

        omc = read_diodem(trial / "omc.csv")
        t_omc = np.arange(omc.n) / omc.rate
        pairs = (("seg2", "seg3", (1.0, 0, 0)), ("seg3", "seg4", (0, 1.0, 0)))
        pairs += (("seg4", "seg5", (0, 0, 1.0)),)
        for kind in ("rigid", "nonrigid"):
            f = read_diodem(trial / f"imu_{kind}.csv")
            segs = [f"seg{k}" for k in range(1, 6)]

            def offset(f=f, segs=segs):  # the truth's time offset, as `evaluate --sync auto`
                return magfree.evaluation.sync.estimate_truth_offset(
                    [f.vector(s, "gyr") for s in segs],
                    [omc.quat(s) for s in segs],
                    f.rate,
                    t_truth=t_omc,
                )

            t = np.arange(f.n) / f.rate + 0.0286  # the truth's fixed offset (data README)
            for a, b, axis in pairs:
                qt = magfree.quat.multiply(
                    magfree.quat.conj(magfree.quat.resample(t_omc, omc.quat(a), t)),
                    magfree.quat.resample(t_omc, omc.quat(b), t),
                )
                first = int(np.argmax(np.isfinite(qt).all(axis=1)))
                rec = {"gyr1": f.vector(a, "gyr"), "acc1": f.vector(a, "acc")}
                rec.update(gyr2=f.vector(b, "gyr"), acc2=f.vector(b, "acc"), rate=f.rate)
                rec.update(axis1=np.array(axis), axis2=np.array(axis), truth=qt)
                rec.update(mag1=f.vector(a, "mag"), mag2=f.vector(b, "mag"))
                rec.update(q0=qt[first] if first == 0 else None, q_ref=None)
                rec["extra"] = [("truth_offset", offset)] if a == "seg2" else []
                yield f"diodem_{kind}_{a}{b}", rec, kind == "rigid" and a == "seg2"
    else:
        print(f"DIODEM: no recordings at {trial}; skipped")
    circle = data / "openaxes" / "circle-100"
    if (circle / "imu_carpus.csv").is_file():

        def table(name: str) -> np.ndarray:
            return np.loadtxt(circle / name, delimiter=",", skiprows=1)

        r, c = table("imu_radius.csv")[:, 1:], table("imu_carpus.csv")[:, 1:]
        rec = {"gyr1": r[:, 3:6], "acc1": r[:, 0:3], "gyr2": c[:, 3:6], "acc2": c[:, 0:3]}
        # the mounting is unknown: tracked with the axes estimated offline (fixed here)
        axes = magfree.estimate_hinge_axes(*(rec[k] for k in rec), 125.0, warn=False)
        rec.update(rate=125.0, axis1=axes.axis1, axis2=axes.axis2, q0=None, q_ref=None)
        rec.update(mag1=None, truth=None)
        yield "openaxes_circle100", rec, False
    else:
        print(f"OpenAXES: no recordings at {circle}; skipped")


# --- comparing ---------------------------------------------------------------------------------


def difference(key: str, a: np.ndarray, b: np.ndarray) -> tuple[float, str]:
    """(max abs difference, note) of reference ``a`` and new ``b``; inf for a mismatch."""
    if a.dtype.kind in "USO" or b.dtype.kind in "USO":
        if a.shape == b.shape and a.dtype.kind == b.dtype.kind and np.array_equal(a, b):
            return 0.0, ""
        return np.inf, f"text differs: {short(a)} -> {short(b)}"
    if a.shape != b.shape:
        return np.inf, f"shape {a.shape} -> {b.shape}"
    a, b = a.astype(float), b.astype(float)
    odd = ~np.isfinite(a) | ~np.isfinite(b)
    same_odd = (np.isnan(a) & np.isnan(b)) | (np.isinf(a) & (a == b))
    mismatch = int(np.count_nonzero(odd & ~same_odd))
    if mismatch:
        return np.inf, f"NaN/inf pattern differs at {mismatch} values"
    field = key.rsplit("/", 1)[-1]
    a, b = np.where(odd, 0.0, a), np.where(odd, 0.0, b)
    d = np.abs(a - b)
    if "quat" in field and a.ndim >= 1 and a.shape[-1] == 4:  # up to sign, row by row
        flip = np.abs(a + b)
        d = np.minimum(d.max(axis=-1), flip.max(axis=-1))
    return (float(d.max()) if d.size else 0.0), ""


def error_text(a: np.ndarray, key: str) -> str:
    """The message of an error entry (a path that could not run), for the report."""
    return f": {short(a)}" if key.endswith(ERROR) else ""


def short(a: np.ndarray) -> str:
    s = repr(a.tolist() if a.ndim else a.item())
    return s if len(s) < 120 else s[:117] + "..."


def allowed(key: str, patterns: list[str]) -> bool:
    parts = key.split("/")
    names = {key, "/".join(parts[1:]), parts[-1]}
    return any(fnmatch.fnmatchcase(n, p) for p in patterns for n in names)


def compare(ref: dict, new: dict, tol: float, allow: list[str], verbose: bool) -> int:
    """Print the differences per path and field; the number of failures."""
    failures = 0
    by_path: dict[str, list[tuple[str, float, str]]] = {}
    for key in sorted(set(ref) | set(new)):
        if key.startswith("__meta__/"):
            continue
        if key not in new:
            d, note = np.inf, "missing (in the reference only)" + error_text(ref[key], key)
        elif key not in ref:
            d, note = np.inf, "new (not in the reference)" + error_text(new[key], key)
        else:
            d, note = difference(key, ref[key], new[key])
        case_path, field = key.rsplit("/", 1)
        by_path.setdefault(case_path, []).append((field, d, note))
    for case_path, rows in by_path.items():
        worst = max(rows, key=lambda r: r[1])
        bad = [r for r in rows if r[1] > tol]
        ok = [r for r in bad if allowed(f"{case_path}/{r[0]}", allow)]
        failures += len(bad) - len(ok)
        status = "FAIL" if len(bad) > len(ok) else ("allowed" if bad else "ok")
        print(
            f"{case_path:<40} {status:<8} {len(rows):3d} fields,"
            f" max diff {worst[1]:.3g} ({worst[0]})"
        )
        for field, d, note in rows:
            if verbose or d > 0 or note:
                mark = "allowed " if (d > tol and (field, d, note) in ok) else ""
                print(f"    {field:<36} {mark}{d:.3g} {note}".rstrip())
    return failures


# --- main ------------------------------------------------------------------------------------


def collect(quick: bool, data: Path | None) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    inputs = list(simulated(quick))
    if data is not None:
        inputs += list(shared(data))
    for name, rec, full in inputs:
        t0 = time.perf_counter()
        out.update(run_case(name, rec, full))
        print(f"  {name}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    out["__meta__/magfree"] = np.array(str(Path(magfree.__file__).parent))
    out["__meta__/version"] = np.array(getattr(magfree, "__version__", NONE))
    out["__meta__/git"] = np.array(git_commit(Path(magfree.__file__).parent))
    out["__meta__/numpy"] = np.array(np.__version__)
    return out


def git_commit(folder: Path) -> str:
    try:
        res = subprocess.run(
            ["git", "-C", str(folder), "describe", "--always", "--dirty"],
            capture_output=True,
            text=True,
            check=True,
        )
        return res.stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--save", type=Path, metavar="FILE.npz", help="write every output")
    mode.add_argument("--compare", type=Path, metavar="FILE.npz", help="compare with FILE")
    ap.add_argument("--tol", type=float, default=1e-12, help="largest allowed abs difference")
    ap.add_argument(
        "--allow",
        action="append",
        default=[],
        metavar="PATTERN",
        help="intended change: reported, not failed (fnmatch on case/path/field)",
    )
    ap.add_argument("--allow-file", type=Path, help="file of --allow patterns, one a line")
    ap.add_argument(
        "--shared",
        type=Path,
        default=ROOT.parent / "shared" / "data",
        help="folder of the real recordings (default ../shared/data)",
    )
    ap.add_argument("--quick", action="store_true", help="one tiny simulated case only")
    ap.add_argument("-v", "--verbose", action="store_true", help="print every field")
    args = ap.parse_args(argv)
    print(f"magfree {getattr(magfree, '__version__', '?')} from {Path(magfree.__file__).parent}")
    data = None
    if not args.quick:
        if args.shared.is_dir():
            data = args.shared
        else:
            print(f"shared data: {args.shared} not found; DIODEM and OpenAXES skipped")
    t0 = time.perf_counter()
    new = collect(args.quick, data)
    print(f"{len(new)} arrays in {time.perf_counter() - t0:.1f} s")
    if args.save:
        np.savez_compressed(args.save, **new)
        print(f"saved to {args.save}")
        return 0
    with np.load(args.compare, allow_pickle=False) as f:
        ref = {k: f[k] for k in f.files}
    print(
        f"reference: magfree {short(ref.get('__meta__/git', np.array('?')))} "
        f"from {short(ref.get('__meta__/magfree', np.array('?')))}"
    )
    allow = list(args.allow)
    if args.allow_file:
        for line in args.allow_file.read_text().splitlines():
            line = line.split("#", 1)[0].strip()
            if line:
                allow.append(line)
    failures = compare(ref, new, args.tol, allow, args.verbose)
    print(f"{failures} field(s) differ beyond {args.tol:g}" if failures else "no differences")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
