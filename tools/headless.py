"""Open an HTML file in headless Chromium and report what the page did.

Talks the DevTools protocol over ``--remote-debugging-pipe`` (file descriptors 3 and 4,
NUL-terminated JSON), so it needs nothing but the Debian ``chromium`` package and the
standard library. Used by the browser tests of the HTML reports and, as a script, to take
the README's screenshots:

    .venv/bin/python tools/headless.py REPORT.html --screenshot page.png [--element CSS]

The network is cut off (every host resolves to nothing), so a page that tries to load
anything from outside fails loudly; such requests are also listed in ``requests``.
"""

from __future__ import annotations

import argparse
import base64
import fcntl
import json
import os
import pathlib
import select
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional

# WebGL without a GPU: ANGLE on SwiftShader (software Vulkan) draws plotly's 3D scenes.
CHROMIUM_FLAGS = (
    "--headless", "--no-sandbox", "--remote-debugging-pipe", "--no-first-run",
    "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist",
    "--host-resolver-rules=MAP * ~NOTFOUND", "--disable-extensions", "--mute-audio",
    "--hide-scrollbars",
)
# Plotly draws after the load event; wait until every plot has rendered.
READY_JS = """(() => {
  const plots = [...document.querySelectorAll('.js-plotly-plot')];
  const scenes = p => Object.keys(p._fullLayout).some(k => /^scene\\d*$/.test(k));
  return plots.length > 0 && plots.every(p => p._fullLayout && !p._transitioning
                                             && (!scenes(p) || p.querySelector('canvas')));
})()"""
# What the tests check: plots, 3D scenes with a WebGL canvas, external references.
INSPECT_JS = """(() => {
  const rect = e => { const r = e.getBoundingClientRect();
    return {x: r.x + scrollX, y: r.y + scrollY, width: r.width, height: r.height}; };
  const plots = [...document.querySelectorAll('.js-plotly-plot')].map(p => ({
    id: p.id,
    types: [...new Set((p._fullData || []).map(t => t.type))],
    scenes: Object.keys(p._fullLayout || {}).filter(k => /^scene\\d*$/.test(k)),
    gl_canvases: [...p.querySelectorAll('canvas')].map(c => ({
      width: c.width, height: c.height,
      webgl: !!(c.getContext('webgl2') || c.getContext('webgl'))})),
    no_webgl: !!p.querySelector('.no-webgl'),
    rect: rect(p)}));
  const refs = [...document.querySelectorAll('[src],[href]')].map(
    e => e.getAttribute('src') || e.getAttribute('href'));
  const annotations = [...document.querySelectorAll('.js-plotly-plot .annotation-scene')].map(
    a => ({plot: a.closest('.js-plotly-plot').id, text: a.textContent, rect: rect(a)}));
  return {title: document.title, plots, refs, annotations,
          height: document.documentElement.scrollHeight,
          text: document.body.innerText};
})()"""


@dataclass
class PageResult:
    """What happened when the page was opened."""

    info: Dict[str, Any]                 # INSPECT_JS's answer
    errors: List[str]                    # uncaught exceptions, console errors, log errors
    requests: List[str]                  # URLs other than the page itself and data: URIs
    screenshot: bytes                    # PNG of the whole page
    element_shots: Dict[str, bytes] = field(default_factory=dict)  # CSS selector -> PNG


class Chromium:
    """One headless Chromium process driven over the DevTools pipe."""

    def __init__(self, executable: Optional[str] = None, timeout_s: float = 60.0):
        exe = executable or shutil.which("chromium") or shutil.which("chromium-browser")
        if exe is None:
            raise FileNotFoundError("chromium is not installed (tools/bootstrap.sh installs it)")
        self.timeout_s = timeout_s
        self._profile = tempfile.TemporaryDirectory(prefix="hybridreg-chromium-")
        # The child reads commands on fd 3 and writes answers on fd 4. Our ends of the pipes
        # are first moved to fds >= 10, so the dup2 calls in the child cannot clobber them.
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()
        child_in = fcntl.fcntl(to_browser_r, fcntl.F_DUPFD_CLOEXEC, 10)
        child_out = fcntl.fcntl(from_browser_w, fcntl.F_DUPFD_CLOEXEC, 10)
        os.close(to_browser_r)
        os.close(from_browser_w)
        # A sanitizer preload (make sanitize) is for our module, not for the browser: under
        # ASan, Chromium never answered.
        env = {key: value for key, value in os.environ.items() if key != "LD_PRELOAD"}
        try:
            self._proc = subprocess.Popen(
                [exe, *CHROMIUM_FLAGS, f"--user-data-dir={self._profile.name}", "about:blank"],
                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                env=env,
                close_fds=False,  # our fds are close-on-exec anyway (PEP 446)
                preexec_fn=lambda: (os.dup2(child_in, 3), os.dup2(child_out, 4)))
        finally:
            os.close(child_in)
            os.close(child_out)
        self._buffer = b""
        self._next_id = 0
        self.events: List[Dict[str, Any]] = []

    def close(self) -> None:
        try:
            self.send("Browser.close")
        except (OSError, RuntimeError, TimeoutError):
            pass
        try:
            self._proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()
        os.close(self._to_browser)
        os.close(self._from_browser)
        self._profile.cleanup()

    def __enter__(self) -> "Chromium":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _read_message(self, deadline: float) -> Dict[str, Any]:
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self._from_browser], [], [], left)[0]:
                raise TimeoutError("chromium did not answer in time")
            chunk = os.read(self._from_browser, 1 << 20)
            if not chunk:
                raise RuntimeError(f"chromium exited (status {self._proc.poll()})")
            self._buffer += chunk
        message, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(message)

    def send(self, method: str, session: Optional[str] = None, **params) -> Dict[str, Any]:
        """Send one command and return its result; events that arrive meanwhile are kept."""
        self._next_id += 1
        command: Dict[str, Any] = {"id": self._next_id, "method": method, "params": params}
        if session:
            command["sessionId"] = session
        os.write(self._to_browser, json.dumps(command).encode() + b"\0")
        deadline = time.monotonic() + self.timeout_s
        while True:
            message = self._read_message(deadline)
            if message.get("id") == self._next_id:
                if "error" in message:
                    raise RuntimeError(f"{method}: {message['error']}")
                return message.get("result", {})
            self.events.append(message)

    def wait_for_event(self, method: str, deadline: float) -> None:
        while not any(e.get("method") == method for e in self.events):
            self.events.append(self._read_message(deadline))

    def evaluate(self, session: str, expression: str) -> Any:
        result = self.send("Runtime.evaluate", session, expression=expression,
                           returnByValue=True)
        if "exceptionDetails" in result:
            raise RuntimeError(f"evaluating {expression[:40]!r}: {result['exceptionDetails']}")
        return result["result"].get("value")

    def open(self, path: str, width: int = 1280, height: int = 900,
             elements: tuple = ()) -> PageResult:
        """Load ``path``, wait until its plots rendered, inspect it and take screenshots."""
        url = pathlib.Path(path).resolve().as_uri()
        target = self.send("Target.createTarget", url="about:blank")["targetId"]
        session = self.send("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
        for domain in ("Page", "Runtime", "Log", "Network"):
            self.send(f"{domain}.enable", session)
        self.send("Emulation.setDeviceMetricsOverride", session, width=width, height=height,
                  deviceScaleFactor=1, mobile=False)
        self.events.clear()
        self.send("Page.navigate", session, url=url)
        deadline = time.monotonic() + self.timeout_s
        self.wait_for_event("Page.loadEventFired", deadline)
        while not self.evaluate(session, READY_JS):
            if time.monotonic() > deadline:
                raise TimeoutError(f"{path}: the plots did not finish rendering")
            time.sleep(0.1)
        # One more frame, so WebGL has presented what it drew.
        self.evaluate(session, "new Promise(r => requestAnimationFrame(() => "
                               "requestAnimationFrame(() => r(true))))")
        info = self.evaluate(session, INSPECT_JS)
        shot = self.send("Page.captureScreenshot", session, format="png",
                         captureBeyondViewport=True)
        element_shots = {}
        for css in elements:
            r = self.evaluate(session, f"""(() => {{ const e = document.querySelector({json.dumps(css)});
                if (!e) return null; e.scrollIntoView(); const r = e.getBoundingClientRect();
                return {{x: r.x + scrollX, y: r.y + scrollY, width: r.width, height: r.height}};
              }})()""")
            if r is None:
                raise ValueError(f"{path}: no element matches {css!r}")
            clip = dict(r, scale=1)
            element_shots[css] = base64.b64decode(self.send(
                "Page.captureScreenshot", session, format="png", clip=clip,
                captureBeyondViewport=True)["data"])
        self.send("Target.closeTarget", targetId=target)
        return PageResult(info=info, errors=self._errors(), requests=self._requests(url),
                          screenshot=base64.b64decode(shot["data"]),
                          element_shots=element_shots)

    def _errors(self) -> List[str]:
        out = []
        for event in self.events:
            method, params = event.get("method"), event.get("params", {})
            if method == "Runtime.exceptionThrown":
                details = params["exceptionDetails"]
                out.append(details.get("exception", {}).get("description")
                           or details.get("text", "exception"))
            elif method == "Runtime.consoleAPICalled" and params.get("type") in ("error",
                                                                                  "assert"):
                out.append(" ".join(str(a.get("value", a.get("description", "")))
                                    for a in params.get("args", [])))
            elif method == "Log.entryAdded" and params["entry"].get("level") == "error":
                out.append(params["entry"].get("text", ""))
        return out

    def _requests(self, page_url: str) -> List[str]:
        urls = [e["params"]["request"]["url"] for e in self.events
                if e.get("method") == "Network.requestWillBeSent"]
        return [u for u in urls if u != page_url and not u.startswith("data:")]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("html")
    parser.add_argument("--screenshot", required=True, metavar="PNG")
    parser.add_argument("--element", metavar="CSS", help="only this element of the page")
    parser.add_argument("--width", type=int, default=1280)
    parser.add_argument("--height", type=int, default=900)
    args = parser.parse_args()
    with Chromium() as browser:
        elements = (args.element,) if args.element else ()
        page = browser.open(args.html, args.width, args.height, elements)
    png = page.element_shots[args.element] if args.element else page.screenshot
    pathlib.Path(args.screenshot).write_bytes(png)
    for problem in page.errors + page.requests:
        print(f"{args.html}: {problem}")
    return 1 if page.errors or page.requests else 0


if __name__ == "__main__":
    raise SystemExit(main())
