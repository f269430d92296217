"""locomimic: GPU-parallel robot learning on MuJoCo Warp."""

from locomimic.registry import list_tasks, make, register_task, get_task

__all__ = ["get_task", "list_tasks", "make", "register_task"]
__version__ = "0.1.0"
