"""Choosing and opening a live viewer: every refusal (an unknown name, the missing extra, a port in use, no
display) is one line, said before the env is built."""

from __future__ import annotations

import socket

from locomimic.utils.config import ConfigError

VIEWERS = ("none", "web", "native")
"""``viewer=``: none (the rollout as it always ran), web (viser, in a browser), native (MuJoCo's window)."""
EXTRA = 'pip install -e ".[viewer]"'
"""What installs the web viewer's dependency (viser)."""


def port_in_use(host: str, port: int) -> bool:
    """Whether a server listens on ``host:port`` (a port that a closed server left in TIME_WAIT is free, as for
    viser, which binds with SO_REUSEADDR)."""
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind((host, port))
        except OSError:
            return True
    return False


def check_viewer(name: str, host: str = "127.0.0.1", port: int = 8080) -> str:
    """``name`` when that viewer can open here; else a :class:`ConfigError` saying why and what to do."""
    if name not in VIEWERS:
        raise ConfigError(f"viewer={name!r}: expected one of {', '.join(VIEWERS)}")
    if name == "web":
        try:
            import viser  # noqa: F401
        except ImportError:
            raise ConfigError(f"viewer=web needs viser, the viewer extra: {EXTRA}") from None
        if isinstance(port, bool) or not isinstance(port, int) or not 1 <= port <= 65535:
            raise ConfigError(f"port={port!r}: expected a TCP port, 1 to 65535")
        if port_in_use(host, port):
            raise ConfigError(f"port={port}: in use on {host} (another viewer?); pick a free one, e.g. port={port + 1}")
    if name == "native":
        from locomimic.viewer.native import display_problem

        problem = display_problem()
        if problem:
            raise ConfigError(f"viewer=native: {problem}; use viewer=web (a browser) or video=out.mp4")
    return name


def open_viewer(name: str, env, host: str = "127.0.0.1", port: int = 8080):
    """The viewer ``name`` (checked by :func:`check_viewer`) on ``env``; prints where it is."""
    if name == "web":
        from locomimic.viewer.web import WebViewer

        try:
            viewer = WebViewer(env, host, port)
        except OSError as e:  # taken while the env was built
            raise ConfigError(f"port={port}: {e}") from None
        print(f"viewer: {viewer.url} (Ctrl-C stops)", flush=True)
        return viewer
    from locomimic.viewer.native import NativeViewer

    return NativeViewer(env)
