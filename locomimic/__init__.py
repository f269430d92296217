"""locomimic: GPU-parallel robot learning on MuJoCo Warp."""

from locomimic.registry import (
    agent_config,
    get_agent,
    get_pipeline,
    get_task,
    list_agents,
    list_pipelines,
    list_tasks,
    make,
    make_runner,
    register_agent,
    register_pipeline,
    register_task,
)

__all__ = [
    "agent_config",
    "get_agent",
    "get_pipeline",
    "get_task",
    "list_agents",
    "list_pipelines",
    "list_tasks",
    "make",
    "make_runner",
    "register_agent",
    "register_pipeline",
    "register_task",
]
__version__ = "0.1.0"
