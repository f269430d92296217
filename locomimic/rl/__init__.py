"""What every runner shares: the rollout collector, the replay buffer, the training-loop cadence, the runner
protocol, checkpoints and logging, the annealed weights (``Anneal``) (networks and the observation normaliser: :mod:`locomimic.rl.networks`,
:mod:`locomimic.rl.normalizer`).

Names are imported from their modules at first use, so that finding a run's checkpoints
(``latest_checkpoint``) imports no torch: the commands answer a bad command line before the heavy imports.
"""

from __future__ import annotations

from locomimic.utils.lazy import lazy_attributes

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
    "Anneal": "schedule",
}

__all__ = sorted(_HOMES)
__getattr__, __dir__ = lazy_attributes(__name__, _HOMES)
