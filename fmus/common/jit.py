"""Optional numba: one source per equation, compiled where numba is present, plain Python elsewhere.

Two decorators, both no-ops without numba (`AVAILABLE` False: numba not importable, or the
environment variable ``STEWART_NO_NUMBA=1``):

* `jitable`: an equation (a scalar function of floats and arrays) that compiled kernels call and that
  Python code calls directly (numba's ``register_jitable``: the decorated function stays the Python
  function; inside a compiled caller numba compiles it into the caller).
* `stable_cache_jit`: a compiled entry point (``numba.njit``) with a persistent, content-keyed cache.

Only numba's import failing (ImportError) selects plain Python; any other error while importing it
(a broken llvmlite, say) propagates, so a broken installation is not mistaken for a missing one.

Compilation cache: FMUs run from a fresh extraction folder every time, and numba's default cache
folder name contains a hash of the source file's folder, so the default cache would miss on every
run. `stable_cache_jit` keys the cache folder on the source CONTENT instead:
``<root>/<module>-<sha256[:16]>/``. numba compiles every callee (a `jitable` function, or another
compiled entry point) into its caller's cache entry without tracking the callee's file, so the
digest covers the caller's file and the files of every callee it reaches (`callee_files`, followed
through the globals the code names): editing a callee re-keys its callers' caches.

The root is the first writable folder of `cache_roots`: ``$NUMBA_CACHE_DIR`` when set, then
``$XDG_CACHE_HOME/stewart-cosim/numba`` (default ``~/.cache/...``), then a per-user folder in the
temporary directory. Nothing is written beside the source, so an FMU extracted into a read-only
folder still runs and caches.
"""

from __future__ import annotations

import contextlib
import hashlib
import inspect
import os
import tempfile
import types
from collections.abc import Callable, Iterator
from pathlib import Path


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/stewart-cosim/numba`` (``~/.cache`` when XDG_CACHE_HOME is unset)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "stewart-cosim" / "numba"


def fallback_cache_dir() -> Path:
    """The per-user folder in the temporary directory, used when no other root is writable."""
    user = os.getuid() if hasattr(os, "getuid") else os.environ.get("USERNAME", "user")
    return Path(tempfile.gettempdir()) / f"stewart-cosim-{user}" / "numba"


def cache_roots() -> list[Path]:
    """The candidate cache roots, in order of preference."""
    roots = [Path(os.environ["NUMBA_CACHE_DIR"])] if os.environ.get("NUMBA_CACHE_DIR") else []
    return [*roots, default_cache_dir(), fallback_cache_dir()]


def numba_disabled() -> bool:
    """True when STEWART_NO_NUMBA is set to anything but "" or "0"."""
    return os.environ.get("STEWART_NO_NUMBA", "").strip() not in ("", "0")


AVAILABLE = False
if not numba_disabled():
    try:
        import numba
        from numba.core import caching as _caching
        from numba.extending import register_jitable as _register_jitable
    except ImportError:
        pass
    else:
        AVAILABLE = True


#: numba's error model of every compiled function: "numpy", a division by zero gives inf/nan (caught by
#: the status checks) instead of raising ZeroDivisionError, so the kernels never raise
ERROR_MODEL = "numpy"


def jitable(func: Callable) -> Callable:
    """Mark `func` as an equation compiled kernels may call (numba's ``register_jitable``); the
    function itself is returned unchanged, so Python callers run it as plain Python."""
    if AVAILABLE:  # compiled with the entry points' error model (see `stable_cache_jit`)
        _register_jitable(error_model=ERROR_MODEL)(func)
    func.__stewart_jitable__ = True  # type: ignore[attr-defined]
    return func


def python_function(func: Callable) -> Callable:
    """The plain Python function of a compiled entry point (the function itself without numba)."""
    return getattr(func, "py_func", func)


def _names(code: types.CodeType) -> Iterator[str]:
    yield from code.co_names
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            yield from _names(const)


def _python_function(obj: object) -> types.FunctionType | None:
    """The Python function behind a `jitable` function or a compiled entry point, else None."""
    if isinstance(obj, types.FunctionType) and getattr(obj, "__stewart_jitable__", False):
        return obj
    py_func = getattr(obj, "py_func", None)
    if isinstance(py_func, types.FunctionType) and getattr(py_func, "__stewart_compiled__", False):
        return py_func
    return None


def _callees(func: types.FunctionType) -> Iterator[types.FunctionType]:
    """The `jitable` functions and compiled entry points `func` names: globals, and attributes of
    global modules (``module.name``)."""
    names = set(_names(func.__code__))
    for name in names:
        obj = func.__globals__.get(name)
        if isinstance(obj, types.ModuleType):
            for attr in names:
                callee = _python_function(getattr(obj, attr, None))
                if callee is not None:
                    yield callee
            continue
        callee = _python_function(obj)
        if callee is not None:
            yield callee


def callee_files(func: types.FunctionType) -> list[str]:
    """The source files of `func` and of every callee it reaches, transitively (sorted)."""
    seen: set[types.FunctionType] = set()
    todo = [func]
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        todo.extend(_callees(f))
    return sorted({inspect.getfile(f) for f in seen})


def source_digest(func: types.FunctionType, py_file: str | None = None) -> str:
    """sha256 (16 hex digits) over this module (the compiler options) and the contents of
    `callee_files(func)`, in order (`py_file` in place of `func`'s own file when given)."""
    own = inspect.getfile(func)
    h = hashlib.sha256(Path(__file__).read_bytes())  # this module: the compiler options
    for path in callee_files(func):
        h.update(Path(py_file if (py_file and path == own) else path).read_bytes())
    return h.hexdigest()[:16]


if AVAILABLE:

    class ContentCacheLocator(_caching._SourceFileBackedLocatorMixin, _caching._CacheLocator):
        """Cache locator independent of the source file's folder: ``<root>/<module>-<digest>`` with
        the digest of `source_digest` and the first writable root of `cache_roots`, so every
        extraction of the same FMU (a new temp path each run) and the installed package share one
        cache, and different versions of the source (or of a callee) never share entries. numba
        additionally stamps the index with the source hash and keys each entry on the bytecode,
        signature, CPU and numba version."""

        def __init__(self, py_func: types.FunctionType, py_file: str, root: Path | None = None) -> None:
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            folder = f"{py_func.__module__}-{source_digest(py_func, py_file)}"
            self._cache_path = str((root or cache_roots()[0]) / folder)

        def get_cache_path(self) -> str:
            return self._cache_path

        @classmethod
        def from_function(cls, py_func: types.FunctionType, py_file: str) -> ContentCacheLocator | None:
            """The locator on the first writable root, None when there is none (no cache)."""
            if not os.path.exists(py_file):
                return None
            for root in cache_roots():
                locator = cls(py_func, py_file, root)
                try:
                    locator.ensure_cache_path()
                except OSError:
                    continue
                return locator
            return None

    class _ContentCacheImpl(_caching.CompileResultCacheImpl):
        _locator_classes = [ContentCacheLocator]

    class _ContentFunctionCache(_caching.FunctionCache):
        _impl_class = _ContentCacheImpl


def stable_cache_jit(func: Callable) -> Callable:
    """``numba.njit`` with the content-keyed cache (no cache when no root is writable: compiles on
    every run, still correct); the plain function when numba is unavailable."""
    func.__stewart_compiled__ = True  # type: ignore[attr-defined]
    if not AVAILABLE:
        return func
    dispatcher = numba.njit(error_model=ERROR_MODEL)(func)
    with contextlib.suppress(RuntimeError):  # numba: "cannot cache function ...: no locator available"
        dispatcher._cache = _ContentFunctionCache(dispatcher.py_func)
    return dispatcher
