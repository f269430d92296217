"""fetch_lafan1 against a local HTTP server: download, cache, convert, and clear failures."""

from __future__ import annotations

import functools
import http.server
import socket
import threading
from pathlib import Path

import numpy as np
import pytest

from locomimic.cli.motion import main as motion_cli
from locomimic.motions.fetch import MotionFetchError, fetch_lafan1
from locomimic.motions.formats import MotionFormatError, load_npz
from locomimic.robots.unitree_g1 import JOINT_NAMES


def write_clip_csv(path: Path, num_frames: int = 16, num_columns: int = 36) -> None:
    """A small retargeted-G1-style clip at 30 fps: the pelvis walks forward, the knees swing."""
    t = np.arange(num_frames) / 30.0
    table = np.zeros((num_frames, 36))
    table[:, 0] = 0.5 * t
    table[:, 2] = 0.78
    table[:, 6] = 1.0  # quaternion x y z w = identity
    table[:, 7 + JOINT_NAMES.index("left_knee_joint")] = 0.4 + 0.2 * np.sin(2 * t)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savetxt(path, table[:, :num_columns], delimiter=",", fmt="%.6f")


@pytest.fixture
def server(tmp_path):
    """Serves ``tmp_path/www`` on 127.0.0.1; yields (base_url, www folder, list of requested paths)."""
    www = tmp_path / "www"
    www.mkdir()
    requests: list[str] = []

    class Handler(http.server.SimpleHTTPRequestHandler):
        def do_GET(self):
            requests.append(self.path)
            super().do_GET()

        def log_message(self, *args):
            pass

    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(Handler, directory=str(www)))
    thread = threading.Thread(target=httpd.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}/datasets/lafan1", www, requests
    httpd.shutdown()
    httpd.server_close()
    thread.join()


def test_fetch_downloads_converts_and_caches(server, tmp_path):
    base_url, www, requests = server
    write_clip_csv(www / "datasets" / "lafan1" / "g1" / "walk1_subject1.csv")
    cache = tmp_path / "cache"
    npz = fetch_lafan1("walk1_subject1", cache_dir=cache, base_url=base_url)
    assert requests == ["/datasets/lafan1/g1/walk1_subject1.csv"]
    assert npz.parent == cache and (cache / "walk1_subject1.csv").is_file()
    assert sorted(p.name for p in cache.iterdir()) == ["walk1_subject1.csv", "walk1_subject1_50fps.npz"]  # no temp files
    clip = load_npz(npz)
    assert clip.fps == 50.0 and clip.num_frames == 26 and clip.joint_names == list(JOINT_NAMES)  # 0.5 s at 50 fps
    np.testing.assert_allclose(clip.body_lin_vel_w[:, clip.body_names.index("pelvis"), 0], 0.5, atol=1e-4)
    # a second call is served from the cache
    assert fetch_lafan1("walk1_subject1", cache_dir=cache, base_url=base_url) == npz
    assert len(requests) == 1
    # another frame rate converts the cached CSV again, without downloading
    assert load_npz(fetch_lafan1("walk1_subject1", cache_dir=cache, base_url=base_url, output_fps=30)).fps == 30.0
    assert len(requests) == 1


def test_fetch_reads_url_and_cache_from_the_environment(server, tmp_path, monkeypatch):
    base_url, www, _ = server
    write_clip_csv(www / "datasets" / "lafan1" / "g1" / "dance2.csv")
    monkeypatch.setenv("LOCOMIMIC_LAFAN1_URL", base_url)
    monkeypatch.setenv("LOCOMIMIC_CACHE", str(tmp_path / "root"))
    assert fetch_lafan1("dance2") == tmp_path / "root" / "lafan1" / "dance2_50fps.npz"


def test_fetch_404_names_the_url(server, tmp_path, capsys):
    base_url, _, _ = server
    cache = tmp_path / "cache"
    with pytest.raises(MotionFetchError, match=rf"could not download {base_url}/g1/missing\.csv: HTTP 404"):
        fetch_lafan1("missing", cache_dir=cache, base_url=base_url)
    assert not any(cache.iterdir()), "a failed download left a file behind"
    assert motion_cli(["fetch", "lafan1", "missing", "--cache", str(cache), "--url", base_url]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{base_url}/g1/missing.csv: HTTP 404" in err


def test_fetch_rejects_a_bad_download(server, tmp_path):
    base_url, www, _ = server
    write_clip_csv(www / "datasets" / "lafan1" / "g1" / "short.csv", num_columns=35)
    cache = tmp_path / "cache"
    with pytest.raises(MotionFormatError, match=rf"downloaded {base_url}/g1/short\.csv .*expected 36 columns.*found 35"):
        fetch_lafan1("short", cache_dir=cache, base_url=base_url)
    assert not any(cache.iterdir())


def test_fetch_connection_refused_and_bad_names(tmp_path):
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    url = f"http://127.0.0.1:{port}"
    with pytest.raises(MotionFetchError, match=rf"could not download {url}/g1/walk\.csv"):
        fetch_lafan1("walk", cache_dir=tmp_path, base_url=url, timeout_s=5)
    with pytest.raises(MotionFetchError, match="expected a clip name"):
        fetch_lafan1("../walk", cache_dir=tmp_path, base_url=url)


def test_cli_fetch(server, tmp_path, capsys):
    base_url, www, _ = server
    write_clip_csv(www / "datasets" / "lafan1" / "g1" / "run1.csv")
    assert motion_cli(["fetch", "lafan1", "run1", "--cache", str(tmp_path / "c"), "--url", base_url]) == 0
    assert capsys.readouterr().out.strip() == str(tmp_path / "c" / "run1_50fps.npz")
