"""File modes that follow the umask: temporary files and folders become what a plain open() would make."""

from __future__ import annotations

import os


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
