"""Termination signals handled as Ctrl-C: a run stopped by a scheduler keeps its iterations.

``SIGTERM`` is what ``timeout``, ``kill``, ``docker stop`` and cluster schedulers send, ``SIGHUP`` what a
closed terminal sends; Python ends on both without unwinding, so a training run would lose every
iteration since its last checkpoint. :func:`interrupt_on_termination` turns them into
:class:`Terminated` (a ``KeyboardInterrupt``), which the commands already handle by saving.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

_HANDLED = tuple(s for s in (getattr(signal, "SIGTERM", None), getattr(signal, "SIGHUP", None)) if s is not None)


class Terminated(KeyboardInterrupt):
    """Raised in the main thread when the process receives ``signum`` (SIGTERM, SIGHUP)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _raise(signum, frame) -> None:
    raise Terminated(signum)


def interrupt_on_termination() -> None:
    """Raise :class:`Terminated` on SIGTERM and SIGHUP from now on (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        return
    for s in _HANDLED:
        signal.signal(s, _raise)


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """Hold SIGINT, SIGTERM and SIGHUP until the block ends (e.g. while the last checkpoint is written);
    the first one that arrived is raised afterwards."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []
    sigs = (signal.SIGINT, *_HANDLED)
    old = {s: signal.signal(s, lambda signum, frame: pending.append(signum)) for s in sigs}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        if pending:
            if pending[0] == signal.SIGINT:
                raise KeyboardInterrupt
            raise Terminated(pending[0])


def describe(error: KeyboardInterrupt) -> str:
    """``"stopped by SIGTERM"`` or ``"interrupted"`` (Ctrl-C)."""
    return f"stopped by {signal.Signals(error.signum).name}" if isinstance(error, Terminated) else "interrupted"


def exit_code(error: KeyboardInterrupt) -> int:
    """The shell's convention, 128 + the signal's number: 130 for Ctrl-C, 143 for SIGTERM, 129 for SIGHUP."""
    return 128 + (error.signum if isinstance(error, Terminated) else int(signal.SIGINT))
