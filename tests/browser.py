"""A headless Chromium driven over the Chrome DevTools protocol, for the web viewer's tests.

    from browser import Browser, find_chromium

Debian's ``chromium`` package (``.ci/run`` installs it); WebGL runs in software (SwiftShader). The protocol's
websocket is spoken with ``websockets`` (a dependency of viser, the viewer extra).
"""

from __future__ import annotations

import base64
import itertools
import json
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
import urllib.request

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome")


def find_chromium() -> str | None:
    return next((path for name in CHROMIUM_NAMES if (path := shutil.which(name))), None)


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class Browser:
    """One headless Chromium with one page; a context manager that ends the browser's process group."""

    def __init__(self, width: int = 1280, height: int = 800):
        from websockets.sync.client import connect

        self._profile = tempfile.TemporaryDirectory(prefix="locomimic-chromium-")
        port = free_port()
        self.process = subprocess.Popen(
            [find_chromium(), "--headless=new", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
             f"--remote-debugging-port={port}", "--remote-debugging-address=127.0.0.1",
             f"--user-data-dir={self._profile.name}", f"--window-size={width},{height}", "--no-first-run",
             "--disable-extensions", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
        )
        pages = self.wait_for(lambda: self._pages(port), 30, "chromium's DevTools port")
        page = next(p for p in pages if p["type"] == "page")
        self._ws = connect(page["webSocketDebuggerUrl"], max_size=None, open_timeout=10)
        self._ids = itertools.count(1)
        self.call("Emulation.setDeviceMetricsOverride", width=width, height=height, deviceScaleFactor=1, mobile=False)

    def _pages(self, port: int) -> list | None:
        if self.process.poll() is not None:
            raise RuntimeError(f"chromium exited with status {self.process.returncode}")
        try:
            pages = json.loads(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=5).read())
        except OSError:
            return None
        return pages if any(p["type"] == "page" for p in pages) else None

    def call(self, method: str, **params) -> dict:
        """One protocol command; its result (events that arrive meanwhile are dropped)."""
        msg_id = next(self._ids)
        self._ws.send(json.dumps({"id": msg_id, "method": method, "params": params}))
        while True:
            reply = json.loads(self._ws.recv(timeout=60))
            if reply.get("id") == msg_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply["result"]

    def open(self, url: str) -> None:
        self.call("Page.navigate", url=url)

    def evaluate(self, expression: str):
        """The value of a JavaScript expression in the page."""
        result = self.call("Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True)
        return result["result"].get("value")

    def text(self) -> str:
        return self.evaluate("document.body ? document.body.innerText : ''") or ""

    def click_button(self, label: str) -> bool:
        """Click the first ``<button>`` whose text is ``label``; False when there is none."""
        return bool(self.evaluate(
            f"(() => {{ const b = [...document.querySelectorAll('button')].find(e => e.innerText.trim() === "
            f"{json.dumps(label)}); if (b) b.click(); return !!b; }})()"
        ))

    def screenshot(self):
        """The page as an ``[H, W, 3]`` uint8 array."""
        import io

        import numpy as np
        from PIL import Image

        png = base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])
        return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))

    def wait_for(self, predicate, timeout: float, what: str, poll: float = 0.25):
        """Poll ``predicate()`` until it is truthy (returned) or ``timeout`` seconds pass (an AssertionError)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if value := predicate():
                return value
            time.sleep(poll)
        raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")

    def close(self) -> None:
        try:
            self._ws.close()
        except Exception:
            pass
        if self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGTERM)  # the browser and its renderer / GPU children
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait()
        self._profile.cleanup()

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
