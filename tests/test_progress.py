"""The shared progress display: off is silent, on writes to stderr only."""

from __future__ import annotations

from cablekit.progress import ProgressBar


def test_disabled_bar_is_silent(capsys):
    with ProgressBar("work", 5, unit="items", enabled=False) as bar:
        bar.advance(2)
        bar.update(completed=4, label="more")
        bar.print("hidden")
    out = capsys.readouterr()
    assert out.out == "" and out.err == ""
    assert not bar.enabled


def test_enabled_bar_writes_to_stderr(capsys):
    with ProgressBar("work", 3, unit="items", enabled=True, transient=False) as bar:
        bar.advance(3)
        bar.print("a line")
    out = capsys.readouterr()
    assert out.out == ""
    assert "a line" in out.err and "3/3" in out.err and "items" in out.err


def test_no_work_shows_no_bar(capsys):
    with ProgressBar("work", 0, enabled=True) as bar:
        bar.advance()
    assert not bar.enabled and capsys.readouterr().err == ""
