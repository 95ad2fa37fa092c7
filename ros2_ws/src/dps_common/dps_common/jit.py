"""The suite's one compile decorator for its kernels: numba, nopython, cached, no fastmath.

``njit`` compiles a function of plain numbers and float/int arrays with numba
(``nopython``, ``cache=True``, IEEE arithmetic: no fastmath, so a kernel's result is the
same bits wherever it is called from and equals the interpreted run of the same code;
numpy's error model: a float division has no zero check, so loops vectorise; kernels
never divide by zero on purpose, as the interpreted run would raise there).
``DPS_NO_JIT=1`` (or numba's own ``NUMBA_DISABLE_JIT=1``) leaves every kernel a plain Python
function: the same code, interpreted (slow; for tests and debugging). ``ENABLED`` says which.

Cache: numba keys a kernel's cache by its own file only, so a kernel whose callee (in
another file) changed would load stale machine code. The cache therefore lives in a
directory named by a hash of every kernel module of the suite (``*_kernels.py`` and
kmath.py of the packages in KERNEL_PACKAGES): ``$NUMBA_CACHE_DIR/<hash>`` (scripts/env.sh
sets NUMBA_CACHE_DIR under the repository; without it ``~/.cache/dps-numba``). The source
tree and a colcon install hold the same files, hence share the hash; numba keeps their
entries apart by path.
"""
import hashlib
import importlib.util
import os
from pathlib import Path

__all__ = ["ENABLED", "njit", "cache_dir", "kernel_sources"]

#: packages whose ``*_kernels.py`` files (and dps_common/kmath.py) hold the suite's kernels
KERNEL_PACKAGES = ("dps_common", "dps_sim", "dps_control", "dps_loop")

ENABLED = os.environ.get("DPS_NO_JIT", "") not in ("1", "true", "yes") and os.environ.get(
    "NUMBA_DISABLE_JIT", "0") in ("", "0")


def kernel_sources():
    """Return the kernel module files of the suite (sorted paths), found without importing."""
    files = []
    for name in KERNEL_PACKAGES:
        spec = importlib.util.find_spec(name)
        if spec is None or not spec.submodule_search_locations:
            continue
        for folder in spec.submodule_search_locations:
            here = Path(folder)
            files += [p for p in here.glob("*.py")
                      if p.name.endswith("_kernels.py") or p.name == "kmath.py"]
    return sorted(files)


def cache_dir():
    """Directory of the numba cache of this set of kernel sources (see the module docstring)."""
    h = hashlib.sha256()
    for p in kernel_sources():
        h.update(p.name.encode())
        h.update(p.read_bytes())
    root = os.environ.get("NUMBA_CACHE_DIR") or str(Path.home() / ".cache" / "dps-numba")
    return str(Path(root) / h.hexdigest()[:16])


if ENABLED:
    import numba

    numba.config.CACHE_DIR = cache_dir()

    def njit(fn):
        """Compile ``fn`` (nopython, cached, no fastmath); see the module docstring."""
        return numba.njit(cache=True, fastmath=False, nogil=True, boundscheck=False,
                          error_model="numpy")(fn)
else:
    def njit(fn):
        """Leave ``fn`` interpreted (DPS_NO_JIT=1 or NUMBA_DISABLE_JIT=1)."""
        return fn
