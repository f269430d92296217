"""The exported metadata holds every key of mjlab's export beside ours, so a deploy stack written for mjlab's
files reads ours unchanged: the plain export and the one with the motion baked in. No training: the
policies are untrained MLPs."""

from __future__ import annotations

import pytest
import torch
from torch import nn

import locomimic
from locomimic.export import export_policy, read_metadata
from locomimic.registry import get_task
from locomimic.tasks.tracking.tracking_env_cfg import TrackingEnvCfg

MJLAB_KEYS = {
    # mjlab, src/mjlab/rl/exporter_utils.py, get_base_metadata(env, run_path): the keys of every task's export
    "run_path", "joint_names", "joint_stiffness", "joint_damping", "default_joint_pos", "command_names",
    "observation_names", "observation_terms_scale", "observation_terms_flatten_history_dim",
    "observation_terms_history_length", "observation_terms_clip", "action_scale",
    # mjlab, src/mjlab/tasks/tracking/rl/exporter.py, attach_onnx_metadata: what the tracking task adds
    "anchor_body_name", "body_names",
}  # fmt: skip
"""mjlab's ONNX metadata keys of a tracking policy (later mjlab versions add transmission and tendon keys for
robots with tendon actuators, which the G1 has none of)."""

PER_TERM_KEYS = ("observation_terms_scale", "observation_terms_clip", "observation_terms_history_length",
                 "observation_terms_flatten_history_dim")
MJLAB_MOTION_OUTPUTS = ["actions", "joint_pos", "joint_vel", "body_pos_w", "body_quat_w", "body_lin_vel_w",
                        "body_ang_vel_w"]  # mjlab's tracking exporter's output_names, after the inputs obs, time_step


def _mlp(obs_dim: int, act_dim: int) -> nn.Module:
    torch.manual_seed(0)
    return nn.Sequential(nn.Linear(obs_dim, 16), nn.ELU(), nn.Linear(16, act_dim))


@pytest.fixture(scope="module")
def tracking():
    cfg = TrackingEnvCfg()
    cfg.scene.num_envs = 2
    return locomimic.make("Tracking-Flat-G1", cfg=cfg)


def test_the_tracking_export_has_mjlab_s_keys_beside_ours(tracking, tmp_path):
    path = tmp_path / "policy.onnx"
    export_policy(_mlp(160, 29), 160, path, env=tracking)
    meta = read_metadata(path)
    assert MJLAB_KEYS <= set(meta), sorted(MJLAB_KEYS - set(meta))
    assert {"observation_dims", "observation_terms", "joint_effort_limit", "robot_mjcf"} <= set(meta)  # ours stay
    names = meta["observation_names"].split(",")
    assert len(names) == 8 and meta["run_path"] == "local"
    for key in PER_TERM_KEYS:  # one entry per observation term, comma-separated as mjlab writes them
        assert len(meta[key].split(",")) == len(names), key
    # the tracking actor's terms: no scale, no clip, no history, as mjlab writes "none" for each
    assert meta["observation_terms_scale"] == ",".join(["1.0"] * 8)
    assert meta["observation_terms_clip"] == ",".join(["-inf;inf"] * 8)
    assert meta["observation_terms_history_length"] == ",".join(["0"] * 8)
    assert meta["observation_terms_flatten_history_dim"] == ",".join(["1"] * 8)
    assert meta["anchor_body_name"] == "torso_link" and len(meta["body_names"].split(",")) == 14


def test_the_baked_in_export_has_mjlab_s_keys_names_and_run_path(tracking, tmp_path):
    import onnxruntime as ort

    from locomimic.tasks.tracking.export import export_policy_with_motion

    module = _mlp(160, 29)

    class Policy:  # what export_policy_with_motion reads of an rsl-rl runner
        obs_dim, obs_groups = 160, ["policy"]

        def as_onnx(self, verbose=False):
            return module

    runner = type("Runner", (), {})()
    runner.alg = type("Alg", (), {"get_policy": staticmethod(lambda: Policy())})()
    runner.env = type("Env", (), {"get_observations": staticmethod(lambda: tracking.reset()[0])})()
    path = export_policy_with_motion(runner, tracking, tmp_path / "baked.onnx", run_path="runs/Tracking-Flat-G1/ppo/x")
    meta = read_metadata(path)
    assert MJLAB_KEYS <= set(meta), sorted(MJLAB_KEYS - set(meta))
    assert meta["run_path"] == "runs/Tracking-Flat-G1/ppo/x" and {"motion_fps", "motion_num_frames"} <= set(meta)
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    assert [i.name for i in session.get_inputs()] == ["obs", "time_step"]
    assert [o.name for o in session.get_outputs()] == MJLAB_MOTION_OUTPUTS


def test_the_per_term_lists_follow_each_term_s_clip_scale_and_history(tmp_path):
    cfg = get_task("Cartpole").env_cfg()
    terms = cfg.observations["policy"].terms
    terms["joint_pos"].clip, terms["joint_pos"].scale = (-2.0, 2.5), 0.5
    terms["joint_vel"].history_length = 3
    env = locomimic.make("Cartpole", num_envs=2, cfg=cfg)
    obs_dim = env.observation_manager.group_dims["policy"]
    assert obs_dim == 2 + 2 * 3
    path = tmp_path / "cartpole.onnx"
    export_policy(_mlp(obs_dim, 1), obs_dim, path, env=env, metadata={"run_path": "wandb/entity/project/run"})
    meta = read_metadata(path)
    assert meta["observation_names"] == "joint_pos,joint_vel" and meta["run_path"] == "wandb/entity/project/run"
    assert meta["observation_terms_scale"] == "0.5,1.0"
    assert meta["observation_terms_clip"] == "-2.0;2.5,-inf;inf"
    assert meta["observation_terms_history_length"] == "0,3"
    assert meta["observation_terms_flatten_history_dim"] == "1,1"
    assert meta["observation_dims"] == "2,6"  # the history is flattened into the term's width


def test_a_failed_export_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    from locomimic.export.onnx import export_onnx

    path = export_onnx(nn.Linear(3, 2), 3, tmp_path / "policy.onnx")
    before = path.read_bytes()

    def broken(model):
        raise RuntimeError("checker says no")

    monkeypatch.setattr("onnx.checker.check_model", broken)
    with pytest.raises(RuntimeError, match="checker says no"):
        export_onnx(nn.Linear(3, 4), 3, path)
    assert path.read_bytes() == before and [p.name for p in tmp_path.iterdir()] == ["policy.onnx"]
