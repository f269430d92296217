"""Deployment of a velocity policy from the ONNX file alone: the command layout in the metadata, the sim2sim
observation equal to the env's on the same state (as ``test_deploy.py`` checks for tracking), the velocity errors
equal to the command's, the ``--command`` schedule, and one-line errors for bad command strings and files."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest
import torch
from torch import nn

import locomimic
from locomimic.cli.deploy import main
from locomimic.deploy import DeployState, Sim2Sim
from locomimic.deploy.commands import parse_command
from locomimic.export import export_policy, read_metadata
from locomimic.tasks.velocity.velocity_env_cfg import VelocityFlatEnvCfg
from locomimic.utils.config import ConfigError

COMMAND = "base_velocity"


@pytest.fixture(scope="module")
def velocity(tmp_path_factory):
    cfg = VelocityFlatEnvCfg()
    cfg.scene.num_envs = 2
    cfg.events["push_robot"] = None
    env = locomimic.make("Velocity-Flat-G1", cfg=cfg)
    path = tmp_path_factory.mktemp("velocity") / "g1.onnx"
    torch.manual_seed(0)
    err = export_policy(nn.Sequential(nn.Linear(99, 32), nn.ELU(), nn.Linear(32, 29)), 99, path, env=env)
    assert err < 1e-5  # onnxruntime against torch
    return env, path


def test_the_metadata_carries_the_command_layout(velocity):
    _, path = velocity
    meta = read_metadata(path)
    layout = json.loads(meta["command_layout"])
    assert layout == {COMMAND: {"type": "velocity", "names": ["lin_vel_x", "lin_vel_y", "ang_vel_z"],
                                "ranges": [[0.0, 1.0], [0.0, 0.0], [-1.0, 1.0]], "heading_command": True}}
    assert meta["observation_names"].split(",")[3] == "command" and meta["terrain"] == "plane"
    terms = json.loads(meta["observation_terms"])
    assert terms["command"] == {"func": "generated_commands", "params": {"command_name": COMMAND}}
    assert set(json.loads(meta["termination_terms"])) == {"fell_over", "base_contact", "base_too_low"}



def test_the_deploy_side_names_the_command_and_its_errors_as_the_env_does():
    """deploy/ imports no torch, so it spells the velocity command's columns and error units again: kept equal."""
    from locomimic.deploy.commands import VELOCITY_NAMES
    from locomimic.deploy.metrics import VELOCITY_ERROR_UNITS
    from locomimic.mdp.velocity_command import COMMAND_NAMES, UniformVelocityCommand

    assert VELOCITY_NAMES == COMMAND_NAMES and VELOCITY_ERROR_UNITS == UniformVelocityCommand.error_units


def test_velocity_observation_and_errors_equal_the_env_s(velocity):
    env, path = velocity
    gen = torch.Generator().manual_seed(0)
    env.eval_mode()
    env.reset(seed=0)
    for _ in range(7):
        obs, _, terminated, truncated, _ = env.step(torch.randn(2, 29, generator=gen) * 0.3)
        assert not bool((terminated | truncated).any())
    deploy = Sim2Sim(path, command="vx=0.5")
    d = deploy.robot.data
    d.qpos[:] = env.sim.data.qpos[0].double().numpy()
    d.qvel[:] = env.sim.data.qvel[0].double().numpy()
    mujoco.mj_forward(deploy.robot.model, d)
    term = env.command_manager.get_term(COMMAND)
    cmd = term.command[0].double().numpy()
    assert np.abs(cmd).max() > 0.1  # a command that moves, so the slot is checked
    state = DeployState(deploy.robot, None, env.action_manager.action[0].double().numpy(), commands={COMMAND: cmd})
    got, want = deploy.observations.compute(state), obs["policy"][0].numpy()
    start = 0
    for name, dim in deploy.observations.layout:  # term by term, so a failure names the term
        np.testing.assert_allclose(got[start : start + dim], want[start : start + dim], atol=1e-5, err_msg=name)
        start += dim
    assert np.abs(want[:3]).max() > 0.05  # the IMU velocity is not zero
    errors = deploy.tracking_errors(state)
    for key, value in term.tracking_errors().items():
        assert errors[key] == pytest.approx(float(value[0]), abs=1e-5), key
    assert errors["error_vel_xy"] > 0.05
    assert deploy.falls.unchecked == [] and deploy.falls(state) == []  # every termination has a twin
    d.qpos[2] = 0.25  # the pelvis 0.25 m over the floor: too low
    mujoco.mj_forward(deploy.robot.model, d)
    assert "base_too_low" in deploy.falls(state)


def test_sim2sim_follows_a_command_schedule(velocity, tmp_path, capsys):
    _, path = velocity
    schedule = tmp_path / "walk.yaml"
    schedule.write_text("- {t: 0.0, vx: 0.0}\n- {t: 0.1, vx: 0.8, wz: 0.5}\n- {t: 0.2, lin_vel_y: -0.3}\n")
    deploy = Sim2Sim(path, command=str(schedule))
    state = deploy.start()
    seen = []
    for k in (0, 4, 5, 9, 10, 30):  # 20 ms steps: entries start at steps 0, 5 and 10
        deploy.give_commands(state, k)
        seen.append(state.commands[COMMAND].tolist())
    assert seen == [[0, 0, 0]] * 2 + [[0.8, 0, 0.5]] * 2 + [[0, -0.3, 0]] * 2
    out = tmp_path / "report.json"
    assert main(["sim2sim", str(path), "--command", str(schedule), "--seconds", "0.3", "--output", str(out)]) == 0
    report = json.loads(out.read_text())
    assert report["command"] == str(schedule) and report["command_outside_ranges"] == ["lin_vel_y"]
    assert set(report["tracking"]) == {"error_vel_xy", "error_vel_yaw"}
    assert report["tracking_units"] == {"error_vel_xy": "m/s", "error_vel_yaw": "rad/s"}
    printed = capsys.readouterr().out
    assert "vel_xy" in printed and "outside the training ranges: lin_vel_y" in printed
    csv = tmp_path / "walk.csv"
    csv.write_text("t,vx,vy,wz\n0,0.5,0,0.3\n")
    inline_args = ["sim2sim", str(path), "--command", "vx=0.5,vy=0,wz=0.3", "--seconds", "0.1", "--output", str(out)]
    assert main(inline_args) == 0
    inline = json.loads(out.read_text())
    assert main(["sim2sim", str(path), "--command", str(csv), "--seconds", "0.1", "--output", str(out)]) == 0
    assert json.loads(out.read_text())["tracking"] == inline["tracking"]  # the same command, the same episode


@pytest.mark.parametrize("text, suffix, message", [
    (None, None, "--command 'vx=fast': field 'vx': 'fast' is not a number"),
    (None, None, "--command 'speed=1': unknown field 'speed'"),
    (None, None, "--command 'vx=0.5,vx=1': field 'vx' is given twice"),
    (None, None, "--command 'vx': expected key=value pairs"),
    ("- {vx: 0.5}\n", ".yaml", "entry 0: field 't' (its start time [s]) is missing"),
    ("- {t: 0.5, vx: 0.5}\n", ".yaml", "entry 0: field 't' is 0.5, expected the first entry at 0"),
    ("- {t: 0, vx: 0.5}\n- {t: 0, vx: 1}\n", ".yaml", "entry 1: field 't' is 0, expected later than the entry before"),
    ("- {t: 0, vx: .nan}\n", ".yaml", "entry 0: field 'vx': nan is not finite"),
    ("vx: 1\n", ".yaml", "expected a list of entries"),
    ("[\n", ".yaml", "not YAML"),
    ("", ".csv", "the schedule has no entries"),
    ("t,vx\n0,0.5,1\n", ".csv", "entry 0 has 3 values, the header ['t', 'vx'] names 2"),
    ("t,vz\n0,0.5\n", ".csv", "entry 0: unknown field 'vz'"),
])  # fmt: skip
def test_a_bad_command_fails_in_one_line_naming_the_field(velocity, tmp_path, capsys, text, suffix, message):
    _, path = velocity
    spec = message.split("'")[1] if text is None else str(tmp_path / f"schedule{suffix}")
    if text is not None:
        (tmp_path / f"schedule{suffix}").write_text(text)
    assert main(["sim2sim", str(path), "--command", spec]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err
    if text is not None:
        assert str(tmp_path / f"schedule{suffix}") in err  # names the file


def test_a_command_for_a_policy_without_one_or_a_missing_file_fails_cleanly(tmp_path, capsys):
    env = locomimic.make("PassiveWalker", num_envs=1, device="cpu")
    walker = tmp_path / "walker.onnx"
    export_policy(nn.Sequential(nn.Linear(11, 3)), 11, walker, env=env)
    assert main(["sim2sim", str(walker), "--command", "vx=0.5"]) == 2
    assert "takes no command from the deploy side (its metadata has no 'command_layout')" in capsys.readouterr().err
    assert main(["sim2sim", str(walker), "--command", str(tmp_path / "none.yaml")]) == 2
    assert f"--command {tmp_path / 'none.yaml'}: no such file" in capsys.readouterr().err
    with pytest.raises(ConfigError, match=r"expected key=value pairs .* or a schedule file \(.yaml, .yml, .csv\)"):
        parse_command("walk.txt")


def test_the_rough_task_s_height_scan_equals_the_env_s_on_flat_ground(tmp_path):
    """The rough task's observation (its 187-ray height scan included) on a grid of flat tiles, which sim2sim's
    plane reproduces."""
    from locomimic.tasks.velocity.velocity_env_cfg import VelocityRoughEnvCfg
    from locomimic.terrains import FlatTerrainCfg

    cfg = VelocityRoughEnvCfg()
    cfg.scene.num_envs = 1
    cfg.events["push_robot"] = None
    gen = cfg.scene.terrain.generator
    gen.num_rows, gen.num_cols, gen.border_width, gen.max_init_level = 1, 1, 2.0, 0
    gen.sub_terrains = {"flat": FlatTerrainCfg()}
    env = locomimic.make("Velocity-Rough-G1", cfg=cfg)
    path = tmp_path / "rough.onnx"
    export_policy(nn.Sequential(nn.Linear(286, 29)), 286, path, env=env)
    env.eval_mode()
    obs, _ = env.reset(seed=0)
    deploy = Sim2Sim(path)
    d = deploy.robot.data
    d.qpos[:] = env.sim.data.qpos[0].double().numpy()
    d.qvel[:] = env.sim.data.qvel[0].double().numpy()
    mujoco.mj_forward(deploy.robot.model, d)
    cmd = env.command_manager.get_command(COMMAND)[0].double().numpy()
    state = DeployState(deploy.robot, None, np.zeros(29), commands={COMMAND: cmd})
    got, want = deploy.observations.compute(state), obs["policy"][0].numpy()
    assert deploy.observations.layout[-1] == ("height_scan", 187)
    np.testing.assert_allclose(got[-187:], want[-187:], atol=1e-4)
    np.testing.assert_allclose(got, want, atol=1e-4)
    assert abs(want[-187] - 0.76) < 0.05  # the base height over the tile, not a clipped or missed ray
