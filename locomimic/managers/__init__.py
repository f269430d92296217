"""Managers compose an environment from small terms; one file per manager."""

from locomimic.managers.action_manager import ActionManager, JointPositionAction, JointPositionActionCfg
from locomimic.managers.command_manager import CommandManager, CommandTerm
from locomimic.managers.curriculum_manager import CurriculumManager
from locomimic.managers.event_manager import EventManager
from locomimic.managers.manager_term_config import (
    ActionTermCfg,
    CommandTermCfg,
    CurriculumTermCfg,
    EventTermCfg,
    GaussianNoiseCfg,
    ObservationGroupCfg,
    ObservationTermCfg,
    RewardTermCfg,
    TerminationTermCfg,
    UniformNoiseCfg,
)
from locomimic.managers.observation_manager import ObservationManager
from locomimic.managers.reward_manager import RewardManager
from locomimic.managers.termination_manager import TerminationManager

__all__ = [
    "ActionManager", "ActionTermCfg", "CommandManager", "CommandTerm", "CommandTermCfg", "CurriculumManager",
    "CurriculumTermCfg", "EventManager", "EventTermCfg", "GaussianNoiseCfg", "JointPositionAction",
    "JointPositionActionCfg", "ObservationGroupCfg", "ObservationManager", "ObservationTermCfg", "RewardManager",
    "RewardTermCfg", "TerminationManager", "TerminationTermCfg", "UniformNoiseCfg",
]
