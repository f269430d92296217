"""Hydra configuration: ``train.yaml`` (over the ``train_settings`` node), the ``logger/`` group, the
eval / play / export commands' settings and the pipelines' YAML; the ``agent`` group is built from the
agent registry (:mod:`locomimic.cli.config_store`)."""

from pathlib import Path

CONF_DIR = Path(__file__).parent
