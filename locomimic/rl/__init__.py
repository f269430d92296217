"""What every runner shares: the rollout collector, the runner protocol, checkpoints and logging."""

from locomimic.rl.checkpoint import latest_checkpoint, load_checkpoint, save_checkpoint
from locomimic.rl.collector import Collector, EpisodeStats, Transition
from locomimic.rl.logger import MetricLogger
from locomimic.rl.runner import Runner

__all__ = [
    "Collector",
    "EpisodeStats",
    "MetricLogger",
    "Runner",
    "Transition",
    "latest_checkpoint",
    "load_checkpoint",
    "save_checkpoint",
]
