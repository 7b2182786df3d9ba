"""The comparison report in a real browser: headless Chromium driven over the DevTools protocol.

Chromium is Debian's ``chromium`` package; if ``/usr/bin/chromium`` is missing the test
tries ``apt-get update && apt-get install -y chromium`` once (as root) and is skipped,
with the reason, when that is not possible. The page must load from disk with no
network, no console errors and no failed resources; every image must be decoded and
every video must load its metadata, with the run's duration.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import subprocess
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from knee_testbed.cli import main

pytestmark = pytest.mark.slow  # see pyproject.toml's markers

CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--mute-audio",
    "--remote-debugging-port=0",
]

DURATION = 2.0
FPS = 10.0

_INSTALL_ATTEMPTED = Path(tempfile.gettempdir()) / "knee-testbed-chromium-install-attempted"


def find_chromium() -> str | None:
    """Path of a Chromium binary, installing Debian's package once if missing and possible."""
    for name in ("/usr/bin/chromium", "chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    if _INSTALL_ATTEMPTED.exists() or os.geteuid() != 0 or not shutil.which("apt-get"):
        return None
    _INSTALL_ATTEMPTED.touch()
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    try:
        subprocess.run(["apt-get", "update"], env=env, capture_output=True, timeout=600, check=True)
        subprocess.run(
            ["apt-get", "install", "-y", "chromium"],
            env=env,
            capture_output=True,
            timeout=900,
            check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return shutil.which("/usr/bin/chromium") or shutil.which("chromium")


class DevTools:
    """A minimal Chrome DevTools Protocol client over one browser websocket (flat sessions)."""

    def __init__(self, url: str) -> None:
        from websockets.sync.client import connect

        self._stack = contextlib.ExitStack()
        self._socket = self._stack.enter_context(connect(url, max_size=None, open_timeout=30))
        self._next_id = 0
        self.events: list[dict] = []

    def send(
        self,
        method: str,
        params: dict | None = None,
        session: str | None = None,
        timeout: float = 60.0,
    ):
        self._next_id += 1
        message = {"id": self._next_id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = session
        self._socket.send(json.dumps(message))
        deadline = time.monotonic() + timeout
        while True:
            reply = json.loads(self._socket.recv(timeout=max(0.1, deadline - time.monotonic())))
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            self.events.append(reply)

    def wait_for(self, method: str, timeout: float = 60.0, since: int = 0) -> dict:
        """The first ``method`` event from index ``since`` of ``events`` on, waiting for it."""
        for event in self.events[since:]:
            if event.get("method") == method:
                return event
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            event = json.loads(self._socket.recv(timeout=max(0.1, deadline - time.monotonic())))
            self.events.append(event)
            if event.get("method") == method:
                return event
        raise TimeoutError(method)

    def close(self) -> None:
        self._stack.close()


@contextlib.contextmanager
def chromium_session(binary: str, profile: Path) -> Iterator[DevTools]:
    process = subprocess.Popen(
        [binary, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", "about:blank"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    client = None
    try:
        port_file = profile / "DevToolsActivePort"
        deadline = time.monotonic() + 60
        while not (port_file.is_file() and len(port_file.read_text().split()) >= 2):
            if process.poll() is not None or time.monotonic() > deadline:
                pytest.skip("chromium did not start its DevTools endpoint")
            time.sleep(0.1)
        port, path = port_file.read_text().split()[:2]
        client = DevTools(f"ws://127.0.0.1:{port}{path}")
        yield client
    finally:
        if client is not None:
            with contextlib.suppress(Exception):
                client.send("Browser.close", timeout=10)
            client.close()
        try:
            process.wait(timeout=15)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


CHECK_PAGE = """
(async () => {
  const deadline = Date.now() + 30000;
  while (Date.now() < deadline &&
         !(location.protocol === 'file:' && document.readyState === 'complete')) {
    await new Promise(r => setTimeout(r, 100));
  }
  const videos = [...document.querySelectorAll('video')];
  while (Date.now() < deadline &&
         videos.some(v => v.readyState < 1 && !v.error)) {
    await new Promise(r => setTimeout(r, 100));
  }
  // Decode a frame: seek into each video and wait for it to be ready to play.
  for (const v of videos) {
    if (v.error) continue;
    v.currentTime = Math.min(0.5, v.duration / 2);
    const t0 = Date.now();
    while (v.readyState < 2 && !v.error && Date.now() - t0 < 15000) {
      await new Promise(r => setTimeout(r, 100));
    }
  }
  return JSON.stringify({
    title: document.title,
    tables: document.querySelectorAll('table').length,
    rows: document.querySelectorAll('table tbody tr').length,
    images: [...document.images].map(i => ({complete: i.complete, width: i.naturalWidth})),
    videos: videos.map(v => ({src: v.currentSrc, ready: v.readyState, duration: v.duration,
                              width: v.videoWidth, height: v.videoHeight,
                              error: v.error ? v.error.code : null})),
    errors: window.__errors || [],
  });
})()
"""

CAPTURE_ERRORS = """
window.__errors = [];
window.addEventListener('error', e => window.__errors.push(String(e.message || e.target?.src || e)), true);
const _error = console.error;
console.error = (...args) => { window.__errors.push(args.map(String).join(' ')); _error(...args); };
"""


@pytest.fixture(scope="module")
def chromium() -> str:
    pytest.importorskip("websockets", reason="the DevTools client needs the websockets package")
    binary = find_chromium()
    if binary is None:
        pytest.skip(
            "no Chromium: /usr/bin/chromium is missing and `apt-get install -y chromium` was not possible"
        )
    return binary


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("browser") / "compare"
    code = main(
        [
            "compare",
            "--controllers",
            "pid",  # one controller (and the zero baseline) keeps the test short
            "--duration",
            str(DURATION),
            "--fps",
            str(FPS),
            "--video-size",
            "320x240",
            "--out",
            str(out),
            "--quiet",
            "--jobs",
            "1",
            "--run-plots",  # each run's plot.png, embedded: the images checked
        ]
    )
    assert code == 0
    return out / "report.html"


def inspect_page(chromium: str, page: Path, profile: Path) -> tuple[dict, dict[str, list]]:
    """(the page's state from CHECK_PAGE, problems by kind) for a page opened from disk."""
    profile.mkdir(parents=True, exist_ok=True)
    with chromium_session(chromium, profile) as devtools:
        target = devtools.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = devtools.send("Target.attachToTarget", {"targetId": target, "flatten": True})[
            "sessionId"
        ]
        for domain in ("Page", "Runtime", "Log", "Network"):
            devtools.send(f"{domain}.enable", session=session)
        devtools.send(
            "Page.addScriptToEvaluateOnNewDocument", {"source": CAPTURE_ERRORS}, session=session
        )
        start = len(devtools.events)  # about:blank's own load event may be among them
        devtools.send("Page.navigate", {"url": page.as_uri()}, session=session)
        devtools.wait_for("Page.loadEventFired", since=start)
        reply = devtools.send(
            "Runtime.evaluate",
            {"expression": CHECK_PAGE, "awaitPromise": True, "returnByValue": True},
            session=session,
            timeout=90,
        )
        state = json.loads(reply["result"]["value"])
        events = list(devtools.events)

    def params(method: str) -> list[dict]:
        return [e["params"] for e in events if e.get("method") == method]

    problems = {
        "console": [
            p["args"]
            for p in params("Runtime.consoleAPICalled")
            if p["type"] in ("error", "assert")
        ],
        "exceptions": params("Runtime.exceptionThrown"),
        "log": [p["entry"] for p in params("Log.entryAdded") if p["entry"]["level"] == "error"],
        "page": state["errors"],
        "failed": params("Network.loadingFailed"),
        "remote": [
            p["request"]["url"]
            for p in params("Network.requestWillBeSent")
            if not p["request"]["url"].startswith(("file:", "data:", "about:"))
        ],
        "images": [i for i in state["images"] if not (i["complete"] and i["width"] > 0)],
        "videos": [v for v in state["videos"] if v["error"] is not None or v["ready"] < 2],
    }
    return state, {kind: found for kind, found in problems.items() if found}


def test_report_loads_in_chromium_without_errors(
    chromium: str, report: Path, tmp_path: Path
) -> None:
    state, problems = inspect_page(chromium, report, tmp_path / "profile")
    assert not problems, problems
    assert state["tables"] == 2 and state["rows"] == 4  # pid and zero: metrics, timing
    assert len(state["images"]) >= 3  # comparison.png and each run's plot.png
    assert len(state["videos"]) == 3  # comparison.mp4 and each run's video.mp4
    for video in state["videos"]:
        assert video["width"] > 0 and video["height"] > 0
        assert abs(video["duration"] - DURATION) <= 1.0 / FPS + 1e-6, video


def test_the_check_catches_a_broken_report(chromium: str, report: Path, tmp_path: Path) -> None:
    """A copy of the report without its run video and with a script error is flagged."""
    broken = tmp_path / "broken"
    shutil.copytree(report.parent, broken)
    (broken / "runs" / "pid" / "video.mp4").unlink()
    page = broken / "report.html"
    page.write_text(
        page.read_text().replace("</body>", "<script>console.error('boom')</script></body>")
    )
    _, problems = inspect_page(chromium, page, tmp_path / "profile")
    assert problems.get("videos") and problems.get("console"), problems
