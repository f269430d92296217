"""Generic term functions shared by tasks. Task-specific terms live in the task's own ``mdp``."""

from locomimic.mdp.events import *  # noqa: F401,F403
from locomimic.mdp.observations import *  # noqa: F401,F403
from locomimic.mdp.rewards import *  # noqa: F401,F403
from locomimic.mdp.terminations import *  # noqa: F401,F403
from locomimic.mdp.terrain import *  # noqa: F401,F403
from locomimic.mdp.locomotion import *  # noqa: F401,F403
from locomimic.mdp.contacts import *  # noqa: F401,F403
