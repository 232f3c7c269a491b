"""One writer per output folder: an exclusive lock file in the folder that names its holder.

    from harness.folder_lock import folder_lock
    with folder_lock(out_dir, "harness sweep"):
        ...  # write into out_dir

The lock is the file `.harness.lock` in the folder, a small JSON record of its holder (command,
pid, host, boot id, the process's start time, when the lock was taken, a random token). It is
created atomically: the record is written to a file of a unique name and hard-linked to the lock
name (`link(2)` fails with EEXIST if the name exists; it is atomic on local file systems and on
NFS, where `O_CREAT|O_EXCL` is only atomic from NFSv3 on and `flock`/`fcntl` locks depend on the
lock daemon and are silently local on some mounts, so neither is relied on). A link whose reply
was lost on NFS and retried reads as EEXIST: the lock file's inode then tells it was ours. Where
hard links are not supported (some FUSE/SMB mounts), `O_CREAT|O_EXCL` is used instead.

A second writer is refused with one line naming the folder and the holder (`FolderBusyError`).
A lock whose holder is gone is taken over, with a log line:

* same host (same host name and boot id): the holder's pid is not alive, is a zombie, or now
  belongs to another process (its start time in /proc differs);
* another host (or an unreadable record): the holder refreshes the lock file's mtime every
  `heartbeat` seconds from a background thread; a lock not refreshed for `stale_after` seconds is
  stale. Its age is measured against the mtime of a file just written into the same folder, i.e.
  the file server's clock, so client clocks need not agree.

Two processes taking over the same stale lock are serialised by a guard directory
(`.harness.lock.takeover`, `mkdir(2)` is atomic on NFS too) inside which the lock is read and
judged again before it is replaced. A holder that finds its lock taken over (its heartbeat
stalled longer than `stale_after`, e.g. a suspended process) marks it lost: `check()` then raises,
and it does not remove the new holder's lock on release.

Within one process `folder_lock` is re-entrant: a nested lock of a folder already held is a no-op.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import secrets
import socket
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass
from pathlib import Path

from harness.errors import HarnessError

LOCK_NAME = ".harness.lock"
GUARD_SUFFIX = ".takeover"
#: Seconds between refreshes of the lock file's mtime by its holder.
HEARTBEAT_S = 10.0
#: A lock of another host not refreshed for this long is stale (several missed heartbeats).
STALE_AFTER_S = 120.0
#: A takeover guard older than this is left over by a killed taker and removed.
GUARD_STALE_S = 30.0
_ATTEMPTS = 100
_PAUSE_S = 0.05


class FolderBusyError(HarnessError):
    """The folder's lock is held by a live writer; `holder` describes it."""

    def __init__(self, folder: Path, holder: Holder | None, note: str = "") -> None:
        who = holder.describe() if holder else "another writer (unreadable lock record)"
        super().__init__(f"in use by {who}{note}; wait for it to end or choose another output folder",
                         str(folder))
        self.holder = holder


@dataclass(frozen=True)
class Holder:
    """Who holds a lock: the record stored in the lock file."""

    command: str
    pid: int
    host: str
    boot_id: str
    start_ticks: int | None  # the process's start time in clock ticks since boot (/proc), if known
    started: str  # when the lock was taken, UTC, ISO 8601
    token: str

    def describe(self) -> str:
        return f"{self.command} (pid {self.pid} on {self.host}, started {self.started})"

    def same_host(self) -> bool:
        return self.host == socket.gethostname() and self.boot_id == _boot_id()

    @classmethod
    def parse(cls, text: str) -> Holder | None:
        try:
            raw = json.loads(text)
            return cls(str(raw["command"]), int(raw["pid"]), str(raw["host"]), str(raw.get("boot_id", "")),
                       None if raw.get("start_ticks") is None else int(raw["start_ticks"]),
                       str(raw["started"]), str(raw["token"]))
        except (ValueError, KeyError, TypeError):
            return None


def _boot_id() -> str:
    try:
        return Path("/proc/sys/kernel/random/boot_id").read_text().strip()
    except OSError:
        return ""


def process_state(pid: int) -> tuple[str, int | None] | None:
    """(state letter, start time in clock ticks) of a local process, or None if there is none.

    Without /proc (not Linux) the state is "?" and the start time unknown.
    """
    if pid <= 0:
        return None
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return None
    except OSError:
        text = ""
    if text:
        fields = text.rsplit(")", 1)[-1].split()  # the command name may hold spaces and parentheses
        return fields[0], int(fields[19])
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return None
    except PermissionError:
        pass
    return "?", None


def _stale_reason(holder: Holder | None, age: float, stale_after: float) -> str | None:
    """Why the lock's holder is gone, or None if it may be alive."""
    if holder is not None and holder.same_host():
        state = process_state(holder.pid)
        if state is None:
            return f"its process {holder.pid} is gone"
        if state[0] in ("Z", "X"):
            return f"its process {holder.pid} has ended (zombie)"
        if holder.start_ticks is not None and state[1] is not None and state[1] != holder.start_ticks:
            return f"pid {holder.pid} now belongs to another process"
        return None
    if age > stale_after:
        return f"its heartbeat is {age:.0f} s old (more than {stale_after:.0f} s)"
    return None


class FolderLock:
    """The exclusive lock of one folder (not re-entrant; use `folder_lock` for that)."""

    def __init__(self, folder: Path | str, command: str, heartbeat: float = HEARTBEAT_S,
                 stale_after: float = STALE_AFTER_S, log: Callable[[str], None] | None = None) -> None:
        self.folder = Path(folder)
        self.path = self.folder / LOCK_NAME
        self.command = command
        self.heartbeat = heartbeat
        self.stale_after = stale_after
        self.log = log or _say
        self.holder: Holder | None = None
        self.lost: str | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # ------------------------------------------------------------------ acquire / release
    def acquire(self) -> FolderLock:
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise HarnessError(f"cannot create the output folder: {err.strerror}", str(self.folder)) from None
        state = process_state(os.getpid())
        me = Holder(self.command, os.getpid(), socket.gethostname(), _boot_id(),
                    state[1] if state else None,
                    time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), secrets.token_hex(8))
        text = json.dumps(asdict(me)) + "\n"
        last: Holder | None = None
        for _ in range(_ATTEMPTS):
            tmp = self.folder / f"{LOCK_NAME}.{me.host}.{me.pid}.{secrets.token_hex(4)}"
            try:
                _write_file(tmp, text)
            except OSError as err:
                raise HarnessError(f"cannot write the lock file: {err.strerror}", str(self.folder)) from None
            try:
                if self._create(tmp, text):
                    self._taken(me)
                    return self
                seen = self._read()
                if seen is None:
                    continue  # released meanwhile
                last, st = seen
                reason = _stale_reason(last, _fs_now(tmp) - st.st_mtime, self.stale_after)
                if reason is None:
                    raise FolderBusyError(self.folder, last)
                if self._take_over(tmp, text, st, reason):
                    self._taken(me)
                    return self
            finally:
                with contextlib.suppress(OSError):
                    tmp.unlink()
            time.sleep(_PAUSE_S)
        raise FolderBusyError(self.folder, last, " (the lock stayed contended)")

    def _create(self, tmp: Path, text: str) -> bool:
        """Make the lock file from `tmp` if there is none: True if it is now ours."""
        try:
            os.link(tmp, self.path)
        except FileExistsError:
            pass
        except OSError as err:
            if err.errno not in (errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP, errno.ENOSYS, errno.EMLINK):
                raise HarnessError(f"cannot create the lock file: {err.strerror}", str(self.path)) from None
            return self._create_exclusive(text)
        try:
            return os.stat(self.path).st_ino == os.stat(tmp).st_ino
        except FileNotFoundError:
            return False

    def _create_exclusive(self, text: str) -> bool:
        try:
            fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            return False
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        return True

    def _read(self) -> tuple[Holder | None, os.stat_result] | None:
        """The lock's record and stat (None if there is no lock file); an unreadable record is None."""
        for _ in range(3):
            try:
                with open(self.path, encoding="utf-8") as f:
                    st = os.fstat(f.fileno())
                    holder = Holder.parse(f.read())
            except FileNotFoundError:
                return None
            except (OSError, UnicodeDecodeError):
                try:
                    holder, st = None, os.stat(self.path)
                except FileNotFoundError:
                    return None
            if holder is not None:
                return holder, st
            time.sleep(_PAUSE_S)  # an O_EXCL lock file may not be written yet
        return holder, st

    def _take_over(self, tmp: Path, text: str, seen: os.stat_result, reason: str) -> bool:
        """Replace a stale lock under the takeover guard; True if the lock is now ours."""
        guard = self.folder / (LOCK_NAME + GUARD_SUFFIX)
        try:
            guard.mkdir()
        except FileExistsError:
            with contextlib.suppress(OSError):
                if _fs_now(tmp) - guard.stat().st_mtime > GUARD_STALE_S:
                    guard.rmdir()
                    self.log(f"removed a takeover guard left by a killed process in {self.folder}")
            return False
        except OSError as err:
            raise HarnessError(f"cannot take over the lock: {err.strerror}", str(self.path)) from None
        try:
            again = self._read()
            if again is not None:
                holder, st = again
                if st.st_ino != seen.st_ino:
                    return False  # replaced meanwhile: judge the new one
                if _stale_reason(holder, _fs_now(tmp) - st.st_mtime, self.stale_after) is None:
                    return False
                who = holder.describe() if holder else "an unreadable lock record"
                self.log(f"taking over the lock of {self.folder} from {who}: {reason}")
                with contextlib.suppress(FileNotFoundError):
                    self.path.unlink()
            return self._create(tmp, text)
        finally:
            with contextlib.suppress(OSError):
                guard.rmdir()

    def _taken(self, me: Holder) -> None:
        self.holder = me
        self.lost = None
        self._stop.clear()
        self._thread = threading.Thread(target=self._beat, name=f"lock {self.folder}", daemon=True)
        self._thread.start()

    def _beat(self) -> None:
        while not self._stop.wait(self.heartbeat):
            self.refresh()

    def refresh(self) -> bool:
        """Refresh the heartbeat if the lock is still ours; else mark it lost. True if still held."""
        if self.holder is None or self.lost:
            return False
        seen = self._read()
        if seen is None or seen[0] is None or seen[0].token != self.holder.token:
            now = seen[0].describe() if seen and seen[0] else "nobody"
            self.lost = f"its lock was taken over by {now}"
            self.log(f"warning: {self.folder}: {self.lost}")
            return False
        with contextlib.suppress(OSError):
            os.utime(self.path)
        return True

    def check(self) -> None:
        """Raise if the lock was lost (taken over by another writer) since it was acquired."""
        if self.lost:
            raise HarnessError(f"stopped writing: {self.lost}", str(self.folder))

    def release(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        if self.holder is None:
            return
        seen = self._read()
        if seen is not None and seen[0] is not None and seen[0].token == self.holder.token:
            with contextlib.suppress(FileNotFoundError):
                self.path.unlink()
        self.holder = None

    def __enter__(self) -> FolderLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()


def _write_file(path: Path, text: str) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())


def _fs_now(path: Path) -> float:
    """The folder's file-system clock now: the mtime of a file just written there."""
    try:
        return os.stat(path).st_mtime
    except OSError:
        return time.time()


def _say(text: str) -> None:
    from harness.errors import say

    say(text)


_HELD: dict[str, FolderLock] = {}
_HELD_GUARD = threading.Lock()


@contextlib.contextmanager
def folder_lock(folder: Path | str, command: str, log: Callable[[str], None] | None = None,
                heartbeat: float = HEARTBEAT_S, stale_after: float = STALE_AFTER_S) -> Iterator[FolderLock]:
    """Hold the folder's lock for the block (re-entrant within this process); see the module docstring."""
    folder = Path(folder)
    with contextlib.suppress(OSError):
        folder.mkdir(parents=True, exist_ok=True)
    name = os.path.realpath(folder)
    with _HELD_GUARD:
        held = _HELD.get(name)
    if held is not None:
        yield held
        return
    lock = FolderLock(folder, command, heartbeat, stale_after, log).acquire()
    with _HELD_GUARD:
        _HELD[name] = lock
    try:
        yield lock
    finally:
        with _HELD_GUARD:
            _HELD.pop(name, None)
        lock.release()
