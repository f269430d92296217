"""``locomimic-export run_dir=RUN``: the run's policy to ONNX (normalizer inside, metadata, parity-checked)."""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from locomimic.conf import CONF_DIR


@hydra.main(config_path=str(CONF_DIR), config_name="export", version_base=None)
def _main(cfg: DictConfig) -> None:
    from locomimic.utils.config import command_started

    command_started()  # Hydra accepted the command line: a crash from here on exits 1, not 2
    from locomimic.cli.run_folders import read_run_config, run_dir_arg
    from locomimic.utils.config import ConfigError, report_error, writable_file
    from locomimic.utils.threads import set_torch_threads

    try:
        run_dir = run_dir_arg(cfg)
        set_torch_threads(cfg.torch_threads)
        read_run_config(run_dir)  # a wrong folder fails before the env is built
        out = writable_file(cfg.output, "output") if cfg.output else writable_file(run_dir / "policy.onnx", "run_dir")
        from locomimic.cli.runners import load_run

        env, runner, _ = load_run(run_dir, device=cfg.device, num_envs=64, checkpoint=cfg.checkpoint)
        runner.export_onnx(out)
    except ConfigError as e:
        sys.exit(report_error("locomimic-export", e))
    print(f"exported {out} (onnxruntime matches torch within 1e-5)")


def main() -> None:
    from locomimic.utils.config import run_hydra_command

    run_hydra_command(_main)  # a command line Hydra refuses exits 2, like the command's own errors


if __name__ == "__main__":
    main()
