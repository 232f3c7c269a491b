"""fmus.common.jit: only numba's import failure selects plain Python, and the content-keyed cache
follows the callees' files (a stale cache after editing a callee would run the old equation)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from fmus.common import jit

REPO = Path(__file__).resolve().parents[2]
needs_numba = pytest.mark.skipif(not jit.AVAILABLE, reason="numba is not installed")


def _python(code: str, env: dict[str, str], path: Path | None = None) -> subprocess.CompletedProcess:
    paths = [str(p) for p in (path, REPO) if p is not None]
    env = {**env, "PYTHONPATH": os.pathsep.join(paths)}
    return subprocess.run([sys.executable, "-c", code], cwd=REPO, env=env, capture_output=True, text=True,
                          timeout=300)


def _fake_numba(tmp_path: Path, body: str) -> Path:
    folder = tmp_path / "fake"
    (folder / "numba").mkdir(parents=True)
    (folder / "numba" / "__init__.py").write_text(body)
    return folder


def test_a_missing_numba_selects_plain_python(tmp_path: Path) -> None:
    fake = _fake_numba(tmp_path, "raise ImportError('numba is not installed here')\n")
    env = {k: v for k, v in os.environ.items() if k != "STEWART_NO_NUMBA"}
    done = _python("from fmus.common import jit; from fmus.hydraulics import kernel\n"
                   "print(jit.AVAILABLE, hasattr(kernel.advance_kernel, 'py_func'))", env, fake)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["False", "False"]


def test_a_broken_numba_is_not_mistaken_for_a_missing_one(tmp_path: Path) -> None:
    fake = _fake_numba(tmp_path, "raise OSError('libllvmlite.so: cannot open shared object file')\n")
    env = {k: v for k, v in os.environ.items() if k != "STEWART_NO_NUMBA"}
    done = _python("from fmus.common import jit", env, fake)
    assert done.returncode != 0
    assert "OSError: libllvmlite.so: cannot open shared object file" in done.stderr


_CALLEE = '''
from fmus.common.jit import jitable


@jitable
def value(x):
    return {value} * x
'''

_CALLER = '''
from fmus.common.jit import stable_cache_jit

from eqpkg import callee


@stable_cache_jit
def run(x):
    return callee.value(x) + 1.0
'''

_RUN = """
import json
from eqpkg import caller
y = caller.run(2.0)
print(json.dumps({"y": y, "hits": sum(caller.run.stats.cache_hits.values()),
                  "path": caller.run.stats.cache_path}))
"""


@needs_numba
def test_editing_a_callee_recompiles_its_caller(tmp_path: Path) -> None:
    """A callee's edit reaches its compiled caller in the next process; an unchanged source loads
    from the cache."""
    pkg = tmp_path / "src" / "eqpkg"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "caller.py").write_text(_CALLER)
    env = {k: v for k, v in os.environ.items() if k != "STEWART_NO_NUMBA"}
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "cache")

    def run(value: str) -> dict:
        (pkg / "callee.py").write_text(_CALLEE.format(value=value))
        done = _python(_RUN, env, tmp_path / "src")
        assert done.returncode == 0, done.stderr
        return json.loads(done.stdout)

    first = run("3.0")
    assert first["y"] == 7.0 and first["hits"] == 0
    assert Path(first["path"]).parent == tmp_path / "cache"
    again = run("3.0")
    assert again["y"] == 7.0 and again["hits"] == 1 and again["path"] == first["path"]
    edited = run("-3.0")  # the caller's file is unchanged; only the callee's sign flipped
    assert edited["y"] == -5.0 and edited["path"] != first["path"]


_DIVIDE = """
from fmus.common.jit import jitable, stable_cache_jit


@jitable
def ratio(a, b):
    return a / b


@stable_cache_jit
def run(a, b):
    return ratio(a, b)


print(run(1.0, 0.0), ratio(1.0, 2.0))
"""


@needs_numba
def test_compiled_equations_never_raise_on_a_division_by_zero(tmp_path: Path) -> None:
    """A `jitable` equation compiled into an entry point follows the entry point's error model:
    1 / 0 is inf (the kernels' status checks see it), not a ZeroDivisionError."""
    (tmp_path / "divide.py").write_text(_DIVIDE)
    env = {k: v for k, v in os.environ.items() if k != "STEWART_NO_NUMBA"}
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "cache")
    done = _python("import divide", env, tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["inf", "0.5"]


def test_the_digest_follows_module_attributes_and_compiled_callees() -> None:
    """The hydraulic loop reaches the pressure equations (a `jitable` in cylinder.py); the rigid-body
    step reaches the limb kinematics and the 6x6 solver of fmus/common (through `module.name`)."""
    from fmus.common import limb_kernel, linear6
    from fmus.hydraulics import cylinder, kernel
    from fmus.platform_dynamics import kernels

    files = jit.callee_files(jit.python_function(kernel.advance_kernel))
    assert files == sorted([kernel.__file__, cylinder.__file__])
    files = jit.callee_files(jit.python_function(kernels.advance))
    assert files == sorted([kernels.__file__, limb_kernel.__file__, linear6.__file__])


@needs_numba
def test_unwritable_cache_roots_fall_back_to_the_next(tmp_path: Path) -> None:
    """NUMBA_CACHE_DIR unwritable (below a regular file: unwritable for any user): the per-user
    cache folder takes the entries; that one unwritable too: the per-user temporary folder."""
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    env = {k: v for k, v in os.environ.items() if k != "STEWART_NO_NUMBA"}
    env.update(NUMBA_CACHE_DIR=str(blocker / "numba"), XDG_CACHE_HOME=str(tmp_path / "user"),
               TMPDIR=str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    code = "from fmus.hydraulics import kernel; print(kernel.advance_kernel.stats.cache_path)"
    done = _python(code, env)
    assert done.returncode == 0, done.stderr
    assert Path(done.stdout.strip()).parent == tmp_path / "user" / "stewart-cosim" / "numba"
    env["XDG_CACHE_HOME"] = str(blocker)
    done = _python(code, env)
    assert done.returncode == 0, done.stderr
    user = os.getuid()
    assert Path(done.stdout.strip()).parent == tmp_path / "tmp" / f"stewart-cosim-{user}" / "numba"
