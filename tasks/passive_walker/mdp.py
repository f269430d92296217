"""Terms of the passive-walker task: observation, forward-progress reward, reset, and the FSM expert.

The expert runs inside the env as the ``expert`` observation group (:class:`ExpertTargets`), so
every consumer (demo collection, the imitation loss of BC-initialised PPO, which finds it in
rsl-rl's rollout storage next to the policy observation) sees the targets the expert answers
for exactly the state the policy observes, and the FSM resets with the worlds that reset.
"""

from __future__ import annotations

import torch

from locomimic.robots.passive_walker import FOOT_RADIUS, FOOT_SITE_NAMES, HIP, SLIDE_X, TORSO_PITCH, walker_observation
from locomimic.scene import SceneEntityCfg
from locomimic.tasks.passive_walker.expert import WalkerExpert, WalkerExpertCfg, walker_expert_state

_ROBOT = SceneEntityCfg("robot")


def walker_obs(env, absolute_x: bool = False, entity_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
    """The 11-D observation of :func:`~locomimic.robots.passive_walker.walker_observation`, ``[N, 11]``.

    ``slide_x`` (distance travelled) grows without bound along an episode: unless ``absolute_x``,
    slot 0 holds 0, so the policy cannot depend on how far it has walked and the running
    normaliser is not dragged by an ever-growing input. The layout stays 11-D.
    """
    data = env.scene[entity_cfg.name].data
    obs = walker_observation(data.joint_pos, data.joint_vel)
    if not absolute_x:
        obs[:, 0] = 0.0
    return obs


def foot_height(env, entity_cfg: SceneEntityCfg = _ROBOT, site_ids: list[int] | None = None) -> torch.Tensor:
    """Lowest point of each foot sphere above the floor, (left, right), ``[N, 2]`` [m]."""
    entity = env.scene[entity_cfg.name]
    ids = site_ids if site_ids is not None else entity.find_sites(FOOT_SITE_NAMES)[0]
    return entity.data.site_pos_w[:, ids, 2] - FOOT_RADIUS


class ForwardProgress:
    """Mean forward velocity over the last env step, ``(x_t+1 - x_t) / step_dt`` [m/s].

    The reward manager multiplies by ``weight * step_dt``, so with weight 1 the reward is exactly
    the progress ``x_t+1 - x_t`` [m] of the step. Resets never randomise ``slide_x``, so a reset
    world's previous x is its default x.
    """

    def __init__(self, cfg, env):
        data = env.scene["robot"].data
        self._default_x = data.default_joint_pos[:, SLIDE_X]
        self.prev_x = data.joint_pos[:, SLIDE_X].clone()
        self._step_dt = env.step_dt

    def __call__(self, env) -> torch.Tensor:
        x = env.scene["robot"].data.joint_pos[:, SLIDE_X]
        progress = (x - self.prev_x) / self._step_dt
        self.prev_x.copy_(x)
        return progress

    def reset(self, env_mask: torch.Tensor) -> None:
        self.prev_x.copy_(torch.where(env_mask, self._default_x, self.prev_x))


def reset_walker(
    env,
    env_mask: torch.Tensor,
    speed_range: tuple[float, float] = (0.0, 0.0),
    hip_range: tuple[float, float] = (0.0, 0.0),
    pitch_rate_range: tuple[float, float] = (0.0, 0.0),
    entity_cfg: SceneEntityCfg = _ROBOT,
) -> None:
    """Initial state with the launch speed (``default_joint_vel``), plus uniform offsets of the
    forward speed [m/s], hip angle [rad] and torso pitch rate [rad/s] (the perturbations of
    :func:`~locomimic.tasks.passive_walker.expert.rollout_expert`)."""
    data = env.scene[entity_cfg.name].data
    n, dev = env.num_envs, env.device
    q = data.default_joint_pos.clone()
    v = data.default_joint_vel.clone()
    u = torch.rand(n, 3, device=dev)
    lo = torch.tensor((speed_range[0], hip_range[0], pitch_rate_range[0]), device=dev)
    hi = torch.tensor((speed_range[1], hip_range[1], pitch_rate_range[1]), device=dev)
    offset = lo + u * (hi - lo)
    v[:, SLIDE_X] += offset[:, 0]
    q[:, HIP] += offset[:, 1]
    v[:, TORSO_PITCH] += offset[:, 2]
    data.write_joint_state(q, v, env_mask)


class ExpertTargets:
    """Observation term: the FSM expert's joint targets ``[N, 3]`` (hip, left_knee, right_knee).

    The FSM runs at the env's control rate (``expert_cfg.control_decimation`` is only used by the
    plain-MuJoCo rollout). It advances once per env step (its first evaluation in the step). A second evaluation in
    the same step (the observation after auto-reset when ``record_final_obs`` already evaluated the
    pre-reset state, or ``env.reset()``) advances only the worlds reset since, so the expert state
    never depends on how often observations are computed.
    """

    def __init__(self, cfg, env):
        self.expert = WalkerExpert(env.num_envs, env.device, cfg.params.get("expert_cfg") or WalkerExpertCfg())
        self._targets = torch.zeros(env.num_envs, 3, device=env.device)
        self._pending = torch.zeros(env.num_envs, dtype=torch.bool, device=env.device)
        self._step = -1
        self._site_ids = env.scene["robot"].find_sites(FOOT_SITE_NAMES)[0]

    def __call__(self, env, expert_cfg: WalkerExpertCfg | None = None) -> torch.Tensor:
        state = walker_expert_state(env.scene["robot"].data.joint_pos, foot_height(env, site_ids=self._site_ids))
        if self._step != env.common_step_counter:
            self._step = env.common_step_counter
            self._targets.copy_(self.expert(state))
        else:
            ex, redo = self.expert, self._pending
            swing, knee = ex.swing_leg.clone(), ex.knee_target.clone()
            targets = ex(state)
            ex.swing_leg.copy_(torch.where(redo, ex.swing_leg, swing))
            ex.knee_target.copy_(torch.where(redo.unsqueeze(-1), ex.knee_target, knee))
            self._targets.copy_(torch.where(redo.unsqueeze(-1), targets, self._targets))
        self._pending.zero_()
        return self._targets.clone()

    def reset(self, env_mask: torch.Tensor) -> None:
        self.expert.reset(env_mask)
        self._pending |= env_mask


def expert_action(env) -> torch.Tensor:
    """The expert's targets ``[N, 3]`` for the env's current state (its ``expert`` observation group)."""
    if env.obs is None:
        env.reset()
    return env.obs["expert"]
