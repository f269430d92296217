"""Configuration dataclasses of manager terms. A task is a set of dicts of these; ``None`` removes a term."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal


@dataclass(kw_only=True)
class ManagerTermBaseCfg:
    func: Callable[..., Any] | type
    """A function ``f(env, **params)`` or a class ``C(cfg, env)`` whose instances are called as ``c(env, **params)``."""
    params: dict[str, Any] = field(default_factory=dict)


# ---------------------------------------------------------------------- observations
@dataclass(kw_only=True)
class UniformNoiseCfg:
    n_min: float = -0.0
    n_max: float = 0.0


@dataclass(kw_only=True)
class GaussianNoiseCfg:
    std: float = 0.0
    mean: float = 0.0


NoiseCfg = UniformNoiseCfg | GaussianNoiseCfg


@dataclass(kw_only=True)
class ObservationTermCfg(ManagerTermBaseCfg):
    noise: NoiseCfg | None = None
    """Additive noise, applied when the group's corruption is on and the env is not in eval mode."""
    clip: tuple[float, float] | None = None
    scale: float | None = None
    history_length: int = 0
    """Stack the last ``history_length`` frames (oldest first); 0 = current frame only."""


@dataclass(kw_only=True)
class ObservationGroupCfg:
    terms: dict[str, ObservationTermCfg | None]
    concatenate_terms: bool = True
    enable_corruption: bool = False
    history_length: int | None = None
    """Overrides every term's history length when set."""


# ---------------------------------------------------------------------- actions
@dataclass(kw_only=True)
class ActionTermCfg:
    class_type: type
    entity_name: str = "robot"


# ---------------------------------------------------------------------- rewards / terminations
@dataclass(kw_only=True)
class RewardTermCfg(ManagerTermBaseCfg):
    weight: float


@dataclass(kw_only=True)
class TerminationTermCfg(ManagerTermBaseCfg):
    time_out: bool = False
    """A time limit (truncation: bootstrap) rather than a terminal state."""


# ---------------------------------------------------------------------- commands / events / curriculum
@dataclass(kw_only=True)
class CommandTermCfg:
    class_type: type
    resampling_time_range: tuple[float, float] = (1e9, 1e9)
    """Seconds between resamples; the default never resamples within an episode."""
    debug_vis: bool = False


@dataclass(kw_only=True)
class EventTermCfg(ManagerTermBaseCfg):
    mode: Literal["startup", "reset", "interval"]
    interval_range_s: tuple[float, float] | None = None
    """For ``interval`` terms: per-env time between firings, sampled uniformly."""


@dataclass(kw_only=True)
class CurriculumTermCfg(ManagerTermBaseCfg):
    pass
