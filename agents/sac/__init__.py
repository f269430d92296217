"""SAC and MeanSAC for batched GPU envs (LocoMimic report section 2.2, 4.1 and Appendix D).

Registered as ``agent=sac`` and ``agent=meansac``: one runner (:func:`make_runner`), two default
configs; MeanSAC's sets ``layer_norm=True`` and ``mean_q=True`` (see :func:`mean_sac_cfg`).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Literal

from locomimic.agents.sac.config import SacCfg, mean_sac_cfg, replay_bytes_per_env
from locomimic.registry import register_agent
from locomimic.utils.memory import check_fits
from locomimic.utils.lazy import lazy_attributes

if TYPE_CHECKING:  # the runner (torch) is imported when a runner is made: registering stays light
    import torch

    from locomimic.agents.sac.runner import SacRunner


def make_runner(
    env,
    cfg: dict | SacCfg,
    log_dir: str | Path | None,
    device: str | torch.device,
    logger_backend: Literal["tensorboard", "wandb", "none"] = "tensorboard",
    project: str = "locomimic",
) -> SacRunner:
    """A :class:`SacRunner` for ``env``; a dict ``cfg`` is validated by :meth:`SacCfg.from_dict`, and the
    replay buffer of ``env.num_envs`` envs must fit in the device's free memory."""
    from locomimic.agents.sac.runner import SacRunner

    if not isinstance(cfg, SacCfg):
        cfg = SacCfg.from_dict(dict(cfg))
    if hasattr(env, "observation_dims"):
        check_fits(env.num_envs, replay_bytes_per_env(cfg, env.observation_dims, env.num_actions), device,
                   needs=f"the replay buffer of {cfg.buffer_capacity_per_env} steps a world needs",
                   taken_per_world=getattr(env, "bytes_per_world", 0))
    return SacRunner(env, cfg, log_dir=log_dir, device=device, logger_backend=logger_backend, project=project)


def check_sac_config(cfg: dict, num_envs: int) -> None:
    """Every value of a SAC / MeanSAC config (:meth:`SacCfg.from_dict` checks them), before an env exists."""
    SacCfg.from_dict(dict(cfg))


register_agent("sac", make_runner, lambda: SacCfg().to_dict(), description="SAC, twin critics (SacCfg)",
               check=check_sac_config)
register_agent("meansac", make_runner, lambda: mean_sac_cfg().to_dict(),
               description="MeanSAC: LayerNorm critics, mean of the two Q values (mean_sac_cfg)", check=check_sac_config)

__all__ = ["SacCfg", "SacRunner", "make_runner", "mean_sac_cfg"]

__getattr__, _ = lazy_attributes(__name__, {"SacRunner": "runner"})  # imported at first use: registering stays light
