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
directory named by a hash of every kernel module of the suite (``*_kernels.py``, kmath.py
and this file, of the packages in KERNEL_PACKAGES): ``$NUMBA_CACHE_DIR/<hash>`` (scripts/env.sh
sets NUMBA_CACHE_DIR under the repository; without it ``~/.cache/dps-numba``). Within it
``SuiteCacheLocator`` files each kernel under its package's name rather than its path, so
the source tree and a colcon install (the same files: numba stamps a source by its
content) share one cache.
"""
import hashlib
import importlib.util
import os
from pathlib import Path

import numpy as np

__all__ = ["ENABLED", "njit", "cache_dir", "kernel_sources", "kernel_array"]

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
                      if p.name.endswith("_kernels.py") or p.name in ("kmath.py", "jit.py")]
    return sorted(files)


def cache_dir():
    """Directory of the numba cache of this set of kernel sources (see the module docstring).

    The root is $DPS_NUMBA_CACHE_ROOT, else $NUMBA_CACHE_DIR as the caller set it (this
    module then points NUMBA_CACHE_DIR at the subdirectory and keeps the root in
    DPS_NUMBA_CACHE_ROOT, so child processes find the same cache).
    """
    h = hashlib.sha256()
    for p in kernel_sources():
        h.update(p.name.encode())
        h.update(p.read_bytes())
    root = (os.environ.get("DPS_NUMBA_CACHE_ROOT") or os.environ.get("NUMBA_CACHE_DIR")
            or str(Path.home() / ".cache" / "dps-numba"))
    return str(Path(root) / h.hexdigest()[:16])


def kernel_array(value, dtype=float):
    """``value`` as a C-contiguous, writable array of ``dtype`` (a copy only where needed).

    A kernel compiles once per argument type, and numba's types tell read-only and
    non-contiguous arrays apart: the wrappers hand every caller's array over this way, so
    that the calls match the signatures setup.sh compiled (dps_loop.warm).
    """
    return np.require(value, dtype=dtype, requirements=("C", "W", "A"))


if ENABLED:
    # numba reads (and re-reads) its settings from the environment: set them there first
    _CACHE = cache_dir()
    os.environ["DPS_NUMBA_CACHE_ROOT"] = str(Path(_CACHE).parent)
    os.environ["NUMBA_CACHE_DIR"] = _CACHE
    os.environ["NUMBA_CACHE_LOCATOR_CLASSES"] = f"{__name__}.SuiteCacheLocator"
    import numba
    from numba.core.caching import UserProvidedCacheLocator

    class SuiteCacheLocator(UserProvidedCacheLocator):
        """numba's locator of $NUMBA_CACHE_DIR, by package name instead of source path."""

        def __init__(self, py_func, py_file):
            super().__init__(py_func, py_file)
            self._cache_path = os.path.join(numba.config.CACHE_DIR, Path(py_file).parent.name)

    numba.config.CACHE_DIR = _CACHE
    numba.config.CACHE_LOCATOR_CLASSES = f"{__name__}.SuiteCacheLocator"

    def njit(fn):
        """Compile ``fn`` (nopython, cached, no fastmath); see the module docstring."""
        return numba.njit(cache=True, fastmath=False, nogil=True, boundscheck=False,
                          error_model="numpy")(fn)
else:
    def njit(fn):
        """Leave ``fn`` interpreted (DPS_NO_JIT=1 or NUMBA_DISABLE_JIT=1)."""
        return fn
