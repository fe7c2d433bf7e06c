"""The one error type a user sees: printed as one line, exit code 2, never a traceback."""
from __future__ import annotations

WORKER_PREFIX = "Caught "              # torch's DataLoader re-raises a worker's error as "Caught X in ...\nOriginal ..."


class WorkbenchError(Exception):
    """Bad input or a state the user must fix; the message says what and where."""


def first_line(exc: BaseException) -> str:
    """The first line of an exception's message, or its type's name when it has none."""
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def one_line(exc: BaseException) -> str:
    """The message to print: a loader worker's error re-raised by torch carries the worker's traceback in its
    text; keep only the original message (its last line, less the exception's name)."""
    text = str(exc).strip()
    if text.startswith(WORKER_PREFIX) and "\n" in text:
        last = text.splitlines()[-1].strip()
        name = f"{type(exc).__module__}.{type(exc).__name__}: "
        for prefix in (name, f"{type(exc).__name__}: "):
            if last.startswith(prefix):
                return last[len(prefix):]
        return last
    return " ".join(text.split("\n"))
