"""Which tile each world stands on, its origin there, and the level moves of the terrain curriculum (torch)."""

from __future__ import annotations

import numpy as np
import torch


class TerrainOrigins:
    """``num_envs`` worlds spread over the columns (types) of ``tile_origins`` ``[rows, cols, 3]``, each starting on
    a level (row) uniform in ``[0, max_init_level]``."""

    def __init__(self, tile_origins: np.ndarray, num_envs: int, device, max_init_level: int = 0, seed: int = 0):
        self.tile_origins = torch.as_tensor(tile_origins, dtype=torch.float32, device=device)  # [rows, cols, 3]
        self.num_rows, self.num_cols = self.tile_origins.shape[:2]
        g = torch.Generator().manual_seed(seed)
        top = min(max_init_level, self.num_rows - 1)
        self.levels = torch.randint(0, top + 1, (num_envs,), generator=g).to(device)
        """Row of each world's tile, ``[num_envs]`` long."""
        self.types = (torch.arange(num_envs) % self.num_cols).to(device)
        """Column of each world's tile, ``[num_envs]`` long (the worlds fill the columns in turn)."""
        self.env_origins = self.tile_origins[self.levels, self.types].clone()
        """Each world's origin, ``[num_envs, 3]``; updated in place."""

    def update(self, env_mask: torch.Tensor, move_up: torch.Tensor, move_down: torch.Tensor) -> None:
        """Move the worlds of ``env_mask`` a level up or down (``[num_envs]`` bool each; up wins). A world that
        climbs past the last level goes to a random level, so the hardest tiles never collect every world
        (Isaac Lab's rule); none goes below level 0."""
        step = move_up.long() - (move_down & ~move_up).long()
        level = self.levels + torch.where(env_mask, step, torch.zeros_like(step))
        random_level = torch.randint_like(level, 0, self.num_rows)
        level = torch.where(level >= self.num_rows, random_level, level.clamp_min(0))
        self.levels.copy_(level)
        self.env_origins.copy_(self.tile_origins[self.levels, self.types])

    def mean_level(self) -> torch.Tensor:
        return self.levels.float().mean()
