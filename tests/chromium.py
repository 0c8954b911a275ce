"""Headless Chromium for the viewer's browser tests: one page, screenshots over DevTools.

Debian's ``chromium`` runs headless with SwiftShader (software WebGL), so the web viewer's
WebAssembly page draws the scene on a machine without a GPU or a display. The page is loaded
once and kept open (it stays the viewer's controller), and :meth:`Chromium.screenshot` takes
PNGs of it at chosen moments through the DevTools protocol (``websockets``, which MuJoCo
Studio depends on).
"""

from __future__ import annotations

import base64
import io
import json
import os
import resource
import shutil
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path

import numpy as np
from PIL import Image
from websockets.sync.client import connect

CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
INSTALL_HINT = ("run `make browser` (it finds one, or installs Debian's chromium with apt-get), "
                "or set MJWORM_CHROMIUM to a Chromium binary")


def find_chromium() -> str | None:
    """The path of a Chromium binary ($MJWORM_CHROMIUM first), or None."""
    given = os.environ.get("MJWORM_CHROMIUM")
    if given:
        return given if Path(given).is_file() else None
    for name in CANDIDATES:
        path = shutil.which(name)
        if path:
            return path
    return None


def unlimited_memory() -> None:
    """``preexec_fn`` of the browser: lift the suite's soft address-space limit (tests/conftest.py)
    to the hard one, since Chromium reserves far more address space than it uses."""
    resource.setrlimit(resource.RLIMIT_AS, (resource.getrlimit(resource.RLIMIT_AS)[1],) * 2)


class Chromium:
    """A headless Chromium with one page; use as a context manager."""

    def __init__(self, binary: str, width: int = 1200, height: int = 800) -> None:
        self.profile = tempfile.mkdtemp(prefix="mjworm-chromium-")
        args = [binary, "--headless=new", "--use-angle=swiftshader",
                "--enable-unsafe-swiftshader", "--remote-debugging-port=0",
                f"--user-data-dir={self.profile}", f"--window-size={width},{height}",
                "--no-first-run", "--no-default-browser-check", "--mute-audio",
                "about:blank"]
        if os.geteuid() == 0:
            args.insert(1, "--no-sandbox")
        self.process = subprocess.Popen(args, stdout=subprocess.DEVNULL,
                                        stderr=subprocess.DEVNULL, preexec_fn=unlimited_memory)
        self.port = self._devtools_port()
        page = next(t for t in self._targets() if t["type"] == "page")
        self._connection = connect(page["webSocketDebuggerUrl"], max_size=None,
                                   open_timeout=30)
        self.socket = self._connection.__enter__()
        self._id = 0

    def _devtools_port(self) -> int:
        marker = Path(self.profile) / "DevToolsActivePort"
        for _ in range(600):  # Chromium writes it once it listens
            if marker.is_file() and marker.read_text().strip():
                return int(marker.read_text().split()[0])
            if self.process.poll() is not None:
                raise RuntimeError(f"chromium exited with code {self.process.returncode}")
            time.sleep(0.05)
        raise RuntimeError("chromium did not open its DevTools port")

    def _targets(self) -> list[dict]:
        with urllib.request.urlopen(f"http://127.0.0.1:{self.port}/json") as response:
            return json.load(response)

    def call(self, method: str, **params) -> dict:
        """One DevTools command; its result."""
        self._id += 1
        self.socket.send(json.dumps({"id": self._id, "method": method, "params": params}))
        while True:
            message = json.loads(self.socket.recv(timeout=120))
            if message.get("id") == self._id:
                if "error" in message:
                    raise RuntimeError(f"{method}: {message['error']}")
                return message.get("result", {})

    def open(self, url: str) -> None:
        """Load ``url`` in the page."""
        self.call("Page.enable")
        self.call("Page.navigate", url=url)

    def screenshot(self) -> np.ndarray:
        """The page as an RGB image (H, W, 3)."""
        data = self.call("Page.captureScreenshot", format="png")["data"]
        return np.asarray(Image.open(io.BytesIO(base64.b64decode(data))).convert("RGB"))

    def close(self) -> None:
        """Stop the browser and remove its profile."""
        try:
            self._connection.__exit__(None, None, None)
        finally:
            self.process.terminate()
            try:
                self.process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
            shutil.rmtree(self.profile, ignore_errors=True)

    def __enter__(self) -> Chromium:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def main(argv: list[str] | None = None) -> int:
    """``python tests/chromium.py URL FILE.png [--wait S] [--size WxH]``: a screenshot of the
    page once it has drawn (a plain ``chromium --screenshot`` takes it at once, while the
    page still says "Downloading model 0%")."""
    import argparse

    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("url")
    parser.add_argument("file", type=Path)
    parser.add_argument("--wait", type=float, default=15.0,
                        help="seconds between opening the page and the screenshot")
    parser.add_argument("--size", default="1200x800", help="window size, WxH px")
    args = parser.parse_args(argv)
    binary = find_chromium()
    if binary is None:
        parser.error(f"no Chromium found: {INSTALL_HINT}")
    width, height = (int(v) for v in args.size.lower().split("x"))
    with Chromium(binary, width=width, height=height) as browser:
        browser.open(args.url)
        time.sleep(args.wait)
        Image.fromarray(browser.screenshot()).save(args.file)
    print(args.file)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
