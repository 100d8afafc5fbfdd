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


def folder_lock(folder: Path, what: str, attempt_of: str | None = None, wait_s: float = 0.0):
    """The lock of `folder` (its `.mgu.lock`): one writer per dataset, run or results folder.

    Returns `exclusive(folder / LOCK_NAME, what, attempt_of, wait_s)`, a context manager: calling
    this takes no lock; the lock is taken when its `with` block is entered and released when the
    block exits. `what`, `attempt_of` and `wait_s` are as in `exclusive`.
    """
    return exclusive(Path(folder) / LOCK_NAME, what, attempt_of, wait_s)


@contextmanager
def exclusive(path: Path, what: str, attempt_of: str | None = None, wait_s: float = 0.0) -> Iterator[Path]:
    """Hold the lock file `path` while the block runs; refuse if a live process holds it (after
    waiting up to `wait_s` seconds for it to let go).

    A lock left by a process that no longer exists (killed with SIGKILL), or one that cannot be
    read, is taken over. Whether a process lives can only be seen on its own host, so a lock
    held from another host is refused. A lock that names the same `attempt_of` is taken over
    from any host, whether its process lives or not: it is an earlier attempt of this same work.
    On exit the lock is removed only if it still holds this process's pid. The folder of `path`
    is created if need be.

    Args:
        what: names this run in the lock, for the other process's error message.
        attempt_of: the id of one piece of work that a scheduler runs again after the machine of
            its first attempt was lost (a Dask task's key); None for work that is not retried.
        wait_s: while a live process holds the lock, look again every POLL_S seconds for this
            long (saying once on stderr whom it waits for) before refusing; 0 refuses at once.

    Yields:
        `path`.

    Raises:
        LockedError: on entering the block, when a live process (or one on another host) holds
            the lock (still, after `wait_s`), or other runs kept taking it while this one tried.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    me = {"pid": os.getpid(), "host": socket.gethostname(), "what": what,
          "command": " ".join(sys.argv), "since": time.strftime("%Y-%m-%dT%H:%M:%S"), "attempt_of": attempt_of}
    deadline, said = time.monotonic() + max(0.0, wait_s), False
    while True:
        try:
            _take(path, me)
            break
        except LockedError as refused:
            if time.monotonic() + POLL_S > deadline:
                raise
            if not said:
                print(f"waiting up to {wait_s:.0f} s for the lock: {refused}", file=sys.stderr, flush=True)
                said = True
            time.sleep(POLL_S)
    try:
        yield path
    finally:
        if (_holder(path) or {}).get("pid") == me["pid"]:
            path.unlink(missing_ok=True)


POLL_S = 2.0  # seconds between two looks of an `exclusive` that waits


def _take(path: Path, me: dict) -> None:
    """Create the lock file `path` holding `me`, taking over a stale one (see `exclusive`).

    Raises:
        LockedError: a live process (or one on another host) holds it.
    """
    for _ in range(2):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            other = _holder(path)
            same_host = other is not None and other.get("host") == me["host"]
            retried = me["attempt_of"] is not None and other is not None and other.get("attempt_of") == me["attempt_of"]
            if other is not None and not retried and (not same_host or _alive(int(other.get("pid", -1)))):
                raise LockedError(
                    f"{path.parent} is in use by {other.get('what', 'another run')} (pid {other.get('pid')} on "
                    f"{other.get('host')}, since {other.get('since')}: {other.get('command')}); wait for it to "
                    f"finish, or delete {path} if that process is gone") from None
            path.unlink(missing_ok=True)  # stale: its process is gone, or it was an earlier attempt
            continue
        try:
            with os.fdopen(fd, "w") as f:
                json.dump(me, f)
        except OSError as err:  # a full disk: no half-written lock stays, and the message names it
            path.unlink(missing_ok=True)
            raise OSError(err.errno, err.strerror, str(path)) from err
        return
    raise LockedError(f"could not take {path}: another run keeps taking it; try again")
