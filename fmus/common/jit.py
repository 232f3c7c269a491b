"""Optional numba and its persistent, content-keyed compilation cache (shared by every kernel module).

numba is optional: `AVAILABLE` is False when it cannot be imported or when the environment variable
``STEWART_NO_NUMBA=1`` is set; `stable_cache_jit` then returns the plain (slow) Python function and
the callers use their numpy reference instead.

Compilation cache: FMUs run from a fresh temporary extraction folder every time, and numba's default
cache directory name contains a hash of the source file's folder, so the default cache would miss
on every run. Kernels therefore use `stable_cache_jit`, a cache locator keyed on the source CONTENT
(sha256) and the module name only: ``$NUMBA_CACHE_DIR/<module>-<sha256[:16]>/`` (this module sets
``NUMBA_CACHE_DIR`` to ``$XDG_CACHE_HOME/stewart-cosim/numba``, default ``~/.cache/...``, if it is
unset, before importing numba). numba inlines a called kernel into its caller's cache entry without
tracking the callee's source, so the digest also covers `SHARED_SOURCES`, the kernel modules of
`fmus.common` that other kernels call (a changed limb kernel re-keys the platform's and the laws' caches).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
from collections.abc import Callable
from pathlib import Path

#: kernel modules beside this file that kernels elsewhere call (hashed into every cache key)
SHARED_SOURCES = ("limb_kernel.py",)


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/stewart-cosim/numba`` (``~/.cache`` when XDG_CACHE_HOME is unset)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "stewart-cosim" / "numba"


def numba_disabled() -> bool:
    """True when STEWART_NO_NUMBA is set to anything but "" or "0"."""
    return os.environ.get("STEWART_NO_NUMBA", "").strip() not in ("", "0")


AVAILABLE = False
if not numba_disabled():
    os.environ.setdefault("NUMBA_CACHE_DIR", str(default_cache_dir()))
    try:
        import numba
        from numba.core import caching as _caching

        AVAILABLE = True
    except Exception:  # ImportError, or a broken llvmlite: fall back to numpy
        AVAILABLE = False


def _cache_root() -> str:
    return os.environ.get("NUMBA_CACHE_DIR") or str(default_cache_dir())


def _shared_digest() -> bytes:
    here = Path(__file__).resolve().parent
    return b"".join((here / name).read_bytes() for name in SHARED_SOURCES if (here / name).is_file())


if AVAILABLE:

    class ContentCacheLocator(_caching._SourceFileBackedLocatorMixin, _caching._CacheLocator):
        """Cache locator independent of the source file's folder: the cache directory is
        ``<root>/<module>-<sha256(source + shared sources)[:16]>``, so every extraction of the same
        FMU (a new temp path each run) and the installed package share one cache, and different
        versions of the source never overwrite each other's entries. numba additionally stamps the
        index with the source hash and keys each entry on the bytecode, signature, CPU and numba
        version."""

        def __init__(self, py_func: Callable, py_file: str) -> None:
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            with open(py_file, "rb") as f:
                digest = hashlib.sha256(f.read() + _shared_digest()).hexdigest()[:16]
            self._cache_path = os.path.join(_cache_root(), f"{py_func.__module__}-{digest}")

        def get_cache_path(self) -> str:
            return self._cache_path

    class _ContentCacheImpl(_caching.CompileResultCacheImpl):
        _locator_classes = [ContentCacheLocator]

    class _ContentFunctionCache(_caching.FunctionCache):
        _impl_class = _ContentCacheImpl


def stable_cache_jit(func: Callable) -> Callable:
    """``numba.njit(cache=True)`` with the content-keyed cache locator (falls back to numba's own
    cache if its internals differ); the plain function when numba is unavailable."""
    if not AVAILABLE:
        return func
    # error_model "numpy": a division by zero gives inf/nan (caught by the status checks) instead of
    # raising ZeroDivisionError, so the kernels never raise
    dispatcher = numba.njit(error_model="numpy")(func)
    try:
        dispatcher._cache = _ContentFunctionCache(dispatcher.py_func)
    except Exception:  # numba internals changed, or the cache folder is not writable
        with contextlib.suppress(Exception):  # else no cache at all: compiles every run, still correct
            dispatcher.enable_caching()
    return dispatcher
