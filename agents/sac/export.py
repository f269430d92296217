"""The deployable SAC policy: normaliser + actor mean + tanh (exported by :mod:`locomimic.export`)."""

from __future__ import annotations

import copy
import torch
from torch import nn

from locomimic.agents.sac.networks import Actor


class DeterministicPolicy(nn.Module):
    """``obs [B, D] -> actions [B, A] = tanh(mean(normalize(obs)))``; a frozen CPU copy for export."""

    def __init__(self, normalizer: nn.Module, actor: Actor):
        super().__init__()
        self.normalizer = copy.deepcopy(normalizer).cpu()
        self.actor = copy.deepcopy(actor).cpu()
        self.eval()

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.actor.deterministic(self.normalizer(obs))
