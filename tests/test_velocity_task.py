"""The G1 velocity tasks: registered, tracking kernels 1 at perfect tracking, the feet terms, the rough env's
observations and curriculum, and a 2-iteration PPO run of each task through the train command (which exports the
policy with onnxruntime parity), followed by ``locomimic-eval`` and ``locomimic-deploy sim2sim --command``."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from types import SimpleNamespace

import pytest
import torch
import yaml
from hydra import compose, initialize_config_dir

import locomimic
from locomimic import mdp
from locomimic.cli.deploy import main as deploy_main
from locomimic.cli.train import train
from locomimic.conf import CONF_DIR
from locomimic.export import read_metadata

TASKS = ["Velocity-Flat-G1", "Velocity-Flat-G1-Play", "Velocity-Rough-G1", "Velocity-Rough-G1-Play"]
SMALL_TERRAIN = ["+env.scene.terrain.generator.num_rows=2", "+env.scene.terrain.generator.num_cols=3",
                 "+env.scene.terrain.generator.border_width=2.0", "+env.scene.terrain.generator.max_init_level=1"]


def test_tasks_are_registered():
    assert set(TASKS) <= set(locomimic.list_tasks())


def _fake_env(cmd, lin_vel_w, ang_vel_w, yaw):
    q = torch.tensor([[math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]])
    data = SimpleNamespace(root_quat_w=q, root_lin_vel_w=torch.tensor([lin_vel_w]), root_ang_vel_w=torch.tensor([ang_vel_w]))
    return SimpleNamespace(
        scene={"robot": SimpleNamespace(data=data)},
        command_manager=SimpleNamespace(get_command=lambda name: torch.tensor([cmd])),
    )


def test_tracking_kernels_are_one_when_tracking_is_perfect_and_decay_with_error():
    # facing +y, walking +y at 1 m/s is the command's forward 1 m/s
    perfect = _fake_env([1.0, 0.0, 0.5], [0.0, 1.0, 0.0], [0.0, 0.0, 0.5], yaw=math.pi / 2)
    assert mdp.track_lin_vel_xy_exp(perfect, std=0.5).item() == pytest.approx(1.0)
    assert mdp.track_ang_vel_z_exp(perfect, std=0.5).item() == pytest.approx(1.0)
    off = _fake_env([1.0, 0.0, 0.5], [0.5, 1.0, 0.0], [0.0, 0.0, 0.0], yaw=math.pi / 2)
    assert mdp.track_lin_vel_xy_exp(off, std=0.5).item() == pytest.approx(math.exp(-0.25 / 0.25))
    assert mdp.track_ang_vel_z_exp(off, std=0.5).item() == pytest.approx(math.exp(-0.25 / 0.25))


def _train(tmp_path, task, extra=()):
    args = [f"runs_root={tmp_path}", "device=cpu", "logger=none", f"task={task}", "env.num_envs=4",
            "agent.num_steps_per_env=4", "iterations=2", "env.episode_length_s=0.2", *extra]
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
        cfg = compose(config_name="train", overrides=args)
    return train(cfg, args, "ppo")


def _eval_and_deploy(run, tmp_path, command: str) -> dict:
    """``locomimic-eval`` on the run, then ``locomimic-deploy sim2sim`` on its ``policy.onnx`` (exported by the
    train command, onnxruntime checked against torch); returns the eval result."""
    out = tmp_path / "eval.json"
    proc = subprocess.run(
        [sys.executable, "-m", "locomimic.cli.eval", f"run_dir={run}", "num_envs=2", "episodes=2", "device=cpu",
         f"output={out}"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    result = json.loads(out.read_text())
    assert result["episodes"] == 2 and 1 <= result["mean_length"] <= result["max_episode_length"] == 10
    assert set(result["tracking"]) == {"error_vel_xy", "error_vel_yaw"}
    assert result["tracking_units"] == {"error_vel_xy": "m/s", "error_vel_yaw": "rad/s"}
    report = tmp_path / "sim2sim.json"
    assert deploy_main(["sim2sim", str(run / "policy.onnx"), "--command", command, "--seconds", "0.2",
                        "--output", str(report)]) == 0  # fmt: skip
    sim = json.loads(report.read_text())
    assert sim["episode_steps"] >= 1 and set(sim["tracking"]) == {"error_vel_xy", "error_vel_yaw"}
    assert sim["unchecked_terminations"] == []
    return result


def test_two_ppo_iterations_of_the_flat_task_then_eval_and_sim2sim(tmp_path):
    run = _train(tmp_path, "Velocity-Flat-G1")
    agent = yaml.safe_load((run / "config.yaml").read_text())["agent"]
    assert agent["actor"]["hidden_dims"] == [256, 128, 128] and agent["algorithm"]["entropy_coef"] == 0.01
    assert (run / "model_2.pt").is_file()
    _eval_and_deploy(run, tmp_path, "vx=0.5,vy=0,wz=0.3")


def test_two_ppo_iterations_of_the_rough_task_then_eval_and_sim2sim(tmp_path):
    run = _train(tmp_path, "Velocity-Rough-G1", SMALL_TERRAIN)
    agent = yaml.safe_load((run / "config.yaml").read_text())["agent"]
    assert agent["actor"]["hidden_dims"] == [512, 256, 128]
    assert (run / "model_2.pt").is_file()
    assert read_metadata(run / "policy.onnx")["terrain"] == "generated"  # sim2sim stands it on flat ground
    _eval_and_deploy(run, tmp_path, "vx=0.3")  # the height scan's twin reads the plane


def test_rough_env_scans_the_terrain_and_logs_the_mean_level():
    from locomimic.envs import ManagerBasedRlEnv
    from locomimic.tasks.velocity.velocity_env_cfg import VelocityRoughEnvCfg

    cfg = VelocityRoughEnvCfg(episode_length_s=0.1)
    cfg.scene.num_envs = 4
    gen = cfg.scene.terrain.generator
    gen.num_rows, gen.num_cols, gen.border_width, gen.max_init_level = 2, 3, 2.0, 1
    env = ManagerBasedRlEnv(cfg, "cpu")
    obs, _ = env.reset()
    assert env.observation_manager.term_dims["policy"]["height_scan"] == 17 * 11
    assert list(env.observation_manager.term_dims["policy"])[-1] == "height_scan"
    origins = env.scene.terrain_origins(env.device)
    env.eval_mode()  # no observation noise: the scan reads exactly
    obs, _ = env.reset()
    scan = obs["policy"][:, -187:]
    base_over_origin = env.scene["robot"].data.root_pos_w[:, 2] - origins.env_origins[:, 2]
    # the reset puts the base 0.76 m over its tile's centre; the scan's centre ray reads that height
    torch.testing.assert_close(scan[:, 187 // 2], base_over_origin, atol=1e-3, rtol=0)
    logged = {}
    for _ in range(6):  # past the 0.1 s episode: the curriculum runs and logs
        _, _, _, _, extras = env.step(torch.zeros(4, 29))
        logged |= extras["log"]
    assert "Curriculum/terrain_levels" in logged


def _feet(num_envs: int):
    """A :class:`mdp.FootContact` over two feet on flat ground at z = 0."""
    feet = mdp.FootContact.__new__(mdp.FootContact)
    feet.site_ids, feet.entity_name = [0, 1], "robot"
    feet.rays = SimpleNamespace(ground_z=lambda points: torch.zeros(points.shape[:2]))
    feet._start = torch.zeros(num_envs, 2, 3)
    return feet


def _feet_env(feet_pos, cmd, feet_vel=None):
    data = SimpleNamespace(site_pos_w=feet_pos, site_lin_vel_w=feet_vel)
    return SimpleNamespace(
        device=torch.device("cpu"), step_dt=0.02, scene={"robot": SimpleNamespace(data=data)},
        command_manager=SimpleNamespace(get_command=lambda name: cmd),
    )


def test_feet_air_time_pays_a_long_step_at_landing_and_nothing_while_standing():
    term = mdp.feet_air_time.__new__(mdp.feet_air_time)
    term.feet = _feet(2)
    term.air_time = torch.zeros(2, 2)
    term.in_contact = torch.ones(2, 2, dtype=torch.bool)
    feet = torch.zeros(2, 2, 3)
    env = _feet_env(feet, torch.tensor([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]))  # world 1 is told to stand
    paid = []
    for k in range(30):  # the left foot 10 cm up for 25 steps (0.5 s), then down
        feet[:, 0, 2] = 0.1 if k < 25 else 0.0
        paid.append(term(env, site_names=("l", "r"), threshold=0.4))
    paid = torch.stack(paid)  # [steps, worlds]
    assert paid[25, 0].item() == pytest.approx(0.5 - 0.4)  # min(0.5 s, 0.5) - 0.4 at the landing
    assert paid[:25].abs().sum() == 0 and paid[26:].abs().sum() == 0
    assert paid[:, 1].abs().sum() == 0  # standing: nothing
    term.reset(torch.tensor([True, False]))
    assert term.air_time[0].sum() == 0


def test_feet_slip_is_the_squared_speed_of_the_feet_on_the_ground_while_moving():
    term = mdp.feet_slip.__new__(mdp.feet_slip)
    term.feet = _feet(3)
    feet = torch.tensor([[[0.0, 0.0, 0.01], [0.0, 0.0, 0.1]]] * 3)  # left on the ground, right 10 cm up
    vel = torch.tensor([[[0.3, 0.4, 0.2], [2.0, 0.0, 0.0]]] * 3)  # the left slides at 0.5 m/s (z does not count)
    cmd = torch.tensor([[0.5, 0.0, 0.0], [0.0, 0.0, 0.04], [0.0, 0.0, 0.0]])  # moving, below threshold, standing
    got = term(_feet_env(feet, cmd, vel), site_names=("l", "r"), command_threshold=0.05)
    torch.testing.assert_close(got, torch.tensor([0.25, 0.0, 0.0]))


def test_the_tasks_carry_the_slip_torque_acceleration_and_base_height_terms():
    from locomimic.tasks.velocity.velocity_env_cfg import VelocityFlatEnvCfg, VelocityRoughEnvCfg

    for cfg in (VelocityFlatEnvCfg(), VelocityRoughEnvCfg()):
        weights = {name: term.weight for name, term in cfg.rewards.items()}
        assert weights["feet_slip"] == -0.1
        assert weights["joint_torques_l2"] == -1.5e-7 and weights["joint_acc_l2"] == -1.25e-7
        low = cfg.terminations["base_too_low"]
        assert low.func is mdp.root_terrain_height_below and low.params["minimum_height"] == 0.3 and not low.time_out
