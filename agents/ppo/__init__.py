"""PPO from rsl-rl-lib, glued to locomimic envs; registered as ``agent=ppo`` (defaults: ``config.yaml``).

Importing the package registers the agent without importing torch or rsl-rl (:class:`PpoRunner` is
imported when first used), so a command line error is reported before the heavy imports.
"""

from pathlib import Path

import yaml

from locomimic.agents.ppo.config import check_ppo_config, check_ppo_memory
from locomimic.registry import register_agent
from locomimic.utils.lazy import lazy_attributes

CONFIG = Path(__file__).with_name("config.yaml")


def ppo_config() -> dict:
    """PPO's default config, rsl-rl's dict format (``config.yaml``)."""
    return yaml.safe_load(CONFIG.read_text())


def make_runner(env, cfg: dict, log_dir=None, device: str = "cpu", logger_backend: str = "tensorboard",
                project: str = "locomimic"):
    """A :class:`PpoRunner` for ``env``, once the memory of its rollout is checked (its values:
    :func:`check_ppo_config`, the agent's registered check, which :func:`locomimic.make_runner` runs)."""
    from locomimic.agents.ppo.runner import PpoRunner

    check_ppo_memory(cfg, env, device)
    return PpoRunner(env, cfg, log_dir=log_dir, device=device, logger_backend=logger_backend, project=project)


register_agent("ppo", make_runner, ppo_config, description="rsl-rl's PPO (OnPolicyRunner), on-policy",
               check=check_ppo_config)

__all__ = ["PpoRunner", "make_runner", "ppo_config"]

__getattr__, _ = lazy_attributes(__name__, {"PpoRunner": "runner"})  # imported at first use: registering stays light
