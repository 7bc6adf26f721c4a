"""What feedmix prints: the ETA only once it means something, and every line a record of the feedmix logger."""

import io
import logging

from feedmix import terminal
from feedmix.terminal import Echo


def _progress_lines(monkeypatch, steps):
    """Progress lines off a terminal for (seconds since start, done) steps of a 8-unit task."""
    now = [100.0]
    monkeypatch.setattr(terminal.time, "monotonic", lambda: now[0])
    out = io.StringIO()
    e = Echo(0, out, interval=0.0, quiet_start=0.0)
    for t, done in steps:
        now[0] = 100.0 + t
        e.progress("[3/9] gain", done, 8)
    return out.getvalue().splitlines()


def test_no_eta_before_a_tenth_of_the_work_or_two_seconds(monkeypatch):
    lines = _progress_lines(monkeypatch, [(0.0, 0), (0.5, 1), (5.0, 1), (10.0, 4)])
    assert "ETA" not in lines[1]          # 1/8 done after 0.5 s: too early to tell
    assert lines[2].endswith("ETA 35 s")  # 1/8 after 5 s: 7 more at 5 s each
    assert lines[3].endswith("ETA 10 s")  # 4/8 after 10 s


def test_no_eta_of_zero_seconds(monkeypatch):
    lines = _progress_lines(monkeypatch, [(0.0, 0), (3.0, 7)])  # 7/8 at 3 s: 0.4 s left
    assert "ETA" not in lines[-1]


def test_lines_and_warnings_are_records_of_the_feedmix_logger(caplog):
    out = io.StringIO()
    e = Echo(-2, out)  # silent: only the logger
    with caplog.at_level(logging.DEBUG, logger="feedmix"):
        e.line("[1/9] simulate ... done")
        e.detail("why: first run")
        e.warn("the fit is loose")
    assert out.getvalue() == ""
    got = [(r.name, r.levelno, r.getMessage()) for r in caplog.records]
    assert got == [("feedmix", logging.INFO, "[1/9] simulate ... done"), ("feedmix", logging.DEBUG, "why: first run"),
                   ("feedmix", logging.WARNING, "the fit is loose")]
    Echo(-1, out).warn("shown at -q")
    assert out.getvalue() == "feedmix: warning: shown at -q\n"
