"""Hydra nodes built from Python, so that each setting has one home: ``train_settings`` (the top-level
settings of ``locomimic-train``, from :class:`~locomimic.cli.settings.TrainSettings`) and one ``agent``
group entry per registered agent (:func:`locomimic.register_agent`: its default config), so a new
config field, or a new agent from an installed package, is on the command line without a YAML copy.

There is no ``conf/agent/`` folder: the ``agent`` group lives in Hydra's config store only, so an
agent's defaults are never in two places (Hydra would merge a YAML of the same name over them).
"""

from __future__ import annotations

import dataclasses

from hydra.core.config_store import ConfigStore

from locomimic.cli.settings import TrainSettings
from locomimic.registry import get_agent, list_agents


def register_configs() -> None:
    """Store the nodes that ``conf/train.yaml``'s defaults list names; again on every call, so an agent
    registered since the last one is an ``agent=`` choice too (storing a name again replaces it)."""
    cs = ConfigStore.instance()
    cs.store(name="train_settings", node=dataclasses.asdict(TrainSettings()))  # a plain dict: Hydra does not type it
    for name in list_agents():
        cs.store(group="agent", name=name, node=get_agent(name).config())
