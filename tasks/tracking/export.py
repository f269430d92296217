"""Deployment export of tracking policies with the motion reference baked in.

The plain export (``locomimic-export``, ``runner.export_onnx``) already carries the metadata G1
stacks built on mjlab / BeyondMimic read: ``locomimic.export.env_metadata`` gives joint names,
gains, nominal default pose, action scale, observation names and mjlab's per-term lists
(``observation_terms_scale`` ...) and ``run_path``, and picks up ``anchor_body_name`` /
``body_names`` from :meth:`MotionCommand.export_metadata`. :func:`export_policy_with_motion` adds a
model with input ``time_step`` that also returns one clip's reference at that frame, with mjlab's
input and output names.
"""

from __future__ import annotations

from pathlib import Path

import torch

from locomimic.deploy.motion import MOTION_OUTPUTS
from locomimic.tasks.tracking.mdp.commands import MotionCommand


def motion_command_of(env) -> MotionCommand | None:
    """The env's first motion command term, or None when it has none."""
    for name in env.command_manager.term_names:
        term = env.command_manager.get_term(name)
        if isinstance(term, MotionCommand):
            return term
    return None


# ---------------------------------------------------------------------- the motion baked in


class PolicyWithMotion(torch.nn.Module):
    """``(obs [B, D], time_step [B, 1]) -> actions, then the reference at frame time_step`` of one clip.

    ``time_step`` is the clip's frame index (clamped to the clip); the reference bodies are the
    command's tracked bodies in its order, world frame, quaternions wxyz — BeyondMimic's deployment
    interface, so the robot needs no motion file of its own.
    """

    def __init__(self, policy: torch.nn.Module, cmd: MotionCommand, clip: int = 0):
        super().__init__()
        self.policy = policy
        lib = cmd.motion
        start, count = int(lib.frame_offsets[clip]), int(lib.num_frames[clip])
        frames = slice(start, start + count)
        bodies = torch.tensor(lib.body_indices(cmd.body_names))
        self.register_buffer("joint_pos", lib.joint_pos[frames].detach().cpu().clone())
        self.register_buffer("joint_vel", lib.joint_vel[frames].detach().cpu().clone())
        for name in MOTION_OUTPUTS[2:]:
            self.register_buffer(name, getattr(lib, name)[frames][:, bodies].detach().cpu().clone())
        self.num_frames = count

    def forward(self, obs: torch.Tensor, time_step: torch.Tensor):
        idx = time_step.reshape(-1).long().clamp(0, self.num_frames - 1)
        return (self.policy(obs), *(getattr(self, name)[idx] for name in MOTION_OUTPUTS))


def export_policy_with_motion(runner, env, path: str | Path, clip: int = 0, atol: float = 1e-5,
                              run_path: str = "local") -> Path:
    """Export a PPO runner's policy with clip ``clip`` baked in; onnxruntime is checked on every output.

    ``run_path`` is written as mjlab's metadata key of that name (where the policy came from)."""
    import numpy as np
    import onnxruntime as ort

    from locomimic.export import env_metadata
    from locomimic.export.onnx import export_onnx

    cmd = motion_command_of(env)
    if cmd is None:
        raise ValueError(f"export_policy_with_motion: {type(env.cfg).__name__} has no motion command")
    policy = runner.alg.get_policy()
    module = PolicyWithMotion(policy.as_onnx(verbose=False), cmd, clip).eval()
    names = ["actions", *MOTION_OUTPUTS]
    meta = {**env_metadata(env, run_path=run_path), "motion_fps": float(cmd.motion.fps[clip]),
            "motion_num_frames": module.num_frames}
    path = export_onnx(module, policy.obs_dim, path, meta, extra_inputs={"time_step": (1,)}, output_names=names)

    obs = torch.cat([runner.env.get_observations()[g] for g in policy.obs_groups], dim=-1)[:8].cpu().float()
    steps = torch.linspace(0, module.num_frames + 5, obs.shape[0]).round().unsqueeze(-1)
    with torch.no_grad():
        expected = [t.numpy() for t in module(obs, steps)]
    got = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"]).run(
        names, {"obs": obs.numpy(), "time_step": steps.numpy()}
    )
    for name, a, b in zip(names, got, expected):
        err = float(np.abs(a - b).max())
        if err > atol:
            raise AssertionError(f"ONNX export {path}: output {name!r} differs from torch by {err:.3g} (> {atol})")
    return path
