"""Results are those of the code the fingerprints were taken from (tests/golden.py).

Bit for bit on every platform the fingerprints were taken on: a refactoring or a speed-up
that changes one floating-point operation of the plant, the environment, a controller or
the reference model fails there. Everywhere, within golden.RTOL of the reference: a change
of the numbers fails on any machine.
"""
import json
from dataclasses import replace

import golden
import numpy as np
import pytest

IDS = [golden.key(*r) for r in golden.RUNS]


@pytest.fixture(scope="module")
def runs():
    """Run the golden runs, each once for both checks."""
    return golden.take()


@pytest.mark.parametrize("name", IDS)
def test_core_run_is_bit_identical_to_the_golden_fingerprint(runs, name):
    got = golden.fingerprint(runs[name])
    platforms = json.loads(golden.GOLDEN.read_text())["platforms"]
    mine = golden.probe()
    verdict = golden.verdict(platforms, name, got, mine)
    if verdict == "unknown":
        pytest.skip(f"no fingerprints taken on this platform (probe {mine}: "
                    f"{golden.platform_label()}); the reference check covers it; "
                    "python tests/golden.py --add records them")
    same = [p for p in platforms if p.get("probe") == mine]
    assert verdict == "match", (name, got, same[0]["runs"].get(name), same[0]["label"])


def test_verdict_by_hand():
    a, b = {"eta": "1"}, {"eta": "2"}
    platforms = [{"probe": None, "runs": {"r": a}}, {"probe": "p2", "runs": {"r": b}}]
    assert golden.verdict(platforms, "r", a, "p3") == "match"      # another platform's
    assert golden.verdict(platforms, "r", b, "p2") == "match"
    assert golden.verdict(platforms, "r", {"eta": "3"}, "p2") == "mismatch"
    assert golden.verdict(platforms, "r", {"eta": "3"}, "p3") == "unknown"
    assert golden.verdict(platforms, "other", a, "p2") == "mismatch"


@pytest.mark.parametrize("name", IDS)
def test_core_run_is_within_tolerance_of_the_reference(runs, name):
    ref = golden.load_reference()[name]
    got = golden.sample(runs[name])
    assert {k: v.shape for k, v in got.items()} == {k: v.shape for k, v in ref.items()}
    assert golden.worst_deviation(got, ref) <= 1.0, name


def test_reference_tolerance_catches_a_small_change():
    """Negative control: the wind 1e-5 stronger is far outside the tolerance."""
    from dps_loop.core import run_core
    from dps_loop.scenario import scenario
    case, controller, seeds, steps = golden.RUNS[1]
    sc = scenario(case)
    sc = replace(sc, environment=replace(sc.environment,
                                         wind_speed=sc.environment.wind_speed * (1 + 1e-5)))
    got = golden.sample(run_core(sc, controller, list(seeds), n_steps=steps))
    assert golden.worst_deviation(got, golden.load_reference()[golden.key(*golden.RUNS[1])]) > 100


def test_probe_names_this_platform():
    """The probe is a fixed-length name, the same on every call (no state leaks into it)."""
    p = golden.probe()
    assert len(p) == 16 and int(p, 16) >= 0 and golden.probe() == p
    assert np.__version__ in golden.platform_label()
