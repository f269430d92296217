"""``locomimic-pipeline NAME [--quick] [--compare] [--set key=value ...]``: a task's whole curriculum.

Pipelines are registered like tasks (:func:`locomimic.register_pipeline`, by the task packages); each
names its settings' YAML (the built-in ``passive_walker``: ``conf/pipeline/passive_walker.yaml``). The run
folder is ``<runs_root>/<Task>/pipeline/<time>-<config hash>/``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from omegaconf import OmegaConf

from locomimic.registry import get_pipeline, list_pipelines
from locomimic.utils.config import ConfigError


def load_config(name: str, quick: bool = False, overrides: list[str] | None = None):
    """The pipeline's YAML, the quick preset merged over it when asked, then ``key=value`` overrides."""
    spec = get_pipeline(name)
    cfg = OmegaConf.load(spec.config)
    if quick:
        if spec.quick_config is None:
            raise ConfigError(f"--quick: the pipeline {name!r} registers no quick settings")
        cfg = OmegaConf.merge(cfg, OmegaConf.load(spec.quick_config))
    OmegaConf.set_struct(cfg, True)  # a typo in --set fails here, naming the key
    merged = OmegaConf.merge(cfg, OmegaConf.from_dotlist(overrides or []))
    for item in overrides or []:  # the YAML is untyped: check that a number stays a number, a flag a flag
        key = item.partition("=")[0]
        old, new = OmegaConf.select(cfg, key), OmegaConf.select(merged, key)
        if isinstance(old, bool) != isinstance(new, bool) or (
            isinstance(old, (int, float)) and not isinstance(new, (int, float))
        ):
            raise ConfigError(f"--set {item}: {key} expects a {type(old).__name__} (default {old!r}), got {new!r}")
    return merged


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="locomimic-pipeline", description=__doc__.splitlines()[0])
    parser.add_argument("pipeline", choices=list_pipelines())
    parser.add_argument("--quick", action="store_true", help="smoke-test sizes (about a minute)")
    parser.add_argument("--compare", action="store_true", help="also train PPO from scratch for the comparison table")
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="override config values")
    parser.add_argument("--out", type=Path, default=None, help="run folder (default: a new one under runs_root)")
    args = parser.parse_args(argv)

    from omegaconf.errors import ConfigKeyError

    from locomimic.cli.run_folders import new_run_dir
    from locomimic.cli.settings import resolve_device
    from locomimic.utils.config import report_error

    spec = get_pipeline(args.pipeline)
    try:
        cfg = load_config(args.pipeline, args.quick, args.set)
        resolve_device(str(cfg.device))  # before the run folder: device=cuda on a CPU-only machine fails here
    except ConfigKeyError as e:
        return report_error("locomimic-pipeline", ValueError(f"--set: {e}"))
    except ValueError as e:  # a --set value of the wrong type, a device this machine lacks
        return report_error("locomimic-pipeline", e)

    resolved = {"runs_root": cfg.runs_root, "task": spec.task, "pipeline": OmegaConf.to_container(cfg),
                "compare": args.compare}
    try:
        out = args.out or new_run_dir(resolved, "pipeline")  # a runs_root that is a file or read-only: one line
    except ValueError as e:
        return report_error("locomimic-pipeline", e)
    out.mkdir(parents=True, exist_ok=True)
    from locomimic.utils import signals
    from locomimic.utils.files import write_text_atomic

    settings = OmegaConf.create({**resolved, "runs_root": str(cfg.runs_root)})
    write_text_atomic(out / "config.yaml", OmegaConf.to_yaml(settings))
    print(f"[locomimic-pipeline] {args.pipeline} -> {out}", flush=True)
    signals.interrupt_on_termination()  # SIGTERM / SIGHUP stop as Ctrl-C does: what the stages wrote stays
    try:
        summary = spec.run(cfg, out, args.compare)
    except KeyboardInterrupt as e:
        print(f"\n[locomimic-pipeline] {signals.describe(e)}; the stages done so far are in {out}", flush=True)
        return signals.exit_code(e)
    print(spec.summarize(summary), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
