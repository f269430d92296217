"""``locomimic-play run_dir=RUN``: roll out a trained policy (deterministic), optionally to a video."""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from locomimic.conf import CONF_DIR


def rollout(env, runner, steps: int, video: str | None = None) -> dict[str, float]:
    from locomimic.rl import EpisodeStats

    env.eval_mode()
    obs, _ = env.reset()
    stats = EpisodeStats(env.num_envs, env.device)
    frames = []
    renderer = None
    if video:
        from locomimic.envs.render import EnvRenderer

        renderer = EnvRenderer(env)
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = env.step(runner.act(obs, deterministic=True))
        stats.update(reward, terminated | truncated)
        if renderer is not None:
            frames.append(renderer.render(world=0))
    if renderer is not None:
        print(f"wrote {renderer.write(frames, video, fps=round(1.0 / env.step_dt))}")
    return stats.pop()


@hydra.main(config_path=str(CONF_DIR), config_name="play", version_base=None)
def _main(cfg: DictConfig) -> None:
    from locomimic.utils.config import command_started

    command_started()  # Hydra accepted the command line: a crash from here on exits 1, not 2
    from locomimic.cli import runners
    from locomimic.cli.eval import eval_env_overrides
    from locomimic.cli.run_folders import read_run_config, run_dir_arg
    from locomimic.cli.settings import int_setting
    from locomimic.utils.config import ConfigError, report_error
    from locomimic.utils.threads import set_torch_threads
    from locomimic.registry import get_task

    try:  # every value is checked before the env is built and the rollout runs
        run_dir = run_dir_arg(cfg)
        set_torch_threads(cfg.torch_threads)
        int_setting("seed", cfg.seed, 0)
        int_setting("steps", cfg.steps, 1)
        if cfg.video:
            from locomimic.envs.render import EnvRenderer

            EnvRenderer.check_path(cfg.video)  # writable: a video is never lost after the rollout
        task = cfg.task or read_run_config(run_dir)["task"]
        # motion commands start where asked, over the run's own mode (e.g. SAC's uniform sampling)
        over = eval_env_overrides(get_task(task).env_cfg(), pushes=True, sampling=cfg.sampling)
        env, runner, _ = runners.load_run(
            run_dir, device=cfg.device, num_envs=cfg.num_envs, checkpoint=cfg.checkpoint, task=task,
            env_overrides=over, plan=cfg.plan,
        )
    except (ConfigError, KeyError) as e:
        sys.exit(report_error("locomimic-play", e))
    import torch

    torch.manual_seed(cfg.seed)
    print(rollout(env, runner, cfg.steps, cfg.video))


def main() -> None:
    from locomimic.utils.config import run_hydra_command

    run_hydra_command(_main)  # a command line Hydra refuses exits 2, like the command's own errors


if __name__ == "__main__":
    main()
