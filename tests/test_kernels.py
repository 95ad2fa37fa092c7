"""The compiled kernels equal the same code interpreted, bit for bit (dps_common.jit).

tests/kernel_probe.py runs short passes through every kernel; here it runs once in a
subprocess with DPS_NO_JIT=1 (plain Python on the same source) and once compiled in this
process. The kernels use only IEEE operations, no fastmath (no contraction into fused
multiply-adds, no reassociation) and their own sine and cosine (dps_common.kmath), so the
two must agree in every bit; a compiled kernel that took another code path (libm's or
numpy's vectorised sin, an FMA) would fail here.
"""
import subprocess
import sys

import kernel_probe
import numpy as np
import pytest
import srcpath
from dps_common import jit


@pytest.fixture(scope="module")
def interpreted(tmp_path_factory):
    out = tmp_path_factory.mktemp("probe") / "interpreted.npz"
    env = srcpath.environment()
    env["DPS_NO_JIT"] = "1"
    subprocess.run([sys.executable, str(srcpath.REPO / "tests" / "kernel_probe.py"), str(out)],
                   check=True, env=env, timeout=1200)
    with np.load(out) as data:
        return {k: data[k] for k in data.files}


@pytest.fixture(scope="module")
def compiled():
    if not jit.ENABLED:
        pytest.skip("the kernels are interpreted in this process (DPS_NO_JIT / NUMBA_DISABLE_JIT)")
    return kernel_probe.probe()


def test_interpreted_and_compiled_kernels_agree_bit_for_bit(interpreted, compiled):
    assert sorted(interpreted) == sorted(compiled)
    differ = [k for k in compiled if not np.array_equal(compiled[k], interpreted[k],
                                                        equal_nan=True)]
    assert not differ, [(k, float(np.nanmax(np.abs(compiled[k] - interpreted[k]))))
                        for k in differ]


def test_the_probe_is_not_trivial(compiled):
    """Negative control: the probe's numbers move with the model (not constants)."""
    assert all(np.any(np.asarray(v) != 0) for v in compiled.values()), \
        [k for k, v in compiled.items() if not np.any(np.asarray(v) != 0)]
    assert np.ptp(compiled["environment/slow"]) > 0
    assert not np.array_equal(compiled["environment/slow"], compiled["environment/mean"])
