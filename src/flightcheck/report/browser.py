"""A page opened in headless Chromium, driven over the DevTools protocol on a pipe.

``open_page`` starts the system's Chromium (Debian's ``chromium``) with
``--remote-debugging-pipe``: the protocol runs over two file descriptors, so nothing listens on
any port. The page's network is off (``Network.emulateNetworkConditions`` offline, and every
host name resolves to nothing); every request the page makes is recorded, so a test can say that
none left the file. It waits until the page's script says its plots are drawn, then reports the
console errors and uncaught exceptions, the paint timings, what it was asked to evaluate, and
writes a screenshot if asked. The tests, the benchmark and ``report --screenshot`` use it.
"""

from __future__ import annotations

import base64
import contextlib
import json
import os
import select
import shutil
import subprocess
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
READY_JS = (  # loaded, and its script has drawn every plot (a page without plots has no script)
    "document.readyState === 'complete' && (document.documentElement.hasAttribute('data-plots')"
    " || !document.getElementById('fc-data'))"
)
_TIMINGS_JS = """JSON.stringify({
  paint: Object.fromEntries(performance.getEntriesByType('paint').map(e => [e.name, e.startTime])),
  dom: performance.getEntriesByType('navigation')[0].domContentLoadedEventEnd,
  plots: window.flightcheckReport ? window.flightcheckReport.done : null,
  errors: window.flightcheckReport ? window.flightcheckReport.errors : [],
})"""


class BrowserError(RuntimeError):
    """Chromium is missing, did not start, or the page did not get ready in time."""


def find_chromium() -> str | None:
    """The Chromium executable: ``$FLIGHTCHECK_CHROMIUM``, else the first on ``PATH``."""
    given = os.environ.get("FLIGHTCHECK_CHROMIUM")
    if given:
        return given if shutil.which(given) else None
    return next((p for p in map(shutil.which, CANDIDATES) if p), None)


@dataclass(frozen=True)
class PageVisit:
    """What opening a page showed."""

    url: str
    errors: tuple[str, ...]  # console errors, uncaught exceptions, failed plots
    requests: tuple[str, ...]  # every URL the page asked for (itself first)
    first_paint_ms: float | None  # first contentful paint, from the start of navigation
    plots_ms: float | None  # when the page's script had drawn every plot
    values: tuple[Any, ...]  # the results of ``evaluate``, in order
    wall_s: float  # from navigation to ready, as this process saw it


class _Pipe:
    """The DevTools protocol over Chromium's pipe: JSON messages separated by NUL bytes."""

    def __init__(self, exe: str, width: int, height: int) -> None:
        self.profile = tempfile.mkdtemp(prefix="flightcheck-chromium-")
        to_child, self._w = os.pipe()
        self._r, from_child = os.pipe()
        args = [
            exe, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
            "--no-default-browser-check", "--disable-background-networking",
            "--disable-component-update", "--disable-sync", "--disable-extensions",
            "--disable-default-apps", "--mute-audio", "--hide-scrollbars",
            "--host-resolver-rules=MAP * ~NOTFOUND", f"--user-data-dir={self.profile}",
            f"--window-size={width},{height}", "--remote-debugging-pipe", "about:blank",
        ]  # fmt: skip

        def fds() -> None:  # in the child: the protocol's fds are 3 (in) and 4 (out)
            a, b = os.dup(to_child), os.dup(from_child)
            os.dup2(a, 3)
            os.dup2(b, 4)

        try:
            self.proc = subprocess.Popen(
                args,
                preexec_fn=fds,  # only dup2 calls between fork and exec
                close_fds=False,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        finally:
            os.close(to_child)
            os.close(from_child)
        self._buf = b""
        self._id = 0
        self.events: list[dict[str, Any]] = []

    def call(self, method: str, params: dict[str, Any] | None = None, *,
             session: str | None = None, timeout_s: float = 30.0) -> dict[str, Any]:  # fmt: skip
        self._id += 1
        msg: dict[str, Any] = {"id": self._id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._w, json.dumps(msg).encode() + b"\0")
        end = time.monotonic() + timeout_s
        while True:
            reply = self._next(end)
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise BrowserError(f"{method}: {reply['error'].get('message', reply['error'])}")
                result: dict[str, Any] = reply.get("result", {})
                return result
            self.events.append(reply)

    def wait(self, seconds: float) -> None:
        """Collect events for ``seconds``."""
        end = time.monotonic() + seconds
        with contextlib.suppress(TimeoutError):
            while True:
                self.events.append(self._next(end))

    def _next(self, end: float) -> dict[str, Any]:
        while b"\0" not in self._buf:
            left = end - time.monotonic()
            if left <= 0:
                raise TimeoutError
            readable, _, _ = select.select([self._r], [], [], left)
            if readable:
                chunk = os.read(self._r, 1 << 20)
                if not chunk:
                    raise BrowserError("chromium closed the DevTools pipe (did it start?)")
                self._buf += chunk
        line, _, self._buf = self._buf.partition(b"\0")
        message: dict[str, Any] = json.loads(line)
        return message

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self.call("Browser.close", timeout_s=5.0)
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        os.close(self._w)
        os.close(self._r)
        shutil.rmtree(self.profile, ignore_errors=True)


def _errors(events: Sequence[dict[str, Any]]) -> list[str]:
    out = []
    for e in events:
        method, p = e.get("method"), e.get("params", {})
        if method == "Runtime.exceptionThrown":
            d = p.get("exceptionDetails", {})
            out.append(f"exception: {d.get('exception', {}).get('description') or d.get('text')}")
        elif method == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
            words = (str(a.get("value", a.get("description"))) for a in p["args"])
            out.append("console: " + " ".join(words))
        elif method == "Log.entryAdded" and p["entry"].get("level") == "error":
            out.append(f"log: {p['entry'].get('text')} {p['entry'].get('url', '')}".rstrip())
    return out


def open_page(
    path: str | os.PathLike[str],
    *,
    evaluate: Sequence[str] = (),
    screenshot: str | os.PathLike[str] | None = None,
    width: int = 1400,
    height: int = 1000,
    full_page: bool = False,
    timeout_s: float = 60.0,
    chromium: str | None = None,
) -> PageVisit:
    """Open ``path`` from ``file://`` offline, wait for its plots, report what happened."""
    exe = chromium or find_chromium()
    if exe is None:
        raise BrowserError("no Chromium found (Debian: apt-get install chromium)")
    url = Path(path).resolve().as_uri()
    pipe = _Pipe(exe, width, height)
    try:
        target = pipe.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        s = pipe.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        for domain in ("Runtime", "Log", "Page", "Network"):
            pipe.call(f"{domain}.enable", session=s)
        offline = {"offline": True, "latency": 0, "downloadThroughput": -1, "uploadThroughput": -1}
        pipe.call("Network.emulateNetworkConditions", offline, session=s)
        t0 = time.monotonic()
        pipe.call("Page.navigate", {"url": url}, session=s)
        while not _ready(pipe, s):
            if time.monotonic() - t0 > timeout_s:
                raise BrowserError(f"{url}: the page's plots were not drawn in {timeout_s:g} s")
            pipe.wait(0.05)
        wall = time.monotonic() - t0
        timings = json.loads(_value(pipe, s, _TIMINGS_JS))
        values = tuple(_value(pipe, s, js) for js in evaluate)
        if screenshot is not None:
            params: dict[str, Any] = {"format": "png"}
            if full_page:
                params["captureBeyondViewport"] = True
                size = pipe.call("Page.getLayoutMetrics", session=s)["cssContentSize"]
                params["clip"] = {"x": 0, "y": 0, "width": size["width"],
                                  "height": size["height"], "scale": 1}  # fmt: skip
            png = pipe.call("Page.captureScreenshot", params, session=s)["data"]
            Path(screenshot).write_bytes(base64.b64decode(png))
        pipe.wait(0.1)  # late console messages
    finally:
        pipe.close()
    requests = [
        e["params"]["request"]["url"]
        for e in pipe.events
        if e.get("method") == "Network.requestWillBeSent"
    ]
    return PageVisit(
        url=url,
        errors=tuple(_errors(pipe.events) + [f"plot: {e}" for e in timings["errors"]]),
        requests=tuple(requests),
        first_paint_ms=timings["paint"].get("first-contentful-paint"),
        plots_ms=timings["plots"],
        values=values,
        wall_s=wall,
    )


def _ready(pipe: _Pipe, session: str) -> bool:
    """Whether the page's script has drawn its plots (False while the page is still loading:
    the evaluation may land in the document being replaced)."""
    try:
        return bool(_value(pipe, session, READY_JS))
    except BrowserError:
        return False


def _value(pipe: _Pipe, session: str, expression: str) -> Any:
    reply = pipe.call(
        "Runtime.evaluate", {"expression": expression, "returnByValue": True}, session=session
    )
    if "exceptionDetails" in reply:
        raise BrowserError(f"evaluate {expression[:60]!r}: {reply['exceptionDetails'].get('text')}")
    return reply["result"].get("value")
