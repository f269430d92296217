"""Deployment from the ONNX file alone (``locomimic.deploy``): the sim2sim observation equals the env's
on the same state, the robot it builds is the env's, a missing field fails naming it, and the
deploy path runs without torch or warp. No training: the policies are untrained exports."""

from __future__ import annotations

import json
import subprocess
import sys

import mujoco
import numpy as np
import onnx
import pytest
import torch
from torch import nn

import locomimic
from locomimic.cli.deploy import main
from locomimic.deploy import DeployState, Sim2Sim
from locomimic.deploy.motion import ClipReference
from locomimic.export import export_policy, read_metadata
from locomimic.tasks.tracking.tracking_env_cfg import TrackingEnvCfg


def _mlp(obs_dim: int, act_dim: int, seed: int = 0) -> nn.Module:
    torch.manual_seed(seed)
    return nn.Sequential(nn.Linear(obs_dim, 32), nn.ELU(), nn.Linear(32, act_dim))


def _step(env, steps: int, scale: float, seed: int = 0):
    """A few steps of small random actions from a reset (no world resets on the way); the last obs."""
    gen = torch.Generator().manual_seed(seed)
    env.eval_mode()
    env.reset(seed=seed)
    for _ in range(steps):
        obs, _, terminated, truncated, _ = env.step(torch.randn(env.num_envs, env.num_actions, generator=gen) * scale)
        assert not bool((terminated | truncated).any()), "a world reset during the probe steps"
    return obs


def _copy_state(env, deploy: Sim2Sim) -> None:
    """World 0 of the env into the deploy robot's MuJoCo data (the robot is the scene's only entity)."""
    d = deploy.robot.data
    assert d.qpos.shape[0] == env.sim.data.qpos.shape[1]
    d.qpos[:] = env.sim.data.qpos[0].double().numpy()
    d.qvel[:] = env.sim.data.qvel[0].double().numpy()
    mujoco.mj_forward(deploy.robot.model, d)


@pytest.fixture(scope="module")
def walker(tmp_path_factory):
    env = locomimic.make("PassiveWalker", num_envs=2, device="cpu")
    path = tmp_path_factory.mktemp("walker") / "walker.onnx"
    export_policy(_mlp(11, 3), 11, path, env=env)
    return env, path


@pytest.fixture(scope="module")
def tracking(tmp_path_factory):
    cfg = TrackingEnvCfg()
    cfg.scene.num_envs = 2
    for name in ("push_robot", "encoder_bias"):  # the bias is unknown to a deployed robot: compare without it
        cfg.events[name] = None
    cfg.commands["motion"].sampling_mode = "start"
    env = locomimic.make("Tracking-Flat-G1", cfg=cfg)
    path = tmp_path_factory.mktemp("tracking") / "g1.onnx"
    export_policy(_mlp(160, 29), 160, path, env=env)
    return env, path


def _clip(env) -> str:
    return str(env.command_manager.get_term("motion").motion_files[0])


# ---------------------------------------------------------------------- the observation and the robot
def test_walker_observation_equals_the_env_s(walker):
    env, path = walker
    obs = _step(env, steps=25, scale=0.2)
    deploy = Sim2Sim(path)
    _copy_state(env, deploy)
    last = env.action_manager.action[0].double().numpy()
    got = deploy.observations.compute(DeployState(deploy.robot, None, last))
    assert got.shape == (11,)
    np.testing.assert_allclose(got, obs["policy"][0].numpy(), atol=1e-5)
    assert abs(got[3]) > 0.1  # a moving state, not the trivial one


def test_cartpole_observation_with_an_unactuated_joint_equals_the_env_s(tmp_path):
    env = locomimic.make("Cartpole", num_envs=2, device="cpu")
    path = tmp_path / "cartpole.onnx"
    export_policy(_mlp(4, 1), 4, path, env=env)
    obs = _step(env, steps=5, scale=1.0)
    deploy = Sim2Sim(path)
    assert deploy.robot.model_joint_names == ["slider", "hinge"] and deploy.robot.joint_names == ["slider"]
    assert deploy.robot.model.ngeom == env.sim.mj_model.ngeom  # terrain "none": no floor added
    _copy_state(env, deploy)
    got = deploy.observations.compute(DeployState(deploy.robot, None, np.zeros(1)))
    np.testing.assert_allclose(got, obs["policy"][0].numpy(), atol=1e-5)


def test_tracking_observation_and_errors_equal_the_env_s(tracking):
    env, path = tracking
    obs = _step(env, steps=7, scale=0.3)
    cmd = env.command_manager.get_term("motion")
    assert int(cmd.start_frame[0]) == 0
    deploy = Sim2Sim(path, motion=_clip(env))
    _copy_state(env, deploy)
    frame = deploy.reference.at_step(int(cmd.steps[0]))
    state = DeployState(deploy.robot, frame, env.action_manager.action[0].double().numpy(), "torso_link")
    got = deploy.observations.compute(state)
    want = obs["policy"][0].numpy()
    start = 0
    for name, dim in deploy.observations.layout:  # term by term, so a failure names the term
        np.testing.assert_allclose(got[start : start + dim], want[start : start + dim], atol=1e-5, err_msg=name)
        start += dim
    assert np.abs(want[58 + 9 : 58 + 12]).max() > 0.05  # the IMU velocity is not zero
    errors = deploy.tracking_errors(state)
    for key, value in cmd.tracking_errors().items():
        assert errors[key] == pytest.approx(float(value[0]), abs=1e-5), key


def test_the_deploy_robot_is_the_env_s_robot(tracking, walker):
    for env, path in (tracking, walker):
        robot = Sim2Sim(path, motion=_clip(env) if env is tracking[0] else None).robot
        m, em = robot.model, env.sim.mj_model
        for field in ("timestep", "iterations", "ls_iterations", "integrator", "solver", "cone"):
            assert getattr(m.opt, field) == getattr(em.opt, field), field
        np.testing.assert_allclose(m.opt.gravity, em.opt.gravity, rtol=1e-5)  # the MJCF writer keeps 6 digits
        np.testing.assert_allclose(m.body_mass, em.body_mass, rtol=1e-6)
        np.testing.assert_allclose(m.dof_armature, em.dof_armature, rtol=1e-5)
        np.testing.assert_allclose(m.jnt_range, em.jnt_range, rtol=1e-6)
        entity = env.scene["robot"]
        for i, joint in enumerate(robot.joint_names):  # the gains, torque limits and PD law of every joint
            a = entity.actuator_ids[entity.actuator_names.index(joint)]
            np.testing.assert_allclose(m.actuator_gainprm[i, :3], em.actuator_gainprm[a, :3], rtol=1e-9)
            np.testing.assert_allclose(m.actuator_biasprm[i, :3], em.actuator_biasprm[a, :3], rtol=1e-9)
            np.testing.assert_allclose(m.actuator_forcerange[i], em.actuator_forcerange[a], rtol=1e-9)
        action = torch.randn(2, env.num_actions) * 3.0  # beyond the walker's clip
        env.action_manager.process(action)
        terms = [env.action_manager.get_term(n) for n in env.action_manager.term_names]
        targets = torch.cat([t.processed_actions for t in terms], -1)
        np.testing.assert_allclose(robot.pd_targets(action[0].double().numpy()), targets[0].numpy(), atol=1e-6)


def test_clip_reference_interpolates_as_the_motion_library():
    from locomimic.motions import MotionLibrary
    from locomimic.motions.synth import default_walk_clip_path
    from locomimic.robots.unitree_g1 import JOINT_NAMES, g1_model

    path = default_walk_clip_path()
    bodies = ["pelvis", "torso_link", "left_wrist_yaw_link"]
    ref = ClipReference(path, list(JOINT_NAMES), bodies, g1_model(with_actuators=False), step_dt=0.013)  # between frames
    lib = MotionLibrary([path], joint_names=list(JOINT_NAMES), body_names=bodies)
    for k in (0, 7, 100):
        frame, want = ref.at_step(k), lib.state_at(torch.zeros(1, dtype=torch.long), torch.tensor([k * 0.013]))
        for name in ("joint_pos", "joint_vel", "body_pos_w", "body_quat_w", "body_lin_vel_w", "body_ang_vel_w"):
            np.testing.assert_allclose(getattr(frame, name), getattr(want, name)[0].numpy(), atol=1e-5, err_msg=name)


def test_baked_in_reference_equals_the_clip(tracking, tmp_path):
    from locomimic.tasks.tracking.export import export_policy_with_motion

    env, _ = tracking
    module = _mlp(160, 29)

    class Policy:  # what export_policy_with_motion reads of an rsl-rl runner
        obs_dim, obs_groups = 160, ["policy"]

        def as_onnx(self, verbose=False):
            return module

    runner = type("Runner", (), {})()
    runner.alg = type("Alg", (), {"get_policy": staticmethod(lambda: Policy())})()
    runner.env = type("Env", (), {"get_observations": staticmethod(lambda: env.reset()[0])})()
    path = export_policy_with_motion(runner, env, tmp_path / "baked.onnx")
    baked, clip = Sim2Sim(path).reference, Sim2Sim(path, motion=_clip(env)).reference
    assert baked.num_steps == clip.num_steps == 500
    for k in (0, 123, 500):
        a, b = baked.at_step(k), clip.at_step(k)
        np.testing.assert_allclose(a.joint_pos, b.joint_pos, atol=1e-6)
        for name in ("body_pos_w", "body_quat_w", "body_lin_vel_w"):
            same_bodies = [b.index(n) for n in a.body_names]
            np.testing.assert_allclose(getattr(a, name), getattr(b, name)[same_bodies], atol=1e-6)
    report = Sim2Sim(path).run(seconds=0.1)
    assert report["episode_steps"] == 5 and "(baked in)" in report["motion"]


# ---------------------------------------------------------------------- the command
def test_sim2sim_command_reports_the_episode(walker, tracking, tmp_path, capsys):
    _, path = walker
    out = tmp_path / "walker.json"
    assert main(["sim2sim", str(path), "--seconds", "0.3", "--output", str(out)]) == 0
    report = json.loads(out.read_text())
    assert report["decimation"] == 10 and report["physics_dt"] == pytest.approx(0.001)
    assert report["episode_steps"] == 30 and report["falls"] == 0 and report["ended_by"] == "time"
    assert report["distance_m"] > 0.1  # the launch push carries it down the slope
    env, g1 = tracking
    assert main(["sim2sim", str(g1), "--motion", _clip(env), "--seconds", "1.5", "--output", str(out)]) == 0
    report = json.loads(out.read_text())
    assert len(report["tracking_per_second"]) == (2 if report["episode_steps"] > 50 else 1)
    assert set(report["tracking"]) >= {"error_anchor_pos", "error_body_pos", "error_joint_pos"}
    assert "anchor_pos" in capsys.readouterr().out


@pytest.mark.parametrize(
    "field", ["joint_stiffness", "robot_mjcf", "observation_terms", "step_dt", "termination_terms"]
)
def test_a_missing_metadata_field_fails_in_one_line_naming_it(walker, tmp_path, capsys, field):
    _, path = walker
    model = onnx.load(str(path))
    kept = [p for p in model.metadata_props if p.key != field]
    del model.metadata_props[:]
    model.metadata_props.extend(kept)
    broken = tmp_path / "broken.onnx"
    onnx.save(model, str(broken))
    assert main(["sim2sim", str(broken), "--seconds", "0.1"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"'{field}'" in err, err


def test_a_wrong_width_fails_naming_the_field(walker, tmp_path, capsys):
    _, path = walker
    model = onnx.load(str(path))
    for p in model.metadata_props:
        if p.key == "joint_damping":
            p.value = "3.0,100.0"
    broken = tmp_path / "short.onnx"
    onnx.save(model, str(broken))
    assert main(["sim2sim", str(broken)]) == 2
    assert "'joint_damping' has 2 values, expected one per joint (3)" in capsys.readouterr().err


def test_widths_that_do_not_add_up_and_a_bad_video_path_fail_cleanly(walker, tmp_path, capsys):
    _, path = walker
    model = onnx.load(str(path))
    for p in model.metadata_props:
        if p.key == "observation_dims":
            p.value = "12"
    broken = tmp_path / "wide.onnx"
    onnx.save(model, str(broken))
    assert main(["sim2sim", str(broken)]) == 2
    assert "'observation_dims'" in capsys.readouterr().err
    assert main(["sim2sim", str(path), "--seconds", "0.1", "--video", str(tmp_path / "replay.gif")]) == 2
    assert "expected a .mp4 file" in capsys.readouterr().err


def test_metadata_lists_the_deployment_fields(walker):
    meta = read_metadata(walker[1])
    assert meta["action_clip_max"] == "0.5,0.3,0.3" and meta["joint_effort_limit"] == "50.0,500.0,500.0"
    assert json.loads(meta["observation_terms"]) == {"walker": {"func": "walker_obs", "params": {}}}
    assert json.loads(meta["termination_terms"])["torso_low"] == {
        "func": "root_height_below", "params": {"minimum_height": 0.5}
    }
    model = mujoco.MjModel.from_xml_string(meta["robot_mjcf"])
    assert model.nu == 0 and model.nkey == 1 and model.key_qvel[0, 0] == pytest.approx(0.75)  # the launch push


def test_the_deploy_path_imports_neither_torch_nor_warp(walker):
    _, path = walker
    code = (
        "import sys; from locomimic.cli.deploy import main; "
        f"assert main(['sim2sim', {str(path)!r}, '--seconds', '0.2']) == 0; "
        "heavy = [m for m in ('torch', 'warp', 'mujoco_warp', 'locomimic.envs', 'locomimic.managers', 'tensordict') "
        "if m in sys.modules]; "
        "assert not heavy, heavy; "
        "assert {'mujoco', 'numpy', 'onnxruntime'} <= set(sys.modules)"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "episode" in result.stdout


def test_the_sim2sim_video_draws_the_reference_as_a_ghost(tracking, tmp_path):
    """With --motion the video shows the reference beside the robot, tinted as play's ghost (a reference
    lagging the robot: the frames differ from a video without it only by ghost-blue pixels)."""
    import imageio.v3 as iio

    from locomimic.deploy.sim2sim import _Recorder
    from locomimic.utils.gl import GHOST_RGBA, gl_backend

    try:
        gl_backend()
    except RuntimeError as e:
        pytest.skip(str(e))
    env, g1 = tracking
    deploy = Sim2Sim(g1, motion=_clip(env))
    state = deploy.start()
    later = deploy.reference.at_step(40)  # a pose away from the robot's: the ghost is visible beside it
    videos = {}
    for name, reference in (("robot", None), ("ghost", later)):
        videos[name] = tmp_path / f"{name}.mp4"
        with _Recorder(deploy.robot, videos[name], width=160, height=120) as recorder:
            recorder.frame(0, reference)
    robot, ghost = (iio.imread(videos[n])[0].astype(float) for n in ("robot", "ghost"))
    changed = np.abs(ghost - robot).sum(-1) > 30
    assert changed.mean() > 0.002, "no ghost drawn"
    tint = ghost[changed].mean(0)
    assert tint[2] > tint[0], f"the changed pixels are not ghost-blue: {tint}"  # GHOST_RGBA is blue
    assert GHOST_RGBA[2] > GHOST_RGBA[0]
    assert state.reference is not None
