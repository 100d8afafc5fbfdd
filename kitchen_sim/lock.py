"""A lock file that keeps two runs from writing into the same folder at once."""

from __future__ import annotations

import json
import os
import socket
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

LOCK_NAME = ".mgu.lock"


class LockedError(RuntimeError):
    """Another live process holds the lock."""


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    return True


def _holder(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def folder_lock(folder: Path, what: str):
    """`exclusive(folder / .mgu.lock)`: one writer per dataset, run or results folder."""
    return exclusive(Path(folder) / LOCK_NAME, what)


@contextmanager
def exclusive(path: Path, what: str) -> Iterator[Path]:
    """Hold the lock file `path` while the block runs; refuse if a live process holds it.

    A lock left by a process that no longer exists (killed with SIGKILL) is taken over. `what`
    names this run in the lock, for the other process's error message.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    me = {"pid": os.getpid(), "host": socket.gethostname(), "what": what,
          "command": " ".join(sys.argv), "since": time.strftime("%Y-%m-%dT%H:%M:%S")}
    for _ in range(2):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            other = _holder(path)
            same_host = other is not None and other.get("host") == me["host"]
            if other is not None and (not same_host or _alive(int(other.get("pid", -1)))):
                raise LockedError(
                    f"{path.parent} is in use by {other.get('what', 'another run')} (pid {other.get('pid')} on "
                    f"{other.get('host')}, since {other.get('since')}: {other.get('command')}); wait for it to "
                    f"finish, or delete {path} if that process is gone") from None
            path.unlink(missing_ok=True)  # stale: its process is gone
            continue
        with os.fdopen(fd, "w") as f:
            json.dump(me, f)
        break
    else:
        raise LockedError(f"could not take {path}: another run keeps taking it; try again")
    try:
        yield path
    finally:
        if (_holder(path) or {}).get("pid") == me["pid"]:
            path.unlink(missing_ok=True)
