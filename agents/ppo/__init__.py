"""PPO from rsl-rl-lib, glued to locomimic envs."""

from locomimic.agents.ppo.runner import PpoRunner


def make_runner(env, cfg: dict, log_dir=None, device: str = "cpu", logger_backend: str = "tensorboard",
                project: str = "locomimic") -> PpoRunner:
    return PpoRunner(env, cfg, log_dir=log_dir, device=device, logger_backend=logger_backend, project=project)


__all__ = ["PpoRunner", "make_runner"]
