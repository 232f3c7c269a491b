"""An FMU extracted into a read-only folder runs, and numba's cache goes to the per-user folder under
the FMU's own module names (`fmus_<digest>...`, one build's code per FMU)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from buildtools.build import FMU_SOURCES, build_fmu
from fmus.common import jit

REPO = Path(__file__).resolve().parents[2]

_SIMULATE = """
import json, sys
from fmpy import simulate_fmu
result = simulate_fmu(sys.argv[1], stop_time=0.01, step_size=1e-3, output_interval=1e-3)
print(json.dumps({"p2": float(result["p2"][-1]), "rows": len(result)}))
"""


def _read_only_command(folder: Path, argv: list[str]) -> list[str] | None:
    """argv run with `folder` mounted read-only (a private mount namespace), or None when this
    machine cannot do that."""
    unshare = shutil.which("unshare")
    if unshare is None:
        return None
    probe = subprocess.run(
        [unshare, "-rm", "sh", "-c", f'mount --bind -o ro "{folder}" "{folder}" && ! touch "{folder}/probe"'],
        capture_output=True, timeout=30,
    )
    if probe.returncode != 0:
        return None
    script = 'mount --bind -o ro "$0" "$0" && exec "$@"'
    return [unshare, "-rm", "sh", "-c", script, str(folder), *argv]


@pytest.mark.skipif(not jit.AVAILABLE, reason="numba is not installed")
def test_a_read_only_extraction_runs_and_caches_in_the_user_folder(tmp_path: Path) -> None:
    source = next(s for s in FMU_SOURCES if s.model_name == "HydraulicActuator")
    fmu = build_fmu(source, tmp_path / "build")
    folder = tmp_path / "extracted"
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(folder)
    command = _read_only_command(folder, [sys.executable, "-c", _SIMULATE, str(folder)])
    if command is None:
        pytest.skip("no private mount namespace here (unshare -rm) to mount the folder read-only")
    cache = tmp_path / "user-cache"
    env = {k: v for k, v in os.environ.items() if k not in ("STEWART_NO_NUMBA", "NUMBA_CACHE_DIR")}
    env["XDG_CACHE_HOME"] = str(cache)
    before = sorted(p.relative_to(folder) for p in folder.rglob("*"))
    runs = []
    for _ in range(2):
        done = subprocess.run(command, cwd=REPO, env=env, capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stderr
        runs.append(json.loads(done.stdout.strip().splitlines()[-1]))
        entries = sorted((cache / "stewart-cosim" / "numba").glob("fmus_*.hydraulics.kernel-*/*"))
        runs[-1]["entries"] = [str(p) for p in entries]
    assert runs[0]["rows"] == 11 and runs[0]["p2"] > 0.0
    assert runs[1] == runs[0]  # the second run loads the cache: same results, no new entries
    assert any(p.endswith(".nbi") for p in runs[0]["entries"])
    assert any(p.endswith(".nbc") for p in runs[0]["entries"])
    assert sorted(p.relative_to(folder) for p in folder.rglob("*")) == before
