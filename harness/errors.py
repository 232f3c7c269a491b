"""Errors of the harness: every user-facing failure names the file and the element it concerns."""

from __future__ import annotations

import contextlib
import sys
from dataclasses import dataclass

#: Longest error line the harness prints (a huge value or log text is cut in the middle).
MAX_LINE = 600


def one_line(text: object, limit: int = MAX_LINE) -> str:
    """`text` as one printable line: control characters (newlines too) escaped as `\\xNN`/`\\n`,
    at most `limit` characters (the middle is replaced by ` ... `)."""
    line = "".join(
        ch if ch.isprintable() else ch.encode("unicode_escape").decode("ascii") for ch in str(text)
    )
    if len(line) > limit:
        keep = (limit - 5) // 2
        line = f"{line[:keep]} ... {line[len(line) - keep:]}"
    return line


def say(line: str, limit: int = 2000) -> None:
    """Print `line` on stderr as one bounded line; a closed or full stderr is ignored."""
    with contextlib.suppress(OSError, ValueError, AttributeError):
        print(one_line(line, limit), file=sys.stderr, flush=True)


@dataclass(frozen=True)
class Problem:
    """One problem found while checking an archive: `file: element: message`."""

    file: str
    element: str
    message: str

    def __str__(self) -> str:
        parts = [p for p in (self.file, self.element) if p]
        return one_line(": ".join([*parts, self.message]))


class HarnessError(Exception):
    """A user-facing error; `str()` is the one-line message the CLI prints (no traceback)."""

    def __init__(self, message: str, file: str = "", element: str = "") -> None:
        super().__init__(message)
        self.message = message
        self.file = file
        self.element = element

    @classmethod
    def from_problem(cls, problem: Problem) -> HarnessError:
        return cls(problem.message, problem.file, problem.element)

    @property
    def problem(self) -> Problem:
        return Problem(self.file, self.element, self.message)

    def __str__(self) -> str:
        return str(self.problem)


class ProblemsError(HarnessError):
    """Several problems at once (validation); the message is the first, `problems` holds all."""

    def __init__(self, problems: list[Problem]) -> None:
        first = problems[0]
        extra = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        super().__init__(first.message + extra, first.file, first.element)
        self.problems = problems


class StepFailedError(HarnessError):
    """A component failed (non-OK status) during a step or an FMI call; results up to `time` exist."""

    def __init__(self, component: str, time: float, detail: str, log: str = "") -> None:
        message = f"t={time:.9g} s: {detail}" + (f": {log}" if log else "")
        super().__init__(message, "", f"component {component}")
        self.component = component
        self.time = time
        self.log = log
