"""Drive headless Chromium over the Chrome DevTools Protocol on a pipe; check a page as a user sees it.

No dependency beyond the standard library: Chromium started with ``--remote-debugging-pipe``
reads NUL-terminated JSON commands on its fd 3 and writes NUL-terminated JSON replies and events
on its fd 4 (``os.posix_spawn`` maps two pipes onto those descriptors, so no Python code runs
between fork and exec). Every wait has a deadline: a hung or crashed browser raises
:class:`BrowserError` (with the tail of Chromium's log) instead of hanging the caller.

:meth:`Browser.check_page` opens one page in a fresh tab 1400 CSS pixels wide and returns a
:class:`PageCheck`: console errors, uncaught exceptions, error log entries, every image's
``naturalWidth``, the page's ``scrollWidth`` (and the elements that stick out), every
``src``/``href``/``srcset``/``poster`` reference and every resource the page fetched.
:func:`problems` turns that into precise failure messages against a results root.
"""

from __future__ import annotations

import base64
import errno
import json
import os
import select
import shutil
import signal
import tempfile
import time
import urllib.parse
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["Browser", "BrowserError", "PageCheck", "VIEWPORT_WIDTH", "find_chromium", "problems"]

VIEWPORT_WIDTH = 1400
VIEWPORT_HEIGHT = 1000
COMMAND_TIMEOUT = 30.0   # seconds for any one DevTools command or event
LAUNCH_TIMEOUT = 30.0
PAGE_TIMEOUT = 45.0      # navigate + load + checks of one page
SCREENSHOT_MAX_HEIGHT = 16000

CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable", "chrome",
              "headless_shell")


def find_chromium() -> str | None:
    """``$RAYLAB_CHROMIUM`` if set, else the first of :data:`CANDIDATES` on ``PATH``, else None."""
    explicit = os.environ.get("RAYLAB_CHROMIUM")
    if explicit:
        return shutil.which(explicit) or (explicit if os.access(explicit, os.X_OK) else None)
    for name in CANDIDATES:
        found = shutil.which(name)
        if found:
            return found
    return None


class BrowserError(RuntimeError):
    """The browser failed to start, crashed, hung past a deadline, or answered with an error."""


def _high_fd(fd: int) -> int:
    """A close-on-exec duplicate of ``fd`` numbered >= 10 (so mapping onto 3 and 4 cannot clash)."""
    import fcntl

    high = fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 10)
    os.close(fd)
    return high


class Browser:
    """One headless Chromium process, spoken to over ``--remote-debugging-pipe``.

    Use as a context manager, or call :meth:`close`. A command that times out marks the
    browser dead: every later call fails at once instead of waiting again.
    """

    def __init__(self, executable: str | None = None, *, extra_args: tuple[str, ...] = ()):
        executable = executable or find_chromium()
        if executable is None:
            raise BrowserError("no Chromium found (set RAYLAB_CHROMIUM or install chromium)")
        self.executable = executable
        self._dir = Path(tempfile.mkdtemp(prefix="raylab-chromium-"))
        self.log_path = self._dir / "chromium.log"
        self._buffer = b""
        self._next_id = 0
        self._events: list[dict[str, Any]] = []
        self._dead: str | None = None
        self.pid: int | None = None
        args = [
            executable, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
            "--no-first-run", "--no-default-browser-check", "--disable-background-networking",
            "--disable-component-update", "--disable-sync", "--disable-extensions",
            "--disable-default-apps", "--mute-audio", "--hide-scrollbars",
            f"--window-size={VIEWPORT_WIDTH},{VIEWPORT_HEIGHT}",
            f"--user-data-dir={self._dir / 'profile'}", "--remote-debugging-pipe", *extra_args,
            "about:blank",
        ]
        to_browser_r, to_browser_w = os.pipe()
        from_browser_r, from_browser_w = os.pipe()
        to_browser_r, from_browser_w = _high_fd(to_browser_r), _high_fd(from_browser_w)
        log_fd = os.open(self.log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_CLOEXEC, 0o644)
        try:
            self.pid = os.posix_spawn(
                executable, args, dict(os.environ),
                file_actions=[
                    (os.POSIX_SPAWN_OPEN, 0, os.devnull, os.O_RDONLY, 0),
                    (os.POSIX_SPAWN_DUP2, log_fd, 1),
                    (os.POSIX_SPAWN_DUP2, log_fd, 2),
                    (os.POSIX_SPAWN_DUP2, to_browser_r, 3),
                    (os.POSIX_SPAWN_DUP2, from_browser_w, 4),
                ],
                setsid=True,  # its own process group: close() ends the browser and its children only
            )
        except OSError as exc:
            for fd in (to_browser_r, to_browser_w, from_browser_r, from_browser_w, log_fd):
                os.close(fd)
            shutil.rmtree(self._dir, ignore_errors=True)
            raise BrowserError(f"cannot start {executable}: {exc}") from None
        for fd in (to_browser_r, from_browser_w, log_fd):
            os.close(fd)
        self._write_fd, self._read_fd = to_browser_w, from_browser_r
        try:
            self.version = self.send("Browser.getVersion", timeout=LAUNCH_TIMEOUT)
        except BrowserError:
            self.close()
            raise

    # ------------------------------------------------------------------ protocol plumbing

    @property
    def dead(self) -> bool:
        """True once the browser hung, crashed or was closed: every later call fails at once."""
        return self._dead is not None

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def log_tail(self, lines: int = 15) -> str:
        """The last lines Chromium wrote on stdout/stderr."""
        try:
            text = self.log_path.read_text(errors="replace")
        except OSError:
            return ""
        return "\n".join(text.splitlines()[-lines:])

    def _fail(self, message: str) -> BrowserError:
        self._dead = message
        tail = self.log_tail()
        return BrowserError(message + (f"\nChromium's log ({self.log_path}):\n{tail}" if tail else ""))

    def _read_message(self, deadline: float) -> dict[str, Any]:
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                raise self._fail("timed out waiting for the browser")
            ready, _, _ = select.select([self._read_fd], [], [], left)
            if not ready:
                continue
            chunk = os.read(self._read_fd, 1 << 20)
            if not chunk:
                raise self._fail("the browser closed its DevTools pipe (crashed or exited)")
            self._buffer += chunk
        raw, _, self._buffer = self._buffer.partition(b"\0")
        return json.loads(raw)

    def send(self, method: str, params: dict[str, Any] | None = None, *, session: str | None = None,
             timeout: float = COMMAND_TIMEOUT) -> dict[str, Any]:
        """Send one command and return its ``result``; events that arrive meanwhile are kept."""
        if self._dead:
            raise BrowserError(f"the browser is unusable: {self._dead}")
        self._next_id += 1
        message: dict[str, Any] = {"id": self._next_id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = session
        data = json.dumps(message).encode() + b"\0"
        try:
            while data:
                data = data[os.write(self._write_fd, data):]
        except OSError as exc:
            if exc.errno in (errno.EPIPE, errno.EBADF):
                raise self._fail(f"cannot send {method}: the browser is gone") from None
            raise
        deadline = time.monotonic() + timeout
        while True:
            try:
                reply = self._read_message(deadline)
            except BrowserError as exc:
                raise BrowserError(f"{method}: {exc}") from None
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise BrowserError(f"{method} failed: {reply['error']}")
                return reply.get("result", {})
            if "method" in reply:
                self._events.append(reply)

    def wait_event(self, method: str, *, session: str | None = None,
                   timeout: float = COMMAND_TIMEOUT) -> dict[str, Any]:
        """Wait for (and consume) the first event ``method`` of ``session``."""
        deadline = time.monotonic() + timeout
        while True:
            for i, event in enumerate(self._events):
                if event["method"] == method and event.get("sessionId") == session:
                    return self._events.pop(i)["params"]
            if self._dead:
                raise BrowserError(f"the browser is unusable: {self._dead}")
            try:
                reply = self._read_message(deadline)
            except BrowserError as exc:
                raise BrowserError(f"waiting for {method}: {exc}") from None
            if "method" in reply:
                self._events.append(reply)

    def take_events(self, session: str) -> list[dict[str, Any]]:
        """Remove and return every event received so far for ``session``."""
        mine = [e for e in self._events if e.get("sessionId") == session]
        self._events = [e for e in self._events if e.get("sessionId") != session]
        return mine

    def close(self) -> None:
        """Ask the browser to close, then end its process group; remove its profile."""
        if self.pid is not None:
            if not self._dead:
                try:
                    self.send("Browser.close", timeout=5)
                except BrowserError:
                    pass
                deadline = time.monotonic() + 5
                while time.monotonic() < deadline:  # exited? (WNOWAIT: not reaped, so its id stays ours)
                    try:
                        if os.waitid(os.P_PID, self.pid, os.WEXITED | os.WNOHANG | os.WNOWAIT):
                            break
                    except ChildProcessError:
                        break
                    time.sleep(0.05)
            try:  # the group of the browser we started (setsid): its renderers and helpers
                os.killpg(self.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
            try:
                os.waitpid(self.pid, 0)
            except ChildProcessError:
                pass
            self.pid = None
            for fd in (self._write_fd, self._read_fd):
                try:
                    os.close(fd)
                except OSError:
                    pass
            self._dead = self._dead or "closed"
        shutil.rmtree(self._dir, ignore_errors=True)

    # ------------------------------------------------------------------ pages

    def check_page(self, path: str | os.PathLike, *, screenshot: str | os.PathLike | None = None,
                   full_page: bool = True, timeout: float = PAGE_TIMEOUT) -> PageCheck:
        """Open ``path`` (a local HTML file) in a new tab 1400 px wide and measure it.

        Parameters
        ----------
        path : path-like
            The page.
        screenshot : path-like, optional
            Write a PNG screenshot here (the whole page with ``full_page``, else the viewport).
        timeout : float
            Seconds for the whole page: navigation, load, images, checks, screenshot.
        """
        path = Path(path).resolve()
        url = path.as_uri()
        deadline = time.monotonic() + timeout

        def left() -> float:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise self._fail(f"{path}: the page took more than {timeout:.0f} s")
            return min(remaining, COMMAND_TIMEOUT)

        target = self.send("Target.createTarget", {"url": "about:blank"}, timeout=left())["targetId"]
        session = self.send("Target.attachToTarget", {"targetId": target, "flatten": True},
                            timeout=left())["sessionId"]
        try:
            for method in ("Page.enable", "Runtime.enable", "Log.enable"):
                self.send(method, session=session, timeout=left())
            self.send("Emulation.setDeviceMetricsOverride",
                      {"width": VIEWPORT_WIDTH, "height": VIEWPORT_HEIGHT, "deviceScaleFactor": 1,
                       "mobile": False}, session=session, timeout=left())
            self.take_events(session)  # whatever about:blank said
            nav = self.send("Page.navigate", {"url": url}, session=session, timeout=left())
            check = PageCheck(path=path, url=url)
            if nav.get("errorText"):
                check.navigation_error = nav["errorText"]
                return check
            self.wait_event("Page.loadEventFired", session=session, timeout=left())
            measured = self.send("Runtime.evaluate",
                                 {"expression": _MEASURE_JS, "awaitPromise": True, "returnByValue": True},
                                 session=session, timeout=left())
            if "exceptionDetails" in measured:
                raise BrowserError(f"{path}: the checker's script failed: {measured['exceptionDetails']}")
            values = measured["result"]["value"]
            check.base_uri = values["baseURI"]
            check.scroll_width = values["scrollWidth"]
            check.overflowing = values["overflowing"]
            check.images = values["images"]
            check.references = values["references"]
            check.resources = values["resources"]
            check.title = values["title"]
            if screenshot is not None:
                self._screenshot(session, Path(screenshot), full_page=full_page, timeout=left)
            for event in self.take_events(session):
                check.add_event(event["method"], event["params"])
            return check
        finally:
            if not self._dead:  # else the error that killed it is on its way up
                self.send("Target.closeTarget", {"targetId": target}, timeout=10)

    def _screenshot(self, session: str, out: Path, *, full_page: bool, timeout) -> None:
        params: dict[str, Any] = {"format": "png"}
        if full_page:
            metrics = self.send("Page.getLayoutMetrics", session=session, timeout=timeout())
            size = metrics.get("cssContentSize") or metrics["contentSize"]
            params["clip"] = {"x": 0, "y": 0, "width": max(VIEWPORT_WIDTH, size["width"]),
                              "height": min(size["height"], SCREENSHOT_MAX_HEIGHT), "scale": 1}
            params["captureBeyondViewport"] = True
        data = self.send("Page.captureScreenshot", params, session=session, timeout=timeout())["data"]
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_bytes(base64.b64decode(data))


# Runs in the page after its load event: make lazy images load, wait (bounded) for every image
# to settle and two frames to render, then measure.
_MEASURE_JS = r"""
(async () => {
  const imgs = Array.from(document.images);
  for (const img of imgs) { if (img.loading === "lazy") img.loading = "eager"; }
  const settle = img => img.complete ? Promise.resolve() : new Promise(done => {
    img.addEventListener("load", done, {once: true});
    img.addEventListener("error", done, {once: true});
  });
  await Promise.race([Promise.all(imgs.map(settle)), new Promise(done => setTimeout(done, 10000))]);
  await new Promise(done => requestAnimationFrame(() => requestAnimationFrame(done)));
  await new Promise(done => setTimeout(done, 50));
  const short = v => (v && v.length > 120) ? v.slice(0, 100) + "...(" + v.length + " chars)" : v;
  const describe = el => {
    let d = el.tagName.toLowerCase();
    if (el.id) d += "#" + el.id;
    if (typeof el.className === "string" && el.className.trim()) d += "." + el.className.trim().split(/\s+/).join(".");
    return d;
  };
  const limit = document.documentElement.clientWidth;
  const overflowing = [];
  for (const el of document.body ? document.body.getElementsByTagName("*") : []) {
    const r = el.getBoundingClientRect();
    if (r.right > limit + 0.5 && r.width > 0) {
      // only the outermost sticking-out element of a subtree
      let p = el.parentElement, inside = false;
      while (p && p !== document.body) {
        if (p.getBoundingClientRect().right > limit + 0.5) { inside = true; break; }
        p = p.parentElement;
      }
      if (!inside) overflowing.push({element: describe(el), right: Math.round(r.right), width: Math.round(r.width)});
      if (overflowing.length >= 10) break;
    }
  }
  const refs = [];
  const attrs = ["src", "href", "xlink:href", "srcset", "poster", "data", "action", "background"];
  for (const el of document.getElementsByTagName("*")) {
    for (const a of el.attributes) {
      if (!attrs.includes(a.name.toLowerCase())) continue;
      if (a.name.toLowerCase() === "srcset") {
        for (const part of a.value.split(",")) {
          const u = part.trim().split(/\s+/)[0];
          if (u) refs.push({element: describe(el), attribute: "srcset", value: u});
        }
      } else {
        refs.push({element: describe(el), attribute: a.name, value: a.value});
      }
    }
  }
  return {
    title: document.title,
    baseURI: document.baseURI,
    scrollWidth: document.documentElement.scrollWidth,
    overflowing,
    images: imgs.map(img => ({src: short(img.getAttribute("src") || ""), alt: img.alt,
                              dataFile: img.getAttribute("data-file"),
                              naturalWidth: img.naturalWidth, complete: img.complete})),
    references: refs,
    resources: performance.getEntriesByType("resource").map(e => e.name),
  };
})()
"""


@dataclass
class PageCheck:
    """What :meth:`Browser.check_page` saw on one page."""

    path: Path
    url: str
    title: str = ""
    base_uri: str = ""
    navigation_error: str | None = None
    scroll_width: int = 0
    overflowing: list[dict[str, Any]] = field(default_factory=list)
    images: list[dict[str, Any]] = field(default_factory=list)
    references: list[dict[str, str]] = field(default_factory=list)
    resources: list[str] = field(default_factory=list)
    console_errors: list[str] = field(default_factory=list)
    exceptions: list[str] = field(default_factory=list)
    log_errors: list[str] = field(default_factory=list)

    def add_event(self, method: str, params: dict[str, Any]) -> None:
        if method == "Runtime.consoleAPICalled" and params.get("type") in ("error", "assert"):
            args = params.get("args", [])
            text = " ".join(str(a.get("value", a.get("description", a.get("type", "")))) for a in args)
            frame = (params.get("stackTrace") or {}).get("callFrames") or [{}]
            where = f" ({frame[0].get('url', '')}:{frame[0].get('lineNumber', 0) + 1})" if frame[0] else ""
            self.console_errors.append(f"console.{params['type']}: {text}{where}")
        elif method == "Runtime.exceptionThrown":
            details = params.get("exceptionDetails", {})
            description = (details.get("exception") or {}).get("description") or details.get("text", "")
            where = details.get("url") or ""
            self.exceptions.append(f"{description.splitlines()[0] if description else 'exception'} "
                                   f"({where}:{details.get('lineNumber', 0) + 1}:"
                                   f"{details.get('columnNumber', 0) + 1})")
        elif method == "Log.entryAdded":
            entry = params.get("entry", {})
            if entry.get("level") == "error":
                url = f" [{entry['url']}]" if entry.get("url") else ""
                self.log_errors.append(f"{entry.get('source', 'log')}: {entry.get('text', '')}{url}")


def _shorten(value: str, n: int = 100) -> str:
    return value if len(value) <= n else value[:n] + f"...({len(value)} chars)"


def reference_problem(value: str, base_uri: str, root: Path) -> str | None:
    """Why the reference ``value`` (as written in a page at ``base_uri``) is not a file in ``root``.

    ``data:`` URIs and in-page ``#anchors`` are fine (None). Anything with a scheme (``http:``,
    ``file:``, ``javascript:``, ...) or a network path (``//host``), an absolute path, a path that
    leaves ``root`` and a path to nothing (or to a folder) is a problem.
    """
    raw = value.strip()
    if not raw or raw.startswith("#"):
        return None if raw else "an empty reference"
    if raw.lower().startswith("data:"):
        return None
    parsed = urllib.parse.urlsplit(raw)
    if parsed.scheme and len(parsed.scheme) > 1:  # one letter: a Windows drive, below
        return f"an absolute URL ({parsed.scheme}:), not a relative path"
    if raw.startswith("//") or raw.startswith("\\\\"):
        return "a network path, not a relative path"
    if raw.startswith("/") or raw.startswith("\\") or (len(raw) > 1 and raw[1] == ":"):
        return "an absolute path, not a relative one"
    target_url = urllib.parse.urljoin(base_uri, raw)
    target = urllib.parse.urlsplit(target_url)
    if target.scheme != "file":
        return f"resolves to {target_url}, not to a local file"
    target_path = Path(urllib.request.url2pathname(target.path)).resolve()
    try:
        target_path.relative_to(root.resolve())
    except ValueError:
        return f"resolves to {target_path}, outside the results folder {root}"
    if not target_path.exists():
        return f"resolves to {target_path}, which does not exist"
    if not target_path.is_file():
        return f"resolves to {target_path}, a folder, not a file"
    return None


def problems(check: PageCheck, root: str | os.PathLike, *, max_width: int = VIEWPORT_WIDTH) -> list[str]:
    """Every failed check of one page, one precise line each (empty: the page is fine).

    Parameters
    ----------
    check : PageCheck
    root : path-like
        The results folder every reference must stay inside.
    max_width : int
        The widest ``document.documentElement.scrollWidth`` allowed, in CSS pixels.
    """
    root = Path(root)
    page = _page_name(check.path, root)
    out: list[str] = []
    if check.navigation_error:
        return [f"{page}: cannot open it: {check.navigation_error}"]
    out += [f"{page}: console error: {e}" for e in check.console_errors]
    out += [f"{page}: uncaught exception: {e}" for e in check.exceptions]
    out += [f"{page}: error logged: {e}" for e in check.log_errors]
    for i, img in enumerate(check.images):
        if not img["naturalWidth"]:
            name = img.get("dataFile") or img.get("alt") or ""
            out.append(f"{page}: image {i + 1} of {len(check.images)} did not load (naturalWidth 0): "
                       f"src={_shorten(img['src'])!r}" + (f" ({name})" if name else ""))
    if check.scroll_width > max_width:
        wide = ", ".join(f"{o['element']} (right edge at {o['right']} px, {o['width']} px wide)"
                         for o in check.overflowing[:5])
        out.append(f"{page}: {check.scroll_width} px wide (document.documentElement.scrollWidth) in a "
                   f"{max_width} px window" + (f"; sticking out: {wide}" if wide else ""))
    for ref in check.references:
        why = reference_problem(ref["value"], check.base_uri or check.url, root)
        if why:
            out.append(f"{page}: <{ref['element']} {ref['attribute']}={_shorten(ref['value'])!r}>: {why}")
    for resource in check.resources:
        why = reference_problem(resource, check.url, root) if not resource.startswith("file:") else \
            _file_url_problem(resource, root)
        if why:
            out.append(f"{page}: fetched {_shorten(resource)}: {why}")
    return out


def _file_url_problem(url: str, root: Path) -> str | None:
    path = Path(urllib.request.url2pathname(urllib.parse.urlsplit(url).path)).resolve()
    try:
        path.relative_to(root.resolve())
    except ValueError:
        return f"outside the results folder {root}"
    return None if path.is_file() else "no such file"


def _page_name(path: Path, root: Path) -> str:
    try:
        return str(path.resolve().relative_to(root.resolve()))
    except ValueError:
        return str(path)
