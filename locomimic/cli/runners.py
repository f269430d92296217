"""Runners for the commands: built through the agent registry, and rebuilt from a run folder.

:func:`build_runner` is the one place the commands make a runner (``locomimic.make_runner``, with the
logger's environment and a config error for a misspelled ``agent.*`` key); :func:`load_run` rebuilds a
finished run's env and runner from its ``config.yaml`` and loads a checkpoint (eval, export, play);
:func:`build_env` builds a task's env without a run (play of an untrained task).
"""

from __future__ import annotations

import contextlib
import io
import os
from pathlib import Path

from locomimic.cli.overrides import apply_env_overrides
from locomimic.cli.run_folders import read_run_config
from locomimic.cli.settings import resolve_device
from locomimic.registry import get_task, make_runner
from locomimic.utils.config import ConfigError


def build_runner(env, agent: str, agent_cfg: dict, log_dir, device: str, logger_cfg: dict):
    """The registered ``agent``'s runner with ``agent_cfg``, logging as ``logger_cfg`` says into ``log_dir``
    (None: no logging, no files)."""
    backend = logger_cfg.get("backend", "tensorboard") if log_dir is not None else "none"
    if backend == "wandb":
        os.environ["WANDB_DIR"] = str(log_dir)  # rsl-rl's writer does not pass a dir: keep wandb files in the run
        if logger_cfg.get("mode"):
            os.environ["WANDB_MODE"] = str(logger_cfg["mode"])
    try:
        return make_runner(agent, env, dict(agent_cfg), log_dir=log_dir, device=device, logger_backend=backend,
                           project=str(logger_cfg.get("project") or "locomimic"))
    except TypeError as e:  # a misspelled +agent.<key>: the class it reached refuses it
        if "unexpected keyword argument" not in str(e):
            raise
        raise ConfigError(f"agent config ({agent}): {e}; check the agent.* overrides") from None
    except KeyError as e:  # a misspelled +agent.<key> of a config dataclass (DictConfigMixin.from_dict)
        if "unknown key" not in str(e):
            raise
        raise ConfigError(f"agent config ({agent}): {e.args[0]}; check the agent.* overrides") from None


def load_run(run_dir: str | Path, device: str = "auto", num_envs: int | None = None, checkpoint: str | None = None,
             env_overrides: dict | None = None, task: str | None = None, plan: bool | None = None):
    """Rebuild the env and runner of a finished run and load its checkpoint: ``(env, runner, resolved)``.

    ``plan`` (TD-MPC2 runs): False acts with the policy prior instead of MPPI; None as trained.
    """
    from locomimic.rl import latest_checkpoint

    run_dir = Path(run_dir)
    resolved = read_run_config(run_dir)
    over = dict(resolved.get("env_overrides", {}))
    over.update(env_overrides or {})
    if num_envs is not None:
        over["num_envs"] = num_envs
    device = resolve_device(device)
    if checkpoint:
        ckpt = Path(checkpoint)
        if not ckpt.is_file() and (run_dir / ckpt).is_file():  # checkpoint=model_50.pt: inside the run folder
            ckpt = run_dir / ckpt
        if not ckpt.is_file():
            raise ConfigError(f"checkpoint={checkpoint!r}: no such file (here or in {str(run_dir)!r})")
    else:
        ckpt = latest_checkpoint(run_dir)
        if ckpt is None:
            raise ConfigError(f"run_dir={str(run_dir)!r}: no checkpoint model_<iteration>.pt found")
    agent = dict(resolved["agent"])
    if plan is not None:
        if "plan" not in agent:
            raise ConfigError(f"plan={plan!r}: only TD-MPC2 runs plan (this run's agent: {resolved['agent_choice']!r})")
        if not isinstance(plan, bool):
            raise ConfigError(f"plan={plan!r}: expected true, false or null")
        agent["plan"] = plan
    env = build_env(task or resolved["task"], device, over, int(resolved.get("seed", 0)))  # task: e.g. a play variant
    # rsl-rl prints its networks while the runner is built: training shows them, eval / export / play do not
    with contextlib.redirect_stdout(io.StringIO()):
        runner = build_runner(env, resolved["agent_choice"], agent, None, device, {"backend": "none"})
    load_checkpoint_into(runner, ckpt)
    return env, runner, resolved


def build_env(task: str, device: str, env_overrides: dict, seed: int):
    """The registered ``task``'s env with ``env_overrides`` (``num_envs`` among them) on ``device`` (resolved)."""
    from locomimic.envs import ManagerBasedRlEnv

    env_cfg = get_task(task).env_cfg()
    apply_env_overrides(env_cfg, env_overrides)
    env_cfg.seed = seed
    return ManagerBasedRlEnv(env_cfg, device=resolve_device(device))


def load_checkpoint_into(runner, checkpoint: Path) -> None:
    """``runner.load(checkpoint)``; an unreadable file is a config error naming the run's other checkpoints."""
    from locomimic.rl.checkpoint import CheckpointMismatch, checkpoints

    try:
        runner.load(checkpoint)
    except ValueError as e:
        others = [p.name for p in checkpoints(checkpoint.parent) if p != checkpoint]
        what = "a checkpoint of another run" if isinstance(e, CheckpointMismatch) else "the damaged file"
        raise ConfigError(
            f"{e}; other checkpoints in {str(checkpoint.parent)!r}: {others or 'none'} (eval, export and play take "
            f"checkpoint=<file>; move {what} away to resume from the one before)"
        ) from None
