"""What every runner shares: the rollout collector, the replay buffer, the training-loop cadence, the runner
protocol, checkpoints and logging (networks and the observation normaliser: :mod:`locomimic.rl.networks`,
:mod:`locomimic.rl.normalizer`).

Names are imported from their modules at first use, so that finding a run's checkpoints
(``latest_checkpoint``) imports no torch: the commands answer a bad command line before the heavy imports.
"""

from __future__ import annotations

import importlib

_HOMES = {
    "latest_checkpoint": "checkpoint",
    "load_checkpoint": "checkpoint",
    "save_checkpoint": "checkpoint",
    "Collector": "collector",
    "EpisodeStats": "collector",
    "Transition": "collector",
    "MetricLogger": "logger",
    "Iteration": "loop",
    "checkpoint_path": "loop",
    "training_iterations": "loop",
    "ReplayBuffer": "replay",
    "Window": "replay",
    "Runner": "runner",
}

__all__ = sorted(_HOMES)


def __getattr__(name: str):
    if name in _HOMES:
        return getattr(importlib.import_module(f"locomimic.rl.{_HOMES[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_HOMES))
