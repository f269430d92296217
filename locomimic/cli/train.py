"""``locomimic-train task=NAME agent=ppo env.num_envs=N iterations=K [resume=true]``."""

from __future__ import annotations

import math
import shutil
import sys
import time
from pathlib import Path

import hydra
import yaml
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from locomimic.cli.config_store import register_configs
from locomimic.conf import CONF_DIR
from locomimic.utils import signals

register_configs()  # before Hydra composes train.yaml: its defaults name these nodes


def train(cfg: DictConfig, cli_overrides: list[str], agent_choice: str) -> Path | None:
    """Resolve, validate, build and train; returns the run folder (``None`` on ranks other than 0).

    ``resume=true`` continues a run with its own ``config.yaml`` under the new command line. Under
    ``torchrun`` every process trains its own env on ``cuda:LOCAL_RANK`` (or the CPU, over gloo) with
    seed ``seed + rank``; only rank 0 writes the run folder, logs, checkpoints and exports.
    """
    from locomimic.cli.run_config import check_agent_config, resolve_run_config
    from locomimic.cli.run_folders import check_runs_root, read_run_config, resume_target
    from locomimic.cli.settings import check_device_name, int_setting, resolve_device
    from locomimic.utils.config import ConfigError, writable_folder
    from locomimic.utils.threads import set_torch_threads

    # every value of the command line is checked here, before an env or a run folder exists; the settings
    # and paths first, before the task's config (torch, the simulator) is imported: a typo costs a second
    int_setting("iterations", cfg.iterations, 1)
    int_setting("seed", cfg.seed, 0)
    limit = cfg.time_limit_min
    if limit is not None and (isinstance(limit, bool) or not isinstance(limit, (int, float))
                              or not math.isfinite(limit) or limit <= 0):
        raise ConfigError(f"time_limit_min={limit!r}: expected a positive number of minutes or null")
    if cfg.env.num_envs is not None:
        int_setting("env.num_envs", cfg.env.num_envs, 1)
    check_device_name(cfg.device)
    set_torch_threads(cfg.torch_threads)  # before torch is imported: its pool starts at that size
    resume = resume_target(cfg, agent_choice) if cfg.resume else None
    if resume:
        writable_folder(resume[0], "run_dir")
    else:
        check_runs_root(cfg.runs_root)
    base = read_run_config(resume[0]) if resume else None
    resolved, env_cfg = resolve_run_config(cfg, cli_overrides, agent_choice, base)
    check_agent_config(resolved["agent_choice"], resolved["agent"], env_cfg.scene.num_envs)
    from locomimic.rl import distributed  # torch: after every check of the command line

    try:
        device = distributed.rank_device(resolve_device(cfg.device))
    except ConfigError:
        raise
    except ValueError as e:
        raise ConfigError(f"device={cfg.device!r}: {e}") from None
    with distributed.process_group(device) as device:
        return _train(cfg, resolved, env_cfg, device, resume, base)


def _train(cfg: DictConfig, resolved: dict, env_cfg, device: str, resume: tuple[Path, Path] | None,
           base: dict | None) -> Path | None:
    import torch

    from locomimic.cli import runners
    from locomimic.cli.run_config import changed_settings
    from locomimic.cli.run_folders import new_run_dir
    from locomimic.envs import ManagerBasedRlEnv
    from locomimic.rl import distributed
    from locomimic.utils.config import ConfigError, cfg_to_dict
    from locomimic.utils.files import write_text_atomic

    main = distributed.is_main_process()
    agent = resolved["agent_choice"]
    env_cfg.seed = distributed.rank_seed(int(resolved["seed"]))
    torch.manual_seed(env_cfg.seed)
    env = ManagerBasedRlEnv(env_cfg, device=device)  # before the run folder: a bad env config leaves none behind
    run_dir, checkpoint = resume if resume else (None, None)

    def write_config() -> None:  # atomically: a full disk leaves no empty config.yaml
        write_text_atomic(run_dir / "config.yaml", yaml.safe_dump(resolved, sort_keys=False))
        write_text_atomic(run_dir / "env_config.yaml", yaml.safe_dump(cfg_to_dict(env_cfg), sort_keys=False))

    if main and not resume:
        run_dir = new_run_dir(resolved, agent)
    try:
        if main and not resume:
            write_config()
        if main:
            ranks = f" x {distributed.world_size()} ranks" if distributed.is_distributed() else ""
            threads = f" ({torch.get_num_threads()} torch threads)" if str(device) == "cpu" else ""
            print(f"[locomimic] task {resolved['task']} | agent {agent} | device {device}{ranks}{threads} | "
                  f"run {run_dir}", flush=True)
        runner = runners.build_runner(env, agent, resolved["agent"], run_dir if main else None, device,
                                      resolved["logger"])
        if checkpoint is not None:  # every rank loads it (optimizer state too), so it must be visible to all
            runners.load_checkpoint_into(runner, checkpoint)  # before anything in the run folder changes
    except BaseException:
        if not resume and run_dir is not None:  # a new run that never started: nothing to keep
            shutil.rmtree(run_dir, ignore_errors=True)
        raise
    if checkpoint is not None:
        changed = changed_settings(base, resolved) if main else []
        if changed:  # the run goes on with the new settings: config.yaml says so, the old one is kept
            stamp = checkpoint.stem.split("_")[-1]
            (run_dir / "config.yaml").rename(run_dir / f"config_until_{stamp}.yaml")
            write_config()
            print(f"[locomimic] resuming with changed settings (the old ones: config_until_{stamp}.yaml): "
                  + "; ".join(changed), flush=True)
        if main:
            print(f"[locomimic] resumed from {checkpoint} at iteration {runner.current_iteration}", flush=True)
    deadline = None if cfg.time_limit_min is None else time.monotonic() + 60.0 * float(cfg.time_limit_min)
    start = runner.current_iteration
    try:
        runner.learn(int(cfg.iterations), deadline=deadline)
    except ConfigError:  # refused when training starts (e.g. a runner's demonstrations): a new run keeps nothing
        if main and not resume and runner.current_iteration == start:
            shutil.rmtree(run_dir, ignore_errors=True)
        raise
    except KeyboardInterrupt as e:  # Ctrl-C, SIGTERM, SIGHUP: keep the iterations done since the last checkpoint
        if main and runner.current_iteration > start:
            path = run_dir / f"model_{runner.current_iteration}.pt"
            with signals.deferred():  # a second signal must not cut the checkpoint short
                if not path.exists():
                    runner.save(path)
            print(f"\n[locomimic] {signals.describe(e)} at iteration {runner.current_iteration}, saved {path}; "
                  f"continue with: locomimic-train resume=true run_dir={run_dir}", flush=True)
        elif main:
            print(f"\n[locomimic] {signals.describe(e)} before the first iteration ended: nothing to save "
                  f"(the last checkpoint, if any, is unchanged)", flush=True)
        raise
    if main and runner.current_iteration < start + int(cfg.iterations):
        print(f"[locomimic] time limit of {cfg.time_limit_min} min reached at iteration {runner.current_iteration}",
              flush=True)
    if cfg.export_onnx and main:
        path = run_dir / "policy.onnx"
        runner.export_onnx(path)  # every runner checks onnxruntime against torch (1e-5)
        print(f"[locomimic] exported {path}", flush=True)
    return run_dir if main else None


@hydra.main(config_path=str(CONF_DIR), config_name="train", version_base=None)
def _hydra_main(cfg: DictConfig) -> None:
    from locomimic.utils.config import command_started

    command_started()  # Hydra accepted the command line: a crash from here on exits 1, not 2
    from locomimic.utils.config import ConfigError, report_error

    hc = HydraConfig.get()
    try:
        train(cfg, list(hc.overrides.task), hc.runtime.choices.get("agent"))
    except ConfigError as e:
        sys.exit(report_error("locomimic-train", e))
    except KeyboardInterrupt as e:
        sys.exit(signals.exit_code(e))


def main() -> None:
    from locomimic.utils.config import run_hydra_command

    signals.interrupt_on_termination()  # SIGTERM / SIGHUP (schedulers, timeout, docker stop) stop as Ctrl-C does
    register_configs()  # agents registered since this module was imported
    run_hydra_command(_hydra_main)  # a command line Hydra refuses exits 2, like the command's own errors


if __name__ == "__main__":
    main()
