"""``locomimic-play run_dir=RUN``: roll out a trained policy (deterministic), optionally to a video or live in a
viewer (``viewer=web | native``, :mod:`locomimic.viewer`); ``task=NAME`` without a run plays zero or random
actions."""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig, OmegaConf

from locomimic.conf import CONF_DIR

DEFAULT_STEPS = 500
"""Env steps of a rollout without a viewer when ``steps`` is not given (a viewer runs until Ctrl-C)."""
PLAY_SUFFIX = "-Play"
"""A task's viewing variant (e.g. ``Tracking-Flat-G1-Play``: the reference as a ghost) is this name after it."""


def viewing_task(task: str) -> str:
    """``task``'s viewing variant when one is registered, else ``task``."""
    from locomimic.registry import list_tasks

    return task + PLAY_SUFFIX if not task.endswith(PLAY_SUFFIX) and task + PLAY_SUFFIX in list_tasks() else task


def rollout(env, runner, steps: int, video: str | None = None) -> dict[str, float]:
    """``steps`` deterministic env steps of ``runner``'s policy, with a progress bar on stderr; with
    ``video``, world 0 is rendered after every ``frame_stride`` steps (time and return of its episode in
    the corner) and streamed to that file. Returns the means over the episodes finished (:class:`EpisodeStats`)."""
    from contextlib import nullcontext

    from locomimic.rl import EpisodeStats
    from locomimic.utils.progress import progress

    env.eval_mode()
    obs, _ = env.reset()
    stats = EpisodeStats(env.num_envs, env.device, env.nan_resets)
    renderer = writer = None
    stride = 1
    if video:
        from locomimic.envs.render import EnvRenderer, frame_stride
        from locomimic.utils.video import VideoWriter

        renderer = EnvRenderer(env)
        stride = frame_stride(env.step_dt)
        writer = VideoWriter(video, fps=round(1.0 / (env.step_dt * stride)))
    episode, episode_steps, episode_return, last = 1, 0, 0.0, ""  # world 0's, for the overlay
    with progress(steps, "play", unit="step") as bar, writer or nullcontext():
        for step in range(steps):
            obs, reward, terminated, truncated, _ = env.step(runner.act(obs, deterministic=True))
            done = terminated | truncated
            stats.update(reward, done)
            if renderer is not None:
                episode_steps, episode_return = episode_steps + 1, episode_return + float(reward[0])
                if bool(done[0]):  # the world was reset in this step: the frame shows the next episode's start
                    last = f" (last: {episode_return:.3f} in {episode_steps * env.step_dt:.2f} s)"
                    episode, episode_steps, episode_return = episode + 1, 0, 0.0
                if step % stride == 0:
                    overlay = (f"t {episode_steps * env.step_dt:6.2f} s", f"return {episode_return:8.3f}",
                               f"episode {episode}{last}")
                    writer.append(renderer.render(world=0, overlay=overlay))
                    bar.set_postfix_str(f"frames {writer.frames}", refresh=False)
            bar.update()
    if writer is not None:
        print(f"wrote {writer.path} ({writer.frames} frames, {writer.fps} fps)")
    return stats.pop()


class NoPolicy:
    """The actor of a task played without a run: ``zero`` actions, or ``random`` ones uniform in [-1, 1]."""

    KINDS = ("zero", "random")

    def __init__(self, env, kind: str):
        self.kind, self.shape, self.device = kind, (env.num_envs, env.num_actions), env.device

    def act(self, obs, deterministic: bool = True):
        import torch

        if self.kind == "zero":
            return torch.zeros(self.shape, device=self.device)
        return torch.rand(self.shape, device=self.device) * 2.0 - 1.0


def format_play(stats: dict[str, float], max_episode_length: int) -> str:
    """The rollout's means, laid out as ``locomimic-eval``'s report."""
    count = int(stats["episode/count"])
    lines = [f"episodes     {count} finished"]
    if count:
        lines += [
            f"mean return  {stats['episode/return']:.3f}",
            f"mean length  {stats['episode/length']:.1f} (of {max_episode_length})",
        ]
    if stats.get("sim/nan_resets"):
        lines.append(f"nan resets   {int(stats['sim/nan_resets'])}")
    return "\n".join(lines)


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
    from locomimic.viewer.launch import check_viewer, open_viewer

    try:  # every value is checked before the env is built and the rollout runs
        no_run = OmegaConf.is_missing(cfg, "run_dir") and cfg.task is not None
        run_dir = None if no_run else run_dir_arg(cfg)
        set_torch_threads(cfg.torch_threads)
        int_setting("seed", cfg.seed, 0)
        if cfg.steps is not None:
            int_setting("steps", cfg.steps, 1)
        if no_run and cfg.actions not in NoPolicy.KINDS:
            raise ConfigError(f"actions={cfg.actions!r}: expected zero or random")
        viewer = check_viewer("none" if cfg.viewer is None else str(cfg.viewer), cfg.host, cfg.port)
        if viewer != "none" and cfg.video:
            raise ConfigError(f"video= and viewer={viewer} are exclusive: a live viewer or a video, not both")
        if cfg.video:
            from locomimic.utils.video import check_video_path

            check_video_path(cfg.video)  # writable: a video is never lost after the rollout
        run_task = cfg.task if no_run else read_run_config(run_dir)["task"]
        task = cfg.task or viewing_task(run_task)
        # motion commands start where asked, over the run's own mode (e.g. SAC's uniform sampling)
        over = eval_env_overrides(get_task(task).env_cfg(), pushes=True, sampling=cfg.sampling, clips=cfg.clips)
        gl_probe = None
        if cfg.video:  # the GL probe (a subprocess, ~1.5 s) runs while the env and runner are built
            from concurrent.futures import ThreadPoolExecutor

            from locomimic.utils.gl import gl_backend

            gl_probe = ThreadPoolExecutor(max_workers=1).submit(gl_backend)
        if no_run:
            env = runners.build_env(task, cfg.device, {**over, "num_envs": cfg.num_envs}, cfg.seed)
            runner, resolved = NoPolicy(env, cfg.actions), {"agent_choice": f"{cfg.actions} actions (no run)"}
        else:
            env, runner, resolved = runners.load_run(
                run_dir, device=cfg.device, num_envs=cfg.num_envs, checkpoint=cfg.checkpoint, task=task,
                env_overrides=over, plan=cfg.plan,
            )
        if gl_probe is not None:  # no working backend: said before the rollout, not after it
            try:
                gl_probe.result()
            except RuntimeError as e:
                raise ConfigError(f"video={cfg.video!r}: {e}") from None
        live = open_viewer(viewer, env, cfg.host, cfg.port) if viewer != "none" else None
    except (ConfigError, KeyError) as e:
        sys.exit(report_error("locomimic-play", e))
    import torch

    shown = task if task == run_task else f"{task} (the run's {run_task}, viewed; task={run_task} plays it as trained)"
    steps = cfg.steps if cfg.steps is not None or live is not None else DEFAULT_STEPS
    print(f"locomimic-play {shown} | {resolved['agent_choice']} | {env.num_envs} envs | "
          f"{f'{steps} steps' if steps else 'until Ctrl-C'} | {env.device}", flush=True)
    torch.manual_seed(cfg.seed)
    if live is None:
        stats = rollout(env, runner, steps, cfg.video)
    else:
        from locomimic.utils.signals import interrupt_on_termination
        from locomimic.viewer.loop import watch

        interrupt_on_termination()  # SIGTERM closes the viewer as Ctrl-C does
        stats = watch(env, lambda obs: runner.act(obs, deterministic=True), live, steps)
    print(format_play(stats, env.max_episode_length))


def main() -> None:
    from locomimic.utils.config import run_hydra_command

    run_hydra_command(_main)  # a command line Hydra refuses exits 2, like the command's own errors


if __name__ == "__main__":
    main()
