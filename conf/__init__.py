"""Hydra configuration: ``train.yaml`` with the ``agent/`` and ``logger/`` groups."""

from pathlib import Path

CONF_DIR = Path(__file__).parent
