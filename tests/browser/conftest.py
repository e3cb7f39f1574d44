"""What a teacher and a student see, in a real browser: Debian's chromium driven by Playwright.

Without a ``chromium`` on the path these tests are skipped, loudly; with
``PAPERLIB_BROWSER_TESTS=required`` (set by ``.ci/run``) a missing browser fails them.
Playwright's own browser download is never used: the tests launch the system's chromium
through ``executable_path``.
"""

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
REQUIRED = os.environ.get("PAPERLIB_BROWSER_TESTS") == "required"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run", "--disable-default-apps"]
#: JupyterLab's autosave interval on the test server [s].
AUTOSAVE_S = 3
# JupyterLab settings for the test server: every cell in the page (no virtual scrolling,
# so a locator finds any cell) and no news or update checks (no network, no toast).
LAB_SETTINGS = {
    "@jupyterlab/notebook-extension/tracker.jupyterlab-settings": {"windowingMode": "none"},
    "@jupyterlab/apputils-extension/notification.jupyterlab-settings":
        {"fetchNews": "false", "checkForUpdates": False},
    # autosave every few seconds (default 120 s): a test can wait past one
    "@jupyterlab/docmanager-extension/plugin.jupyterlab-settings":
        {"autosave": True, "autosaveInterval": AUTOSAVE_S},
}
_skipped = []


def _unavailable(reason):
    if REQUIRED:
        pytest.fail(f"{reason}, and PAPERLIB_BROWSER_TESTS=required", pytrace=False)
    _skipped.append(reason)
    pytest.skip(reason)


def pytest_terminal_summary(terminalreporter):
    # figures a test measured (a benchmark, not an assertion), set on the config by the test
    for line in getattr(terminalreporter.config, "paperlib_measured", []):
        terminalreporter.write_line(line, bold=True)
    if _skipped:
        bar = "!" * 78
        terminalreporter.write_line(bar, red=True, bold=True)
        terminalreporter.write_line(f"BROWSER TESTS SKIPPED: {_skipped[0]}.", red=True, bold=True)
        terminalreporter.write_line("Nothing checked what JupyterLab or the book show. Install "
                                    "Debian's chromium (apt-get install chromium) to run them.",
                                    red=True, bold=True)
        terminalreporter.write_line(bar, red=True, bold=True)


@pytest.fixture(scope="session")
def browser():
    executable = shutil.which("chromium") or shutil.which("chromium-browser")
    if executable is None:
        _unavailable("no chromium on the path")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _unavailable("Playwright for Python is not installed (it is pinned in environment.txt)")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=executable, args=CHROMIUM_ARGS)
        try:
            yield browser
        finally:
            browser.close()


class PageLog:
    """Console errors, uncaught exceptions and every URL a page requested."""

    def __init__(self, page):
        self.errors, self.requests = [], []
        page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: self.errors.append(f"uncaught: {e}"))
        page.on("request", lambda r: self.requests.append(r.url))


@pytest.fixture
def page(browser):
    context = browser.new_context(viewport={"width": 1400, "height": 1000})
    page = context.new_page()
    page.log = PageLog(page)
    try:
        yield page
    finally:
        context.close()


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _request(url, token, method="GET", timeout=5):
    request = urllib.request.Request(url, method=method,
                                     headers={"Authorization": f"token {token}"})
    with urllib.request.urlopen(request, timeout=timeout) as r:
        return r.status


class Lab:
    """A JupyterLab server started by ``make lab`` on a copy of the notebooks."""

    def __init__(self, root, port, token):
        self.root, self.port, self.token = root, port, token
        self.base = f"http://127.0.0.1:{port}"
        self.autosave_s = AUTOSAVE_S

    def kernel_idle(self, name, timeout=90):
        """Wait until the server's kernel for notebook ``name`` has started and is idle."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            request = urllib.request.Request(f"{self.base}/api/sessions",
                                             headers={"Authorization": f"token {self.token}"})
            with urllib.request.urlopen(request, timeout=5) as r:
                sessions = json.loads(r.read())
            if any(s["path"].endswith(name) and s["kernel"]["execution_state"] == "idle"
                   for s in sessions):
                return
            time.sleep(0.3)
        raise AssertionError(f"no idle kernel for {name} after {timeout} s")

    def url(self, path="lab"):
        sep = "&" if "?" in path else "?"
        return f"{self.base}/{path}{sep}token={self.token}"


@pytest.fixture(scope="module")
def lab(browser, tmp_path_factory):
    """JupyterLab on 127.0.0.1, a free port and a token, serving a copy of notebooks/.

    Started with ``make lab`` (the README's command) from the venv running the tests,
    so the test also checks that target; stopped, with its kernels, when the module ends.
    """
    tmp = tmp_path_factory.mktemp("lab")
    root = tmp / "notebooks"
    shutil.copytree(ROOT / "notebooks", root,
                    ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
    settings = tmp / "settings"
    for name, value in LAB_SETTINGS.items():
        (settings / name).parent.mkdir(parents=True, exist_ok=True)
        (settings / name).write_text(json.dumps(value))
    port, token = _free_port(), os.urandom(16).hex()
    env = dict(os.environ, PAPERLIB_FIGURES=str(tmp / "figures"))
    command = ["make", "--no-print-directory", "-C", str(ROOT), "lab", f"VENV={sys.prefix}",
               f"LAB_DIR={root}", f"LAB_PORT={port}", f"LAB_TOKEN={token}",
               f"LAB_ARGS=--LabApp.user_settings_dir={settings} "
               f"--LabApp.workspaces_dir={tmp / 'ws'} "
               # a fresh trust database: a notebook this machine once ran and saved is
               # trusted in the global one, and JupyterLab would then try the stored
               # widget view (model not found) instead of the stored picture
               "--NotebookNotary.db_file=:memory:"]
    log = (tmp / "lab.log").open("w")
    server = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=env,
                              start_new_session=True)
    lab = Lab(root, port, token)
    try:
        deadline = time.monotonic() + 120
        while True:
            try:
                if _request(f"{lab.base}/api/status", token) == 200:
                    break
            except (urllib.error.URLError, ConnectionError, TimeoutError):
                pass
            if server.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError("JupyterLab did not answer:\n" + (tmp / "lab.log").read_text())
            time.sleep(0.5)
        yield lab
    finally:
        try:                                  # shuts the kernels down too
            _request(f"{lab.base}/api/shutdown", token, method="POST")
            server.wait(timeout=30)
        except Exception:
            pass
        if server.poll() is None:
            os.killpg(server.pid, signal.SIGTERM)
            try:
                server.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(server.pid, signal.SIGKILL)
                server.wait()
        log.close()
