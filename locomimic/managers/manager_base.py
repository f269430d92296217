"""What every manager shares: building terms (functions or stateful classes) from their configs."""

from __future__ import annotations

import inspect
from typing import Any

import torch

from locomimic.scene import SceneEntityCfg


def resolve_params(params: dict[str, Any], env) -> dict[str, Any]:
    """Resolve every :class:`SceneEntityCfg` in ``params`` against the env's scene, once."""
    for value in params.values():
        if isinstance(value, SceneEntityCfg):
            value.resolve(env.scene)
    return params


def build_term(name: str, cfg, env, manager: str):
    """Return a callable ``term(env, **params)``; classes are instantiated with ``(cfg, env)``."""
    func = cfg.func
    if func is None:
        raise ValueError(f"{manager}: term {name!r} has no func")
    resolve_params(cfg.params, env)
    if inspect.isclass(func):
        func = func(cfg, env)
    else:
        sig = inspect.signature(func)
        accepted = set(sig.parameters)
        has_kwargs = any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values())
        unknown = [k for k in cfg.params if k not in accepted and not has_kwargs]
        if unknown:
            raise TypeError(
                f"{manager}: term {name!r} ({func.__module__}.{func.__name__}) got unknown params {unknown};"
                f" it accepts {[p for p in accepted if p != 'env']}"
            )
    return func


def reset_term(term, env_mask: torch.Tensor) -> None:
    reset = getattr(term, "reset", None)
    if callable(reset):
        reset(env_mask)


def active(terms: dict[str, Any]) -> dict[str, Any]:
    """The terms that are not ``None`` (setting a term to None removes it)."""
    return {k: v for k, v in terms.items() if v is not None}


def masked_mean(x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Mean over the envs where ``mask`` ([num_envs] bool) is set, 0 where none is; no host sync.

    ``x [num_envs]`` gives a device scalar, ``x [num_envs, K]`` the ``K`` column means at once (one
    reduction for every term of a manager instead of one per term).
    """
    m = mask.float()
    weights = m if x.dim() == 1 else m.unsqueeze(-1)
    return (x * weights).sum(0) / m.sum().clamp_min(1.0)
