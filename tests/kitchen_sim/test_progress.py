"""Progress bars: a plain line every 5 % in a log, never a carriage return."""

from __future__ import annotations

import io

from kitchen_sim.progress import progress_bar


def test_a_log_gets_about_one_plain_line_per_five_percent(monkeypatch):
    log = io.StringIO()  # not a terminal
    monkeypatch.setattr("sys.stderr", log)
    bar = progress_bar(1000, "demos", unit="ep")
    for _ in range(1000):
        bar.update()
    bar.close()
    lines = log.getvalue().splitlines()
    assert "\r" not in log.getvalue()
    assert 20 <= len(lines) <= 23, lines
    assert lines[-1].startswith("demos: 100%") and "1000/1000" in lines[-1]


def test_a_disabled_bar_writes_nothing(monkeypatch):
    log = io.StringIO()
    monkeypatch.setattr("sys.stderr", log)
    bar = progress_bar(10, "x", disable=True)
    bar.update(10)
    bar.close()
    assert log.getvalue() == ""


def test_a_slow_bar_keeps_its_five_percent_lines(monkeypatch):
    """tqdm's monitor thread, seeing no line for `maxinterval` s, drops miniters to 1, after
    which every update is a line; a log's bar must not let it (a training epoch takes > 10 s)."""
    import time

    from tqdm import tqdm
    from tqdm._monitor import TMonitor

    monkeypatch.setattr("sys.stderr", io.StringIO())
    bar = progress_bar(1000, "train", unit="batch")
    bar.update()
    bar.last_print_t -= 3600  # an hour without a line
    monitor = TMonitor(tqdm, 0.01)  # checks every 10 ms
    try:
        time.sleep(0.2)
    finally:
        monitor.exit()
    assert bar.miniters == 50
    bar.close()


def test_two_open_bars_in_a_log_write_no_cursor_moves(monkeypatch):
    log = io.StringIO()
    monkeypatch.setattr("sys.stderr", log)
    outer = progress_bar(10, "trainings", unit="shard")
    inner = progress_bar(4, "rollouts", unit="shard")  # tqdm stacks it under the first with cursor moves
    inner.update(4)
    inner.close()
    outer.update(10)
    outer.close()
    assert "\x1b" not in log.getvalue()
    assert any(line.startswith("rollouts: 100%") for line in log.getvalue().splitlines())
