"""Every page of the built site and each FMU's documentation page, seen in a real browser.

Headless Chromium (Debian's package ``chromium``) is driven through the
DevTools protocol (``websocket-client``).  A page fails on a console error or
an uncaught exception, a request that fails (a missing image, stylesheet or
script), an image that did not load, or an empty body.  Screenshots of the
home page and of the FMI 2.0 plant's documentation page go to
``build/screenshots/`` (git-ignored), for a person to look at.
"""

from __future__ import annotations

import base64
import functools
import http.server
import json
import shutil
import subprocess
import tempfile
import threading
import time
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCREENSHOTS = ROOT / "build" / "screenshots"
FMUS = (
    "FurutaPendulum.fmu",
    "SmcAnnController.fmu",
    "fmi3/FurutaPendulum.fmu",
    "native/FurutaPendulum.fmu",
    "native/fmi3/FurutaPendulum.fmu",
)
MAIN_PAGE = {"2.0": "documentation/_main.html", "3.0": "documentation/index.html"}
#: What a page may take to load and settle [s] (a shared 2-core machine).
LOAD_TIMEOUT = 30
# Root needs --no-sandbox; the machine has no network, and without the
# background-networking flags Chromium floods it with refused connections.
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-default-apps",
    "--disable-extensions",
    "--mute-audio",
    "--window-size=1280,900",
    "--remote-debugging-port=0",
    "--remote-allow-origins=*",
)

_CHECK_PAGE = """(() => {
  const broken = Array.from(document.images)
      .filter(i => !i.complete || i.naturalWidth === 0).map(i => i.src);
  const body = document.body ? document.body.innerText.trim() : "";
  return JSON.stringify({broken, text: body.length, title: document.title});
})()"""


def _chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


class DevTools:
    """One page of a headless Chromium, through the DevTools protocol."""

    def __init__(self, websocket_url: str):
        import websocket

        self.ws = websocket.create_connection(
            websocket_url, timeout=LOAD_TIMEOUT, suppress_origin=True
        )
        self.next_id = 0
        self.events: list[dict] = []
        for domain in ("Page", "Runtime", "Log", "Network"):
            self.call(f"{domain}.enable")

    def call(self, method: str, **params) -> dict:
        self.next_id += 1
        self.ws.send(json.dumps({"id": self.next_id, "method": method, "params": params}))
        while True:
            message = json.loads(self.ws.recv())
            if message.get("id") == self.next_id:
                if "error" in message:
                    raise RuntimeError(f"{method}: {message['error']}")
                return message.get("result", {})
            self.events.append(message)

    def wait_for(self, event: str, timeout: float = LOAD_TIMEOUT) -> None:
        deadline = time.monotonic() + timeout
        while not any(e.get("method") == event for e in self.events):
            if time.monotonic() > deadline:
                raise TimeoutError(f"no {event} within {timeout} s")
            self.ws.settimeout(max(0.1, deadline - time.monotonic()))
            self.events.append(json.loads(self.ws.recv()))

    def settle(self, seconds: float = 0.5) -> None:
        """Collect the events of ``seconds`` more (late requests, scripts' errors)."""
        import websocket

        deadline = time.monotonic() + seconds
        while (left := deadline - time.monotonic()) > 0:
            self.ws.settimeout(left)
            try:
                self.events.append(json.loads(self.ws.recv()))
            except websocket.WebSocketTimeoutException:
                break

    def visit(self, url: str) -> dict:
        """Load ``url``; return the page's findings: problems, text length, title."""
        self.events = []
        self.call("Page.navigate", url=url)
        self.wait_for("Page.loadEventFired")
        self.settle()
        found = json.loads(
            self.call("Runtime.evaluate", expression=_CHECK_PAGE, returnByValue=True)["result"][
                "value"
            ]
        )
        found["problems"] = _problems(self.events) + [
            f"image not loaded: {src}" for src in found["broken"]
        ]
        return found

    def screenshot(self, path: Path) -> None:
        data = self.call("Page.captureScreenshot", format="png")["data"]
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(base64.b64decode(data))

    def close(self) -> None:
        self.ws.close()


def _problems(events: list[dict]) -> list[str]:
    problems = []
    for e in events:
        method, params = e.get("method"), e.get("params", {})
        if method == "Runtime.consoleAPICalled" and params.get("type") in ("error", "assert"):
            args = " ".join(str(a.get("value", a.get("description", ""))) for a in params["args"])
            problems.append(f"console.{params['type']}: {args}")
        elif method == "Runtime.exceptionThrown":
            details = params["exceptionDetails"]
            description = details.get("exception", {}).get("description") or details.get("text")
            problems.append(f"exception: {description}")
        elif method == "Log.entryAdded" and params["entry"]["level"] == "error":
            entry = params["entry"]
            problems.append(f"console error: {entry['text']} {entry.get('url', '')}".strip())
        elif method == "Network.loadingFailed" and not params.get("canceled"):
            problems.append(f"request failed: {params.get('errorText')} ({params.get('type')})")
        elif method == "Network.responseReceived" and params["response"]["status"] >= 400:
            problems.append(f"HTTP {params['response']['status']}: {params['response']['url']}")
    return problems


@pytest.fixture(scope="module")
def browser():
    exe = _chromium()
    if exe is None:
        pytest.skip("chromium is not installed (Debian: apt-get install chromium)")
    pytest.importorskip(
        "websocket", reason="websocket-client is not installed: pip install -e '.[test]'"
    )
    profile = Path(tempfile.mkdtemp(prefix="chromium-profile-"))
    process = subprocess.Popen(
        [exe, *FLAGS, f"--user-data-dir={profile}", "about:blank"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        port_file = profile / "DevToolsActivePort"
        deadline = time.monotonic() + LOAD_TIMEOUT
        while not (port_file.is_file() and len(port_file.read_text().split()) >= 2):
            if process.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError("chromium did not start its DevTools server")
            time.sleep(0.1)
        port = int(port_file.read_text().split()[0])
        import urllib.request

        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10) as r:
            pages = [t for t in json.load(r) if t["type"] == "page"]
        tools = DevTools(pages[0]["webSocketDebuggerUrl"])
        yield tools
        tools.close()
    finally:
        process.terminate()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
        shutil.rmtree(profile, ignore_errors=True)


@pytest.fixture(scope="module")
def served_site(built_site):
    """The built site over HTTP on 127.0.0.1, a free port."""

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

    handler = functools.partial(Quiet, directory=str(built_site))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}", built_site
    server.shutdown()
    server.server_close()


def _assert_page_is_good(found: dict, what: str) -> None:
    assert not found["problems"], f"{what}:\n  " + "\n  ".join(found["problems"])
    assert found["text"] > 200, f"{what}: an empty page ({found['text']} characters of text)"


@pytest.mark.slow
def test_every_page_of_the_site_loads_cleanly(browser, served_site):
    url, site = served_site
    pages = sorted(str(p.relative_to(site)) for p in site.rglob("*.html"))
    assert "index.html" in pages and len(pages) > 20
    for page in pages:
        found = browser.visit(f"{url}/{page}")
        if page == "404.html":
            # the page of a missing page: it only must not fail itself
            found["text"] = max(found["text"], 201)
        _assert_page_is_good(found, page)
        if page == "index.html":
            browser.screenshot(SCREENSHOTS / "site-home.png")


@pytest.mark.slow
@pytest.mark.parametrize("fmu", FMUS)
def test_the_fmu_documentation_page_loads_cleanly(browser, fmu, tmp_path):
    path = ROOT / "build" / fmu
    if not path.is_file():
        pytest.skip(f"{path} not built: run 'make fmu' (make test does it)")
    with zipfile.ZipFile(path) as archive:
        archive.extractall(tmp_path)
    description = (tmp_path / "modelDescription.xml").read_text(encoding="utf-8")
    version = "3.0" if 'fmiVersion="3.0"' in description else "2.0"
    page = tmp_path / MAIN_PAGE[version]
    assert page.is_file(), f"{fmu} has no {MAIN_PAGE[version]}"
    found = browser.visit(page.as_uri())
    _assert_page_is_good(found, f"{fmu}: {MAIN_PAGE[version]}")
    assert found["broken"] == [] and "tau" in page.read_text(encoding="utf-8")
    if fmu == "FurutaPendulum.fmu":
        browser.screenshot(SCREENSHOTS / "fmu-FurutaPendulum-fmi2.png")


@pytest.mark.slow
def test_a_missing_image_and_a_console_error_are_found(browser, tmp_path):
    """The check itself: a page with a broken image and an error must fail it."""
    page = tmp_path / "bad.html"
    page.write_text(
        "<!DOCTYPE html><html><head><title>bad</title></head><body>"
        + "<p>text</p>" * 50
        + "<img src='missing.png' alt='x'>"
        "<script>console.error('boom')</script></body></html>"
    )
    found = browser.visit(page.as_uri())
    assert any("missing.png" in p for p in found["problems"]), found["problems"]
    assert any("boom" in p for p in found["problems"]), found["problems"]
    empty = tmp_path / "empty.html"
    empty.write_text("<!DOCTYPE html><html><head><title>e</title></head><body> </body></html>")
    with pytest.raises(AssertionError, match="empty page"):
        _assert_page_is_good(browser.visit(empty.as_uri()), "empty.html")
