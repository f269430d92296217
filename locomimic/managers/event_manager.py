"""Events: state and model randomization at ``startup``, on ``reset``, or at random ``interval``s.

Event functions take ``(env, env_mask, **params)``; ``env_mask`` ([num_envs] bool) selects the
worlds the event applies to, so no index lists (and no host syncs) are needed. A term that
randomizes model fields lists them in a ``model_fields`` attribute; the manager makes those
fields per-world before the physics graph is captured.
"""

from __future__ import annotations

import torch

from locomimic.managers.manager_base import active, build_term
from locomimic.managers.manager_term_config import EventTermCfg


class EventManager:
    def __init__(self, cfg: dict[str, EventTermCfg | None], env):
        self.env = env
        self.cfgs = active(cfg)
        self._terms = {}
        for name, c in self.cfgs.items():
            if c.mode not in ("startup", "reset", "interval"):
                raise ValueError(f"events.{name}: mode {c.mode!r}; expected 'startup', 'reset' or 'interval'")
            if c.mode == "interval" and c.interval_range_s is None:
                raise ValueError(f"events.{name}: interval events need interval_range_s")
            self._terms[name] = build_term(name, c, env, "events")
        fields: list[str] = []
        for name, term in self._terms.items():
            fields += list(getattr(term, "model_fields", ()))
            fields += list(getattr(self.cfgs[name].func, "model_fields", ()))
        env.sim.expand_model_fields(tuple(dict.fromkeys(fields)))
        n = env.num_envs
        self._time_left = {
            name: torch.zeros(n, device=env.device) for name, c in self.cfgs.items() if c.mode == "interval"
        }
        for name in self._time_left:
            self._sample_interval(name, torch.ones(n, dtype=torch.bool, device=env.device))

    def _sample_interval(self, name: str, env_mask: torch.Tensor) -> None:
        lo, hi = self.cfgs[name].interval_range_s
        t = torch.rand(self.env.num_envs, device=self.env.device) * (hi - lo) + lo
        self._time_left[name].copy_(torch.where(env_mask, t, self._time_left[name]))

    def apply(self, mode: str, env_mask: torch.Tensor | None = None, dt: float = 0.0) -> None:
        env = self.env
        if env_mask is None:
            env_mask = torch.ones(env.num_envs, dtype=torch.bool, device=env.device)
        for name, term in self._terms.items():
            c = self.cfgs[name]
            if c.mode != mode:
                continue
            if mode == "interval":
                left = self._time_left[name]
                left -= dt
                due = left <= 0.0
                term(env, due, **c.params)
                self._sample_interval(name, due)
            else:
                term(env, env_mask, **c.params)

    def reset(self, env_mask: torch.Tensor) -> None:
        for name in self._time_left:
            self._sample_interval(name, env_mask)
