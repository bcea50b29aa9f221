"""Notebook 03's panel rendered in a real browser: a JupyterLab server started here (loopback, random
port, token), headless Chromium driven over the DevTools protocol runs the notebook's panel cell in a
live kernel, and the screenshot must show the figure and the sliders."""

from __future__ import annotations

import base64
import json
import os
import secrets
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
from repo_paths import NOTEBOOKS, REPO

from fjr_symbolic.gains import paper_gains

NB03 = NOTEBOOKS / "03_gain_tuning.ipynb"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser") or "chromium"
BUDGET = 240.0
"""Upper bound on the whole test [s] (server start, kernel start, first compile, render)."""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait(what: str, probe: Callable[[], object], deadline: float, every: float = 0.25) -> object:
    last: object = None
    while time.monotonic() < deadline:
        try:
            last = probe()
            if last:
                return last
        except AssertionError:
            raise
        except Exception as exc:  # noqa: BLE001 - a probe failing means "not yet"
            last = exc
        time.sleep(every)
    raise AssertionError(f"timed out waiting for {what} (last: {last!r})")


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


def _panel_notebook(root: Path) -> Path:
    """Notebook 03 up to and including its first code cell (the panel's three lines)."""
    nbformat = pytest.importorskip("nbformat")
    nb = nbformat.read(NB03, as_version=4)
    first = next(i for i, c in enumerate(nb.cells) if c.cell_type == "code")
    nb.cells = nb.cells[:first + 1]
    path = root / "panel.ipynb"
    nbformat.write(nb, path)
    return path


@pytest.fixture
def jupyter(tmp_path: Path, fresh_cache: Path) -> Iterator[tuple[str, str, Path]]:
    """A JupyterLab server on 127.0.0.1 (random free port, a token), stopped in teardown: (base url, token, root)."""
    pytest.importorskip("jupyterlab")
    root = tmp_path / "root"
    root.mkdir()
    _panel_notebook(root)
    port, token = _free_port(), secrets.token_hex(16)
    settings = tmp_path / "settings" / "@jupyterlab" / "apputils-extension"
    settings.mkdir(parents=True)
    (settings / "notification.jupyterlab-settings").write_text('{"fetchNews": "false"}')
    env = {**os.environ, "JUPYTER_CONFIG_DIR": str(tmp_path / "cfg"), "JUPYTER_DATA_DIR": str(tmp_path / "data"),
           "JUPYTERLAB_SETTINGS_DIR": str(tmp_path / "settings"), "JUPYTER_RUNTIME_DIR": str(tmp_path / "rt"),
           "IPYTHONDIR": str(tmp_path / "ipy"), "MPLBACKEND": "Agg",
           "PYTHONPATH": os.pathsep.join([str(REPO),
                                          *filter(None, [os.environ.get("PYTHONPATH")])])}
    log = open(tmp_path / "jupyter.log", "w")  # noqa: SIM115 - closed in teardown
    server = subprocess.Popen(
        [sys.executable, "-m", "jupyterlab", "--no-browser", "--ip=127.0.0.1", f"--port={port}",
         "--ServerApp.port_retries=0", f"--IdentityProvider.token={token}", f"--ServerApp.root_dir={root}",
         "--LabApp.expose_app_in_browser=True", f"--LabApp.workspaces_dir={tmp_path / 'ws'}",
         "--LabApp.news_url=", "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate",
         "--ServerApp.terminals_enabled=False", *(["--allow-root"] if os.geteuid() == 0 else [])],
        stdout=log, stderr=subprocess.STDOUT, env=env)
    base = f"http://127.0.0.1:{port}"
    try:
        def up() -> bool:
            if server.poll() is not None:
                raise AssertionError(f"the Jupyter server exited: {(tmp_path / 'jupyter.log').read_text()[-2000:]}")
            return urllib.request.urlopen(f"{base}/api/status?token={token}", timeout=5).status == 200

        _wait("the Jupyter server", up, time.monotonic() + 90)
        yield base, token, root
    finally:
        _stop(server)
        log.close()


class DevTools:
    """The smallest Chrome DevTools protocol client: one page, commands in order."""

    def __init__(self, url: str) -> None:
        import websocket

        self.ws = websocket.create_connection(url, timeout=60, suppress_origin=True)
        self.next_id = 0

    def __call__(self, method: str, **params: object) -> dict:
        self.next_id += 1
        self.ws.send(json.dumps({"id": self.next_id, "method": method, "params": params}))
        while True:
            msg = json.loads(self.ws.recv())
            if msg.get("id") == self.next_id:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg["result"]

    def js(self, expression: str) -> object:
        out = self("Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in out:
            raise RuntimeError(out["exceptionDetails"])
        return out["result"].get("value")

    def close(self) -> None:
        self.ws.close()


@pytest.fixture
def browser(tmp_path: Path) -> Iterator[DevTools]:
    """Headless Chromium with a DevTools port on loopback, its own profile, stopped in teardown."""
    pytest.importorskip("websocket")
    profile = tmp_path / "profile"
    proc = subprocess.Popen(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic",
         f"--user-data-dir={profile}", "--remote-debugging-address=127.0.0.1", "--remote-debugging-port=0",
         "--window-size=1500,1100", "about:blank"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    client = None
    try:
        port_file = profile / "DevToolsActivePort"
        port = _wait("Chromium's DevTools port", lambda: port_file.exists() and port_file.read_text().split()[0],
                     time.monotonic() + 60)
        targets = _wait("a page target", lambda: [t for t in json.load(urllib.request.urlopen(
            f"http://127.0.0.1:{port}/json/list", timeout=5)) if t["type"] == "page"], time.monotonic() + 30)
        client = DevTools(targets[0]["webSocketDebuggerUrl"])
        client("Emulation.setDeviceMetricsOverride", width=1500, height=1100, deviceScaleFactor=1, mobile=False)
        yield client
    finally:
        if client is not None:
            client.close()
        _stop(proc)


def _coloured_pixels(img: np.ndarray) -> int:
    """Pixels of saturated colour: the plot lines (JupyterLab's text and the widgets are mostly grey)."""
    return int(np.count_nonzero(img.max(axis=2) - img.min(axis=2) > 0.35))


@pytest.mark.slow
@pytest.mark.needs_chromium
def test_notebook_03_panel_renders_in_headless_chromium(jupyter, browser, tmp_path):
    base, token, _ = jupyter
    deadline = time.monotonic() + BUDGET
    browser("Page.enable")
    browser("Page.navigate", url=f"{base}/lab/tree/panel.ipynb?token={token}")
    _wait("the notebook in JupyterLab", lambda: browser.js(
        "!!(window.jupyterapp && document.querySelector('.jp-Notebook .jp-CodeCell'))"), deadline)
    notebook = ("Array.from(window.jupyterapp.shell.widgets('main'))"
                ".find(w => w.sessionContext && w.context && w.context.path === 'panel.ipynb')")
    _wait("an idle kernel", lambda: browser.js(f"{notebook}?.sessionContext?.session?.kernel?.status") == "idle",
          deadline)
    before = browser.js("document.querySelectorAll('.widget-slider').length")
    browser.js(f"(() => {{ const nb = {notebook}; window.jupyterapp.shell.activateById(nb.id);"
               " return window.jupyterapp.commands.execute('notebook:run-all-cells').then(() => true); })()")
    # the panel's figure is a widget Image holding the PNG of the Agg canvas; wait until it is decoded
    rect = _wait("the panel's figure", lambda: browser.js(
        "(() => { const img = document.querySelector('.jp-OutputArea img.widget-image');"
        " if (!img || !img.complete || img.naturalWidth === 0) return null;"
        " img.scrollIntoView(); const r = img.getBoundingClientRect();"
        " return {x: r.x, y: r.y, w: r.width, h: r.height, nw: img.naturalWidth}; })()"), deadline)
    sliders = browser.js("document.querySelectorAll('.jp-OutputArea .widget-slider').length")
    run = (f"(code) => {{ const k = {notebook}.sessionContext.session.kernel; let out = '';"
           " const f = k.requestExecute({code}); f.onIOPub = m => { if (m.header.msg_type === 'stream')"
           " out += m.content.text; if (m.header.msg_type === 'error') out += 'ERROR ' + m.content.evalue; };"
           " return f.done.then(() => out); }")
    # the browser rendered the sliders without moving them: the kernel still holds the paper's gains, exactly
    shown = json.loads(browser.js(f"({run})('import json; print(json.dumps(Out[1].values()))')"))
    want = paper_gains(2).pbc_lse
    assert shown["Kp[1]"] == want.Kp[0] and shown["S[1]"] == want.S[0] and shown["KH"] == want.KH, shown
    assert (shown["qd[1]"], shown["qd[2]"]) == (0.6, 0.5)
    readouts = browser.js("Array.from(document.querySelectorAll('.jp-OutputArea .widget-readout'))"
                          ".map(e => e.innerText || e.textContent)")
    assert float(readouts[0]) == want.Kp[0] and float(readouts[4]) == want.S[0], readouts  # 4 significant digits
    # a change in the kernel (what a slider event does) reaches the browser as a new figure
    src = browser.js("document.querySelector('.jp-OutputArea img.widget-image').src")
    assert browser.js(f"({run})('Out[1].set(\"Kp[1]\", 30.0); print(Out[1].gains().Kp[0])')").strip() == "30.0"
    _wait("the redrawn figure", lambda: browser.js(
        "document.querySelector('.jp-OutputArea img.widget-image').src") != src, deadline)
    assert browser.js("Array.from(document.querySelectorAll('.jp-OutputArea .widget-readout'))"
                      ".map(e => e.innerText || e.textContent)")[0] == "30.00"  # the slider moved too
    src = browser.js("document.querySelector('.jp-OutputArea img.widget-image').src")
    browser.js(f"({run})('Out[1].reset()')")
    _wait("the paper's gains again", lambda: browser.js(
        "document.querySelector('.jp-OutputArea img.widget-image').src") != src, deadline)
    errors = browser.js("document.querySelectorAll('.jp-OutputArea-output[data-mime-type=\"application/"
                        "vnd.jupyter.stderr\"]').length")
    time.sleep(1.0)  # let the page paint
    rect = browser.js("(() => { const r = document.querySelector('.jp-OutputArea img.widget-image')"
                      ".getBoundingClientRect(); return {x: r.x, y: r.y, w: r.width, h: r.height}; })()")
    shot = tmp_path / "panel.png"  # kept in the pytest tmp dir for a failed run
    shot.write_bytes(base64.b64decode(browser("Page.captureScreenshot", format="png")["data"]))
    import matplotlib.image as mpimg
    img = mpimg.imread(shot)[..., :3]
    assert before == 0 and sliders >= 15, (before, sliders)   # 13 gains + 2 set points, rendered by the widget JS
    assert errors == 0
    x0, y0 = max(int(rect["x"]), 0), max(int(rect["y"]), 0)
    x1, y1 = min(int(rect["x"] + rect["w"]), img.shape[1]), min(int(rect["y"] + rect["h"]), img.shape[0])
    assert x1 - x0 > 300 and y1 - y0 > 200, rect
    inside = _coloured_pixels(img[y0:y1, x0:x1])
    outside = _coloured_pixels(img) - inside
    # the figure's lines are the saturated colour of the page: C0 blue and C1 orange both present
    figure = img[y0:y1, x0:x1]
    blue = np.count_nonzero((figure[..., 2] > 0.55) & (figure[..., 0] < 0.35))
    orange = np.count_nonzero((figure[..., 0] > 0.85) & (figure[..., 2] < 0.25) & (figure[..., 1] > 0.35))
    assert inside > 2000 and blue > 500 and orange > 500, (inside, blue, orange)
    # the figure is where the plot colours are: JupyterLab's chrome is blue too, but nothing of it is C1
    # orange, so nearly all orange pixels of the page lie in the figure's image
    page_orange = np.count_nonzero((img[..., 0] > 0.85) & (img[..., 2] < 0.25) & (img[..., 1] > 0.35))
    assert orange >= 0.9 * page_orange, (orange, page_orange, inside, outside)
    if os.environ.get("FJR_PANEL_SCREENSHOT"):  # docs/panel.png: the output area of the panel cell
        box = browser.js("(() => { const r = document.querySelector('.jp-OutputArea-output').getBoundingClientRect();"
                         " return [r.x, r.y, r.width, r.height]; })()")
        from PIL import Image
        x, y, w, h = (round(v) for v in box)
        Image.open(shot).crop((x, max(y, 0), x + w, y + h)).save(os.environ["FJR_PANEL_SCREENSHOT"])
