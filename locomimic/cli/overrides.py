"""Command-line overrides: Hydra's override strings as dotted keys, and setting them on an env config.

``+env.rewards.alive.weight=2.0`` reaches the dataclass field it names (:func:`set_path`); a path
that does not exist, a term replaced by a number or a value of the wrong kind fails naming the path.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from locomimic.cli.settings import TASK_DEFAULT_ENV
from locomimic.utils.config import ConfigError


def parse_cli_overrides(overrides: list[str]) -> dict[str, Any]:
    """``{"agent.algorithm.learning_rate": 3e-4, ...}`` from Hydra's override strings (deletions left out)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    out = {}
    for o in OverridesParser.create().parse_overrides(overrides):
        key = o.key_or_group.lstrip("+~")
        if o.is_delete():
            continue
        out[key] = o.value()
    return out


def flatten(d: dict, prefix: str = "") -> dict[str, Any]:
    """``{"rewards": {"alive": {"weight": 1}}}`` -> ``{"rewards.alive.weight": 1}`` (lists are leaves)."""
    out = {}
    for key, value in d.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict) and value:
            out.update(flatten(value, path + "."))
        else:
            out[path] = value
    return out


def set_path(obj: Any, path: list[str], value: Any, full: str) -> None:
    """Set ``value`` at ``path`` (field or key names) under a dataclass or dict; ``full`` names it in errors."""
    head, rest = path[0], path[1:]
    if isinstance(obj, dict):
        if head not in obj:
            raise ConfigError(f"env config: {full!r}: no key {head!r} (keys: {sorted(obj)})")
        if not rest:
            current = obj[head]
            if dataclasses.is_dataclass(current) and value is not None and not dataclasses.is_dataclass(value):
                raise ConfigError(
                    f"env config: {full!r} is a {type(current).__name__}: set one of its fields "
                    f"({full}.<field>, fields: {[f.name for f in dataclasses.fields(current)]}) or null to remove it"
                )
            obj[head] = value
        else:
            set_path(obj[head], rest, value, full)
        return
    if dataclasses.is_dataclass(obj):
        names = [f.name for f in dataclasses.fields(obj)]
        if head not in names:
            raise ConfigError(f"env config: {full!r}: {type(obj).__name__} has no field {head!r} (fields: {names})")
        if not rest:
            current = getattr(obj, head)
            if isinstance(current, tuple) and isinstance(value, list):
                value = tuple(value)
            if isinstance(current, bool) and not isinstance(value, bool):
                raise ConfigError(f"env config: {full!r}: expected true or false, got {value!r}")
            if isinstance(current, (int, float)) and not isinstance(current, bool) and not isinstance(value, (int, float)):
                raise ConfigError(f"env config: {full!r}: expected a number, got {value!r}")
            setattr(obj, head, value)
        else:
            set_path(getattr(obj, head), rest, value, full)
        return
    raise ConfigError(f"env config: {full!r}: cannot descend into {type(obj).__name__} at {head!r}")


def apply_env_overrides(env_cfg: Any, overrides: dict[str, Any]) -> Any:
    """Apply ``{"rewards.alive.weight": 2.0, "num_envs": 64}`` to an env config dataclass."""
    for key, value in overrides.items():
        if value is None and key in TASK_DEFAULT_ENV:  # null: the task's own value
            continue
        if key == "num_envs":  # env.num_envs is the scene's
            env_cfg.scene.num_envs = value
            continue
        set_path(env_cfg, key.split("."), value, key)
    _check_values(env_cfg)
    return env_cfg


def _check_values(env_cfg: Any) -> None:
    """Every number of the env config finite and in its range, the episode at least one env step long: what
    the env checks when it is built, here before the run's other checks and any work."""
    from locomimic.envs.manager_based_rl_env_cfg import check_env_cfg

    check_env_cfg(env_cfg)
