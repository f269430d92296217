"""The robot of a policy file in classic MuJoCo: its MJCF, a floor, and PD actuators from the metadata.

The robot stands on a plane at z = 0 (a policy trained on generated terrain too: sim2sim checks it on
flat ground). The MJCF is the one embedded in the metadata (``robot_mjcf``, written by the export with the training
physics options and a keyframe ``init``) or a file it names (``robot_mjcf_file``, relative to the
policy file); ``mjcf=`` overrides both. Actuators already in the MJCF are removed: one position
actuator per ``joint_names`` entry, in that order, gets its ``kp``, ``kd`` and effort limit from the
metadata, so ``data.ctrl[i]`` is the PD target of ``joint_names[i]`` and MuJoCo applies
``kp (target - q) - kd qdot``, clipped to the limit, at every physics step.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import mujoco
import numpy as np

from locomimic.deploy.frames import quat_apply_inverse
from locomimic.deploy.metadata import MetadataError, PolicyMetadata

_HINGE_SLIDE = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))


def robot_spec(meta: PolicyMetadata, mjcf: str | Path | None = None) -> mujoco.MjSpec:
    """The robot's MjSpec: ``mjcf`` when given, else the metadata's embedded or named MJCF."""
    if mjcf is not None:
        if not Path(mjcf).is_file():
            raise MetadataError(f"--mjcf {mjcf}: no such file")
        return _parsed(lambda: mujoco.MjSpec.from_file(str(mjcf)), f"--mjcf {mjcf}")
    if "robot_mjcf" in meta:
        return _parsed(lambda: mujoco.MjSpec.from_string(meta.text("robot_mjcf")),
                       f"{meta.path}: metadata field 'robot_mjcf'")  # fmt: skip
    if "robot_mjcf_file" in meta:
        path = Path(meta.text("robot_mjcf_file"))
        path = path if path.is_absolute() else meta.path.parent / path
        if not path.is_file():
            raise MetadataError(f"{meta.path}: metadata field 'robot_mjcf_file' names {str(path)!r}, "
                                f"which does not exist")  # fmt: skip
        return _parsed(lambda: mujoco.MjSpec.from_file(str(path)), f"{meta.path}: metadata field 'robot_mjcf_file'")
    raise MetadataError(f"{meta.path}: metadata field 'robot_mjcf' is missing (needed for the robot model; "
                        f"or pass --mjcf)")  # fmt: skip


def _parsed(parse, source: str) -> mujoco.MjSpec:
    """``parse()``, MuJoCo's refusal of the MJCF as one line naming ``source``."""
    try:
        return parse()
    except ValueError as e:
        raise MetadataError(f"{source}: not a loadable MJCF ({' '.join(str(e).split())})") from None


class DeployRobot:
    """One robot on its terrain, stepped by classic MuJoCo. The action side (gains, offsets, scales, clips)
    is in ``joint_names`` order; the ``model_*`` arrays cover every hinge / slide joint in model order."""

    def __init__(self, meta: PolicyMetadata, mjcf: str | Path | None = None):
        self.meta = meta
        self.joint_names = meta.joint_names
        kp = meta.per_joint("joint_stiffness", "the PD gains")
        kd = meta.per_joint("joint_damping", "the PD gains")
        effort = meta.per_joint("joint_effort_limit", "the actuators' torque limits")
        self.default_joint_pos = np.array(meta.per_joint("default_joint_pos", "the action offset"))
        self.action_scale = np.array(meta.per_joint("action_scale", "the action scale"))
        self.action_min = np.array(meta.per_joint("action_clip_min", "the action clip"))
        self.action_max = np.array(meta.per_joint("action_clip_max", "the action clip"))
        self.step_dt = meta.step_dt

        spec = robot_spec(meta, mjcf)
        for actuator in list(spec.actuators):
            spec.delete(actuator)
        known = {j.name for j in spec.joints}
        missing = [j for j in self.joint_names if j not in known]
        if missing:
            raise MetadataError(f"{meta.path}: metadata field 'joint_names' lists {missing}, "
                                f"which the robot MJCF lacks")  # fmt: skip
        for name, p, d, e in zip(self.joint_names, kp, kd, effort):
            act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.set_to_position(kp=p, kv=d)
            if math.isfinite(e):
                act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
                act.forcerange = [-e, e]
        # the training terrain: a plane at z = 0; a generated one is stood in for by flat ground of its friction
        if meta.props.get("terrain", "plane") in ("plane", "generated"):
            friction = meta.floats("terrain_friction") if "terrain_friction" in meta else [1.0, 0.005, 0.0001]
            spec.worldbody.add_geom(
                name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=(0.0, 0.0, 0.05), contype=1, conaffinity=1,
                friction=friction, rgba=(0.35, 0.4, 0.45, 1.0),
            )
        spec.worldbody.add_light(pos=(0, 0, 3), dir=(0, 0, -1), type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
        self.model = _parsed(spec.compile, f"--mjcf {mjcf}" if mjcf is not None else f"{meta.path}: the robot MJCF")
        self.data = mujoco.MjData(self.model)
        m = self.model

        ratio = self.step_dt / m.opt.timestep
        self.decimation = round(ratio)
        if self.decimation < 1 or abs(ratio - self.decimation) > 1e-6:
            raise MetadataError(f"{meta.path}: metadata field 'step_dt' ({self.step_dt}) is not a whole number of "
                                f"physics steps ({m.opt.timestep} s, the MJCF's timestep)")  # fmt: skip
        self.root_body_id = 1  # the first body under the world: the robot's root, as the env's entity has it
        free = [j for j in range(m.njnt) if int(m.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_FREE)]
        self.is_floating = bool(free)
        if free:
            self._root_qpos = int(m.jnt_qposadr[free[0]])
            self._root_dof = int(m.jnt_dofadr[free[0]])
        joints = [j for j in range(m.njnt) if int(m.jnt_type[j]) in _HINGE_SLIDE]
        self.model_joint_names = [m.joint(j).name for j in joints]
        """Every hinge and slide joint in model order: the joints of the env's entity, as its terms read them."""
        self._model_qpos_adr = np.array([m.jnt_qposadr[j] for j in joints], dtype=int)
        self._model_dof_adr = np.array([m.jnt_dofadr[j] for j in joints], dtype=int)
        key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "init")
        if key >= 0:  # the env's default pose and velocity (its init state)
            self.model_default_joint_pos = m.key_qpos[key][self._model_qpos_adr].copy()
            self.model_default_joint_vel = m.key_qvel[key][self._model_dof_adr].copy()
        else:  # a hand-made MJCF: the action offset where there is one, else 0
            offset = dict(zip(self.joint_names, self.default_joint_pos))
            self.model_default_joint_pos = np.array([offset.get(n, 0.0) for n in self.model_joint_names])
            self.model_default_joint_vel = np.zeros(len(joints))
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """The keyframe ``init`` when the MJCF has one (the env's initial state), else ``qpos0`` at rest."""
        m, d = self.model, self.data
        key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "init")
        if key >= 0:
            mujoco.mj_resetDataKeyframe(m, d, key)
        else:
            mujoco.mj_resetData(m, d)
        mujoco.mj_forward(m, d)

    def write_state(self, root_pos, root_quat, root_lin_vel_w, root_ang_vel_w, joint_pos, joint_vel) -> None:
        """Root pose and velocity (world frame) and the positions / velocities of every joint in model order
        (:attr:`model_joint_names`, the order of a motion reference), then kinematics."""
        d = self.data
        if self.is_floating:
            a, v = self._root_qpos, self._root_dof
            d.qpos[a : a + 3], d.qpos[a + 3 : a + 7] = root_pos, root_quat
            d.qvel[v : v + 3] = root_lin_vel_w
            d.qvel[v + 3 : v + 6] = quat_apply_inverse(np.asarray(root_quat), np.asarray(root_ang_vel_w))  # body frame
        d.qpos[self._model_qpos_adr], d.qvel[self._model_dof_adr] = joint_pos, joint_vel
        mujoco.mj_forward(self.model, d)

    def reference_qpos(self, frame) -> np.ndarray:
        """``qpos`` of the robot posed as a reference :class:`~locomimic.deploy.motion.MotionFrame` (its root body's
        pose and the joints), e.g. to draw the reference beside the robot."""
        qpos = self.data.qpos.copy()
        if self.is_floating:
            root = frame.index(self.model.body(self.root_body_id).name)
            a = self._root_qpos
            qpos[a : a + 3], qpos[a + 3 : a + 7] = frame.body_pos_w[root], frame.body_quat_w[root]
        qpos[self._model_qpos_adr] = frame.joint_pos
        return qpos

    def pd_targets(self, action: np.ndarray) -> np.ndarray:
        """``default_joint_pos + action_scale * clip(action)`` [rad or m], ``[J]``."""
        return self.default_joint_pos + self.action_scale * np.clip(action, self.action_min, self.action_max)

    def step(self, action: np.ndarray) -> None:
        """One control step: the targets held for ``decimation`` physics steps, then kinematics."""
        self.data.ctrl[:] = self.pd_targets(action)
        for _ in range(self.decimation):
            mujoco.mj_step(self.model, self.data)
        mujoco.mj_forward(self.model, self.data)

    # ------------------------------------------------------------------ reading the state
    def id_of(self, kind: mujoco.mjtObj, name: str, field: str) -> int:
        i = mujoco.mj_name2id(self.model, kind, name)
        if i < 0:
            raise MetadataError(f"{self.meta.path}: {field} names {name!r}, which the robot MJCF lacks")
        return i

    def model_joint_ids(self, entity_cfg: dict | None = None) -> np.ndarray:
        """Indices into :attr:`model_joint_names` of a term's ``entity_cfg`` (JSON: ``joint_names`` are
        regexes, full match, as ``SceneEntityCfg``'s), all joints without one."""
        exprs = (entity_cfg or {}).get("joint_names")
        names = self.model_joint_names
        if exprs is None:
            return np.arange(len(names))
        ids = [i for i, n in enumerate(names) if any(re.fullmatch(e, n) for e in exprs)]
        if not ids:
            raise MetadataError(f"{self.meta.path}: a term's joint_names {list(exprs)} match none of {names}")
        return np.array(ids)

    @property
    def model_joint_pos(self) -> np.ndarray:  # [all hinge / slide joints]
        return self.data.qpos[self._model_qpos_adr].copy()

    @property
    def model_joint_vel(self) -> np.ndarray:
        return self.data.qvel[self._model_dof_adr].copy()

    def body_pos_w(self, ids) -> np.ndarray:  # [B, 3]
        return self.data.xpos[ids].copy()

    def body_quat_w(self, ids) -> np.ndarray:  # [B, 4]
        return self.data.xquat[ids].copy()

    def body_vel_w(self, ids) -> tuple[np.ndarray, np.ndarray]:
        """Linear velocity of each body frame's origin and angular velocity, world frame: ``[B, 3]`` x2."""
        out = np.zeros((len(ids), 6))
        for k, i in enumerate(ids):
            mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_XBODY, int(i), out[k], 0)
        return out[:, 3:], out[:, :3]

    def site_lin_vel_local(self, site_id: int) -> np.ndarray:
        """What a velocimeter at the site reads: the site point's velocity in the site frame, ``[3]``."""
        out = np.zeros(6)
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, site_id, out, 1)
        return out[3:]

    def ground_z(self, points_w: np.ndarray, geom_groups=(0,)) -> np.ndarray:
        """The z where a downward ray from each point ``[R, 3]`` hits a geom of ``geom_groups`` (NaN where none):
        ``mj_ray`` per ray, the twin of the env's ``TerrainRays``. The robot's own geoms are in other groups."""
        groups = np.array([1 if g in geom_groups else 0 for g in range(6)], dtype=np.uint8)
        down, geom = np.array([0.0, 0.0, -1.0]), np.zeros(1, dtype=np.int32)
        out = np.empty(len(points_w))
        for k, p in enumerate(np.asarray(points_w, dtype=np.float64)):
            dist = mujoco.mj_ray(self.model, self.data, p, down, groups, 1, -1, geom)
            out[k] = p[2] - dist if dist >= 0 else np.nan
        return out

    @property
    def root_pos_w(self) -> np.ndarray:
        return self.data.xpos[self.root_body_id].copy()

    @property
    def root_quat_w(self) -> np.ndarray:
        return self.data.xquat[self.root_body_id].copy()

    def root_vel_b(self) -> tuple[np.ndarray, np.ndarray]:
        """The root frame origin's linear and angular velocity in the root frame, ``[3]`` x2."""
        out = np.zeros(6)
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_XBODY, self.root_body_id, out, 1)
        return out[3:], out[:3]
