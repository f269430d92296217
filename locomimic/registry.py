"""Registries of tasks, agents and pipelines, and their entry-point discovery.

* :func:`register_task`: an env config and its per-agent defaults (``locomimic.make``, ``task=NAME``).
* :func:`register_agent`: a runner factory and its default config (``agent=NAME``, ``locomimic-bench``).
* :func:`register_pipeline`: a task's curriculum, stage after stage (``locomimic-pipeline NAME``).

Installed packages add to them through entry-point groups: ``locomimic.tasks`` (tasks, and the
pipelines their task packages register) and ``locomimic.agents``. Each entry point names a module
(imported for its ``register_*`` calls) or a callable (called once); the built-in ones are entry
points of this package too.
"""

from __future__ import annotations

import copy
import difflib
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

from locomimic.utils.lazy import lazy_callable

TASK_GROUP = "locomimic.tasks"
AGENT_GROUP = "locomimic.agents"


@dataclass(frozen=True)
class TaskSpec:
    name: str
    env_cfg: Callable[[], Any]
    """A factory (usually the env config dataclass itself) returning a fresh env config."""
    agents: dict[str, Callable[[], Any]] = field(default_factory=dict)
    """Agent name -> factory of this task's overrides of that agent's defaults (``"ppo"``, ``"sac"`` ...)."""
    description: str = ""
    agent_env: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Agent name -> env overrides (dotted paths, as ``+env.`` on the command line) that this task
    applies when trained with that agent, under the command line's (e.g. uniform motion sampling
    for the off-policy agents, whose replay buffer a moving start distribution would make stale)."""


@dataclass(frozen=True)
class AgentSpec:
    name: str
    make_runner: Callable[..., Any]
    """``make_runner(env, cfg, log_dir, device, logger_backend, project)`` -> a :class:`locomimic.rl.Runner`:
    ``cfg`` is a plain dict (the defaults with the task's and the command line's overrides), ``log_dir``
    the run folder (None: write nothing), ``logger_backend`` one of ``tensorboard``, ``wandb``, ``none``."""
    config: Callable[[], dict]
    """A fresh copy of the default config: the Hydra ``agent=NAME`` entry, every key an ``agent.*`` override."""
    description: str = ""
    check: Callable[[dict, int], None] | None = None
    """``check(cfg, num_envs)`` raises a :class:`~locomimic.utils.config.ConfigError` for a bad value of ``cfg``;
    the commands call it before any env is built (``make_runner`` checks again, for the Python API)."""


@dataclass(frozen=True)
class PipelineSpec:
    name: str
    task: str
    """The task whose run folders hold the pipeline's: ``<runs_root>/<task>/pipeline/<time>-<hash>/``."""
    run: Callable[[Any, Path, bool], dict]
    """``run(cfg, out, compare) -> summary``: every stage into the run folder ``out``."""
    summarize: Callable[[dict], str]
    """The lines the command prints from a summary."""
    config: Path
    """The YAML of the pipeline's settings (``--set key=value`` overrides them)."""
    quick_config: Path | None = None
    """Smoke-test sizes merged over ``config`` by ``--quick``."""
    description: str = ""


_TASKS: dict[str, TaskSpec] = {}
_AGENTS: dict[str, AgentSpec] = {}
_PIPELINES: dict[str, PipelineSpec] = {}
_discovered: set[str] = set()
"""The entry-point groups loaded so far (each once per process)."""


def register_task(
    name: str,
    env_cfg: Callable[[], Any] | str,
    agents: dict[str, Callable[[], Any] | str] | None = None,
    description: str = "",
    agent_env: dict[str, dict[str, Any]] | None = None,
) -> None:
    """Register a task under ``name``; re-registering the same name replaces it. ``env_cfg`` and the agent
    overrides are factories or ``"package.module:name"`` strings imported at first use (:func:`lazy`)."""
    tuned = {agent: lazy_callable(f) for agent, f in (agents or {}).items()}
    _TASKS[name] = TaskSpec(name, lazy_callable(env_cfg), tuned, description, dict(agent_env or {}))


def register_agent(name: str, make_runner: Callable[..., Any], config: dict | Callable[[], dict],
                   description: str = "", check: Callable[[dict, int], None] | None = None) -> None:
    """Register an agent under ``name`` (``agent=NAME`` on the command line); re-registering replaces it.

    ``config`` is the default config, a dict or a factory of one; see :class:`AgentSpec` for ``make_runner``
    and ``check``.
    """
    factory = config if callable(config) else (lambda: copy.deepcopy(config))
    _AGENTS[name] = AgentSpec(name, make_runner, factory, description, check)


def register_pipeline(name: str, task: str, run: Callable[[Any, Path, bool], dict] | str,
                      summarize: Callable[[dict], str] | str, config: str | Path, quick_config: str | Path | None = None,
                      description: str = "") -> None:
    """Register a pipeline under ``name`` (``locomimic-pipeline NAME``); see :class:`PipelineSpec`; ``run`` and
    ``summarize`` may be ``"package.module:name"`` strings (:func:`lazy`)."""
    quick = Path(quick_config) if quick_config is not None else None
    _PIPELINES[name] = PipelineSpec(name, task, lazy_callable(run), lazy_callable(summarize), Path(config), quick, description)


def _discover(group: str) -> None:
    """Load the entry points of ``group`` once: one broken plugin warns and leaves the others registered."""
    if group in _discovered:
        return
    _discovered.add(group)
    for ep in entry_points(group=group):
        try:
            obj = ep.load()
        except Exception as e:  # one broken plugin must not hide the others
            warnings.warn(f"locomimic: {group} entry point {ep.name!r} ({ep.value}) failed to load: {e}", stacklevel=3)
            continue
        if callable(obj):
            obj()


def _names(registry: dict, group: str) -> list[str]:
    _discover(group)
    return sorted(registry)


def _lookup(kind: str, name: str, registry: dict, group: str) -> Any:
    _discover(group)
    if name not in registry:
        close = difflib.get_close_matches(name, list(registry), n=3)
        hint = f"; did you mean {close}?" if close else ""
        raise KeyError(f"unknown {kind} {name!r}{hint} (registered: {sorted(registry)})")
    return registry[name]


def list_tasks() -> list[str]:
    return _names(_TASKS, TASK_GROUP)


def get_task(name: str) -> TaskSpec:
    return _lookup("task", name, _TASKS, TASK_GROUP)


def list_agents() -> list[str]:
    return _names(_AGENTS, AGENT_GROUP)


def get_agent(name: str) -> AgentSpec:
    return _lookup("agent", name, _AGENTS, AGENT_GROUP)


def list_pipelines() -> list[str]:  # pipelines are registered by task packages
    return _names(_PIPELINES, TASK_GROUP)


def get_pipeline(name: str) -> PipelineSpec:
    return _lookup("pipeline", name, _PIPELINES, TASK_GROUP)


def agent_config(agent: str, task: str | None = None, base: dict | None = None) -> dict:
    """``agent``'s config for ``task``: ``base`` (default: the agent's registered defaults) with the task's
    overrides for that agent merged over it (``register_task(agents={agent: ...})``)."""
    from omegaconf import OmegaConf

    cfg = copy.deepcopy(base) if base is not None else get_agent(agent).config()
    tuned = get_task(task).agents.get(agent) if task is not None else None
    if tuned is None:
        return cfg
    return OmegaConf.to_container(OmegaConf.merge(cfg, tuned() if callable(tuned) else tuned))


def make_runner(agent: str, env, cfg: dict | None = None, log_dir: str | Path | None = None, device: str = "cpu",
                logger_backend: str = "none", project: str = "locomimic"):
    """The registered ``agent``'s runner on ``env``: ``cfg`` (default: the agent's defaults, see
    :func:`agent_config`), checked by the agent's ``check``, and a run folder ``log_dir`` (None: it writes nothing)."""
    spec = get_agent(agent)
    cfg = spec.config() if cfg is None else cfg
    if spec.check is not None:  # the agent's check of its values (the commands ran it before the env, too)
        spec.check(cfg, env.num_envs)
    return spec.make_runner(env, cfg, log_dir=log_dir, device=device, logger_backend=logger_backend, project=project)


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
