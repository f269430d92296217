"""Task registry: ``register_task`` / ``list_tasks`` / ``make``, plus entry-point discovery.

Other installed packages add tasks through the ``locomimic.tasks`` entry-point group: each entry
point names a module (imported for its ``register_task`` calls) or a callable (called once).
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from typing import Any

ENTRY_POINT_GROUP = "locomimic.tasks"


@dataclass(frozen=True)
class TaskSpec:
    name: str
    env_cfg: Callable[[], Any]
    """A factory (usually the env config dataclass itself) returning a fresh env config."""
    agents: dict[str, Callable[[], Any]] = field(default_factory=dict)
    """Agent name -> factory of that agent's default config for this task (``"ppo"``, ``"sac"`` ...)."""
    description: str = ""
    agent_env: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Agent name -> env overrides (dotted paths, as ``+env.`` on the command line) that this task
    applies when trained with that agent, under the command line's (e.g. uniform motion sampling
    for the off-policy agents, whose replay buffer a moving start distribution would make stale)."""


_REGISTRY: dict[str, TaskSpec] = {}
_discovered = False


def register_task(
    name: str,
    env_cfg: Callable[[], Any],
    agents: dict[str, Callable[[], Any]] | None = None,
    description: str = "",
    agent_env: dict[str, dict[str, Any]] | None = None,
) -> None:
    """Register a task under ``name``; re-registering the same name replaces it."""
    _REGISTRY[name] = TaskSpec(name, env_cfg, dict(agents or {}), description, dict(agent_env or {}))


def _discover() -> None:
    global _discovered
    if _discovered:
        return
    _discovered = True
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        try:
            obj = ep.load()
        except Exception as e:  # one broken plugin must not hide the other tasks
            import warnings

            warnings.warn(f"locomimic: task entry point {ep.name!r} ({ep.value}) failed to load: {e}", stacklevel=2)
            continue
        if callable(obj):
            obj()


def list_tasks() -> list[str]:
    _discover()
    return sorted(_REGISTRY)


def get_task(name: str) -> TaskSpec:
    _discover()
    if name not in _REGISTRY:
        import difflib

        close = difflib.get_close_matches(name, list(_REGISTRY), n=3)
        hint = f"; did you mean {close}?" if close else ""
        raise KeyError(f"unknown task {name!r}{hint} (registered: {sorted(_REGISTRY)})")
    return _REGISTRY[name]


def make(name: str, num_envs: int | None = None, device: str = "cpu", cfg: Any = None, **overrides: Any):
    """Build the registered task's env: ``locomimic.make("Cartpole", num_envs=64, device="cuda")``.

    ``cfg`` replaces the task's default env config; keyword ``overrides`` set its top-level fields.
    """
    from locomimic.envs import ManagerBasedRlEnv

    spec = get_task(name)
    env_cfg = copy.deepcopy(cfg) if cfg is not None else spec.env_cfg()
    if num_envs is not None:
        env_cfg.scene.num_envs = num_envs
    for key, value in overrides.items():
        if not hasattr(env_cfg, key):
            raise AttributeError(f"task {name!r}: env config has no field {key!r}")
        setattr(env_cfg, key, value)
    return ManagerBasedRlEnv(env_cfg, device=device)
