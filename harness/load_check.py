"""`harness validate`'s load test: every FMU binary instantiated and freed in a child process.

A binary that passes the static checks (`harness.binary_check`) may still crash or hang when
loaded (a corrupt relocation, a Python slave that segfaults on import). `harness validate`
therefore loads each distinct FMU of the archive once in a child process (`python -m
harness.load_check`): fmpy's FMU2Slave, fmi2Instantiate with the harness's logger, the start-value
read-back of `FmuSlave`, fmi2FreeInstance. The child reports each FMU on one line (`ok <i>` or
`error <i> <message>`); a child that dies or hangs is reported for the FMU it was loading, and the
remaining FMUs are loaded in a new child. `harness run` loads the binaries in its own process, after
the same static checks.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

from harness.errors import HarnessError, Problem, one_line

#: Seconds one FMU may take to load, instantiate and free in the child.
LOAD_TIMEOUT = 120.0


def check_loading(items: list[tuple[str, Path, object]]) -> list[Problem]:
    """Load each (label, unzipdir, ModelInfo) in child processes; a Problem per FMU that fails."""
    problems: list[Problem] = []
    todo = list(range(len(items)))
    while todo:
        spec = json.dumps([(i, str(items[i][1])) for i in todo])
        done, failure = _child(spec, len(todo))
        for i, message in done:
            if message:
                problems.append(Problem(items[i][0], "loading the binary", message))
        finished = {i for i, _ in done}
        rest = [i for i in todo if i not in finished]
        if not rest:
            break
        problems.append(Problem(items[rest[0]][0], "loading the binary", failure))
        todo = rest[1:]
    return problems


def _child(spec: str, n: int) -> tuple[list[tuple[int, str]], str]:
    """Run the child on `spec`; (reported results, why it stopped early)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "harness.load_check", spec],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL, text=True,
    )
    try:
        out, _ = proc.communicate(timeout=LOAD_TIMEOUT * n)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
        return _parse(out), f"loading did not finish within {LOAD_TIMEOUT:g} s (hangs?)"
    finally:
        if proc.poll() is None:  # interrupted while waiting: the child must not outlive us
            proc.kill()
            proc.wait()
    code = proc.returncode
    if code < 0:
        why = f"loading the binary crashed the process ({signal.Signals(-code).name})"
    else:
        why = f"the loading process ended with exit code {code}"
    return _parse(out), why


def _parse(out: str) -> list[tuple[int, str]]:
    done = []
    for line in out.splitlines():
        word, _, rest = line.partition(" ")
        if word in ("ok", "error"):
            idx, _, message = rest.partition(" ")
            done.append((int(idx), message if word == "error" else ""))
    return done


def _load_one(unzipdir: Path, index: int) -> None:
    from harness.fmu import FmuSlave, read_model

    model = read_model(unzipdir, str(unzipdir))
    slave = FmuSlave(f"load_check_{index}", unzipdir, model)
    slave.free()


def main(argv: list[str]) -> int:
    """Child: load every (index, unzipdir) of the JSON list in argv[0]; one line per FMU on stdout."""
    for index, unzipdir in json.loads(argv[0]):
        print(f"loading {index}", flush=True)
        try:
            _load_one(Path(unzipdir), index)
        except HarnessError as err:
            print(f"error {index} {one_line(err.message)}", flush=True)
        except Exception as err:  # noqa: BLE001 - reported to the parent as one line
            print(f"error {index} {one_line(f'{type(err).__name__}: {err}')}", flush=True)
        else:
            print(f"ok {index}", flush=True)
    sys.stdout.flush()
    os._exit(0)  # an FMU built by pythonfmu 0.7 itself (not ours) may abort at exit


if __name__ == "__main__":
    main(sys.argv[1:])
