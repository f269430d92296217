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


def test_the_walker_pipeline_stages_show_a_bar(capsys):
    """BC (like the demos and evaluation stages) reports its progress on stderr while it trains."""
    import numpy as np

    from locomimic.tasks.passive_walker.curriculum.bc import BcCfg, train_bc
    from locomimic.tasks.passive_walker.curriculum.demos import Demos

    rng = np.random.default_rng(0)
    m = 64
    demos = Demos(obs=rng.normal(size=(m, 11)).astype(np.float32), actions=rng.normal(size=(m, 3)).astype(np.float32),
                  world=np.zeros(m, dtype=int), step=np.arange(m), done=np.zeros(m, dtype=bool), step_dt=0.02)
    train_bc(demos, demos, "mse", BcCfg(epochs=3, batch_size=32, hidden_dims=(8,)))
    err = capsys.readouterr().err
    assert "BC (mse)" in err and "3/3" in err
