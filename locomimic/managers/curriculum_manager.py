"""Curriculum terms adjust the task as training progresses; called on resets, their values are logged."""

from __future__ import annotations

import torch

from locomimic.managers.manager_base import active, build_term
from locomimic.managers.manager_term_config import CurriculumTermCfg


class CurriculumManager:
    def __init__(self, cfg: dict[str, CurriculumTermCfg | None], env):
        self.env = env
        self.cfgs = active(cfg)
        self._terms = {name: build_term(name, c, env, "curriculum") for name, c in self.cfgs.items()}

    @property
    def active(self) -> bool:
        """Whether any term is configured (their Python state changes between steps)."""
        return bool(self._terms)

    def compute(self, env_mask: torch.Tensor) -> dict[str, torch.Tensor]:
        log = {}
        for name, term in self._terms.items():
            value = term(self.env, env_mask, **self.cfgs[name].params)
            if value is not None:
                log[f"Curriculum/{name}"] = torch.as_tensor(value, device=self.env.device, dtype=torch.float32)
        return log
