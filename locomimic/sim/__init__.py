"""Batched MuJoCo Warp simulation with zero-copy torch views."""

from locomimic.sim.simulation import Simulation, SimulationCfg

__all__ = ["Simulation", "SimulationCfg"]
