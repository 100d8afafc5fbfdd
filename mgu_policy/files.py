"""File modes that follow the umask: temporary files and folders become what a plain open() would make."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def share_like_open(fd: int) -> None:
    """Give a ``tempfile.mkstemp`` file (0600) the mode ``open()`` would: 0666 less the umask."""
    os.fchmod(fd, 0o666 & ~_umask())


def share_like_mkdir(path: str | os.PathLike) -> None:
    """Give a ``tempfile.mkdtemp`` folder (0700) the mode ``mkdir`` would: 0777 less the umask."""
    os.chmod(path, 0o777 & ~_umask())


def share_path_like_open(path: str | os.PathLike) -> None:
    """:func:`share_like_open` for a file written by a library that makes its own (0600) file."""
    os.chmod(path, 0o666 & ~_umask())


def atomic_write(path: str | os.PathLike, write: Callable[[IO[Any]], Any], binary: bool = False) -> None:
    """Write ``path`` through ``write(file)`` under a temporary name, then rename it into place.

    A crash leaves the previous file or none, never half of one; the temporary file is removed
    on failure; the file gets the mode ``open()`` would give it; a failed write (a full disk)
    is an ``OSError`` that names ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        share_like_open(fd)
        with os.fdopen(fd, "wb" if binary else "w") as f:
            write(f)
        os.replace(tmp, path)
    except OSError as err:
        if err.errno is None or err.filename is not None:
            raise
        raise OSError(err.errno, err.strerror, str(path)) from err
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
