"""Managers compose an environment from small terms; one file per manager.

Names are imported from their modules at first use (:mod:`locomimic.utils.lazy`): a task's config
reaches the term configs without the managers' runtime imports (tensordict).
"""

from __future__ import annotations

from locomimic.utils.lazy import lazy_attributes

_HOMES = {
    "ActionManager": "action_manager",
    "JointPositionAction": "action_manager",
    "JointPositionActionCfg": "action_manager",
    "CommandManager": "command_manager",
    "CommandTerm": "command_manager",
    "CurriculumManager": "curriculum_manager",
    "EventManager": "event_manager",
    "ObservationManager": "observation_manager",
    "RewardManager": "reward_manager",
    "TerminationManager": "termination_manager",
    **{name: "manager_term_config" for name in (
        "ActionTermCfg", "CommandTermCfg", "CurriculumTermCfg", "EventTermCfg", "GaussianNoiseCfg",
        "ObservationGroupCfg", "ObservationTermCfg", "RewardTermCfg", "TerminationTermCfg", "UniformNoiseCfg",
    )},
}

__all__ = sorted(_HOMES)
__getattr__, __dir__ = lazy_attributes(__name__, _HOMES)
