"""Single-task TD-MPC2 (report section 2.3, Appendix E): a latent world model planned with MPPI; ``agent=tdmpc2``.

Modules: :mod:`.math` (symlog, two-hot, SimNorm), :mod:`.config` (:class:`TdMpc2Cfg`),
:mod:`.world_model`, :mod:`.planner` (batched MPPI), :mod:`.agent` (the update) and :mod:`.runner`
(:class:`TdMpc2Runner`, the training loop). Its training windows come from the shared replay buffer
(:meth:`locomimic.rl.ReplayBuffer.sample_windows`).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Literal

from locomimic.agents.tdmpc2.config import TdMpc2Cfg
from locomimic.registry import register_agent
from locomimic.utils.lazy import lazy_attributes

if TYPE_CHECKING:  # the runner (torch) is imported when a runner is made: registering stays light
    import torch

    from locomimic.agents.tdmpc2.runner import TdMpc2Runner


def make_runner(
    env,
    cfg: dict | TdMpc2Cfg,
    log_dir: str | Path | None = None,
    device: str | torch.device = "cpu",
    logger_backend: Literal["tensorboard", "wandb", "none"] = "tensorboard",
    project: str = "locomimic",
) -> TdMpc2Runner:
    """A :class:`TdMpc2Runner` from a config object or a plain (YAML) dict (unknown keys fail)."""
    from locomimic.agents.tdmpc2.runner import TdMpc2Runner

    return TdMpc2Runner(env, cfg, log_dir=log_dir, device=device, logger_backend=logger_backend, project=project)


def check_tdmpc2_config(cfg: dict, num_envs: int) -> None:
    """Every value of a TD-MPC2 config (:meth:`TdMpc2Cfg.from_dict` checks them), before an env exists."""
    TdMpc2Cfg.from_dict(dict(cfg))


register_agent("tdmpc2", make_runner, lambda: TdMpc2Cfg().to_dict(),
               description="TD-MPC2: latent world model planned with batched MPPI (TdMpc2Cfg)", check=check_tdmpc2_config)

__all__ = ["TdMpc2Cfg", "TdMpc2Runner", "make_runner"]

__getattr__, _ = lazy_attributes(__name__, {"TdMpc2Runner": "runner"})  # imported at first use: registering stays light
