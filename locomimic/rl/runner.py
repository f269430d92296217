"""The protocol every runner (PPO, SAC/MeanSAC, TD-MPC2) satisfies, so the CLI treats them alike."""

from __future__ import annotations

from pathlib import Path
from typing import Protocol, runtime_checkable

import torch
from tensordict import TensorDict


@runtime_checkable
class Runner(Protocol):
    current_iteration: int

    def learn(self, num_iterations: int, deadline: float | None = None) -> None:
        """Train for ``num_iterations`` more iterations, logging and checkpointing as configured; stop
        early, after a whole iteration and with a final checkpoint, once ``time.monotonic()`` passes
        ``deadline``."""

    def save(self, path: str | Path) -> None:
        """Write the full training state atomically (models, optimizers, normalizers, iteration)."""

    def load(self, path: str | Path) -> None:
        """Restore what :meth:`save` wrote; training continues from the saved iteration."""

    def act(self, obs: TensorDict, deterministic: bool = True) -> torch.Tensor:
        """Actions ``[num_envs, num_actions]`` for a batch of observations."""

    def export_onnx(self, path: str | Path) -> None:
        """Export the deployable actor (normalizer inside) to ONNX."""
