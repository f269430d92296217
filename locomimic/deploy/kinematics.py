"""Forward kinematics of a clip on the CPU: MuJoCo's ``mj_kinematics`` once per frame of ``qpos [T, nq]``.

The motion tools (conversion, the GMR and layout checks, retargeting reports, rendering) and the
deployment side's layout check all pose a model frame by frame this way; numpy and mujoco only, so
deployment imports it without torch.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import mujoco
import numpy as np


def posed_frames(model: mujoco.MjModel, qpos: np.ndarray, qvel: np.ndarray | None = None) -> Iterator[mujoco.MjData]:
    """One ``MjData`` posed at each frame of ``qpos [T, nq]`` (and ``qvel [T, nv]``) by ``mj_kinematics``.

    The same ``MjData`` every frame: copy what outlives the frame. Stages past kinematics
    (``mj_comPos``, ``mj_comVel``) are the caller's.
    """
    data = mujoco.MjData(model)
    for t in range(len(qpos)):
        data.qpos[:] = qpos[t]
        if qvel is not None:
            data.qvel[:] = qvel[t]
        mujoco.mj_kinematics(model, data)
        yield data


def clip_forward_kinematics(model: mujoco.MjModel, qpos: np.ndarray,
                            body_ids: Sequence[int] | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World poses ``(pos [T, B, 3], quat [T, B, 4] wxyz)`` of ``body_ids`` at each frame of ``qpos [T, nq]``."""
    pos, quat = np.empty((len(qpos), len(body_ids), 3)), np.empty((len(qpos), len(body_ids), 4))
    for t, data in enumerate(posed_frames(model, qpos)):
        pos[t], quat[t] = data.xpos[body_ids], data.xquat[body_ids]
    return pos, quat
