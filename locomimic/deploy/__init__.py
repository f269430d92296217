"""Deployment of exported policies from the ONNX file alone: its metadata, and sim-to-sim in plain MuJoCo.

Nothing here imports torch, warp or the env stack: a policy runs with ``mujoco``, ``numpy`` and
``onnxruntime``, as it would on the robot's computer. ``docs/deploy.md`` lists the metadata keys.
"""

from locomimic.deploy.commands import CommandSchedule, parse_command
from locomimic.deploy.metadata import MetadataError, PolicyMetadata
from locomimic.deploy.observations import DeployState, ObservationBuilder
from locomimic.deploy.robot import DeployRobot
from locomimic.deploy.sim2sim import Sim2Sim, format_report, run_sim2sim

__all__ = [
    "CommandSchedule", "DeployRobot", "DeployState", "MetadataError", "ObservationBuilder", "PolicyMetadata",
    "Sim2Sim", "format_report", "parse_command", "run_sim2sim",
]
