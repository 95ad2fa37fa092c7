"""Fingerprints of in-memory closed-loop runs, to prove that a change leaves results as they were.

Two checks, both against tests/data:

- **Bit for bit, per floating-point platform** (golden.json, ``platforms``): the sha256 of
  each result array, as taken on each platform the suite has run on. numpy's transcendental
  functions and BLAS take other code paths on other CPUs (AVX-512 or not), so the last bits
  of a run depend on the machine; a platform is told apart by ``probe()``, a hash of those
  functions' results on fixed inputs. A run that matches no platform's fingerprints fails
  on a platform whose probe is recorded (a change of the numbers there) and is skipped,
  with its probe in the reason, on a platform none was taken on.
- **Within tolerance, everywhere** (golden_reference.npz): every REFERENCE_EVERY-th state
  and force of each run, to ``RTOL`` of each array's largest magnitude. A platform's
  rounding differs from another's by about 1e-16 of that (measured: the runs contract; the
  negative control in tests/test_golden.py shows that a 1e-5 change of the wind fails).

``python tests/golden.py --write`` retakes the reference and this platform's fingerprints
and drops the other platforms' (a change may do that only when it means to change the
numbers, and says so in its commit); ``--add`` records this platform's fingerprints beside
the others after checking the runs against the reference.
"""
import hashlib
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np
import srcpath

HERE = Path(__file__).resolve().parent
GOLDEN = HERE / "data" / "golden.json"
REFERENCE = HERE / "data" / "golden_reference.npz"
#: (case, controller, seeds, steps): short enough for the tests, long enough to cover the
#: first waypoint step (t = 300 s), the current ramp and, for case 2, the model uncertainty.
RUNS = [(1, "rafc", (3,), 4000), (1, "pid", (0,), 4000), (2, "afc", (1, 2), 4000),
        (1, "fuzzy", (0,), 4000), (2, "mcf", (0,), 4000)]
KEYS = ("eta", "nu", "tau", "tau_cmd")
#: Step of the samples kept in the reference (every 10th state and force).
REFERENCE_EVERY = 10
#: Tolerance of the reference check, relative to each array's largest magnitude.
RTOL = 1e-9


def fingerprint(run):
    """sha256 of the float64 bytes of each array of a run_core result."""
    return {k: hashlib.sha256(np.ascontiguousarray(run[k], dtype=np.float64).tobytes())
            .hexdigest() for k in KEYS}


def key(case, controller, seeds, steps):
    return f"case{case}/{controller}/seeds{','.join(map(str, seeds))}/steps{steps}"


def probe():
    """16 hex digits naming this machine's floating-point results of numpy's functions.

    The numpy version and the results of the transcendental ufuncs and of small matrix
    products (BLAS) on fixed inputs: what differs between CPUs (code paths) and libraries.
    """
    x = np.linspace(-40.0, 40.0, 4099)
    m = np.sin(np.arange(9.0) + 0.5).reshape(3, 3)
    a = np.cos(np.arange(390.0)).reshape(130, 3)
    parts = [np.sin(x), np.cos(x), np.tan(x), np.exp(x / 4.0), np.expm1(x / 40.0),
             np.log(np.abs(x) + 1e-3), np.log1p(np.abs(x)), np.tanh(x / 8.0), np.arctan(x),
             np.arctan2(x, x[::-1] + 0.5), np.hypot(x, 1.5), np.power(np.abs(x), 1.5),
             np.sqrt(np.abs(x)), np.cbrt(x), m @ m, m @ x[:3], a @ m, a.T @ a]
    h = hashlib.sha256(np.__version__.encode())
    for p in parts:
        h.update(np.ascontiguousarray(p, dtype=np.float64).tobytes())
    return h.hexdigest()[:16]


def platform_label():
    """Human-readable name of this platform: CPU, numpy and its enabled CPU features."""
    try:
        from numpy._core._multiarray_umath import __cpu_features__ as features
        top = [f for f in ("X86_V4", "X86_V3", "AVX512F", "AVX2", "FMA3", "ASIMD", "SVE")
               if features.get(f)]
    except ImportError:
        top = []
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, numpy {np.__version__}, CPU features {' '.join(top) or '?'}"


def verdict(platforms, name, got, mine):
    """Bit-for-bit verdict of run ``name``'s fingerprints ``got`` on the platform ``mine``.

    "match": some platform has exactly these; "mismatch": the platform with probe ``mine``
    has others (a change of the numbers); "unknown": none was taken on this platform.
    """
    if any(p["runs"].get(name) == got for p in platforms):
        return "match"
    return "mismatch" if any(p.get("probe") == mine for p in platforms) else "unknown"


def sample(run):
    """Return the reference samples of a run: every REFERENCE_EVERY-th step of each array."""
    return {k: np.ascontiguousarray(run[k][:, ::REFERENCE_EVERY], dtype=np.float64)
            for k in KEYS}


def worst_deviation(got, ref):
    """Largest |got - ref| / (RTOL * max |ref|) over the arrays (> 1: outside tolerance)."""
    worst = 0.0
    for k in KEYS:
        scale = RTOL * max(float(np.max(np.abs(ref[k]))), 1e-300)
        worst = max(worst, float(np.max(np.abs(got[k] - ref[k]))) / scale)
    return worst


def load_reference():
    """{run key: {array key: samples}} from golden_reference.npz."""
    with np.load(REFERENCE) as z:
        out = {}
        for name in z.files:
            run, arr = name.rsplit("/", 1)
            out.setdefault(run, {})[arr] = z[name]
    return out


def take():
    """Run every RUNS entry: {run key: run_core result}."""
    srcpath.add_to_sys_path()
    from dps_loop.core import run_core  # the source tree's packages, put on sys.path here
    from dps_loop.scenario import scenario
    return {key(*r): run_core(scenario(r[0]), r[1], list(r[2]), n_steps=r[3]) for r in RUNS}


def _this_platform(runs):
    return {"probe": probe(), "label": platform_label(), "taken": time.strftime("%Y-%m-%d"),
            "runs": {k: fingerprint(run) for k, run in sorted(runs.items())}}


def main(argv):
    runs = take()
    if "--write" in argv:
        np.savez_compressed(REFERENCE, **{f"{k}/{a}": v for k, run in runs.items()
                                          for a, v in sample(run).items()})
        GOLDEN.write_text(json.dumps({"platforms": [_this_platform(runs)]}, indent=1) + "\n")
        print(f"wrote {GOLDEN} and {REFERENCE}")
    elif "--add" in argv:
        ref = load_reference()
        bad = {k: worst_deviation(sample(run), ref[k]) for k, run in runs.items()}
        bad = {k: v for k, v in bad.items() if v > 1.0}
        if bad:
            print(f"golden: not added, outside the reference tolerance: {bad}", file=sys.stderr)
            return 1
        data = json.loads(GOLDEN.read_text())
        mine = _this_platform(runs)
        data["platforms"] = [p for p in data["platforms"] if p.get("probe") != mine["probe"]]
        data["platforms"].append(mine)
        GOLDEN.write_text(json.dumps(data, indent=1) + "\n")
        print(f"added the fingerprints of {mine['label']} (probe {mine['probe']}) to {GOLDEN}")
    else:
        print(json.dumps(_this_platform(runs), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
