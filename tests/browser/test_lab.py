"""Browser test of the live path: JupyterLab opens the chapters as notebooks and runs them.

It starts JupyterLab on ``notebooks/`` as ``make lab`` does (jupytext's notebook viewer
for ``.md``, autosave off), on a free loopback port, with its home, config, data,
runtime, settings and workspace folders and its checkpoints in a temporary folder, and
``COMPANION_PROFILE=ci`` in the server's environment (the kernel inherits it). In
headless Chromium it opens chapter 01, runs every cell and waits for a figure (an
``<img>`` in an output); then it opens chapter 02, runs it, moves the explorer's first
slider with the keyboard and waits for the figure to change. It needs no built book.

JupyterLab 4 renders only the cells near the viewport; the test sets the notebook's
``windowingMode`` to ``none`` so that every output is in the page, and drives the
application through ``window.jupyterapp`` (``--LabApp.expose_app_in_browser``). At the
end the kernels and the server are shut down, and the test asserts that the chapters'
``.md`` files are unchanged and that no ``.ipynb_checkpoints/`` appeared in the tree.
"""

from __future__ import annotations

import hashlib
import json
import os
import secrets
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import requests

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = ROOT / "notebooks"
BIN = Path(sys.executable).parent
START_TIMEOUT = 90      # s, for the server to answer and for JupyterLab to open a notebook
RUN_TIMEOUT = 600       # s, for all cells of a chapter under the ci profile
REDRAW_TIMEOUT = 120    # s, for the explorer to redraw after a slider moved


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _digests() -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(NOTEBOOKS.glob("*.md"))}


def _checkpoint_dirs() -> set[Path]:
    return set(NOTEBOOKS.rglob(".ipynb_checkpoints"))  # the server sees notebooks/ only


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """A JupyterLab server in a temporary home of its own; yields ``(base_url, token)``."""
    tmp = tmp_path_factory.mktemp("lab")
    config = tmp / "config"
    settings = config / "labconfig" / "default_setting_overrides.json"
    # the viewer setting as make lab writes it (jupytext's own command), plus the test's
    # own: autosave off, and every cell rendered whatever the viewport
    subprocess.run([BIN / "jupytext-config", "--settings-file", settings,
                    "set-default-viewer", "markdown", "myst"], check=True)
    overrides = json.loads(settings.read_text())
    overrides["@jupyterlab/docmanager-extension:plugin"]["autosave"] = False
    overrides["@jupyterlab/notebook-extension:tracker"] = {"windowingMode": "none"}
    overrides["@jupyterlab/apputils-extension:notification"] = {"fetchNews": "false"}
    settings.write_text(json.dumps(overrides))

    env = dict(os.environ, COMPANION_PROFILE="ci", OMP_NUM_THREADS="1", HOME=str(tmp / "home"),
               MPLCONFIGDIR=str(tmp / "matplotlib"),
               JUPYTER_CONFIG_DIR=str(config), JUPYTER_DATA_DIR=str(tmp / "data"),
               JUPYTER_RUNTIME_DIR=str(tmp / "runtime"), JUPYTERLAB_SETTINGS_DIR=str(tmp / "settings"),
               JUPYTERLAB_WORKSPACES_DIR=str(tmp / "workspaces"), IPYTHONDIR=str(tmp / "ipython"),
               PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT / "src"), os.environ.get("PYTHONPATH")])))
    port, token = _free_port(), secrets.token_hex(16)
    args = [BIN / "jupyter-lab", "--no-browser", "--ServerApp.ip=127.0.0.1", f"--ServerApp.port={port}",
            "--ServerApp.port_retries=0", f"--IdentityProvider.token={token}",
            f"--ServerApp.root_dir={NOTEBOOKS}", "--LabApp.expose_app_in_browser=True",
            f"--FileCheckpoints.checkpoint_dir={tmp / 'checkpoints'}",
            f"--LabApp.workspaces_dir={tmp / 'workspaces'}", "--LabApp.news_url=", "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate"]
    if os.geteuid() == 0:
        args.append("--allow-root")
    before, checkpoints, log = _digests(), _checkpoint_dirs(), (tmp / "server.log").open("w")
    server = subprocess.Popen(args, env=env, cwd=tmp, stdout=log, stderr=subprocess.STDOUT,
                              start_new_session=True)
    base = f"http://127.0.0.1:{port}"
    auth = {"Authorization": f"token {token}"}
    try:
        deadline = time.time() + START_TIMEOUT
        while True:
            assert server.poll() is None, f"JupyterLab exited with {server.returncode}: {(tmp / 'server.log').read_text()[-3000:]}"
            try:
                if requests.get(f"{base}/api/status", headers=auth, timeout=5).ok:
                    break
            except requests.ConnectionError:
                pass
            assert time.time() < deadline, f"JupyterLab did not answer on port {port} in {START_TIMEOUT} s"
            time.sleep(0.5)
        yield base, token
    finally:
        try:
            for kernel in requests.get(f"{base}/api/kernels", headers=auth, timeout=10).json():
                requests.delete(f"{base}/api/kernels/{kernel['id']}", headers=auth, timeout=30)
        except (requests.RequestException, ValueError):
            pass
        server.send_signal(signal.SIGTERM)
        try:
            server.wait(30)
        except subprocess.TimeoutExpired:
            os.killpg(server.pid, signal.SIGKILL)
            server.wait(10)
        log.close()
        left = sorted(p.name for p in (tmp / "runtime").glob("kernel-*.json"))
        assert not left, f"kernels still running after the server stopped: {left}"
        assert _digests() == before, "opening and running the chapters changed a notebooks/*.md file"
        new = _checkpoint_dirs() - checkpoints
        assert not new, f"checkpoints left in the tree: {sorted(map(str, new))}"


# ---- JupyterLab, driven through window.jupyterapp ----------------------------------------

_FIND = """
const app = window.jupyterapp;
const w = app && Array.from(app.shell.widgets('main')).find(w => w.context && w.context.path === arguments[0]);
"""

_KERNEL = _FIND + """
if (!w || !w.content || !w.content.model || !w.sessionContext.session) return null;
app.shell.activateById(w.id);
return w.sessionContext.session.kernel ? w.sessionContext.session.kernel.status : null;
"""

_PROGRESS = _FIND + """
const cells = Array.from(w.content.model.cells).filter(c => c.type === 'code');
const errors = [];
for (const c of cells) for (let i = 0; i < c.outputs.length; i++) {
  const o = c.outputs.get(i).toJSON();
  if (o.output_type === 'error') errors.push(o.ename + ': ' + o.evalue);
}
const idle = w.sessionContext.session.kernel.status === 'idle';
return {done: cells.filter(c => c.executionCount !== null).length, total: cells.length,
        busy: !idle || cells.some(c => c.executionCount === null), errors};
"""

_IMAGES = _FIND + """
return Array.from(w.node.querySelectorAll('.jp-OutputArea-output img'))
  .filter(i => i.complete && i.naturalWidth > 0).map(i => i.src.length);
"""


def _wait(what: str, timeout: float, check):
    deadline = time.time() + timeout
    while time.time() < deadline:
        value = check()
        if value:
            return value
        time.sleep(0.5)
    raise AssertionError(f"{what}: not seen within {timeout:.0f} s")


def _open_and_run(driver, base: str, token: str, chapter: str) -> dict:
    """Open ``notebooks/<chapter>`` in JupyterLab as a notebook and run all its cells."""
    driver.get(f"{base}/lab/tree/{chapter}?token={token}")
    _wait(f"{chapter} opened as a notebook with an idle kernel", START_TIMEOUT,
          lambda: driver.execute_script(_KERNEL, chapter) == "idle")
    driver.execute_script(_FIND + "app.shell.activateById(w.id); app.commands.execute('notebook:run-all-cells');",
                          chapter)

    def finished():
        p = driver.execute_script(_PROGRESS, chapter)
        assert not p["errors"], f"{chapter} raised in the kernel: {p['errors']}"
        return p if p["done"] == p["total"] and not p["busy"] else None

    return _wait(f"every cell of {chapter} executed", RUN_TIMEOUT, finished)


def test_chapter01_runs_and_draws(driver, lab):
    chapter = "01_bandit_example.md"
    progress = _open_and_run(driver, *lab, chapter)
    assert progress["total"] > 3, progress
    images = _wait("a figure (an <img> output) in chapter 01", 30,
                   lambda: driver.execute_script(_IMAGES, chapter))
    assert images, "chapter 01 ran but shows no figure"


def test_chapter02_slider_redraws(driver, lab):
    from selenium.webdriver.common.keys import Keys

    chapter = "02_causal_bounds.md"
    _open_and_run(driver, *lab, chapter)
    explorer = ".jp-OutputArea-output .widget-interact"
    handle = _wait("the explorer's sliders rendered", 60, lambda: driver.execute_script(
        _FIND + f"return w.node.querySelector('{explorer} .widget-slider .noUi-handle');", chapter))

    def figure():
        return driver.execute_script(_FIND + f"""
            const i = w.node.querySelector('{explorer} .widget-output img');
            return i && i.complete && i.naturalWidth > 0 ? i.src : null;""", chapter)

    before = _wait("the explorer's first figure", REDRAW_TIMEOUT, figure)
    driver.execute_script("arguments[0].scrollIntoView({block: 'center'});", handle)
    handle.click()
    handle.send_keys(Keys.ARROW_RIGHT)
    after = _wait("the explorer redrawn after its first slider moved", REDRAW_TIMEOUT,
                  lambda: (src := figure()) and src != before and src)
    assert after != before
