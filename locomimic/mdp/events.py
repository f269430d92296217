"""Event terms: ``f(env, env_mask, **params)``; they touch only the worlds in ``env_mask``."""

from __future__ import annotations

from typing import Literal

import torch

from locomimic.scene import SceneEntityCfg
from locomimic.scene.entity import resolve_expr
from locomimic.utils import math as lm

_ROBOT = SceneEntityCfg("robot")

__all__ = [
    "push_by_setting_velocity", "randomize_field", "reset_joints_by_offset", "reset_root_state_uniform",
    "uniform", "uniform_vec",
]


def uniform(lo: float, hi: float, shape, device) -> torch.Tensor:
    return torch.rand(shape, device=device) * (hi - lo) + lo


def uniform_vec(ranges: dict[str, tuple[float, float]], keys: tuple[str, ...], n: int, device) -> torch.Tensor:
    """``[n, len(keys)]`` samples, one uniform range per key (missing keys: 0)."""
    lo = torch.tensor([ranges.get(k, (0.0, 0.0))[0] for k in keys], device=device)
    hi = torch.tensor([ranges.get(k, (0.0, 0.0))[1] for k in keys], device=device)
    return torch.rand(n, len(keys), device=device) * (hi - lo) + lo


def reset_joints_by_offset(
    env,
    env_mask: torch.Tensor,
    position_range: tuple[float, float] = (0.0, 0.0),
    velocity_range: tuple[float, float] = (0.0, 0.0),
    entity_cfg: SceneEntityCfg = _ROBOT,
) -> None:
    """Default joint state plus uniform offsets, clamped to the soft joint limits."""
    data = env.scene[entity_cfg.name].data
    q = data.default_joint_pos + uniform(*position_range, data.default_joint_pos.shape, env.device)
    lim = data.soft_joint_pos_limits
    q = torch.maximum(torch.minimum(q, lim[..., 1]), lim[..., 0])
    v = data.default_joint_vel + uniform(*velocity_range, data.default_joint_vel.shape, env.device)
    data.write_joint_state(q, v, env_mask)


def reset_root_state_uniform(
    env,
    env_mask: torch.Tensor,
    pose_range: dict[str, tuple[float, float]] | None = None,
    velocity_range: dict[str, tuple[float, float]] | None = None,
    entity_cfg: SceneEntityCfg = _ROBOT,
    origins: torch.Tensor | None = None,
) -> None:
    """Default root pose offset by uniform ``x, y, z, roll, pitch, yaw`` and a uniform velocity; ``origins``
    ``[N, 3]`` (e.g. each world's tile on a terrain) shift the positions."""
    data = env.scene[entity_cfg.name].data
    n, dev = env.num_envs, env.device
    pose = uniform_vec(pose_range or {}, ("x", "y", "z", "roll", "pitch", "yaw"), n, dev)
    vel = uniform_vec(velocity_range or {}, ("x", "y", "z", "roll", "pitch", "yaw"), n, dev)
    quat = lm.quat_mul(lm.quat_from_rotvec(_euler_rotvec(pose[:, 3:])), data.default_root_quat)
    pos = data.default_root_pos + pose[:, :3] + (0.0 if origins is None else origins)
    data.write_root_state(pos, quat, vel[:, :3], vel[:, 3:], env_mask)


def _euler_rotvec(rpy: torch.Tensor) -> torch.Tensor:
    """Rotation vector of intrinsic yaw-pitch-roll (z-y-x) angles, ``[N, 3]``."""
    ex = torch.tensor([1.0, 0, 0], device=rpy.device)
    ey = torch.tensor([0, 1.0, 0], device=rpy.device)
    ez = torch.tensor([0, 0, 1.0], device=rpy.device)
    q = lm.quat_mul(
        lm.quat_from_angle_axis(rpy[:, 2], ez.expand_as(rpy)),
        lm.quat_mul(lm.quat_from_angle_axis(rpy[:, 1], ey.expand_as(rpy)), lm.quat_from_angle_axis(rpy[:, 0], ex.expand_as(rpy))),
    )
    return lm.axis_angle_from_quat(q)


def push_by_setting_velocity(
    env,
    env_mask: torch.Tensor,
    velocity_range: dict[str, tuple[float, float]],
    entity_cfg: SceneEntityCfg = _ROBOT,
) -> None:
    """Add a random root velocity kick (world frame; ``roll, pitch, yaw`` are angular rates)."""
    data = env.scene[entity_cfg.name].data
    kick = uniform_vec(velocity_range, ("x", "y", "z", "roll", "pitch", "yaw"), env.num_envs, env.device)
    data.write_root_state(
        data.root_pos_w, data.root_quat_w, data.root_lin_vel_w + kick[:, :3], data.root_ang_vel_w + kick[:, 3:], env_mask
    )


class randomize_field:
    """Per-world randomization of a model field (friction, mass, CoM offset, gains ...).

    ``field`` is an ``mjw.Model`` array field; ``names`` selects rows by geom / body / actuator /
    dof name regex (of the entity), ``operation`` is ``"scale"`` (multiply the default), ``"add"``
    (add to the default) or ``"abs"`` (set); ``ranges`` is one ``(lo, hi)`` or one per column.
    ``shared`` draws one sample per world (and column) for all the selected rows, e.g. one friction
    for every sole geom. Values are drawn from the default (startup) value, so repeated resets do not drift.
    """

    _KIND = {"geom": "geom", "body": "body", "actuator": "actuator", "dof": "dof", "jnt": "jnt"}

    def __init__(self, cfg, env):
        p = cfg.params
        self.field = p["field"]
        self.model_fields = (self.field,)
        kind = self.field.split("_")[0]
        if kind not in self._KIND:
            raise ValueError(f"events: randomize_field cannot index field {self.field!r} (prefix {kind!r})")
        entity = env.scene[p.get("entity_cfg", _ROBOT).name]
        model = env.scene.mj_model
        ids, names = self._rows(kind, entity, model)
        sel = resolve_expr(p.get("names", (".*",)), names, kind, f"events randomize_field({self.field})")
        self.rows = torch.tensor([ids[i] for i in sel], device=env.device)
        self._default = None

    @staticmethod
    def _rows(kind, entity, model):
        prefix = f"{entity.name}/"
        if kind == "body":
            return entity.body_ids, entity.body_names
        if kind == "geom":
            ids = [g for g in range(model.ngeom) if model.geom_bodyid[g] in set(entity.body_ids)]
            return ids, [model.geom(g).name.removeprefix(prefix) or f"geom{g}" for g in ids]
        if kind == "actuator":
            return entity.actuator_ids, entity.actuator_names
        if kind == "dof":
            return entity.joint_dof_adr, entity.joint_names
        return entity.joint_model_ids, entity.joint_names

    def __call__(
        self,
        env,
        env_mask: torch.Tensor,
        field: str,
        ranges,
        operation: Literal["scale", "add", "abs"] = "scale",
        names=(".*",),
        columns: tuple[int, ...] | None = None,
        shared: bool = False,
        entity_cfg: SceneEntityCfg = _ROBOT,
    ) -> None:
        values = env.sim.model_field(field)  # [num_envs, rows, (cols)]
        if self._default is None:
            self._default = values[:, self.rows].clone()
        base = self._default
        cols = base[..., list(columns)] if columns is not None and base.dim() == 3 else base
        rng = torch.as_tensor(ranges, dtype=torch.float32, device=env.device)
        lo, hi = (rng[..., 0], rng[..., 1]) if rng.dim() > 1 else (rng[0], rng[1])
        sample = torch.rand_like(cols[:, :1] if shared else cols) * (hi - lo) + lo  # [num_envs, 1 or rows, (cols)]
        new = {"scale": cols * sample, "add": cols + sample, "abs": sample.expand_as(cols)}[operation]
        if columns is not None and base.dim() == 3:
            full = values[:, self.rows].clone()
            full[..., list(columns)] = new
            new = full
        m = env_mask.view(-1, *([1] * (new.dim() - 1)))
        values[:, self.rows] = torch.where(m, new, values[:, self.rows])
