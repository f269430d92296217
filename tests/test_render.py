"""Videos of a rollout (locomimic.envs.render, locomimic-play, locomimic-eval): a checker floor that
exists only for the renderer, the time / return overlay, progress bars and tables on the commands
(CPU, skipped where no OpenGL backend works)."""

from __future__ import annotations

import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from PIL import Image

import locomimic
from locomimic.conf import CONF_DIR
from locomimic.envs.render import RENDER_PREFIX, EnvRenderer, render_model
from locomimic.scene.scene import Scene, SceneCfg
from locomimic.utils.gl import gl_backend

BOX_ON_FLOOR = """
<mujoco>
  <worldbody>
    <body name="box" pos="0 0 0.3"><freejoint/><geom type="box" size="0.1 0.1 0.1" mass="1"/></body>
  </worldbody>
</mujoco>
"""


@pytest.fixture(scope="module")
def gl():
    try:
        return gl_backend()
    except RuntimeError as e:
        pytest.skip(str(e))


def alternates(row: np.ndarray, min_contrast: float = 20.0) -> int:
    """How often a row of RGB pixels switches between its light and its dark colour (0: one colour)."""
    grey = row.astype(float).mean(axis=-1)
    if grey.max() - grey.min() < min_contrast:
        return 0
    light = grey > (grey.max() + grey.min()) / 2
    return int(np.count_nonzero(light[1:] != light[:-1]))


def test_checker_floor_is_in_the_render_model_only():
    from locomimic.scene.entity import EntityCfg

    scene = Scene(SceneCfg(entities={"box": EntityCfg(spec_fn=lambda: mujoco.MjSpec.from_string(BOX_ON_FLOOR))}))
    model = render_model(scene.spec)
    floor = model.geom("terrain")
    assert model.mat(floor.matid[0]).name == f"{RENDER_PREFIX}floor"
    assert model.tex(model.mat_texid[floor.matid[0], mujoco.mjtTextureRole.mjTEXROLE_RGB]).name == f"{RENDER_PREFIX}checker"
    # the simulated model and the scene's spec are as they were: no material, no texture
    assert scene.mj_model.ntex == scene.mj_model.nmat == 0
    assert scene.mj_model.geom("terrain").matid[0] == -1
    assert next(g for g in scene.spec.geoms if g.name == "terrain").material == ""
    # the same bodies and joints in the same places: world state copies over index for index
    assert (model.nq, model.nv, model.nbody, model.ngeom) == (
        scene.mj_model.nq, scene.mj_model.nv, scene.mj_model.nbody, scene.mj_model.ngeom)
    np.testing.assert_array_equal(model.geom_friction, scene.mj_model.geom_friction)


def test_rendering_leaves_the_simulation_as_it_is(gl):
    """The G1 on its terrain (contacts with the floor), with and without a renderer drawing every step."""
    trajectories = []
    for render in (False, True):
        env = locomimic.make("Tracking-Flat-G1", num_envs=1)
        obs, _ = env.reset(seed=0)
        renderer = EnvRenderer(env, width=64, height=48) if render else None
        qpos = []
        for _ in range(15):
            env.step(torch.zeros_like(env.action_manager.action))
            if renderer is not None:
                renderer.render(0, overlay=("t 0.00 s",))
            qpos.append(env.sim.data.qpos.clone())
        trajectories.append(torch.stack(qpos))
    assert torch.equal(trajectories[0], trajectories[1])


def test_g1_floor_is_checkered_and_overlay_drawn(gl):
    env = locomimic.make("Tracking-Flat-G1", num_envs=1)
    env.reset(seed=0)
    renderer = EnvRenderer(env, width=320, height=240)
    renderer.render(0)  # llvmpipe's first frame differs in a few pixels by a level or two
    plain = renderer.render(0)
    assert alternates(plain[int(0.92 * plain.shape[0])]) >= 2, "the floor below the robot should show tiles"

    text = renderer.render(0, overlay=("t  1.00 s", "return 12.345"))
    changed = np.abs(text.astype(int) - plain.astype(int)).sum(-1) > 0  # [H, W]
    rows, cols = np.nonzero(changed)
    assert rows.max() < 0.3 * text.shape[0] and cols.max() < 0.6 * text.shape[1], "only the top-left corner changes"
    corner = text[: rows.max() + 1, : cols.max() + 1].astype(int).sum(-1)
    assert (corner > 600).mean() > 0.03 and (corner < 100).mean() > 0.3  # white text on a dark box


# ------------------------------------------------------------------- the commands, on a Cartpole run


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    from locomimic.cli.train import train

    args = [f"runs_root={tmp_path_factory.mktemp('runs')}", "device=cpu", "logger=none", "iterations=1",
            "env.num_envs=4", "agent.num_steps_per_env=4", "export_onnx=false"]
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
        cfg = compose(config_name="train", overrides=args)
    return train(cfg, args, "ppo")


def run_command(module, argv: list[str], monkeypatch) -> None:
    monkeypatch.setattr(sys, "argv", [module.__name__, *argv])
    module.main()


def test_play_shows_progress_prints_a_table_and_writes_readable_frames(gl, run, tmp_path, monkeypatch, capsys):
    from locomimic.cli import play

    frames = tmp_path / "frames"
    run_command(play, [f"run_dir={run}", "steps=60", "num_envs=2", f"video={frames}", "device=cpu"], monkeypatch)
    out, err = capsys.readouterr()
    assert "play: 100%|" in err and "60/60 steps" in err and "frames 30" in err  # the bar, on stderr
    lines = out.splitlines()
    assert lines[0] == "locomimic-play Cartpole | ppo | 2 envs | 60 steps | cpu"
    assert lines[1] == f"wrote {frames} (30 frames, 25 fps)"  # every 2nd 0.02 s step: real time
    assert lines[2].startswith("episodes     ") and lines[2].endswith(" finished") and int(lines[2].split()[1]) >= 1
    assert lines[3].startswith("mean return  ") and lines[4].startswith("mean length  ") and lines[4].endswith("(of 250)")
    assert "{" not in out and "episode/" not in out  # a table, not a dict
    assert "MLP" not in out and "Actor" not in out  # rsl-rl's network dump is silenced

    images = [np.asarray(Image.open(p)) for p in sorted(frames.glob("frame_*.png"))]
    assert len(images) == 30 and images[0].shape == (480, 640, 3)
    last = images[-1]
    assert alternates(last[int(0.9 * last.shape[0])]) >= 2, "the floor should show tiles"
    corner = last[:40, :150].astype(int).sum(-1)
    assert (corner > 600).any() and (corner < 100).mean() > 0.3, "the time / return overlay"
    assert not np.array_equal(images[0][:40, :150], images[-1][:40, :150]), "the overlay's time moves on"


def test_eval_and_load_run_show_a_bar_and_no_network_dump(run, tmp_path, monkeypatch, capsys):
    from locomimic.cli import eval as eval_cli
    from locomimic.cli.runners import load_run

    load_run(run, device="cpu", num_envs=1)
    assert capsys.readouterr().out == ""  # eval, export and play build the runner silently

    run_command(eval_cli, [f"run_dir={run}", "num_envs=2", "episodes=2", "device=cpu", f"output={tmp_path}/e.json"],
                monkeypatch)
    out, err = capsys.readouterr()
    assert "eval: 100%|" in err and "episodes 2/2" in err
    assert out.startswith("episodes     2\nmean return  ") and "MLP" not in out


def test_play_without_a_gl_backend_stops_before_the_rollout(run, tmp_path, monkeypatch, capsys):
    from locomimic.cli import play
    from locomimic.utils import gl as gl_module

    def no_backend():
        raise RuntimeError("no offscreen OpenGL backend works (MUJOCO_GL unset): egl: none; osmesa: none")

    monkeypatch.setattr(gl_module, "gl_backend", no_backend)
    video = tmp_path / "play.mp4"
    with pytest.raises(SystemExit) as e:
        run_command(play, [f"run_dir={run}", "steps=5", f"video={video}", "device=cpu"], monkeypatch)
    assert e.value.code == 2
    out, err = capsys.readouterr()
    assert err == f"locomimic-play: error: video='{video}': no offscreen OpenGL backend works (MUJOCO_GL unset): " \
                  "egl: none; osmesa: none\n"
    assert "%|" not in err and out == "" and not video.exists()  # no bar: no rollout


def test_offscreen_renderer_sizes_its_buffer_for_any_frame():
    """A frame larger than the model's default offscreen buffer (640 x 480) renders: the renderer sizes it."""
    from locomimic.utils.gl import offscreen_renderer

    model = mujoco.MjModel.from_xml_string(BOX_ON_FLOOR)
    with offscreen_renderer(model, 1280, 720) as renderer:
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        renderer.update_scene(data)
        assert renderer.render().shape == (720, 1280, 3)


def test_a_video_appears_whole_when_its_writer_closes(tmp_path):
    """Streamed to a hidden sibling, renamed at close: no half file under the video's name meanwhile."""
    import imageio.v2 as imageio
    import numpy as np

    from locomimic.utils.video import VideoWriter

    out = tmp_path / "clip.mp4"
    with VideoWriter(out, fps=10) as video:
        for k in range(5):
            video.append(np.full((32, 48, 3), 40 * k, dtype=np.uint8))
        assert not out.exists() and len(list(tmp_path.iterdir())) == 1
    with imageio.get_reader(out) as reader:
        assert video.frames == 5 and reader.count_frames() == 5
    with VideoWriter(tmp_path / "empty.mp4", fps=10):
        pass  # no frame: no file
    with pytest.raises(KeyboardInterrupt), VideoWriter(tmp_path / "stopped.mp4", fps=10) as video:
        video.append(np.zeros((32, 48, 3), dtype=np.uint8))
        raise KeyboardInterrupt  # Ctrl-C half-way: no half video
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clip.mp4"]
