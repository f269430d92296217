"""Configuration dataclasses of manager terms. A task is a set of dicts of these; ``None`` removes a term."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

from locomimic.utils.validation import at_least, non_negative, ordered_pair


@dataclass(kw_only=True)
class ManagerTermBaseCfg:
    func: Callable[..., Any] | type
    """A function ``f(env, **params)`` or a class ``C(cfg, env)`` whose instances are called as ``c(env, **params)``."""
    params: dict[str, Any] = field(default_factory=dict)
    """Keyword arguments of every call; a ``SceneEntityCfg`` among them is resolved against the scene at start-up."""


# ---------------------------------------------------------------------- observations
@dataclass(kw_only=True)
class UniformNoiseCfg:
    n_min: float = -0.0
    """Lower bound of the additive noise, in the term's units."""
    n_max: float = 0.0
    """Upper bound of the additive noise."""


@dataclass(kw_only=True)
class GaussianNoiseCfg:
    std: float = field(default=0.0, metadata=non_negative())
    """Standard deviation of the additive noise, in the term's units."""
    mean: float = 0.0
    """Mean of the additive noise."""


NoiseCfg = UniformNoiseCfg | GaussianNoiseCfg


@dataclass(kw_only=True)
class ObservationTermCfg(ManagerTermBaseCfg):
    noise: NoiseCfg | None = None
    """Additive noise, applied when the group's corruption is on and the env is not in eval mode."""
    clip: tuple[float, float] | None = field(default=None, metadata=ordered_pair())
    """``(lo, hi)`` the value (after noise) is clamped to; None: no clipping."""
    scale: float | None = None
    """Factor applied after noise and clipping; None: 1."""
    history_length: int = field(default=0, metadata=at_least(0))
    """Stack the last ``history_length`` frames (oldest first); 0 = current frame only."""


@dataclass(kw_only=True)
class ObservationGroupCfg:
    terms: dict[str, ObservationTermCfg | None]
    """The group's terms, concatenated in this order."""
    concatenate_terms: bool = True
    """One ``[num_envs, dim]`` tensor for the group; False: the list of the terms' tensors."""
    enable_corruption: bool = False
    """Add the terms' noise (training only: ``env.eval_mode()`` turns it off)."""
    history_length: int | None = field(default=None, metadata=at_least(0))
    """Overrides every term's history length when set."""


# ---------------------------------------------------------------------- actions
@dataclass(kw_only=True)
class ActionTermCfg:
    class_type: type
    """The action term class, built as ``class_type(cfg, env)``."""
    entity_name: str = "robot"
    """The scene entity whose actuators the term drives."""


# ---------------------------------------------------------------------- rewards / terminations
@dataclass(kw_only=True)
class RewardTermCfg(ManagerTermBaseCfg):
    weight: float
    """Multiplies the term (and the step dt) in the reward sum; 0 removes the term."""


@dataclass(kw_only=True)
class TerminationTermCfg(ManagerTermBaseCfg):
    time_out: bool = False
    """A time limit (truncation: bootstrap) rather than a terminal state."""


# ---------------------------------------------------------------------- commands / events / curriculum
@dataclass(kw_only=True)
class CommandTermCfg:
    class_type: type
    """The command term class (a ``CommandTerm``), built as ``class_type(cfg, env)``."""
    resampling_time_range: tuple[float, float] = field(default=(1e9, 1e9), metadata=ordered_pair(low=0))
    """Seconds between resamples; the default never resamples within an episode."""


@dataclass(kw_only=True)
class EventTermCfg(ManagerTermBaseCfg):
    mode: Literal["startup", "reset", "interval"]
    """When the term runs: once at start-up (may expand model fields), at each reset, or on a per-world timer."""
    interval_range_s: tuple[float, float] | None = field(default=None, metadata=ordered_pair(low=0))
    """For ``interval`` terms: per-env time between firings, sampled uniformly."""


@dataclass(kw_only=True)
class CurriculumTermCfg(ManagerTermBaseCfg):
    pass
