"""The batched simulation: one mujoco_warp model and data for every world, with torch views.

Names are imported from their modules at first use (:mod:`locomimic.utils.lazy`): a config reaches
:class:`SimulationCfg` without importing warp.
"""

from __future__ import annotations

from locomimic.utils.lazy import lazy_attributes

_HOMES = {"Simulation": "simulation", "SimulationCfg": "sim_cfg"}

__all__ = sorted(_HOMES)
__getattr__, __dir__ = lazy_attributes(__name__, _HOMES)
