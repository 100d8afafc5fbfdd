"""Progress bars that suit where they are shown: a live bar on a terminal, plain lines in a log."""

from __future__ import annotations

import re
import sys
from typing import Any, TextIO

from tqdm import tqdm

LOG_STEPS = 20  # in a log, one line per 1/LOG_STEPS of the work (every 5 %)
_CURSOR_MOVES = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")  # what tqdm writes to stack bars on a terminal


class _Lines:
    """A stream for tqdm that turns its carriage-return redraws into one plain line each (and
    drops the cursor moves it uses to stack two bars, meaningless in a log)."""

    def __init__(self, stream: TextIO):
        self.stream = stream

    def write(self, text: str) -> None:
        text = _CURSOR_MOVES.sub("", text.replace("\r", "")).strip()
        if text:
            self.stream.write(text + "\n")

    def flush(self) -> None:
        self.stream.flush()


def progress_bar(total: int, desc: str, unit: str = "it", disable: bool = False, **kwargs: Any) -> tqdm:
    """A tqdm bar on stderr; when stderr is not a terminal (a log file, `nohup`), a line every
    5 % of `total` instead of a redraw every fraction of a second."""
    stream = sys.stderr
    if disable or stream.isatty():
        return tqdm(total=total, desc=desc, unit=unit, disable=disable, file=stream, **kwargs)
    # maxinterval=inf: else tqdm's monitor thread, seeing no line for 10 s (one slow training
    # epoch), sets miniters to 1 and every update after that becomes a line of the log.
    return tqdm(total=total, desc=desc, unit=unit, file=_Lines(stream), mininterval=0,
                maxinterval=float("inf"), miniters=max(1, total // LOG_STEPS), ascii=True, **kwargs)
