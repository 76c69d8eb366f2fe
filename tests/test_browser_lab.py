"""JupyterLab in a real browser: run a notebook, see widgets and figures render.

Starts ``jupyter lab`` from this venv on a free localhost port (token, temp
root/settings/workspaces dirs, ``LIEGEO_FAST=1``), drives Debian's
``/usr/bin/chromium`` headless with Playwright, runs all cells through
``window.jupyterapp`` and checks: no error output, an ipywidgets slider is
drawn and answers the keyboard (its readout changes), and a matplotlib figure
(or other image) is drawn. Screenshots go to ``test-output/browser_lab_*.png``.

The notebooks driven: ``tests/data/lab_smoke.ipynb`` (widget, inline
matplotlib, static pyvista view), the course's ``notebooks/00_start_here.ipynb``
(its setup check: a slider, a figure, a pyvista view that must not be blank)
``notebooks/03_nelder_mead_step_by_step.ipynb``, whose SimplexPlayer's
"step forward" button is clicked: the operation label's text and the figure's
image must both change, and ``notebooks/06_registration_errors.ipynb`` (no
widget: its figures must render).

Without Chromium the test fails when ``CI`` is set and skips otherwise, naming
the install command.
"""

import contextlib
import json
import os
import pathlib
import re
import secrets
import shutil
import socket
import subprocess
import sys
import time
import urllib.request

import pytest

REPO = pathlib.Path(__file__).resolve().parent.parent
CHROMIUM = "/usr/bin/chromium"
INSTALL_HINT = "scripts/system-deps.sh browser (as root, or with sudo)"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--disable-dev-shm-usage"]
NOTEBOOKS = [REPO / "tests" / "data" / "lab_smoke.ipynb",
             REPO / "notebooks" / "00_start_here.ipynb",
             REPO / "notebooks" / "03_nelder_mead_step_by_step.ipynb",
             REPO / "notebooks" / "06_registration_errors.ipynb"]
#: Figures each notebook must show at least (smoke: matplotlib + pyvista PNG; 06: its TRE
#: maps, FRE against TRE, the MI registrations' TRE maps).
MIN_FIGURES = {"lab_smoke": 2, "06_registration_errors": 3}
#: Notebooks that show no ipywidgets (their slider check is skipped; figures still counted).
WITHOUT_WIDGETS = {"06_registration_errors"}

#: Seconds: the server was serving after 3–5 s here (PRACTICE.md); 90 s allows
#: for the other engineers' jobs on the same 2 cores.
SERVER_START_TIMEOUT = 90
#: Milliseconds for the whole notebook to run in the kernel (fast mode).
RUN_TIMEOUT_MS = 300_000
#: Milliseconds for the page, the kernel and a widget to appear.
UI_TIMEOUT_MS = 90_000

pytestmark = [pytest.mark.browser, pytest.mark.slow]


def _require_chromium() -> None:
    if os.path.exists(CHROMIUM):
        return
    message = f"Debian's Chromium is not installed at {CHROMIUM}; install it with {INSTALL_HINT}"
    if os.environ.get("CI"):
        pytest.fail(message)
    pytest.skip(message)


def _free_port() -> int:
    with contextlib.closing(socket.socket()) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """A running JupyterLab server: yields (base_url, token, root_dir)."""
    _require_chromium()
    root = tmp_path_factory.mktemp("lab")
    settings = root / "settings"
    note = settings / "@jupyterlab" / "apputils-extension"
    note.mkdir(parents=True)
    (note / "notification.jupyterlab-settings").write_text(
        json.dumps({"fetchNews": "false", "checkForUpdates": False}))
    port, token = _free_port(), secrets.token_hex(16)
    cmd = [sys.executable, "-m", "jupyter", "lab", "--no-browser", "--ip=127.0.0.1",
           f"--port={port}", f"--IdentityProvider.token={token}", f"--ServerApp.root_dir={root}",
           "--ServerApp.allow_root=True", "--LabApp.expose_app_in_browser=True",
           "--LabApp.news_url=None",
           "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate",
           f"--LabApp.user_settings_dir={settings}",
           f"--LabApp.workspaces_dir={root / 'workspaces'}"]
    env = dict(os.environ, LIEGEO_FAST="1")
    log = open(root / "lab.log", "w")  # closed in the finally below, after the server
    server = subprocess.Popen(cmd, cwd=root, env=env, stdout=log, stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + SERVER_START_TIMEOUT
        while True:
            try:
                with urllib.request.urlopen(f"{url}/api/status?token={token}", timeout=2) as r:
                    if r.status == 200:
                        break
            except OSError:
                pass
            if server.poll() is not None or time.monotonic() > deadline:
                pytest.fail("jupyter lab did not start:\n" + (root / "lab.log").read_text()[-3000:])
            time.sleep(0.5)
        yield url, token, root
    finally:
        server.terminate()
        try:
            server.wait(timeout=15)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait()
        log.close()


@pytest.fixture(scope="module")
def browser(lab):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
        yield b
        b.close()


KERNEL_IDLE = """() => {
  const w = window.jupyterapp && window.jupyterapp.shell.currentWidget;
  const k = w && w.sessionContext && w.sessionContext.session && w.sessionContext.session.kernel;
  return !!(w && w.content && w.context.isReady && k && k.status === 'idle');
}"""

#: Done when the kernel is idle and every non-empty code cell has run, or a
#: cell failed (Lab then stops the run; later cells never get a count).
RUN_FINISHED = """() => {
  const w = window.jupyterapp.shell.currentWidget;
  const k = w.sessionContext.session.kernel;
  const cells = w.content.widgets.filter(
      c => c.model.type === 'code' && c.model.sharedModel.getSource().trim());
  const failed = cells.some(c => c.model.outputs.toJSON().some(o => o.output_type === 'error'));
  const done = cells.every(c => c.model.executionCount !== null
                               && c.model.executionState !== 'running');
  return k.status === 'idle' && (done || failed);
}"""

ERRORS = """() => window.jupyterapp.shell.currentWidget.content.widgets
  .filter(c => c.model.type === 'code')
  .flatMap((c, i) => c.model.outputs.toJSON()
      .filter(o => o.output_type === 'error')
      .map(o => `code cell ${i + 1}: ${o.ename}: ${o.evalue}`))"""

FIGURES = """() => {
  const node = window.jupyterapp.shell.currentWidget.node;
  return [...node.querySelectorAll('.jp-OutputArea-output img')]
      .filter(img => img.complete && img.naturalWidth > 50).length
    + node.querySelectorAll('.jp-OutputArea-output .jupyter-matplotlib-figure').length;
}"""


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=[nb.stem for nb in NOTEBOOKS])
def test_notebook_runs_in_jupyterlab(lab, browser, notebook, png_dir):
    url, token, root = lab
    assert notebook.exists(), f"missing notebook {notebook}"
    shutil.copy(notebook, root / notebook.name)  # Lab saves outputs: keep the repo's clean
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    start = time.perf_counter()
    try:
        # A workspace of its own per notebook, so Lab does not reopen the previous one.
        page.goto(f"{url}/lab/workspaces/{notebook.stem}/tree/{notebook.name}?token={token}",
                  timeout=UI_TIMEOUT_MS)
        page.wait_for_function(KERNEL_IDLE, timeout=UI_TIMEOUT_MS, polling=250)
        # "; null": a command that opens a dialog would otherwise hang evaluate().
        page.evaluate("window.jupyterapp.commands.execute('notebook:run-all-cells'); null")
        page.wait_for_function(RUN_FINISHED, timeout=RUN_TIMEOUT_MS, polling=500)
        ran = time.perf_counter() - start
        panel = page.locator(".jp-NotebookPanel:visible")
        panel.locator(".jp-OutputArea-output").last.scroll_into_view_if_needed()
        page.screenshot(path=str(png_dir / f"browser_lab_{notebook.stem}_end.png"))
        errors = page.evaluate(ERRORS)
        assert not errors, f"{notebook.name} raised in JupyterLab:\n" + "\n".join(errors)

        if notebook.stem not in WITHOUT_WIDGETS:
            _check_slider_answers_the_keyboard(page, panel, png_dir / f"browser_lab_"
                                               f"{notebook.stem}_widget.png")

        shown, wanted = page.evaluate(FIGURES), MIN_FIGURES.get(notebook.stem, 1)
        assert shown >= wanted, f"{notebook.name}: {shown} figures rendered, expected {wanted}+"
        if notebook.stem.startswith("00_"):
            _check_pyvista_view_is_not_blank(page, panel, png_dir / "browser_lab_00_pyvista.png")
        if notebook.stem.startswith("03_"):
            _check_step_button_changes_label_and_figure(page, png_dir)
        print(f"{notebook.name}: opened and ran in {ran:.1f} s "
              f"(whole check {time.perf_counter() - start:.1f} s)")
    finally:
        page.close()


def _check_slider_answers_the_keyboard(page, panel, path) -> None:
    slider = panel.locator(".jp-OutputArea-output .widget-slider").first
    slider.wait_for(state="visible", timeout=UI_TIMEOUT_MS)
    slider.scroll_into_view_if_needed()
    readout = slider.locator(".widget-readout")
    before = readout.inner_text()
    slider.locator(".noUi-handle").first.focus()
    page.keyboard.press("ArrowRight")
    page.wait_for_function("([el, old]) => el.innerText !== old",
                           arg=[readout.element_handle(), before], timeout=10_000)
    page.screenshot(path=str(path))


#: The first SimplexPlayer: its operation label's text and its figure's image source.
PLAYER_STATE = """() => {
  const node = window.jupyterapp.shell.currentWidget.node;
  const button = [...node.querySelectorAll('button')]
      .find(b => b.innerText.includes('step forward'));
  const player = button.closest('.widget-vbox');
  const label = player.querySelector('.widget-html-content');
  const img = player.querySelector('img');
  return [label ? label.innerText : null, img ? img.src : null];
}"""

#: A screenshot region counts as a picture when its grey levels vary this much (0–255):
#: a blank (uniform) canvas has standard deviation 0, a rendered view tens.
MIN_PIXEL_STD = 8.0


def _check_step_button_changes_label_and_figure(page, png_dir) -> None:
    before = page.evaluate(PLAYER_STATE)
    assert before[0] and before[1], f"player label or image not found: {before}"
    button = page.locator(".jp-NotebookPanel:visible button:has-text('step forward')").first
    button.scroll_into_view_if_needed()
    page.screenshot(path=str(png_dir / "browser_lab_03_player_before.png"))
    button.click()
    page.wait_for_function(
        "([label, src]) => { const s = (" + PLAYER_STATE + ")();"
        " return s[0] !== label && s[1] !== src; }", arg=before, timeout=30_000)
    after = page.evaluate(PLAYER_STATE)
    page.screenshot(path=str(png_dir / "browser_lab_03_player_after.png"))
    # one iteration on (the slider check above may already have moved this player)
    first, then = (int(re.match(r"Iteration (\d+)", t).group(1)) for t in (before[0], after[0]))
    assert then == first + 1, (before[0], after[0])


def _check_pyvista_view_is_not_blank(page, panel, path) -> None:
    import io

    import numpy as np
    from PIL import Image

    cell = panel.locator(".jp-Cell:has(.jp-OutputArea-output:has-text('3-D views:'))").first
    img = cell.locator(".jp-OutputArea-output img").first
    img.scroll_into_view_if_needed()
    grey = np.asarray(Image.open(io.BytesIO(img.screenshot(path=str(path)))).convert("L"), float)
    assert grey.shape[0] > 100 and grey.shape[1] > 100, grey.shape
    assert grey.std() > MIN_PIXEL_STD, f"the pyvista view looks blank (std {grey.std():.1f})"
