"""The commands' progress bar: one style over ``tqdm`` for every long loop (play, eval, pipeline stages,
motion conversion).

A bar goes to stderr, so stdout keeps only results (tables, ``wrote <path>``) and stays parseable.
On a terminal it redraws ten times a second; into a file or a pipe (a log, a CI job, a test's
captured output) it writes a line at most every ``LOG_INTERVAL_S`` seconds and a last one at the end,
so a log shows that the command is alive without filling up with redraws.

    with progress(steps, "play", unit="step") as bar:
        for _ in range(steps):
            ...
            bar.update()
            bar.set_postfix_str(f"frames {len(frames)}", refresh=False)
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator
from typing import TypeVar

from tqdm import tqdm

T = TypeVar("T")

LOG_INTERVAL_S = 5.0
"""Seconds between two lines of a bar that does not write to a terminal."""
BAR_FORMAT = "{desc}: {percentage:3.0f}%|{bar:20}| {n_fmt}/{total_fmt} {unit}s [{elapsed}<{remaining}, {rate_fmt}]{postfix}"
"""Steps (or items) done of all, elapsed < ETA, rate; ``postfix`` carries what else counts (frames, episodes)."""


def progress(total: int | None, desc: str, unit: str = "step", file=None, leave: bool = True) -> tqdm:
    """A bar over ``total`` items (None: unknown, no ETA), named ``desc``; use it as a context manager
    and call ``update(n)`` per item, ``set_postfix_str`` for extra counts. ``file`` defaults to stderr."""
    file = sys.stderr if file is None else file
    terminal = bool(getattr(file, "isatty", lambda: False)())
    return tqdm(
        total=total, desc=desc, unit=unit, file=file, leave=leave, dynamic_ncols=terminal,
        mininterval=0.1 if terminal else LOG_INTERVAL_S, maxinterval=LOG_INTERVAL_S if terminal else 1e9,
        bar_format=BAR_FORMAT if total is not None else None, ascii=None if terminal else " #",
    )


def track(items: Iterable[T], desc: str, total: int | None = None, unit: str = "item") -> Iterator[T]:
    """``items`` with a bar, for a loop over a known collection (``total`` defaults to ``len(items)``)."""
    if total is None and hasattr(items, "__len__"):
        total = len(items)  # type: ignore[arg-type]
    with progress(total, desc, unit=unit) as bar:
        for item in items:
            yield item
            bar.update()
