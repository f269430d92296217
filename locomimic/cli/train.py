"""``locomimic-train task=NAME agent=ppo env.num_envs=N iterations=K [resume=true]``."""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
import yaml
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from locomimic.cli.config_store import register_agent_configs
from locomimic.conf import CONF_DIR
from locomimic.rl import latest_checkpoint

register_agent_configs()


def train(cfg: DictConfig, cli_overrides: list[str], agent_choice: str | None = None) -> Path:
    """Resolve, validate, build and train; returns the run folder."""
    import torch

    from locomimic.cli.common import (
        ConfigError, latest_run_dir, make_runner, new_run_dir, resolve_device, resolve_run_config,
    )
    from locomimic.envs import ManagerBasedRlEnv

    resolved, env_cfg = resolve_run_config(cfg, cli_overrides, agent_choice)
    device = resolve_device(cfg.device)
    runner_name = resolved["agent"]["runner"]
    checkpoint = None
    if cfg.resume:
        run_dir = Path(cfg.run_dir) if cfg.run_dir else latest_run_dir(cfg.runs_root, cfg.task, runner_name)
        if run_dir is None or not run_dir.is_dir():
            raise ConfigError(f"resume=true: no run of {cfg.task}/{runner_name} under {cfg.runs_root} (or run_dir)")
        checkpoint = latest_checkpoint(run_dir)
        if checkpoint is None:
            raise ConfigError(f"resume=true: {run_dir} holds no model_<iteration>.pt checkpoint")
    else:
        run_dir = new_run_dir(resolved)
        with open(run_dir / "config.yaml", "w") as f:
            yaml.safe_dump(resolved, f, sort_keys=False)
        from locomimic.utils.config import cfg_to_dict

        with open(run_dir / "env_config.yaml", "w") as f:
            yaml.safe_dump(cfg_to_dict(env_cfg), f, sort_keys=False)
    print(f"[locomimic] task {cfg.task} | agent {resolved['agent_choice']} | device {device} | run {run_dir}", flush=True)
    torch.manual_seed(int(cfg.seed))
    env = ManagerBasedRlEnv(env_cfg, device=device)
    runner = make_runner(env, resolved["agent"], run_dir, device, resolved["logger"])
    if checkpoint is not None:
        runner.load(checkpoint)
        print(f"[locomimic] resumed from {checkpoint} at iteration {runner.current_iteration}", flush=True)
    runner.learn(int(cfg.iterations))
    if cfg.export_onnx:
        path = run_dir / "policy.onnx"
        runner.export_onnx(path)  # every runner checks onnxruntime against torch (1e-5)
        print(f"[locomimic] exported {path}", flush=True)
    return run_dir


@hydra.main(config_path=str(CONF_DIR), config_name="train", version_base=None)
def _hydra_main(cfg: DictConfig) -> None:
    from locomimic.cli.common import ConfigError

    hc = HydraConfig.get()
    try:
        train(cfg, list(hc.overrides.task), hc.runtime.choices.get("agent"))
    except ConfigError as e:
        print(f"locomimic-train: error: {e}", file=sys.stderr)
        sys.exit(2)


def main() -> None:
    _hydra_main()


if __name__ == "__main__":
    main()
