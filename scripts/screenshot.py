"""Save what a person sees of a `workbench review` .rrd as PNGs: rerun's web viewer served on 127.0.0.1 only,
shown in Debian's headless Chromium, driven over the DevTools protocol."""

from __future__ import annotations

import argparse
import base64
import http.server
import json
import os
import select
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.parse
import urllib.request
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

RERUN = Path(sys.executable).with_name("rerun")
# Every flag after the first line keeps a machine without network quiet: no update checks, no sync, no QUIC retries.
CHROMIUM_FLAGS = [
    "--headless", "--no-sandbox", "--remote-debugging-pipe",
    "--disable-quic", "--no-first-run", "--disable-background-networking", "--disable-component-update",
    "--disable-sync", "--disable-extensions", "--disable-default-apps", "--no-default-browser-check", "--mute-audio",
    # The page links Google Fonts, and the wasm asks GitHub for rerun's latest release and posts telemetry: no name
    # but 127.0.0.1 resolves (and no DNS query is made), so none of that leaves the machine.
    "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1",
    # No GPU here: WebGL through ANGLE's software Vulkan (SwiftShader), which Chromium now only allows when asked.
    "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    "--hide-scrollbars", "--disable-breakpad", "--disable-crash-reporter",  # and no crash reports to upload
]


CTRL, SHIFT = 2, 8  # DevTools' modifier bits


class Failure(Exception):
    """A problem worth one line to the user, not a traceback."""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def kill_group(proc: subprocess.Popen | None) -> None:
    """The viewer and Chromium both fork helpers; each was started as its own process group, so none outlives us."""
    if proc is None:
        return
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            continue
        time.sleep(0.5)  # then SIGKILL whatever of the group is still shutting down


class FileServer(http.server.ThreadingHTTPServer):
    """Hands the viewer the .rrd over HTTP. Given the file itself, `rerun --serve-web` follows it for growth and
    keeps a core busy the whole time, which starves the software renderer; served like this it loads at once."""

    def __init__(self, rrd: Path):
        class Handler(http.server.BaseHTTPRequestHandler):
            def do_GET(self) -> None:
                if self.path != "/" + rrd.name:
                    self.send_error(404)
                    return
                data = rrd.read_bytes()
                self.send_response(200)
                # The viewer's page comes from rerun's own port, so this is a cross-origin fetch.
                self.send_header("Access-Control-Allow-Origin", "*")
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(data)

            def log_message(self, *args: object) -> None:
                pass

        super().__init__(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.server_address[1]}/{rrd.name}"
        threading.Thread(target=self.serve_forever, daemon=True).start()


def start_viewer(rrd_url: str, tmp: Path) -> tuple[subprocess.Popen, str]:
    """`rerun --serve-web URL` hosts only the wasm viewer, pointed at URL, and opens no browser itself."""
    port = free_port()
    # rerun reads its analytics opt-out from a config file only: give it a private one rather than touch the user's.
    env = dict(os.environ, XDG_CONFIG_HOME=str(tmp / "config"), XDG_DATA_HOME=str(tmp / "data"))
    subprocess.run([RERUN, "analytics", "disable"], env=env, capture_output=True)
    with open(tmp / "viewer.log", "wb") as log:
        proc = subprocess.Popen([RERUN, "--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", str(port), rrd_url],
                                env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 30
    while True:
        try:
            urllib.request.urlopen(base, timeout=2).close()
            break
        except OSError:
            if proc.poll() is not None or time.monotonic() > deadline:
                raise Failure("rerun's web viewer did not start") from None
            time.sleep(0.2)
    return proc, f"{base}/?url=" + urllib.parse.quote(rrd_url, safe="")


class Browser:
    """Headless Chromium over --remote-debugging-pipe: NUL-separated JSON on fds 3 and 4, so no DevTools port."""

    def __init__(self, chromium: str, size: tuple[int, int], tmp: Path):
        to_child, self._out = os.pipe()
        self._in, from_child = os.pipe()

        def wire_fds() -> None:  # runs in the child: Chromium expects its end of the pipes as fds 3 and 4
            a, b = os.dup(to_child), os.dup(from_child)
            while a in (3, 4) or b in (3, 4):
                a, b = os.dup(a), os.dup(b)
            os.dup2(a, 3)
            os.dup2(b, 4)

        with open(tmp / "chromium.log", "wb") as log:
            self.proc = subprocess.Popen(
                [chromium, *CHROMIUM_FLAGS, f"--user-data-dir={tmp / 'profile'}", "--window-size={},{}".format(*size),
                 "about:blank"],
                stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT, close_fds=False,
                preexec_fn=wire_fds, start_new_session=True)
        os.close(to_child)
        os.close(from_child)
        self._buf, self._next_id, self.session = b"", 0, None

    def call(self, method: str, timeout: float = 120, **params: object) -> dict:
        self._next_id += 1
        msg: dict = {"id": self._next_id, "method": method, "params": params}
        if self.session:
            msg["sessionId"] = self.session
        os.write(self._out, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            while b"\0" in self._buf:
                raw, self._buf = self._buf.split(b"\0", 1)
                reply = json.loads(raw)
                if reply.get("id") == self._next_id:  # events and late replies are of no use here
                    if "error" in reply:
                        raise Failure(f"Chromium: {method}: {reply['error'].get('message')}")
                    return reply.get("result", {})
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self._in], [], [], left)[0]:
                raise Failure(f"Chromium did not answer {method} in {timeout:.0f} s")
            chunk = os.read(self._in, 1 << 20)
            if not chunk:
                raise Failure("Chromium exited")
            self._buf += chunk

    def open(self, url: str, width: int, height: int) -> None:
        target = self.call("Target.createTarget", url="about:blank")["targetId"]
        self.session = self.call("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
        self.resize(width, height)
        self.call("Page.navigate", url=url)

    def resize(self, width: int, height: int) -> None:
        self.call("Emulation.setDeviceMetricsOverride", width=width, height=height, deviceScaleFactor=1, mobile=False)

    def evaluate(self, expression: str) -> object:
        reply = self.call("Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True)
        return reply["result"].get("value")

    def screenshot(self) -> bytes:
        return base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])

    def move(self, x: float, y: float) -> None:
        self.call("Input.dispatchMouseEvent", type="mouseMoved", x=x, y=y)

    def click(self, x: float, y: float) -> None:
        self.move(x, y)  # egui only learns where the pointer is from moves
        for kind in ("mousePressed", "mouseReleased"):
            self.call("Input.dispatchMouseEvent", type=kind, x=x, y=y, button="left", clickCount=1)

    def key(self, key: str, code: int, modifiers: int = 0) -> None:
        for kind in ("rawKeyDown", "keyUp"):
            self.call("Input.dispatchKeyEvent", type=kind, key=key, code=key, windowsVirtualKeyCode=code,
                      modifiers=modifiers)
        # egui runs one shortcut per frame and drops the rest: let a frame pass (two, to be sure) before the next.
        self.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")

    def close(self) -> None:
        kill_group(self.proc)
        for fd in (self._in, self._out):
            try:
                os.close(fd)
            except OSError:
                pass


def pixels(png: bytes) -> np.ndarray:
    img = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise Failure("Chromium sent a screenshot that is not a PNG")
    return img.astype(np.float32)


def wait_for_app(browser: Browser, deadline: float) -> None:
    """The page shows HTML text until the wasm has loaded and started; index.html then sets `window._handle`."""
    while time.monotonic() < deadline:
        state = browser.evaluate("window._handle ? (window._handle.has_panicked() ? 'panic' : 'up') : 'loading'")
        if state == "panic":
            raise Failure(f"the viewer crashed: {browser.evaluate('window._handle.panic_message()')}")
        if state == "up":
            return
        time.sleep(0.5)
    raise Failure("the viewer's wasm did not start in time (see --timeout)")


def still(browser: Browser, timeout: float, nudge: Callable[[], None] | None = None) -> bytes:
    """Real time, not virtual: the wasm paints when it is ready. A frame counts once the next one matches it."""
    deadline, last = time.monotonic() + timeout, None
    while time.monotonic() < deadline:
        if nudge:
            nudge()
        png = browser.screenshot()
        img = pixels(png)
        if last is not None and img.std() > 4 and float(np.abs(img - last).mean()) < 0.05:
            return png
        last = img
        time.sleep(1)
    raise Failure("the viewer did not settle in time (see --timeout)")


def timeline_span(at_end: np.ndarray, at_start: np.ndarray) -> tuple[int, int, int]:
    """Where the time panel maps the recording, found without knowing its layout: between a frame at the end and one
    at the start, only the time cursor moves in the bottom rows of the window (the time panel's streams)."""
    h = at_end.shape[0]
    band = slice(h - 40, h - 8)
    moved = (np.abs(at_end[band] - at_start[band]) > 40).mean(axis=0) > 0.8
    cols = np.flatnonzero(moved)
    if cols.size < 2 or cols[-1] - cols[0] < 50:
        raise Failure("could not find the time panel's timeline at the bottom of the viewer")
    return int(cols[0]), int(cols[-1]), h - 24


def save(png: bytes, path: Path) -> None:
    tmp = path.with_name(f".{path.name}.part")
    tmp.write_bytes(png)
    os.replace(tmp, path)  # a reader never sees half a PNG


def parse_size(text: str) -> tuple[int, int]:
    w, _, h = text.lower().partition("x")
    try:
        return int(w), int(h)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WxH, e.g. 1600x1000, not {text!r}") from None


def capture(browser: Browser, url: str, out: Path, size: tuple[int, int], at: list[float], timeout: float) -> None:
    width, height = size
    start = time.monotonic()
    # SwiftShader's cost is per pixel and the viewer paints every frame while it loads: load in a window a sixteenth
    # the size (10x faster here), then grow it. The layout comes out the same, but for a table's column widths.
    browser.open(url, width // 4, height // 4)
    wait_for_app(browser, start + timeout)
    print(f"screenshot: the viewer's wasm started after {time.monotonic() - start:.0f} s")
    # A file plays from its start while it loads. "Go to end" (rerun 0.41: Ctrl+Shift+Right) switches to following
    # instead: the cursor waits on the newest data, and the picture stops changing once the last has arrived.
    still(browser, timeout, nudge=lambda: browser.key("ArrowRight", 39, CTRL | SHIFT))
    browser.resize(width, height)
    at_end = still(browser, timeout)
    save(at_end, out / "review_open.png")
    print(f"screenshot: loaded and drawn after {time.monotonic() - start:.0f} s: {out / 'review_open.png'}")
    # Pause, or playback would move the cursor on: "step back" (Ctrl+Left) always pauses, where Space would toggle,
    # and restart playback from the start if it had run to the end. Then "go to start" (Ctrl+Shift+Left).
    browser.key("ArrowLeft", 37, CTRL)
    browser.key("ArrowLeft", 37, CTRL | SHIFT)
    x0, x1, y = timeline_span(pixels(at_end), pixels(still(browser, timeout)))
    for frac in at:
        browser.click(x0 + frac * (x1 - x0), y)
        browser.move(width / 2, 1)  # off the time panel: no hover line, no tooltip
        path = out / f"review_t{round(frac * 100):02d}.png"
        save(still(browser, timeout), path)
        print(f"screenshot: {frac:.0%} along the timeline: {path}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("rrd", type=Path, help="the .rrd that `workbench review --out` wrote")
    ap.add_argument("--out", type=Path, default=Path("out/screenshots"), help="folder for the PNGs")
    ap.add_argument("--size", type=parse_size, default=(1600, 1000), help="window size WxH (default 1600x1000)")
    ap.add_argument("--at", type=float, nargs="*", default=[0.25, 0.5, 0.75],
                    help="fractions of the timeline to scrub to, one PNG each (default 0.25 0.5 0.75)")
    ap.add_argument("--theme", choices=["dark", "light"], help="the viewer's theme (default: the browser's)")
    ap.add_argument("--timeout", type=float, default=300,
                    help="seconds to wait for the viewer to load, and for each screenshot after (default 300)")
    ap.add_argument("--chromium", default=shutil.which("chromium") or "/usr/bin/chromium")
    args = ap.parse_args(argv)
    if not args.rrd.is_file():
        raise SystemExit(f"screenshot: no such recording: {args.rrd}")
    if not os.access(args.chromium, os.X_OK):
        raise SystemExit("screenshot: Chromium not found; install Debian's chromium: apt-get install chromium")
    if not RERUN.exists():
        raise SystemExit(f"screenshot: no rerun next to {sys.executable}; run it with the venv's python")
    if not all(0 <= f <= 1 for f in args.at):
        raise SystemExit("screenshot: --at takes fractions between 0 and 1")
    args.out.mkdir(parents=True, exist_ok=True)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))  # so that `kill` cleans up through `finally` too
    viewer = browser = files = None
    with tempfile.TemporaryDirectory(prefix="wb-screenshot-", ignore_cleanup_errors=True) as tmp_name:
        tmp = Path(tmp_name)
        try:
            files = FileServer(args.rrd.resolve())
            viewer, url = start_viewer(files.url, tmp)
            browser = Browser(args.chromium, args.size, tmp)
            theme = f"&theme={args.theme}" if args.theme else ""
            capture(browser, f"{url}&persist=false{theme}", args.out, args.size, args.at, args.timeout)
        except Failure as e:
            for log in tmp.glob("*.log"):  # the temporary folder goes; what went wrong should not
                shutil.copy(log, args.out / f"screenshot-{log.name}")
            print(f"screenshot: {e} (logs: {args.out}/screenshot-*.log)", file=sys.stderr)
            return 1
        except KeyboardInterrupt:
            return 130
        finally:
            if files:
                files.shutdown()
            if browser:
                browser.close()
            kill_group(viewer)
    return 0


if __name__ == "__main__":
    sys.exit(main())
