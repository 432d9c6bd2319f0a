"""Headless Debian Chromium driven over the DevTools protocol, for tests that look at a page.

The protocol runs over ``--remote-debugging-pipe`` (fd 3: commands in, fd 4: replies out,
JSON messages ended by NUL), the transport Puppeteer and Playwright use: no port is opened
and no websocket library is needed. Chromium's one-shot ``--screenshot`` flag only caught
the Rerun viewer's loading page; ``Page.captureScreenshot`` once the page has run a few
seconds shows the whole UI (WebGL under SwiftShader).
"""

from __future__ import annotations

import base64
import contextlib
import json
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

from debian import PackageUnavailable, ensure_program

CHROMIUM_NAMES = ("chromium", "chromium-browser")


class ChromiumUnavailable(RuntimeError):
    """Chromium is missing and could not be installed."""


def find_chromium() -> str | None:
    """Path of a Chromium executable on PATH, or None."""
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def ensure_chromium() -> str:
    """Chromium's path; installs Debian's ``chromium`` package with apt-get when missing.

    Raises:
        ChromiumUnavailable: apt-get is missing, fails, or installs no chromium binary.
    """
    try:
        return ensure_program(CHROMIUM_NAMES, "chromium")
    except PackageUnavailable as exc:
        raise ChromiumUnavailable(str(exc)) from exc


class HeadlessChromium:
    """One headless Chromium showing ``url``; ``screenshot`` saves a PNG of the page.

    Args:
        url: The page to open.
        width, height: Window size, px.
    """

    def __init__(self, url: str, width: int = 1400, height: int = 900) -> None:
        self._profile = tempfile.TemporaryDirectory(prefix="pdqik-chromium-")
        to_chrome_r, self._to_chrome = os.pipe()
        self._from_chrome, from_chrome_w = os.pipe()
        args = [
            ensure_chromium(),
            "--headless=new",
            "--no-sandbox",
            "--remote-debugging-pipe",
            f"--user-data-dir={self._profile.name}",
            f"--window-size={width},{height}",
            "--no-first-run",
            "--no-default-browser-check",
            "--disable-extensions",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--mute-audio",
            url,
        ]
        # Chromium expects the pipe on fds 3 and 4 exactly.
        self._proc = subprocess.Popen(
            args,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            pass_fds=(3, 4),
            preexec_fn=_dup_to_3_4(to_chrome_r, from_chrome_w),  # noqa: PLW1509 - only dup2 in the child
        )
        os.close(to_chrome_r)
        os.close(from_chrome_w)
        self._next_id = 0
        self._pending = b""
        self._session = None

    def _send(self, method: str, params: dict | None = None, session: str | None = None) -> int:
        self._next_id += 1
        message = {"id": self._next_id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = session
        os.write(self._to_chrome, json.dumps(message).encode() + b"\0")
        return self._next_id

    def call(
        self, method: str, params: dict | None = None, session: str | None = None, timeout_s: float = 30.0
    ) -> dict:
        """Sends a command and returns its result (events in between are discarded)."""
        wanted = self._send(method, params, session)
        deadline = time.monotonic() + timeout_s
        for _ in range(1_000_000):
            message = self._read_message(deadline)
            if message.get("id") == wanted:
                if "error" in message:
                    raise RuntimeError(f"DevTools {method} failed: {message['error']}")
                return message["result"]
        raise RuntimeError(f"DevTools {method}: too many messages without its answer")

    def _read_message(self, deadline: float) -> dict:
        import select

        for _ in range(1_000_000):
            if b"\0" in self._pending:
                raw, self._pending = self._pending.split(b"\0", 1)
                return json.loads(raw)
            left = deadline - time.monotonic()
            if left <= 0 or self._proc.poll() is not None:
                raise RuntimeError(
                    f"no DevTools answer from chromium in time (chromium exit code {self._proc.poll()})"
                )
            ready, _, _ = select.select([self._from_chrome], [], [], min(left, 1.0))
            if ready:
                chunk = os.read(self._from_chrome, 1 << 20)
                if not chunk:
                    raise RuntimeError("chromium closed the DevTools pipe")
                self._pending += chunk
        raise RuntimeError("DevTools pipe: message too long")

    def page_session(self) -> str:
        """The DevTools session of the opened page (attached once)."""
        if self._session is None:
            targets = self.call("Target.getTargets")["targetInfos"]
            pages = [t for t in targets if t["type"] == "page"]
            if not pages:
                raise RuntimeError(f"chromium shows no page; targets: {targets}")
            self._session = self.call(
                "Target.attachToTarget", {"targetId": pages[0]["targetId"], "flatten": True}
            )["sessionId"]
        return self._session

    def evaluate(self, expression: str):
        """The value of a JavaScript expression in the page."""
        result = self.call(
            "Runtime.evaluate", {"expression": expression, "returnByValue": True}, session=self.page_session()
        )
        return result["result"].get("value")

    def screenshot(self, path: Path) -> Path:
        """Saves a PNG of the page to ``path``."""
        data = self.call(
            "Page.captureScreenshot", {"format": "png"}, session=self.page_session(), timeout_s=60.0
        )["data"]
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(base64.b64decode(data))
        return path

    def close(self) -> None:
        """Closes the browser (bounded wait, then kill) and its profile folder."""
        with contextlib.suppress(OSError):
            self._send("Browser.close")
        try:
            self._proc.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait(timeout=10.0)
        for fd in (self._to_chrome, self._from_chrome):
            with contextlib.suppress(OSError):
                os.close(fd)
        self._profile.cleanup()

    def __enter__(self) -> HeadlessChromium:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()


def _dup_to_3_4(read_fd: int, write_fd: int):
    def prepare() -> None:
        # dup first to fds above 4 so that neither source is clobbered by the other's dup2.
        r, w = os.dup(read_fd), os.dup(write_fd)
        os.dup2(r, 3)
        os.dup2(w, 4)

    return prepare
