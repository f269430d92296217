"""Action terms turn policy outputs into actuator controls; the manager concatenates them.

The shipped term, :class:`JointPositionAction`, writes PD position targets
``target = default + scale * action - encoder_bias`` into ``ctrl`` once per env step; MuJoCo's
position actuators hold it for every physics substep, so the whole decimation loop is one captured graph.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch

from locomimic.managers.manager_base import active
from locomimic.managers.manager_term_config import ActionTermCfg
from locomimic.scene.entity import resolve_expr, resolve_values
from locomimic.utils.validation import ordered_pair


class JointPositionAction:
    """Position targets ``default_joint_pos + scale * action`` as the robot's controller sets them, in
    its encoders' frame, so the true target is that minus ``EntityData.encoder_bias`` (mjlab's encoder
    bias model). The offset is the true (nominal) default pose, the one exported for deployment."""

    def __init__(self, cfg: JointPositionActionCfg, env):
        self.cfg = cfg
        entity = env.scene[cfg.entity_name]
        owner = f"actions: entity {cfg.entity_name!r}"
        names = entity.actuator_names
        idx = resolve_expr(cfg.joint_names, names, "actuated joint", owner)
        self.joint_names = [names[i] for i in idx]
        dev = env.device
        self.ctrl_ids = torch.tensor([entity.actuator_ids[i] for i in idx], device=dev)
        joint_ids = [entity.actuator_joint_ids[i] for i in idx]
        self.joint_ids = torch.tensor(joint_ids, device=dev)
        self.scale = torch.tensor(resolve_values(cfg.scale, self.joint_names, "scale", owner), device=dev)
        data = entity.data
        self.offset = data.default_joint_pos[:, self.joint_ids] if cfg.use_default_offset else torch.zeros(env.num_envs, len(idx), device=dev)
        self._data = data
        self._ctrl = env.sim.data.ctrl
        self.raw_actions = torch.zeros(env.num_envs, len(idx), device=dev)
        self.processed_actions = torch.zeros_like(self.raw_actions)

    @property
    def action_dim(self) -> int:
        return self.raw_actions.shape[1]

    def process(self, actions: torch.Tensor) -> None:
        self.raw_actions.copy_(actions)
        a = actions if self.cfg.clip is None else actions.clamp(*self.cfg.clip)
        # the bias is read each step (not folded into the offset) so an event may change it at any time
        self.processed_actions.copy_(self.offset + self.scale * a - self._data.encoder_bias[:, self.joint_ids])

    def apply(self) -> None:
        self._ctrl[:, self.ctrl_ids] = self.processed_actions

    def reset(self, env_mask: torch.Tensor) -> None:
        self.raw_actions.masked_fill_(env_mask.unsqueeze(-1), 0.0)


@dataclass(kw_only=True)
class JointPositionActionCfg(ActionTermCfg):
    class_type: type = JointPositionAction
    """The action term class."""
    joint_names: tuple[str, ...] = (".*",)
    """Regexes (full match) of the actuated joints this term drives (taken in the entity's actuator order)."""
    scale: float | dict[str, float] = 1.0
    """Target = offset + scale x action [rad or m per unit action], a scalar or ``{joint regex: value}``."""
    use_default_offset: bool = True
    """Offset the targets by the entity's default joint positions (else by 0)."""
    clip: tuple[float, float] | None = field(default=None, metadata=ordered_pair())
    """Clip the raw action before scaling."""


class ActionManager:
    def __init__(self, cfg: dict[str, ActionTermCfg | None], env):
        self.env = env
        self._terms = {name: c.class_type(c, env) for name, c in active(cfg).items()}
        if not self._terms:
            raise ValueError("actions: the env needs at least one action term")
        dims = [t.action_dim for t in self._terms.values()]
        self.action_dim = sum(dims)
        self._slices = []
        start = 0
        for d in dims:
            self._slices.append(slice(start, start + d))
            start += d
        n = env.num_envs
        self.action = torch.zeros(n, self.action_dim, device=env.device)
        self.prev_action = torch.zeros_like(self.action)

    @property
    def term_names(self) -> list[str]:
        return list(self._terms)

    def get_term(self, name: str):
        return self._terms[name]

    def process(self, action: torch.Tensor) -> None:
        if action.shape != self.action.shape:
            raise ValueError(f"action has shape {tuple(action.shape)}; expected {tuple(self.action.shape)}")
        self.prev_action.copy_(self.action)
        self.action.copy_(action)
        for term, sl in zip(self._terms.values(), self._slices):
            term.process(action[:, sl])

    def apply(self) -> None:
        for term in self._terms.values():
            term.apply()

    def reset(self, env_mask: torch.Tensor) -> None:
        m = env_mask.unsqueeze(-1)
        self.action.masked_fill_(m, 0.0)
        self.prev_action.masked_fill_(m, 0.0)
        for term in self._terms.values():
            term.reset(env_mask)
