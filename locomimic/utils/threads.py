"""The CPU threads of torch's intra-op pool (and OpenMP / MKL under it): one setting for every command.

Small networks and few worlds gain nothing from more threads, and a pool with more threads than free
cores stalls as soon as another process shares them (docs/performance.md, "CPU threads"). The setting
is applied through ``OMP_NUM_THREADS`` / ``MKL_NUM_THREADS`` before torch starts its pool, and through
``torch.set_num_threads`` where torch is already imported.
"""

from __future__ import annotations

import os
import sys
from typing import Any

from locomimic.utils.config import ConfigError

DEFAULT = 1
"""Threads when the setting is ``auto`` (measured: docs/performance.md, "CPU threads")."""


def resolve_threads(value: Any, field: str = "torch_threads") -> int:
    """``auto`` -> :data:`DEFAULT`, ``all`` -> the cores this process may use, else a positive integer."""
    if value in ("auto", None):
        return DEFAULT
    if value == "all":
        return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ConfigError(f"{field}={value!r}: expected auto, all or a positive number of threads")
    return value


def set_torch_threads(value: Any, field: str = "torch_threads") -> int:
    """Apply the setting (see :func:`resolve_threads`) to this process; returns the thread count."""
    n = resolve_threads(value, field)
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = str(n)
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(n)
    return n
