"""A run's resolved configuration: the agent's and the task's defaults under the command line.

Precedence, lowest first: the registered agent's defaults (Hydra's ``agent=`` entry), the task's
overrides for that agent (``register_task(agents=...)``), the command line; for the env: the task's env
config, the task's env overrides for that agent (``agent_env``), ``env.*`` of the settings, the command
line. A resumed run's own ``config.yaml`` stands in for the defaults.
"""

from __future__ import annotations

from typing import Any

from omegaconf import DictConfig, OmegaConf

from locomimic.cli.overrides import apply_env_overrides, flatten, parse_cli_overrides
from locomimic.cli.settings import PER_INVOCATION, TASK_DEFAULT_ENV, int_setting
from locomimic.registry import agent_config, get_agent, get_task
from locomimic.utils.config import ConfigError


def resolve_run_config(cfg: DictConfig, cli_overrides: list[str], agent_choice: str,
                       base: dict | None = None) -> tuple[dict, Any]:
    """Merge task defaults under the command line; returns (resolved dict, env config dataclass).

    ``base`` is the ``config.yaml`` of a run being resumed: its settings, agent and env overrides
    stand in for the defaults, and the command line still wins.
    """
    parsed = parse_cli_overrides(cli_overrides)
    if base is not None:
        if "agent" in parsed and parsed["agent"] != base["agent_choice"]:
            raise ConfigError(f"resume=true: the run was trained with agent={base['agent_choice']}, not {parsed['agent']}")
        cfg = OmegaConf.merge(cfg, {k: v for k, v in base.items()
                                    if k not in (*PER_INVOCATION, "agent", "agent_choice", "env_overrides", "env")
                                    and k not in parsed and k in cfg})
    try:
        spec = get_task(cfg.task)
    except KeyError as e:
        raise ConfigError(f"task={cfg.task!r}: {e.args[0]}") from None
    if base is not None:
        agent, choice = base["agent"], base["agent_choice"]
    else:
        choice = agent_choice
        agent = agent_config(choice, cfg.task, base=OmegaConf.to_container(cfg.agent, resolve=True))
    for key, value in parsed.items():  # the command line wins over task defaults
        if key.startswith("agent."):
            node = OmegaConf.create(agent)
            OmegaConf.update(node, key[len("agent."):], value, merge=True)
            agent = OmegaConf.to_container(node)
    env_cfg = spec.env_cfg()
    env_over = {k[len("env."):]: v for k, v in parsed.items() if k.startswith("env.")}
    if base is not None:
        for key, value in base.get("env_overrides", {}).items():
            env_over.setdefault(key, value)
    else:
        for key, value in flatten(OmegaConf.to_container(cfg.env)).items():
            env_over.setdefault(key, value)
        for key, value in spec.agent_env.get(choice, {}).items():  # the task's, for this agent
            if env_over.get(key) is None:
                env_over[key] = value
    apply_env_overrides(env_cfg, env_over)
    env_cfg.seed = int_setting("seed", cfg.seed, 0)
    resolved = OmegaConf.to_container(cfg, resolve=True)
    del resolved["env"]  # in env_overrides, with the task's and the run's values
    resolved["agent"] = agent
    resolved["agent_choice"] = choice
    resolved["env_overrides"] = {k: v for k, v in env_over.items() if v is not None or k not in TASK_DEFAULT_ENV}
    return resolved, env_cfg


def check_agent_config(agent: str, cfg: dict, num_envs: int) -> None:
    """The registered agent's own check of ``cfg`` (:attr:`AgentSpec.check`), as a config error naming ``agent.*``."""
    check = get_agent(agent).check
    if check is None:
        return
    try:
        check(cfg, num_envs)
    except ConfigError:
        raise
    except (KeyError, TypeError, ValueError) as e:  # a check that raises its own kind of error
        raise ConfigError(f"agent config ({agent}): {e.args[0] if e.args else e}") from None


def changed_settings(before: dict, after: dict) -> list[str]:
    """``"key: old -> new"`` for every setting of a run (not of one invocation) that differs."""
    out = []

    def walk(a: Any, b: Any, path: str) -> None:
        if isinstance(a, dict) and isinstance(b, dict):
            for k in sorted(set(a) | set(b), key=str):
                walk(a.get(k), b.get(k), f"{path}.{k}" if path else str(k))
        elif a != b:
            out.append(f"{path}: {a!r} -> {b!r}")

    walk({k: v for k, v in before.items() if k not in PER_INVOCATION},
         {k: v for k, v in after.items() if k not in PER_INVOCATION}, "")
    return out
