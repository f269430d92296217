"""Tracking end to end on the CPU: the train CLI, the ONNX deployment metadata, and locomimic-eval."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch
import yaml
from hydra import compose, initialize_config_dir

from locomimic.cli.train import train
from locomimic.conf import CONF_DIR
from locomimic.export.onnx import read_metadata
from locomimic.robots.unitree_g1 import ACTION_SCALE, DEFAULT_JOINT_POS, JOINT_MOTORS, JOINT_NAMES, pd_gains
from locomimic.tasks.tracking.mdp import TRACKED_BODY_NAMES

POLICY_TERMS = ["command", "motion_anchor_pos_b", "motion_anchor_ori_b", "base_lin_vel", "base_ang_vel",
                "joint_pos", "joint_vel", "actions"]


def floats(text: str) -> list[float]:
    return [float(x) for x in text.split(",")]


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("runs")
    args = [f"runs_root={root}", "device=cpu", "logger=none", "task=Tracking-Flat-G1", "env.num_envs=4",
            "agent.num_steps_per_env=4", "iterations=2", "env.episode_length_s=0.4"]
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
        cfg = compose(config_name="train", overrides=args)
    return train(cfg, args, "ppo")


def test_training_writes_the_tables_config_and_a_policy(run):
    resolved = yaml.safe_load((run / "config.yaml").read_text())
    agent = resolved["agent"]
    assert agent["obs_groups"] == {"actor": ["policy"], "critic": ["critic"]}
    assert agent["actor"]["hidden_dims"] == [512, 256, 128] == agent["critic"]["hidden_dims"]
    assert agent["algorithm"]["entropy_coef"] == 0.005 and agent["algorithm"]["desired_kl"] == 0.01
    assert agent["num_steps_per_env"] == 4  # the command line wins over the task's 24
    assert (run / "model_2.pt").is_file() and (run / "policy.onnx").is_file()


def test_onnx_metadata_lists_the_joints_in_actuator_order_with_their_gains(run):
    meta = read_metadata(run / "policy.onnx")
    assert meta["joint_names"].split(",") == list(JOINT_NAMES)
    kp = [pd_gains(JOINT_MOTORS[j])[0] for j in JOINT_NAMES]
    kd = [pd_gains(JOINT_MOTORS[j])[1] for j in JOINT_NAMES]
    assert floats(meta["joint_stiffness"]) == pytest.approx(kp, rel=1e-6)
    assert floats(meta["joint_damping"]) == pytest.approx(kd, rel=1e-6)
    assert floats(meta["action_scale"]) == pytest.approx([ACTION_SCALE[j] for j in JOINT_NAMES], rel=1e-6)
    assert meta["observation_names"].split(",") == POLICY_TERMS
    assert meta["command_names"] == "motion"


def test_plain_export_carries_the_motion_side(run, tmp_path):
    from locomimic.cli.runners import load_run

    env, runner, _ = load_run(run, device="cpu", num_envs=2)
    path = tmp_path / "deploy.onnx"
    runner.export_onnx(path)  # parity-checked inside
    meta = read_metadata(path)
    assert meta["anchor_body_name"] == "torso_link"
    assert meta["body_names"].split(",") == list(TRACKED_BODY_NAMES)
    # the nominal pose, not world 0's calibration-offset one
    assert floats(meta["default_joint_pos"]) == pytest.approx([DEFAULT_JOINT_POS[j] for j in JOINT_NAMES], abs=1e-7)
    assert meta["joint_names"].split(",") == list(JOINT_NAMES)


def test_export_with_the_motion_baked_in(run, tmp_path):
    import onnxruntime as ort

    from locomimic.cli.runners import load_run
    from locomimic.tasks.tracking.export import export_policy_with_motion

    env, runner, _ = load_run(run, device="cpu", num_envs=2)
    path = export_policy_with_motion(runner, env, tmp_path / "baked.onnx")  # parity-checked on every output
    meta = read_metadata(path)
    assert meta["anchor_body_name"] == "torso_link" and int(meta["motion_num_frames"]) == 501
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    assert [i.name for i in session.get_inputs()] == ["obs", "time_step"]
    obs = env.reset()[0]["policy"].numpy()
    actions, joint_pos, _, body_pos_w, body_quat_w, *_ = session.run(None, {"obs": obs, "time_step": [[100.0], [100.0]]})
    cmd = env.command_manager.get_term("motion")
    frame = cmd.motion.state_at_frame(torch.zeros(1, dtype=torch.long), torch.tensor([100]))
    assert actions.shape == (2, 29) and body_pos_w.shape == (2, 14, 3) and body_quat_w.shape == (2, 14, 4)
    assert joint_pos[0] == pytest.approx(frame.joint_pos[0].numpy())
    assert body_pos_w[1] == pytest.approx(frame.body_pos_w[0, cmd.motion.body_indices(cmd.body_names)].numpy())


def test_evaluation_is_deterministic(run):
    from locomimic.cli.runners import load_run
    from locomimic.cli.eval import eval_env_overrides, evaluate
    from locomimic.registry import get_task

    over = eval_env_overrides(get_task("Tracking-Flat-G1").env_cfg(), pushes=False, sampling="start")
    assert over == {"commands.motion.sampling_mode": "start", "events.push_robot.interval_range_s": [1e9, 1e9]}
    env, runner, _ = load_run(run, device="cpu", num_envs=2, env_overrides=over)
    first = evaluate(env, runner, episodes=2, seed=3)
    again = evaluate(env, runner, episodes=2, seed=3)
    assert first == again
    assert first["episodes"] == 2 and 1 <= first["mean_length"] <= env.max_episode_length == 20


def test_eval_command_writes_json(run, tmp_path):
    out = tmp_path / "eval.json"
    proc = subprocess.run(
        [sys.executable, "-m", "locomimic.cli.eval", f"run_dir={run}", "num_envs=2", "episodes=4", "device=cpu",
         f"output={out}"],
        capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    result = json.loads(out.read_text())
    assert result["task"] == "Tracking-Flat-G1" and result["episodes"] == 4
    for key in ("mean_return", "std_return", "mean_length", "std_length", "reward_terms", "terminations"):
        assert key in result, key
    tracking = result["tracking"]
    for key in ("error_body_pos", "error_body_rot", "error_joint_pos", "error_anchor_pos"):
        assert tracking[key]["mean"] >= 0, key
    assert result["tracking_units"]["error_body_pos"] == "m" and result["tracking_units"]["error_body_rot"] == "rad"
    assert not result["noise"] and not result["pushes"] and result["sampling"] == "sequence"
    assert "clips" not in result  # one clip: no per-clip table
    assert "mean return" in proc.stdout


def test_eval_of_missing_run_fails_cleanly(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "locomimic.cli.eval", f"run_dir={tmp_path}/nothing"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "no config.yaml" in proc.stderr


def test_evaluate_works_without_a_motion_command():
    from types import SimpleNamespace

    import locomimic
    from locomimic.cli.eval import eval_env_overrides, evaluate
    from locomimic.registry import get_task

    assert eval_env_overrides(get_task("Cartpole").env_cfg(), pushes=False, sampling="start") == {}
    from locomimic.utils.config import ConfigError

    with pytest.raises(ConfigError, match="sampling='sometimes': expected sequence, start, uniform, adaptive or null"):
        eval_env_overrides(get_task("Cartpole").env_cfg(), pushes=False, sampling="sometimes")  # eval's and play's check
    env = locomimic.make("Cartpole", num_envs=3)
    runner = SimpleNamespace(act=lambda obs, deterministic=True: torch.zeros(3, 1))
    result = evaluate(env, runner, episodes=5, seed=0)
    assert "tracking" not in result and result["episodes"] == 6  # two full episodes per env
    assert set(result["terminations"]) <= {"time_out", "pole_fell", "cart_out"}
