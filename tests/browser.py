"""Headless Chromium for the tests of HTML pages (Debian's `chromium`): `Browser` loads a page from
disk, `CHECK` waits for its videos to play and its images to load and says what it found, `screenshot`
takes the page as pixels.

Chromium is driven through the DevTools protocol over `--remote-debugging-pipe` (null-terminated JSON
on file descriptors 3 and 4: the standard library only). It runs in its own session and process group
with a temporary profile, and is killed as a group at the end.
"""

from __future__ import annotations

import base64
import fcntl
import json
import os
import select
import shutil
import signal
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

import imageio.v3 as iio
import imageio_ffmpeg
import numpy as np

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
TIMEOUT = 30.0  # [s] for any one reply of the browser

# Waits for each video to load and play (or fail) and each image to load; returns what it found.
CHECK = """(async () => {
  const until = async (ok, ms) => {
    const end = Date.now() + ms;
    while (!ok() && Date.now() < end) await new Promise(r => setTimeout(r, 25));
  };
  const failed = v => v.error !== null || v.networkState === HTMLMediaElement.NETWORK_NO_SOURCE;
  const box = el => { const r = el.getBoundingClientRect();
    return [r.left + scrollX, r.top + scrollY, r.width, r.height].map(Math.round); };
  const videos = [];
  for (const v of document.querySelectorAll('video')) {
    await until(() => v.readyState >= 1 || failed(v), 10000);
    let play = 'not tried', presented = 0;
    if (!failed(v)) {
      // told of each frame decoded and handed to the compositor
      const count = (_, frame) => { presented = frame.presentedFrames; v.requestVideoFrameCallback(count); };
      v.requestVideoFrameCallback(count);
      try { await v.play(); play = 'ok'; } catch (e) { play = String(e); }
      await until(() => (v.readyState >= 3 && v.currentTime > 0.1 && presented > 1) || failed(v), 10000);
      v.pause();
    }
    v.controls = false;  // the screenshot shows the frame alone (or the empty box, if none was painted)
    videos.push({src: v.querySelector('source').getAttribute('src'), readyState: v.readyState,
      networkState: v.networkState, error: v.error && `${v.error.code} ${v.error.message}`, play,
      duration: v.duration, currentTime: v.currentTime, width: v.videoWidth, height: v.videoHeight,
      presented, box: box(v)});
  }
  const images = [];
  for (const img of document.images) {
    await until(() => img.complete, 10000);
    images.push({src: img.getAttribute('src'), complete: img.complete, naturalWidth: img.naturalWidth,
      naturalHeight: img.naturalHeight, box: box(img)});
  }
  for (let k = 0; k < 3; k++) await new Promise(r => requestAnimationFrame(r));  // the last changes drawn
  const probe = document.createElement('video');
  return JSON.stringify({videos, images, height: document.documentElement.scrollHeight,
    h264: probe.canPlayType('video/mp4; codecs="avc1.640028"')});
})()"""


class Browser:
    """Headless Chromium with one page, driven over the DevTools pipe."""

    def __init__(self) -> None:
        assert CHROMIUM is not None
        self.profile = tempfile.mkdtemp(prefix="kr5sim-chromium-")
        to_browser, self._to = os.pipe()  # the browser reads commands on fd 3 ...
        self._from, from_browser = os.pipe()  # ... and writes replies and events on fd 4
        # its ends above 4 (close-on-exec), so that the child's dup2 onto 3 and 4 clobbers neither
        to_browser, from_browser = (_above_4(fd) for fd in (to_browser, from_browser))
        flags = ["--headless", "--disable-gpu", "--remote-debugging-pipe", f"--user-data-dir={self.profile}"]
        flags += ["--no-first-run", "--no-default-browser-check", "--mute-audio", "--hide-scrollbars"]
        flags += ["--autoplay-policy=no-user-gesture-required", "--disable-background-networking"]
        if os.geteuid() == 0:
            flags.append("--no-sandbox")  # Chromium refuses to run its sandbox as root

        def pipes() -> None:  # in the child: fds 3 and 4 inheritable, the originals close on exec
            os.dup2(to_browser, 3)
            os.dup2(from_browser, 4)

        self.process = subprocess.Popen(
            [CHROMIUM, *flags, "about:blank"],
            close_fds=False,  # else fds 3 and 4 would be closed after `pipes` (the rest close on exec)
            preexec_fn=pipes,
            start_new_session=True,  # its own session and process group: killed as one at the end
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        os.close(to_browser)
        os.close(from_browser)
        self._buffer, self._id, self.events = b"", 0, []  # type: tuple[bytes, int, list[dict[str, Any]]]
        try:
            pages = [t for t in self.call("Target.getTargets")["targetInfos"] if t["type"] == "page"]
            attached = self.call("Target.attachToTarget", {"targetId": pages[0]["targetId"], "flatten": True})
            self.session = attached["sessionId"]
            self.call("Page.enable", session=self.session)
            metrics = {"width": 1280, "height": 900, "deviceScaleFactor": 1, "mobile": False}
            self.call("Emulation.setDeviceMetricsOverride", metrics, session=self.session)
        except BaseException:
            self.close()
            raise

    def _receive(self, deadline: float) -> dict[str, Any]:
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self._from], [], [], left)[0]:
                raise TimeoutError("Chromium did not answer in time")
            chunk = os.read(self._from, 1 << 20)
            if not chunk:
                raise EOFError(f"Chromium exited (status {self.process.poll()})")
            self._buffer += chunk
        message, self._buffer = self._buffer.split(b"\0", 1)
        return dict(json.loads(message))

    def call(self, method: str, params: dict[str, Any] | None = None, session: str | None = None) -> Any:
        """Send one command and return its result (events that arrive meanwhile go to `events`)."""
        self._id += 1
        message: dict[str, Any] = {"id": self._id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = session
        os.write(self._to, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + TIMEOUT
        while True:
            reply = self._receive(deadline)
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply["result"]
            self.events.append(reply)

    def open(self, page: Path) -> None:
        """Load `page` from disk (file://) and wait for its load event."""
        self.events.clear()
        self.call("Page.navigate", {"url": page.resolve().as_uri()}, session=self.session)
        deadline = time.monotonic() + TIMEOUT
        while not any(e.get("method") == "Page.loadEventFired" for e in self.events):
            self.events.append(self._receive(deadline))

    def evaluate(self, script: str) -> Any:
        params = {"expression": script, "awaitPromise": True, "returnByValue": True}
        result = self.call("Runtime.evaluate", params, session=self.session)
        assert "exceptionDetails" not in result, result["exceptionDetails"]
        return result["result"]["value"]

    def screenshot(self, height: int) -> np.ndarray:
        """The page's top `height` px (all of it, beyond the window) as an RGB image (h, w, 3)."""
        clip = {"x": 0, "y": 0, "width": 1280, "height": height, "scale": 1}
        params = {"format": "png", "captureBeyondViewport": True, "clip": clip}
        data = self.call("Page.captureScreenshot", params, session=self.session)["data"]
        return np.asarray(iio.imread(base64.b64decode(data), extension=".png"))[..., :3]

    def close(self) -> list[int]:
        """Stop Chromium: ask it, then kill its process group; returns the ids of any of its processes
        still alive after that (none, if it stopped)."""
        pid = self.process.pid
        try:
            os.write(self._to, json.dumps({"id": 0, "method": "Browser.close"}).encode() + b"\0")
            self.process.wait(timeout=5)
        except (OSError, subprocess.TimeoutExpired):
            pass
        for sig in (signal.SIGTERM, signal.SIGKILL):
            try:
                os.killpg(pid, sig)  # its helpers too (zygote, renderer, GPU and utility processes)
            except ProcessLookupError:
                break
            time.sleep(0.2)
        if self.process.poll() is None:
            self.process.wait(timeout=5)
        os.close(self._to)
        os.close(self._from)
        shutil.rmtree(self.profile, ignore_errors=True)
        return session_members(pid)


def _above_4(fd: int) -> int:
    """`fd` moved to a number above 4 (close-on-exec)."""
    high = fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 5)
    os.close(fd)
    return high


def session_members(session: int) -> list[int]:
    """Processes of the session `session` still alive (zombies are no longer running)."""
    alive = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue  # gone meanwhile
        if int(fields[3]) == session and fields[0] != "Z":  # state, ppid, pgrp, session
            alive.append(int(entry.name))
    return alive


def mp4_duration(path: Path) -> tuple[float, float]:
    """(frames / fps, fps) of an MP4 file, from its own stream (ffmpeg)."""
    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(path))
    fps = float(next(imageio_ffmpeg.read_frames(str(path)))["fps"])
    return frames / fps, fps


def region(shot: np.ndarray, box: list[int]) -> np.ndarray:
    x, y, w, h = box
    return shot[y : y + h, x : x + w]
