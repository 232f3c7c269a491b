"""harness.folder_lock: one writer per folder, refused in one line naming the holder; a dead holder's
lock (gone pid, reused pid, another host's stale heartbeat) taken over, and by one taker only."""

from __future__ import annotations

import errno
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from harness import folder_lock as fl
from harness.errors import HarnessError
from harness.folder_lock import LOCK_NAME, FolderBusyError, FolderLock, folder_lock

ROOT = Path(__file__).resolve().parents[2]

HOLD = """
import sys, time
from harness.folder_lock import FolderLock
lock = FolderLock(sys.argv[1], "holder test").acquire()
print("held", flush=True)
time.sleep(float(sys.argv[2]))
lock.release()
"""

RACE = """
import sys, time
from harness.folder_lock import FolderBusyError, FolderLock
while time.time() < float(sys.argv[2]):
    time.sleep(0.001)
try:
    lock = FolderLock(sys.argv[1], "racer", log=lambda _t: None).acquire()
except FolderBusyError:
    print("busy", flush=True)
else:
    print("got", flush=True)
    time.sleep(1.5)
    lock.release()
"""


def _holder(folder: Path, seconds: float = 30.0) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(folder), str(seconds)], cwd=ROOT,
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "held"
    return proc


def _record(folder: Path, **fields: object) -> Path:
    rec = {"command": "harness sweep", "pid": os.getpid(), "host": socket.gethostname(),
           "boot_id": fl._boot_id(), "start_ticks": fl.process_state(os.getpid())[1],
           "started": "2026-01-01T00:00:00Z", "token": "0" * 16, **fields}
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / LOCK_NAME
    path.write_text(json.dumps(rec), encoding="utf-8")
    return path


def test_a_second_writer_is_refused_in_one_line_naming_folder_and_holder(tmp_path: Path) -> None:
    out = tmp_path / "results"
    proc = _holder(out)
    try:
        with pytest.raises(FolderBusyError) as info, folder_lock(out, "harness sweep"):
            pass
        text = str(info.value)
        assert "\n" not in text and text.startswith(f"{out}: in use by holder test ")
        assert f"(pid {proc.pid} on {socket.gethostname()}, started 20" in text
        assert info.value.holder.pid == proc.pid
    finally:
        proc.kill()
        proc.wait()


def test_a_killed_holders_lock_is_taken_over_with_a_log_line(tmp_path: Path) -> None:
    out = tmp_path / "results"
    proc = _holder(out)
    proc.send_signal(signal.SIGKILL)
    time.sleep(0.2)  # not reaped yet: a zombie is a dead holder too
    lines: list[str] = []
    with folder_lock(out, "harness sweep", log=lines.append) as lock:
        assert lock.holder.pid == os.getpid()
        assert json.loads((out / LOCK_NAME).read_text())["token"] == lock.holder.token
    proc.wait()
    assert len(lines) == 1 and f"taking over the lock of {out} from holder test (pid {proc.pid}" in lines[0]
    assert not (out / LOCK_NAME).exists(), "released on exit"
    assert sorted(p.name for p in out.iterdir()) == [], "no temporary files left"


def test_a_reused_pid_and_a_gone_pid_are_dead_holders(tmp_path: Path) -> None:
    lines: list[str] = []
    _record(tmp_path / "a", start_ticks=fl.process_state(os.getpid())[1] + 1)  # this pid, another start
    with folder_lock(tmp_path / "a", "t", log=lines.append):
        pass
    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True, check=True)
    _record(tmp_path / "b", pid=int(gone.stdout))
    with folder_lock(tmp_path / "b", "t", log=lines.append):
        pass
    assert "now belongs to another process" in lines[0] and "is gone" in lines[1]


def test_a_live_holder_of_this_process_is_not_taken_over(tmp_path: Path) -> None:
    _record(tmp_path)  # this very process, same start time: alive
    with pytest.raises(FolderBusyError, match=f"pid {os.getpid()} on"):
        FolderLock(tmp_path, "t").acquire()


def test_another_hosts_lock_is_stale_only_after_its_heartbeat_age(tmp_path: Path) -> None:
    path = _record(tmp_path, host="node-elsewhere", pid=1)
    with pytest.raises(FolderBusyError, match="pid 1 on node-elsewhere"):
        FolderLock(tmp_path, "t", stale_after=60).acquire()
    old = time.time() - 61
    os.utime(path, (old, old))
    lines: list[str] = []
    lock = FolderLock(tmp_path, "t", stale_after=60, log=lines.append).acquire()
    lock.release()
    assert "its heartbeat is 61 s old (more than 60 s)" in lines[0]


def test_the_heartbeat_refreshes_and_a_lost_lock_stops_the_writer(tmp_path: Path) -> None:
    lines: list[str] = []
    lock = FolderLock(tmp_path, "t", heartbeat=0.05, log=lines.append).acquire()
    path = tmp_path / LOCK_NAME
    old = time.time() - 100
    os.utime(path, (old, old))
    deadline = time.monotonic() + 10
    while path.stat().st_mtime < old + 50 and time.monotonic() < deadline:
        time.sleep(0.02)
    assert path.stat().st_mtime > old + 50, "the heartbeat refreshed the mtime"
    lock.check()
    _record(tmp_path, host="node-elsewhere", pid=7, token="f" * 16)  # taken over meanwhile
    while lock.lost is None and time.monotonic() < deadline:
        time.sleep(0.02)
    with pytest.raises(HarnessError, match="stopped writing: its lock was taken over by harness sweep"):
        lock.check()
    lock.release()
    assert "pid 7 on node-elsewhere" in lines[0]
    assert path.exists(), "the new holder's lock is not removed"


def test_the_lock_is_reentrant_within_a_process(tmp_path: Path) -> None:
    with folder_lock(tmp_path, "outer") as outer, folder_lock(tmp_path / ".", "inner") as inner:
        assert inner is outer
    assert not (tmp_path / LOCK_NAME).exists()


def test_without_hard_links_exclusive_create_is_used(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def no_link(*_a: object) -> None:
        raise OSError(errno.EPERM, "Operation not permitted")

    monkeypatch.setattr(fl.os, "link", no_link)
    lock = FolderLock(tmp_path, "first").acquire()
    with pytest.raises(FolderBusyError, match="in use by first"):
        FolderLock(tmp_path, "second").acquire()
    lock.release()
    assert not (tmp_path / LOCK_NAME).exists()


def test_racing_takers_of_a_stale_lock_give_one_holder(tmp_path: Path) -> None:
    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True, check=True)
    _record(tmp_path, pid=int(gone.stdout))
    start = time.time() + 1.5  # the racers start at once, after their interpreters are up
    procs = [subprocess.Popen([sys.executable, "-c", RACE, str(tmp_path), str(start)], cwd=ROOT,
                              stdout=subprocess.PIPE, text=True) for _ in range(5)]
    outs = [p.communicate(timeout=60)[0].strip() for p in procs]
    assert sorted(outs) == ["busy"] * 4 + ["got"]
