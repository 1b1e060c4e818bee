"""Headless Chromium for the tests, driven over the DevTools protocol on a pipe.

Debian's ``chromium`` speaks the Chrome DevTools Protocol on two inherited file descriptors
when started with ``--remote-debugging-pipe`` (it reads commands on fd 3 and writes answers
and events on fd 4, each message JSON ended by a NUL byte): the transport Playwright and
Puppeteer use, here in the standard library alone, with no driver, no websocket client and no
browser download.  The clicks are real input events (``Input.dispatchMouseEvent``), so they
go through hit testing and the page's own listeners as a person's would.

    with Chromium() as browser:
        page = browser.new_page(width=1280, height=900)
        page.goto(path.as_uri())
        page.click("#point-3")
        page.screenshot(out / "page.png")
        assert not page.errors

``page.errors`` collects every console error, uncaught exception and failed load (a missing
image is a ``Log.entryAdded`` error) of the page.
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

__all__ = ["Chromium", "Page", "DevToolsError", "find_chromium", "ensure_chromium",
           "INSTALL_COMMAND"]

# The names Debian and others give the browser, first found on PATH wins.
CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
# What the test set-up runs when the browser is missing (as root), as it does for POV-Ray.
INSTALL_COMMAND = ["apt-get", "install", "-y", "chromium"]

# Flags for a quiet, reproducible headless browser that needs no display, GPU or sandbox
# helper (the tests run as root in CI, where Chromium's sandbox refuses to start).
_FLAGS = ("--headless", "--remote-debugging-pipe", "--no-sandbox", "--disable-gpu",
          "--disable-dev-shm-usage", "--no-first-run", "--no-default-browser-check",
          "--disable-extensions", "--disable-background-networking", "--disable-sync",
          "--disable-component-update", "--mute-audio", "--hide-scrollbars",
          "--autoplay-policy=no-user-gesture-required")


class DevToolsError(RuntimeError):
    """The browser answered a command with an error, died, or did not answer in time."""


def find_chromium() -> str | None:
    """The browser's executable on PATH, or None."""
    for name in CHROMIUM_NAMES:
        found = shutil.which(name)
        if found:
            return found
    return None


def ensure_chromium() -> tuple[str | None, str]:
    """(executable, "") when Chromium is here or could be installed; (None, why) otherwise.

    As root with apt-get, a missing browser is installed from Debian, as ``make tools``
    installs POV-Ray and ffmpeg; elsewhere the reason names the command to run.
    """
    found = find_chromium()
    if found:
        return found, ""
    command = " ".join(INSTALL_COMMAND)
    if os.geteuid() != 0 or not shutil.which("apt-get"):
        return None, f"chromium is not installed (sudo apt-get update && sudo {command})"
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    for step in (["apt-get", "update"], INSTALL_COMMAND):
        result = subprocess.run(step, capture_output=True, text=True, env=env)
        if result.returncode != 0:
            tail = " ".join(result.stderr.split()[-20:])
            return None, f"chromium could not be installed ({' '.join(step)}: {tail})"
    found = find_chromium()
    return (found, "") if found else (None, f"{command} installed no chromium on PATH")


def _move_above_nine(fd: int) -> int:
    """The same open file on a descriptor >= 10 (the old one closed)."""
    moved = fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 10)
    os.close(fd)
    return moved


class Chromium:
    """One headless Chromium process with a private, temporary profile."""

    def __init__(self, executable: str | None = None, *, timeout: float = 30.0):
        self.executable = executable or find_chromium()
        if not self.executable:
            raise DevToolsError("chromium is not installed")
        self.timeout = timeout
        self._process: subprocess.Popen | None = None
        self._profile: tempfile.TemporaryDirectory | None = None
        self._to_browser = self._from_browser = -1
        self._buffer = b""
        self._next_id = 0
        self._events: list[dict] = []
        self._answers: dict[int, dict] = {}

    # --- the process -----------------------------------------------------------------------
    def start(self) -> "Chromium":
        self._profile = tempfile.TemporaryDirectory(prefix="chromium-profile-")
        commands_r, commands_w = os.pipe()
        answers_r, answers_w = os.pipe()
        # The browser expects the pipe on fds 3 and 4 exactly.  The child's ends are first
        # moved above fd 9, so that none of them is already 3 or 4, and a shell puts them in
        # place just before it becomes the browser (rather than a preexec_fn, which is unsafe
        # with threads).  Bash, because dash takes single-digit descriptors only.
        commands_r, answers_w = (_move_above_nine(fd) for fd in (commands_r, answers_w))
        script = f'exec "$@" 3<&{commands_r} 4>&{answers_w} {commands_r}<&- {answers_w}>&-'
        argv = [shutil.which("bash") or "/bin/bash", "-c", script, "bash", self.executable,
                *_FLAGS, f"--user-data-dir={self._profile.name}", "about:blank"]
        self._process = subprocess.Popen(argv, pass_fds=(commands_r, answers_w),
                                         stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                         stderr=subprocess.DEVNULL, start_new_session=True)
        os.close(commands_r)
        os.close(answers_w)
        self._to_browser, self._from_browser = commands_w, answers_r
        self.call("Browser.getVersion")
        return self

    def close(self) -> None:
        process, self._process = self._process, None
        if process is not None:
            try:
                self._send("Browser.close", {}, None)
                process.wait(timeout=5)
            except (OSError, DevToolsError, subprocess.TimeoutExpired):
                pass
            if process.poll() is None:
                # Its own process group (start_new_session): the browser and its helpers.
                try:
                    os.killpg(process.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                process.wait()
        for fd in (self._to_browser, self._from_browser):
            if fd >= 0:
                os.close(fd)
        self._to_browser = self._from_browser = -1
        if self._profile is not None:
            self._profile.cleanup()
            self._profile = None

    def __enter__(self) -> "Chromium":
        return self.start()

    def __exit__(self, *exc_info) -> None:
        self.close()

    # --- the protocol ----------------------------------------------------------------------
    def _send(self, method: str, params: dict, session: str | None) -> int:
        self._next_id += 1
        message: dict[str, Any] = {"id": self._next_id, "method": method, "params": params}
        if session:
            message["sessionId"] = session
        data = json.dumps(message).encode() + b"\0"
        while data:
            data = data[os.write(self._to_browser, data):]
        return self._next_id

    def _receive(self, deadline: float) -> bool:
        """Read what the browser has written, until ``deadline``; False when nothing came."""
        wait = max(0.0, deadline - time.monotonic())
        ready, _, _ = select.select([self._from_browser], [], [], wait)
        if not ready:
            return False
        chunk = os.read(self._from_browser, 1 << 20)
        if not chunk:
            raise DevToolsError("chromium closed its DevTools pipe (it exited)")
        self._buffer += chunk
        *messages, self._buffer = self._buffer.split(b"\0")
        for raw in messages:
            message = json.loads(raw)
            if "id" in message:
                self._answers[message["id"]] = message
            else:
                self._events.append(message)
        return True

    def call(self, method: str, session: str | None = None, **params: Any) -> dict:
        """Send one command and return its result (or raise its error)."""
        sent = self._send(method, params, session)
        deadline = time.monotonic() + self.timeout
        while sent not in self._answers:
            if not self._receive(deadline) and time.monotonic() >= deadline:
                raise DevToolsError(f"{method}: no answer within {self.timeout:.0f} s")
        answer = self._answers.pop(sent)
        if "error" in answer:
            raise DevToolsError(f"{method}: {answer['error'].get('message', answer['error'])}")
        return answer.get("result", {})

    def events(self, session: str | None = None) -> list[dict]:
        """Every event received so far (of one session), reading what is waiting first."""
        while self._receive(time.monotonic()):
            pass
        return [e for e in self._events if session is None or e.get("sessionId") == session]

    def wait_event(self, method: str, session: str | None = None, *,
                   since: int = 0, timeout: float | None = None) -> dict:
        """The first event ``method`` of ``session`` at or after index ``since`` of its
        events."""
        deadline = time.monotonic() + (timeout or self.timeout)
        while True:
            mine = [e for e in self._events if session is None or e.get("sessionId") == session]
            for event in mine[since:]:
                if event["method"] == method:
                    return event
            if not self._receive(deadline) and time.monotonic() >= deadline:
                raise DevToolsError(f"no {method} event within {timeout or self.timeout:.0f} s")

    def new_page(self, *, width: int = 1280, height: int = 900) -> "Page":
        target = self.call("Target.createTarget", url="about:blank")["targetId"]
        session = self.call("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
        page = Page(self, session)
        for domain in ("Page", "Runtime", "Log", "Network"):
            page.call(f"{domain}.enable")
        page.call("Emulation.setDeviceMetricsOverride", width=width, height=height,
                  deviceScaleFactor=1, mobile=False)
        return page


class Page:
    """One tab, attached in flat mode: every command carries its session id."""

    def __init__(self, browser: Chromium, session: str):
        self.browser = browser
        self.session = session

    def call(self, method: str, **params: Any) -> dict:
        return self.browser.call(method, self.session, **params)

    def goto(self, url: str, *, timeout: float = 30.0) -> None:
        """Navigate and wait for the load event (images, the video's metadata not
        included)."""
        since = len(self.browser.events(self.session))
        answer = self.call("Page.navigate", url=url)
        if answer.get("errorText"):
            raise DevToolsError(f"{url}: {answer['errorText']}")
        self.browser.wait_event("Page.loadEventFired", self.session, since=since,
                                timeout=timeout)

    def evaluate(self, expression: str, *, await_promise: bool = True) -> Any:
        """The value of a JavaScript expression (a promise is awaited)."""
        answer = self.call("Runtime.evaluate", expression=expression, returnByValue=True,
                           awaitPromise=await_promise, userGesture=True)
        if "exceptionDetails" in answer:
            details = answer["exceptionDetails"]
            text = details.get("exception", {}).get("description") or details.get("text")
            raise DevToolsError(f"{expression[:60]!r} threw: {text}")
        return answer["result"].get("value")

    def wait_for(self, expression: str, *, timeout: float = 15.0, poll: float = 0.05) -> Any:
        """Evaluate ``expression`` until it is truthy; return that value."""
        deadline = time.monotonic() + timeout
        while True:
            value = self.evaluate(expression)
            if value:
                return value
            if time.monotonic() >= deadline:
                raise DevToolsError(f"{expression!r} still false after {timeout:.0f} s")
            time.sleep(poll)

    def centre(self, selector: str) -> tuple[float, float]:
        """The viewport position of the middle of the element ``selector`` (scrolled into
        view)."""
        found = self.evaluate(
            f"(() => {{ const e = document.querySelector({json.dumps(selector)});"
            " if (!e) return null; e.scrollIntoView({block: 'center', inline: 'center'});"
            " const r = e.getBoundingClientRect();"
            " return [r.left + r.width / 2, r.top + r.height / 2]; })()")
        if not found:
            raise DevToolsError(f"no element matches {selector!r}")
        return found[0], found[1]

    def hover(self, selector: str) -> None:
        x, y = self.centre(selector)
        self.call("Input.dispatchMouseEvent", type="mouseMoved", x=x, y=y)

    def click(self, selector: str) -> None:
        """A left click in the middle of ``selector``, as mouse events."""
        x, y = self.centre(selector)
        self.call("Input.dispatchMouseEvent", type="mouseMoved", x=x, y=y)
        for kind in ("mousePressed", "mouseReleased"):
            self.call("Input.dispatchMouseEvent", type=kind, x=x, y=y, button="left",
                      buttons=1 if kind == "mousePressed" else 0, clickCount=1)

    def press(self, key: str, code: str, key_code: int) -> None:
        """A key press ('ArrowRight', 'ArrowRight', 39) sent to the focused element."""
        for kind in ("rawKeyDown", "keyUp"):
            self.call("Input.dispatchKeyEvent", type=kind, key=key, code=code,
                      windowsVirtualKeyCode=key_code)

    def screenshot(self, path: str | Path, *, full_page: bool = False) -> Path:
        """Write a PNG of the viewport (or of the whole page) to ``path``."""
        params: dict[str, Any] = {"format": "png"}
        if full_page:
            size = self.call("Page.getLayoutMetrics")["cssContentSize"]
            params.update(captureBeyondViewport=True,
                          clip={"x": 0, "y": 0, "width": size["width"],
                                "height": size["height"], "scale": 1})
        data = base64.b64decode(self.call("Page.captureScreenshot", **params)["data"])
        path = Path(path)
        path.write_bytes(data)
        return path

    @property
    def requests(self) -> list[str]:
        """The URL of every request the page has made so far (``data:`` URLs included)."""
        return [e["params"]["request"]["url"] for e in self.browser.events(self.session)
                if e["method"] == "Network.requestWillBeSent"]

    @property
    def errors(self) -> list[str]:
        """Every console error, uncaught exception and failed load of this page so far."""
        found = []
        for event in self.browser.events(self.session):
            method, params = event["method"], event.get("params", {})
            if method == "Runtime.consoleAPICalled" and params.get("type") in ("error",
                                                                               "assert"):
                text = " ".join(str(a.get("value", a.get("description", "")))
                                for a in params.get("args", []))
                found.append(f"console.{params['type']}: {text}")
            elif method == "Runtime.exceptionThrown":
                details = params.get("exceptionDetails", {})
                text = details.get("exception", {}).get("description") or details.get("text")
                found.append(f"uncaught: {text}")
            elif method == "Log.entryAdded" and params.get("entry", {}).get("level") == "error":
                entry = params["entry"]
                found.append(f"{entry.get('source')}: {entry.get('text')} {entry.get('url', '')}"
                             .rstrip())
        return found
