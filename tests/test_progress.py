"""The commands' progress bar (locomimic.utils.progress): what a log or a captured stream shows."""

from __future__ import annotations

import io

from locomimic.utils import progress as progress_module
from locomimic.utils.progress import progress, track


def test_bar_shows_count_eta_rate_and_extra_counts():
    out = io.StringIO()  # not a terminal: a log, a pipe, a test's capture
    with progress(50, "play", unit="step", file=out) as bar:
        for k in range(50):
            bar.update()
            bar.set_postfix_str(f"frames {k + 1}", refresh=False)
    last = out.getvalue().split("\r")[-1].strip()
    assert last.startswith("play: 100%|")
    assert "50/50 steps" in last and "step/s" in last and "frames 50" in last
    assert "<00:00" in last  # elapsed < remaining: the ETA


def test_a_log_gets_few_lines_not_every_update():
    out = io.StringIO()
    with progress(10_000, "eval", file=out) as bar:
        for _ in range(10_000):
            bar.update()
    # the first line and the last: updates within LOG_INTERVAL_S write nothing into a file
    assert out.getvalue().count("eval:") <= 3
    assert progress_module.LOG_INTERVAL_S >= 1.0


def test_track_yields_every_item_and_ends_full(capsys):
    assert list(track(["a", "b", "c"], "convert", unit="clip")) == ["a", "b", "c"]
    err = capsys.readouterr().err  # bars go to stderr: stdout keeps the results
    assert "convert: 100%" in err and "3/3 clips" in err
