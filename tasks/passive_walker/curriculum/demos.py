"""Expert demonstrations in the batched env: state-action pairs for behaviour cloning, a gait log, and
whole transitions for the off-policy runners.

:func:`collect` drives every world with the FSM expert (the env's ``expert`` observation group) and
records, per env step, the policy observation and the target the expert answered for it: the
action that was applied, never a placeholder (the original code once stored zeros).

:func:`fsm_expert` is the same expert as a ``policy(obs) -> action`` callable, the form the core's
demonstrations take (:func:`locomimic.rl.demos.collect`); :func:`collect_transitions` records it as
:class:`~locomimic.rl.demos.Demonstrations` (reward, next observation, episode ends: what SAC, MeanSAC and
TD-MPC2 replay), the file ``agent.demos.source`` reads.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict

from locomimic.rl.demos import Demonstrations
from locomimic.rl.demos import collect as collect_policy
from locomimic.robots.passive_walker import ACTION_JOINT_NAMES, HIP, LEFT_KNEE, OBS_NAMES, RIGHT_KNEE, TORSO_PITCH, leg_pitch
from locomimic.tasks.passive_walker.expert import FOOT_CONTACT_HEIGHT
from locomimic.tasks.passive_walker.mdp import expert_action, foot_height
from locomimic.utils.progress import track

TASK = "PassiveWalker"
"""The registered name the demonstration files record."""


def fsm_expert(obs: TensorDict) -> torch.Tensor:
    """The FSM expert as a policy: its targets for the observed state (the env's ``expert`` group) [N, 3]."""
    return obs["expert"]


def collect_transitions(env, num_transitions: int, action_noise: tuple[float, ...] = (0.0, 0.0, 0.0),
                        seed: int = 0) -> Demonstrations:  # fmt: skip
    """The expert's transitions in every world of ``env``, ``ceil(num_transitions / num_envs)`` steps from a
    reset; ``action_noise`` (std per joint) perturbs the executed targets, which are what is recorded (a
    transition must be what the env did; see :func:`collect` for the BC labels, which stay clean)."""
    generator = torch.Generator(device=env.device).manual_seed(seed)
    return collect_policy(env, fsm_expert, num_transitions, task=TASK, source="fsm expert",
                          action_noise=tuple(action_noise), generator=generator)  # fmt: skip


@dataclass
class Demos:
    """Expert pairs, ``M = steps x num_envs`` rows in (step, world) order."""

    obs: np.ndarray  # [M, 11] policy observation
    actions: np.ndarray  # [M, 3] expert targets (hip, left_knee, right_knee)
    world: np.ndarray  # [M] world index, for splits that keep whole trajectories apart
    step: np.ndarray  # [M] env step within the collection
    done: np.ndarray  # [M] bool: the episode ended after this step (a fall or the time limit)
    step_dt: float
    collect_s: float = 0.0

    def __len__(self) -> int:
        return len(self.obs)

    def split(self, heldout_fraction: float = 0.2, seed: int = 0) -> tuple[Demos, Demos]:
        """(train, held-out) by whole worlds: held-out trajectories are never seen in training."""
        worlds = np.unique(self.world)
        rng = np.random.default_rng(seed)
        n_held = max(1, int(round(heldout_fraction * len(worlds))))
        held = rng.permutation(worlds)[:n_held]
        mask = np.isin(self.world, held)
        return self._subset(~mask), self._subset(mask)

    def _subset(self, m: np.ndarray) -> Demos:
        return Demos(self.obs[m], self.actions[m], self.world[m], self.step[m], self.done[m], self.step_dt, self.collect_s)

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(
            path, obs=self.obs, actions=self.actions, world=self.world, step=self.step, done=self.done,
            step_dt=self.step_dt, collect_s=self.collect_s, obs_names=np.array(OBS_NAMES),
            action_names=np.array(ACTION_JOINT_NAMES),
        )  # fmt: skip
        return path

    @staticmethod
    def load(path: str | Path) -> Demos:
        with np.load(path) as f:
            return Demos(f["obs"], f["actions"], f["world"], f["step"], f["done"], float(f["step_dt"]), float(f["collect_s"]))


def collect(
    env, steps: int, action_noise: tuple[float, ...] = (0.0, 0.0, 0.0), log_world: int = 0, seed: int | None = 0
) -> tuple[Demos, dict[str, np.ndarray]]:
    """Run the expert in every world of ``env`` for ``steps`` env steps from a reset.

    ``action_noise`` (std per joint) perturbs the *executed* targets while the recorded label stays
    the expert's (noise injection in the spirit of DART): the demos then cover the states a slightly
    wrong policy reaches and the expert's correction there, not only the expert's own narrow tube.

    Returns the demonstrations and a gait log of world ``log_world`` in the format of
    :func:`~locomimic.tasks.passive_walker.expert.rollout_expert` (for :func:`plot_gait`).
    """
    t0 = time.perf_counter()
    env.reset(seed=seed)
    n, dev = env.num_envs, env.device
    obs = torch.zeros(steps, n, env.observation_dims["policy"], device=dev)
    actions = torch.zeros(steps, n, env.num_actions, device=dev)
    done = torch.zeros(steps, n, dtype=torch.bool, device=dev)
    fell = torch.zeros(steps, n, dtype=torch.bool, device=dev)
    noise_std = torch.tensor(action_noise, device=dev)
    robot = env.scene["robot"]
    torso = robot.root_body_id
    w = log_world
    keys = ("x", "z", "x_vel", "com", "joint_pos", "foot_height")
    log = {k: torch.zeros(steps, *s, device=dev) for k, s in zip(keys, ((), (), (), (2,), (7,), (2,)))}
    for k in track(range(steps), "expert demos", unit="step"):
        action = expert_action(env).clone()
        obs[k] = env.obs["policy"]
        actions[k] = action
        executed = action + noise_std * torch.randn_like(action)
        data, d = robot.data, env.sim.data
        log["x"][k] = data.root_pos_w[w, 0]
        log["z"][k] = data.root_pos_w[w, 2]
        log["x_vel"][k] = data.joint_vel[w, 0]
        log["com"][k] = d.subtree_com[w, torso][[0, 2]]
        log["joint_pos"][k] = data.joint_pos[w]
        log["foot_height"][k] = foot_height(env)[w]
        _, _, terminated, truncated, _ = env.step(executed)
        done[k] = terminated | truncated
        fell[k] = terminated
    collect_s = time.perf_counter() - t0

    world = torch.arange(n).repeat(steps, 1)
    step = torch.arange(steps).unsqueeze(1).expand(steps, n)
    demos = Demos(
        obs=obs.reshape(-1, obs.shape[-1]).cpu().numpy(),
        actions=actions.reshape(-1, actions.shape[-1]).cpu().numpy(),
        world=world.reshape(-1).numpy(),
        step=step.reshape(-1).numpy(),
        done=done.reshape(-1).cpu().numpy(),
        step_dt=env.step_dt,
        collect_s=collect_s,
    )
    return demos, _gait_log(log, obs[:, w], actions[:, w], done[:, w], fell[:, w], env.step_dt)


def _gait_log(log: dict, obs, actions, done, fell, dt: float) -> dict[str, np.ndarray]:
    """One world's log, cut at its first episode end, with the fields :func:`plot_gait` reads."""
    end = int(done.nonzero()[0, 0]) + 1 if bool(done.any()) else len(done)
    cut = {k: v[:end].cpu() for k, v in log.items()}
    q = cut.pop("joint_pos")
    actions, obs = actions[:end].cpu(), obs[:end].cpu()
    swing_leg = (actions[:, 0] > 0).long()  # hip target +amplitude while the right leg (1) swings
    out = {k: v.numpy() for k, v in cut.items()}
    out.update(
        t=np.arange(end) * dt,
        pitch=q[:, TORSO_PITCH].numpy(),
        hip=q[:, HIP].numpy(),
        knees=q[:, [LEFT_KNEE, RIGHT_KNEE]].numpy(),
        leg_pitch=leg_pitch(q).numpy(),
        foot_contact=(cut["foot_height"] < FOOT_CONTACT_HEIGHT).numpy(),
        swing_leg=swing_leg.numpy(),
        obs=obs.numpy(),
        actions=actions.numpy(),
        fell=np.asarray(bool(fell[:end].any())),
        steps=np.asarray(int(np.count_nonzero(np.diff(swing_leg.numpy())))),
    )
    return out
