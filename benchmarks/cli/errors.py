"""How the `mgu` command reports a failure: one line naming the problem and the fix."""

from __future__ import annotations

import sys

from kitchen_sim import render
from kitchen_sim.lock import LockedError


def close_progress_bars() -> None:
    """End the progress bars the failure left open, so that the message starts a line of its own."""
    tqdm = getattr(sys.modules.get("tqdm"), "tqdm", None)
    for bar in list(getattr(tqdm, "_instances", ())):
        bar.close()


def expected_errors() -> tuple[type[BaseException], ...]:
    """What bad input, files or the machine cause, as opposed to bugs (which keep their traceback).

    A module's own errors are listed once it is imported: before that, nothing raised them.
    """
    kinds: list[type[BaseException]] = [ValueError, OSError, render.RenderBackendError, LockedError]
    train = sys.modules.get("mgu_policy.training.loop")
    if train is not None:
        kinds.append(train.TrainingDivergedError)
    generate = sys.modules.get("kitchen_sim.generate")
    if generate is not None:
        kinds.append(generate.ExpertFailedError)
    engine = sys.modules.get("benchmarks.study.cluster")
    if engine is not None:
        kinds.append(engine.ClusterError)
    return tuple(kinds)


# a file system error's kind -> how to fix it (its message says what happened)
_OS_FIXES = ((FileExistsError, "give a folder there, or a path that does not exist yet"),
             (NotADirectoryError, "a part of the path is a file: give a path through folders"),
             (IsADirectoryError, "that is a folder: give a file path"),
             (PermissionError, "choose a place you may write to, or change its permissions"),
             (FileNotFoundError, "check the path"))


def problem(exc: Exception) -> str:
    """One line: what went wrong and what to do (the project's messages say both)."""
    if isinstance(exc, OSError) and exc.errno is not None and exc.strerror:
        where = " -> ".join(str(f) for f in (exc.filename, exc.filename2) if f is not None)
        fix = next((fix for kind, fix in _OS_FIXES if isinstance(exc, kind)),
                   "check the path, its permissions and the free disk space")
        text = f"{where + ': ' if where else ''}{exc.strerror}; {fix}"
    else:
        text = str(exc) or type(exc).__name__
    return " ".join(text.split())
