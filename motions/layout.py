"""Which robot checks a motion file in training: the G1, MyoFullBody, or the robot being trained.

The layouts (``named``, ``unnamed``, ``qpos``), the quaternion order and the forward-kinematics check are
read by :mod:`locomimic.deploy.motion_layout`, core code that deployment shares (it checks a clip against
the policy's own MJCF); this module picks the model by the file's ``joint_names`` and re-exports the rest.
The robot is the G1, unless the file's ``joint_names`` hold every joint of another known model
(:data:`KINEMATIC_MODELS`: MyoFullBody's two variants), which is then checked instead. A file whose
names are of neither is checked against the robot the caller trains (``robot``: the motion command's
entity, e.g. a robot of a third-party package, docs/robots.md), when the caller names one.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import mujoco
import numpy as np

from locomimic.deploy.motion_layout import (  # noqa: F401  (re-exported: the training side's names)
    FK_POS_TOLERANCE,
    FK_ROT_TOLERANCE,
    QUAT_ORDERS,
    KinematicCheck,
    MotionFile,
    MotionLayout,
    enforce,
    model_names,
)
from locomimic.deploy.motion_layout import read_layout as read_layout_with

MODEL_NAME = "G1"

KINEMATIC_MODELS: dict[str, str] = {"MyoFullBody": "full", "MyoFullBody (locked fingers)": "locked_fingers"}
"""Models besides the G1 that the check knows (name: MyoFullBody variant), tried in this order."""


@functools.cache
def kinematic_model(name: str = MODEL_NAME) -> mujoco.MjModel:
    """A model of :data:`KINEMATIC_MODELS` (default the G1) without actuators, compiled once."""
    if name == MODEL_NAME:
        from locomimic.robots.unitree_g1 import g1_model

        return g1_model(with_actuators=False)
    from locomimic.robots import myofullbody

    return myofullbody.myofullbody_model(KINEMATIC_MODELS[name])


def _known_model_for(joint_names) -> str | None:
    """The known model a file's ``joint_names`` are for: the G1 or the first of :data:`KINEMATIC_MODELS`
    whose joints the file all has; the G1 for a file without names; None for names of no known model."""
    if joint_names is None or np.asarray(joint_names).ndim != 1:
        return MODEL_NAME
    names = set(np.asarray(joint_names).tolist())
    from locomimic.robots.unitree_g1 import JOINT_NAMES

    if set(JOINT_NAMES) <= names:
        return MODEL_NAME
    from locomimic.robots import myofullbody

    for name, variant in KINEMATIC_MODELS.items():
        if set(myofullbody.joint_names(variant)) <= names:
            return name
    return None


def _kinematic_model_for(joint_names) -> str:
    """The model a file's ``joint_names`` are for among the known ones, else the G1 (also for a file
    without names, as before other models were known)."""
    return _known_model_for(joint_names) or MODEL_NAME


def training_model(arrays: dict[str, np.ndarray],
                   robot: Callable[[], tuple[mujoco.MjModel, str]] | None = None) -> tuple[mujoco.MjModel, str]:
    """(model, name) that checks a file in training, chosen by its ``joint_names``: a known model, else
    ``robot()`` (the robot being trained) when given, else the G1."""
    name = _known_model_for(arrays.get("joint_names"))
    if name is None and robot is not None:
        return robot()
    name = name or MODEL_NAME
    return kinematic_model(name), name


def read_layout(arrays: dict[str, np.ndarray], source: str, quat_order: str = "auto",
                check: bool = True) -> tuple[dict[str, np.ndarray], MotionLayout]:
    """:func:`locomimic.deploy.motion_layout.read_layout` against :func:`training_model`'s robot."""
    return read_layout_with(arrays, source, *training_model(arrays), quat_order, check)
