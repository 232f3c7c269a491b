"""Every command that writes into an output folder it may share with another run refuses a folder
held by another writer, in one line naming the folder and the holder, before it writes anything
(the takeover of a dead holder's lock is the lock module's, tested in tests/unit/test_folder_lock.py
and on a cluster in tests/sweep/test_sweep_lock.py)."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from harness.folder_lock import LOCK_NAME
from tests.studies.conftest import REPO

HOLD = """
import sys, time
from harness.folder_lock import FolderLock
lock = FolderLock(sys.argv[1], "harness sweep").acquire()
print("held", flush=True)
time.sleep(60)
"""


def _workspace(out: Path) -> int:
    from studies.workspace.__main__ import main

    return main(["--poses", "2", "--cosim", "0", "--out", str(out), "--workers", "1",
                 "--volume-samples", "100"])


def _calibration(out: Path) -> int:
    from studies.calibration import main

    return main(["--out", str(out), "--samples", "2", "--workers", "0"])


def _compare(out: Path) -> int:
    from harness.cli import main

    return main(["compare", str(REPO / "build" / "ssp" / "step_rate.ssp"), "--out-dir", str(out), "--quiet"])


def _force_control(out: Path) -> int:
    from studies.force_control import main

    (out / "results.csv").write_text("key,status\n", encoding="utf-8")  # a sweep folder being written
    return main(["contact-map", str(out)])


@pytest.mark.parametrize("command", [_workspace, _calibration, _compare, _force_control],
                         ids=lambda f: f.__name__[1:])
def test_a_second_writer_is_refused_in_one_line(tmp_path: Path, command, capsys) -> None:
    out = tmp_path / "shared"
    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(out)], cwd=REPO, stdout=subprocess.PIPE,
                              text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        capsys.readouterr()
        assert command(out) == 1
        err = capsys.readouterr().err
        assert err.count("\n") == 1, err
        assert f"error: {out}: in use by harness sweep (pid {holder.pid} on {socket.gethostname()}, " \
               "started 20" in err
        written = {p.name for p in out.iterdir()} - {LOCK_NAME, "results.csv"}
        assert not written, "nothing written"
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()

