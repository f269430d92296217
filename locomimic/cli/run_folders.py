"""Run folders: ``<runs_root>/<task>/<agent>/<time>-<config hash>/``, naming, finding and reading them.

A run folder holds the resolved ``config.yaml``, ``env_config.yaml``, ``metrics.jsonl``, the
checkpoints ``model_<iteration>.pt`` and ``policy.onnx``. Its hash covers the run's settings, not
those of one invocation (:data:`~locomimic.cli.settings.PER_INVOCATION`).
"""

from __future__ import annotations

import datetime as dt
import hashlib
from pathlib import Path
from typing import Any

import yaml
from omegaconf import DictConfig, OmegaConf

from locomimic.cli.settings import PER_INVOCATION
from locomimic.utils.config import ConfigError, writable_folder


def config_hash(resolved: dict) -> str:
    """What identifies a run: its settings (task name, agent, env overrides, seed, logger), not those of one
    invocation (how long, where, on which device); not the task's code either."""
    text = yaml.safe_dump({k: v for k, v in resolved.items() if k not in PER_INVOCATION}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:8]


def check_runs_root(runs_root: Any) -> Path:
    """``runs_root`` as a path, if it is a folder this process can write in or can create; nothing is created."""
    if not isinstance(runs_root, (str, Path)) or not str(runs_root):
        raise ConfigError(f"runs_root={runs_root!r}: expected a folder path")
    return writable_folder(runs_root, "runs_root")


def new_run_dir(resolved: dict, kind: str) -> Path:
    """``<runs_root>/<task>/<kind>/<time>-<config hash>/``; ``kind`` is the agent choice or ``pipeline``."""
    stamp = dt.datetime.now().strftime("%Y-%m-%d_%H-%M-%S")
    root = check_runs_root(resolved["runs_root"])
    path = root / resolved["task"] / kind / f"{stamp}-{config_hash(resolved)}"
    try:
        path.mkdir(parents=True, exist_ok=False)
    except OSError as e:
        raise ConfigError(f"runs_root={str(resolved['runs_root'])!r}: cannot create the run folder {path} "
                          f"({e.strerror or e})") from None
    return path


def resume_target(cfg: DictConfig, agent: str) -> tuple[Path, Path]:
    """``(run folder, its last checkpoint)`` that ``resume=true`` continues: ``run_dir``, else the newest run
    of the task and agent (the ``agent=`` choice: sac and meansac apart) that holds a checkpoint."""
    from locomimic.rl import latest_checkpoint

    if cfg.run_dir:
        run_dir = Path(cfg.run_dir)
        if not run_dir.is_dir():
            raise ConfigError(f"resume=true: run_dir={cfg.run_dir!r} is not a folder")
        checkpoint = latest_checkpoint(run_dir)
        if checkpoint is None:
            raise ConfigError(f"resume=true: {run_dir} holds no model_<iteration>.pt checkpoint")
        return run_dir, checkpoint
    root = Path(cfg.runs_root) / cfg.task / agent
    runs = sorted(p for p in root.glob("*") if p.is_dir()) if root.is_dir() else []
    for run_dir in reversed(runs):  # a newer run that never saved (stopped at start-up) does not hide this one
        checkpoint = latest_checkpoint(run_dir)
        if checkpoint is not None:
            return run_dir, checkpoint
    raise ConfigError(f"resume=true: no run of {cfg.task}/{agent} with a model_<iteration>.pt checkpoint under {root}")


def run_dir_arg(cfg) -> Path:
    """The ``run_dir=`` given to eval, export or play (required)."""
    if OmegaConf.is_missing(cfg, "run_dir"):
        raise ConfigError("run_dir=...: required, a run folder of locomimic-train (runs/<task>/<agent>/<time>-<hash>)")
    return Path(cfg.run_dir)


def read_run_config(run_dir: str | Path) -> dict:
    """The resolved configuration a run folder was trained with (its ``config.yaml``)."""
    cfg_path = Path(run_dir) / "config.yaml"
    if not cfg_path.is_file():
        raise ConfigError(f"run_dir={str(run_dir)!r}: no config.yaml (is this a locomimic run folder?)")
    resolved = yaml.safe_load(cfg_path.read_text())
    # Runs trained before the agent registry named their runner module in the agent config; the
    # ``agent_choice`` names the registered agent now, and the runners refuse a key they do not know.
    resolved.get("agent", {}).pop("runner", None)
    return resolved
