"""Offscreen rendering of a clip to PNG frames (skipped where no OpenGL backend works)."""

from __future__ import annotations


import numpy as np
import pytest
from PIL import Image

from locomimic.utils.gl import gl_backend
from locomimic.motions.render import render_clip
from locomimic.motions.synth import synthesize_walk_clip


@pytest.fixture(scope="module")
def clip():
    try:
        gl_backend()
    except RuntimeError as e:
        pytest.skip(str(e))
    return synthesize_walk_clip(duration_s=3.0)


def test_renders_frames_to_a_folder(clip, tmp_path):
    out = render_clip(clip, f"{tmp_path}/frames/", width=160, height=120, frames=[0, clip.num_frames // 2])
    images = [np.asarray(Image.open(p)) for p in sorted(out.glob("frame_*.png"))]
    assert len(images) == 2
    assert all(image.shape == (120, 160, 3) for image in images)
    assert all(image.std() > 10 for image in images), "a blank frame"
    assert np.abs(images[0].astype(int) - images[1].astype(int)).mean() > 0.5, "the robot did not move"


def test_single_png_and_streamed_video(clip, tmp_path):
    import imageio.v2 as imageio

    out = render_clip(clip, tmp_path / "first.png", width=64, height=48, frames=[0])
    assert out == tmp_path / "first.png" and out.is_file()
    out = render_clip(clip, tmp_path / "walk.mp4", width=64, height=48, frames=[0, 1, 2])
    with imageio.get_reader(out) as reader:
        assert reader.count_frames() == 3
    with pytest.raises(ValueError, match=r"render='.*walk\.avi': expected a file ending in \.mp4 or \.gif"):
        render_clip(clip, tmp_path / "walk.avi", width=64, height=48, frames=[0])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["first.png", "walk.mp4"]


def test_ghost_is_drawn(clip, tmp_path):
    alone = render_clip(clip, tmp_path / "alone.png", width=160, height=120, frames=[0])
    ahead = synthesize_walk_clip(duration_s=3.0)
    ahead.body_pos_w = ahead.body_pos_w + np.array([0.0, 0.6, 0.0], dtype=np.float32)  # beside the robot
    both = render_clip(clip, tmp_path / "both.png", width=160, height=120, frames=[0], ghost=ahead)
    difference = np.abs(np.asarray(Image.open(alone), int) - np.asarray(Image.open(both), int))
    assert (difference.sum(-1) > 30).mean() > 0.01, "the ghost should cover part of the image"
