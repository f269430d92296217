"""Commands: goals the policy is asked to follow (a motion reference, a velocity), resampled over time."""

from __future__ import annotations

import torch

from locomimic.managers.manager_base import active, masked_mean
from locomimic.managers.manager_term_config import CommandTermCfg


class CommandTerm:
    """Base class of command terms. Subclasses implement ``command`` and ``_resample``, and may
    override ``_update`` (every env step) and ``update_metrics``."""

    def __init__(self, cfg: CommandTermCfg, env):
        self.cfg = cfg
        self.env = env
        self.num_envs = env.num_envs
        self.device = env.device
        self.time_left = torch.zeros(env.num_envs, device=env.device)
        self.metrics: dict[str, torch.Tensor] = {}
        """Per-world ``[num_envs]`` tensors, averaged over the worlds that end into the episode log."""

    @property
    def command(self) -> torch.Tensor:
        raise NotImplementedError

    def _resample(self, env_mask: torch.Tensor) -> None:
        """New commands for the worlds of ``env_mask``."""
        raise NotImplementedError

    def _update(self, dt: float) -> None:
        """Advance the command (e.g. the motion clock); called every env step."""

    def update_metrics(self, ending: torch.Tensor) -> None:
        """Refresh ``self.metrics`` from the state the step's physics produced (after the rewards,
        before the resets); the worlds where ``ending`` ``[num_envs]`` is set, whose episodes end in
        this step, keep their values."""

    def log_summary(self) -> dict[str, float]:
        """Statistics since the last call that a per-episode mean cannot give (e.g. the motion command's
        per-clip figures), as host floats: read once per logged iteration, never in a step."""
        return {}

    def reset(self, env_mask: torch.Tensor, terminated: torch.Tensor) -> dict[str, torch.Tensor]:
        """New commands for the worlds of ``env_mask``, whose episodes end; ``terminated`` ``[num_envs]``
        bool marks the worlds that ended in a terminal state (a failure, not a time limit)."""
        self._sample_time_left(env_mask)
        self._resample(env_mask)
        return {}

    def _sample_time_left(self, env_mask: torch.Tensor) -> None:
        lo, hi = self.cfg.resampling_time_range
        t = torch.rand(self.num_envs, device=self.device) * (hi - lo) + lo
        self.time_left.copy_(torch.where(env_mask, t, self.time_left))

    def compute(self, dt: float) -> None:
        """One env step: resample the commands whose time ran out, then ``_update``."""
        self.time_left -= dt
        due = self.time_left <= 0.0
        self._sample_time_left(due)
        self._resample(due)
        self._update(dt)


class CommandManager:
    def __init__(self, cfg: dict[str, CommandTermCfg | None], env):
        self._terms = {name: c.class_type(c, env) for name, c in active(cfg).items()}
        self.env = env

    @property
    def term_names(self) -> list[str]:
        return list(self._terms)

    def get_term(self, name: str) -> CommandTerm:
        if name not in self._terms:
            raise KeyError(f"no command {name!r} (commands: {list(self._terms)})")
        return self._terms[name]

    def get_command(self, name: str) -> torch.Tensor:
        return self.get_term(name).command

    def update_metrics(self, ending: torch.Tensor) -> None:
        """The terms' metrics of this step's state; the worlds of ``ending`` (done) keep theirs."""
        for term in self._terms.values():
            term.update_metrics(ending)

    def log_summary(self) -> dict[str, float]:
        """Every term's :meth:`CommandTerm.log_summary`, merged (host floats; once per logged iteration)."""
        out: dict[str, float] = {}
        for term in self._terms.values():
            out.update(term.log_summary())
        return out

    def compute(self, dt: float) -> None:
        """Advance every command one env step (after the resets; the env recomputes kinematics next)."""
        for term in self._terms.values():
            term.compute(dt)

    def reset(self, env_mask: torch.Tensor, terminated: torch.Tensor) -> dict[str, torch.Tensor]:
        """Log the metrics of the worlds in ``env_mask`` and give them new commands; ``terminated``
        ``[num_envs]`` bool: the worlds that ended in a terminal state (passed on to the terms)."""
        log = {}
        for name, term in self._terms.items():
            if term.metrics:  # one reduction for all of a term's metrics
                means = masked_mean(torch.stack(list(term.metrics.values()), dim=-1), env_mask)
                log.update({f"Metrics/{name}/{key}": means[k] for k, key in enumerate(term.metrics)})
            log.update(term.reset(env_mask, terminated))
        return log
