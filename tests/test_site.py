"""The site ``make docs`` builds: whole, checked, and seen in a browser.

The site is built once per test session (:func:`site`), with the Makefile's command, into
``docs/_build/html``; notebook outputs are cached in ``docs/_build/.jupyter_cache``. The
suite puts there the notebooks it executes for their own tests (tests/notebook_runner.py),
so the build finds every notebook executed (``make docs`` alone executes what the cache
lacks, with myst-nb). Checked here:

* the build: no warning at all (``-W``; ``-n``: every reference to a liegeo name resolves,
  no markdown link to a missing page or anchor);
* every notebook of ``notebooks/`` (and ``notebooks/solutions/``) has its page, with figures;
  every internal link and image of every page points at a file (and anchor) that exists;
* the API reference documents every public name of every public module (by identity, so a
  re-export counts once), the command-line page every option of every subcommand;
* the course's code cells link to the API;
* no page loads anything from another host (MathJax and the theme's fonts are in the site);
* codespell over docs/, notebooks/, README.md and liegeo/ (docstrings and comments), with
  the reviewed ignore list of pyproject.toml's ``[tool.codespell]``;
* in Chromium: notebook 03's page shows its figures and its formulas typeset by MathJax;
  ``register``'s API entry shows its signature. Screenshots: ``test-output/site_*.png``.
"""

import contextlib
import functools
import html.parser
import http.server
import importlib
import inspect
import os
import pathlib
import pkgutil
import re
import shutil
import subprocess
import sys
import threading
import time
import urllib.parse

import pytest

import liegeo

REPO = pathlib.Path(__file__).resolve().parent.parent
HTML = REPO / "docs" / "_build" / "html"
#: The Makefile's ``docs`` recipe runs exactly this (tested below).
#: ``-E``: every page is read again (the notebooks' outputs still come from jupyter-cache), so
#: a warning is reported by every build, not only by the one that first read its page.
SPHINX_ARGS = ["-m", "sphinx", "-b", "html", "-c", "docs/site", "-E", "-n", "-W",
               "--keep-going", ".", "docs/_build/html"]
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--disable-dev-shm-usage"]
#: Milliseconds for a page, its images and MathJax's typesetting (a loaded 2-core machine).
PAGE_TIMEOUT_MS = 60_000

pytestmark = pytest.mark.slow


def _seed_the_notebook_cache() -> None:
    """Give the site the notebooks as this session executes them for their own tests
    (:func:`notebook_runner.executed`: the same kernel, folder and ``LIEGEO_FAST=1`` as
    myst-nb's execution), so the suite runs each notebook once, not once more for the
    site (~150 s on 2 cores). Stored under the hash myst-nb looks them up by: the code
    cells' sources and metadata, without nbclient's timing metadata."""
    import copy

    import nbformat
    from jupyter_cache import get_cache
    from jupyter_cache.base import CacheBundleIn
    from notebook_runner import NOTEBOOK_DIR, executed

    cache = get_cache(REPO / "docs" / "_build" / ".jupyter_cache")
    for path in sorted(NOTEBOOK_DIR.rglob("*.ipynb")):
        stored = nbformat.read(path, as_version=4)
        with contextlib.suppress(KeyError):
            cache.match_cache_notebook(stored)
            continue                                    # already there, from a build
        nb = copy.deepcopy(executed(str(path.relative_to(NOTEBOOK_DIR))))
        nb.metadata = stored.metadata
        for cell, source in zip(nb.cells, stored.cells, strict=True):
            cell.metadata = source.metadata
        cache.cache_notebook_bundle(CacheBundleIn(nb, str(path)), check_validity=False)


@functools.cache
def _build() -> tuple[int, str, float]:
    _seed_the_notebook_cache()
    env = dict(os.environ, PYTHONPATH=str(REPO), OPENBLAS_NUM_THREADS="1")
    start = time.perf_counter()
    out = subprocess.run([sys.executable, *SPHINX_ARGS], cwd=REPO, env=env,
                         capture_output=True, text=True, timeout=1800)
    seconds = time.perf_counter() - start
    return out.returncode, out.stdout + out.stderr, seconds


@pytest.fixture(scope="session")
def site() -> pathlib.Path:
    """``docs/_build/html``, built once per session (fails if the build did not finish)."""
    if shutil.which("npm") is None and not (HTML / "_static" / "mathjax").exists():
        message = "the site needs npm for MathJax: scripts/system-deps.sh npm"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    code, log, seconds = _build()
    print(f"site built in {seconds:.1f} s")
    if not (HTML / "index.html").exists():
        pytest.fail(f"the site was not built (exit {code}):\n{log[-5000:]}")
    return HTML


# ------------------------------------------------------------------ the build
def test_the_site_builds_without_a_single_warning(site):
    code, log, seconds = _build()
    # the kernel's own notice about its local TCP ports is not Sphinx's
    kernel_notice = "[IPKernelApp] WARNING | Kernel is running over TCP"
    warnings = [line for line in log.splitlines()
                if ("WARNING" in line or "ERROR" in line) and not line.startswith(kernel_notice)]
    assert code == 0 and not warnings, "\n".join(warnings) or log[-5000:]
    assert "build succeeded" in log


def test_the_makefile_builds_the_site_with_the_same_command():
    makefile = (REPO / "Makefile").read_text()
    recipe = re.search(r"^docs: .*\n((?:\t.*\n)+)", makefile, re.M).group(1)
    joined = re.sub(r"\\\n\s*", "", recipe)
    assert "$(BIN)/python " + " ".join(SPHINX_ARGS) in joined


def _page(path: pathlib.Path) -> pathlib.Path:
    """The page of a source file (``notebooks/03_x.ipynb`` → ``notebooks/03_x.html``)."""
    return HTML / path.relative_to(REPO).with_suffix(".html")


NOTEBOOKS = sorted((REPO / "notebooks").rglob("*.ipynb"))


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_every_notebook_has_its_page_with_every_figure_it_drew(site, notebook):
    """As many pictures on the page as the executed notebook has image outputs (as
    jupyter-cache stored it), each a real file; a course notebook draws at least one."""
    import nbformat
    from jupyter_cache import get_cache

    page = _page(notebook)
    assert page.exists(), f"no page for {notebook.relative_to(REPO)}"
    cache = get_cache(REPO / "docs" / "_build" / ".jupyter_cache")
    record = cache.match_cache_notebook(nbformat.read(notebook, as_version=4))
    nb = cache.get_cache_bundle(record.pk).nb
    drawn = sum(1 for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
                if {"image/png", "image/jpeg"} & set(o.get("data", {})))
    shown = re.findall(r'<img[^>]*src="([^"]*_images/[^"]*\.(?:png|jpg))"', page.read_text())
    assert len(shown) == drawn, f"{page.name}: {len(shown)} pictures shown, {drawn} drawn"
    if notebook.parent.name == "notebooks":
        assert drawn > 0, f"{notebook.name} drew no figure"
    for src in shown:
        image = (page.parent / urllib.parse.unquote(src)).resolve()
        assert image.exists() and image.stat().st_size > 1000, f"{page.name}: {src}"


def test_the_course_and_the_solutions_are_listed_in_order(site):
    course = (HTML / "docs" / "site" / "course.html").read_text()
    names = [p.stem for p in sorted((REPO / "notebooks").glob("*.ipynb"))]
    found = [course.find(f'href="../../notebooks/{n}.html"') for n in names]
    assert all(i >= 0 for i in found), dict(zip(names, found, strict=True))
    assert found == sorted(found), "the course page lists the notebooks out of order"
    solutions = (HTML / "docs" / "site" / "solutions.html").read_text()
    for p in sorted((REPO / "notebooks" / "solutions").glob("*.ipynb")):
        assert f'href="../../notebooks/solutions/{p.stem}.html"' in solutions


class _Links(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.links, self.images, self.ids = [], [], set()

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
        if tag == "a" and a.get("href"):
            self.links.append(a["href"])
        elif tag == "img" and a.get("src"):
            self.images.append(a["src"])
        elif tag in ("link", "script") and (a.get("href") or a.get("src")):
            self.images.append(a.get("href") or a.get("src"))


@functools.cache
def _parsed(page: pathlib.Path) -> _Links:
    p = _Links()
    p.feed(page.read_text())
    return p


def test_no_internal_link_or_image_is_broken(site):
    broken = []
    pages = sorted(p for p in site.rglob("*.html") if "_static" not in p.parts)
    for page in pages:
        for target in _parsed(page).links + _parsed(page).images:
            url = urllib.parse.urlsplit(target)
            if url.scheme or target.startswith("//"):
                continue
            dest = (page.parent / urllib.parse.unquote(url.path)).resolve() if url.path else page
            if not dest.exists():
                broken.append(f"{page.relative_to(site)}: {target}")
            elif url.fragment and dest.suffix == ".html" and url.fragment not in _parsed(dest).ids:
                broken.append(f"{page.relative_to(site)}: {target} (no such anchor)")
    assert len(pages) > 20
    assert not broken, "\n".join(broken[:40])


def test_no_page_loads_anything_from_another_host(site):
    remote = []
    for page in site.rglob("*.html"):
        remote += [f"{page.relative_to(site)}: {src}" for src in _parsed(page).images
                   if urllib.parse.urlsplit(src).scheme in ("http", "https")
                   or src.startswith("//")]
    for css in (site / "_static").rglob("*.css"):
        remote += [f"{css.relative_to(site)}: {u}"
                   for u in re.findall(r"url\(\s*['\"]?((?:https?:)?//[^)'\"]+)", css.read_text())]
    assert not remote, "\n".join(remote[:20])
    assert (site / "_static" / "mathjax" / "tex-chtml.js").exists()


# ------------------------------------------------------------------ API and CLI
def _public_modules():
    names = ["liegeo"] + [m.name for m in pkgutil.walk_packages(liegeo.__path__, "liegeo.")]
    return [importlib.import_module(n) for n in names
            if not any(part.startswith("_") for part in n.split("."))]


def _public_objects():
    """(dotted name, object) of every function and class a public module exports."""
    out = []
    for module in _public_modules():
        names = getattr(module, "__all__", None)
        if names is None:
            names = [n for n, v in vars(module).items() if not n.startswith("_")
                     and (inspect.isfunction(v) or inspect.isclass(v))
                     and v.__module__ == module.__name__]
        for n in names:
            obj = getattr(module, n)
            if inspect.isfunction(obj) or inspect.isclass(obj):
                out.append((f"{module.__name__}.{n}", obj))
    return out


@functools.cache
def _inventory() -> dict[str, str]:
    """``{name: role}`` of the Python objects in the site's ``objects.inv``."""
    from sphinx.util.inventory import InventoryFile

    data = InventoryFile.loads((HTML / "objects.inv").read_bytes(), uri="").data
    return {name: role for role, items in data.items() if role.startswith("py:")
            for name in items}


def _documented_object(name: str):
    """The object a dotted name of the inventory stands for (None if it has none)."""
    parts = name.split(".")
    for cut in range(len(parts), 0, -1):
        with contextlib.suppress(ImportError):
            obj = importlib.import_module(".".join(parts[:cut]))
            break
    else:
        return None
    for attr in parts[cut:]:
        obj = getattr(obj, attr, None)
    return obj


def test_the_api_reference_documents_every_public_function_and_class(site):
    inv = _inventory()
    documented = {}
    for name, role in inv.items():
        if role in ("py:function", "py:class", "py:exception"):
            obj = _documented_object(name)
            if obj is not None:
                documented.setdefault(id(obj), name)
    missing = sorted(n for n, obj in _public_objects() if id(obj) not in documented)
    assert not missing, f"not in the API reference: {missing}"
    # the names the course and the README use, by the name they are imported under
    for name in ("liegeo.SO3", "liegeo.SE3", "liegeo.SL2", "liegeo.LieGroup", "liegeo.register",
                 "liegeo.Image", "liegeo.load", "liegeo.RegistrationResult",
                 "liegeo.mutual_information.MutualInformation", "liegeo.widgets.SimplexPlayer",
                 "liegeo.reproduce.stats.paired"):
        obj = _documented_object(name)
        assert obj is not None, name
        assert id(obj) in documented, name
    for name in ("liegeo.nelder_mead", "liegeo.warp", "liegeo.mutual_information"):
        assert id(getattr(liegeo, name.split(".")[1])) in documented, name


def test_the_api_reference_shows_shapes_and_units_from_the_docstrings(site):
    page = (HTML / "docs" / "site" / "api" / "liegeo.html").read_text()
    entry = page[page.index('id="liegeo.register"'):]
    end = entry.find('class="sig sig-object py"', 100)         # the next entry, if any
    entry = entry[:end] if end > 0 else entry
    for field in ("Parameters", "Returns", "fixed, moving", "mm"):
        assert field in entry, field


def test_the_command_line_page_has_every_subcommand_and_option(site):
    import argparse

    from liegeo.__main__ import build_parser

    page = (HTML / "docs" / "site" / "cli.html").read_text()
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert sub.choices
    for name, parser in sub.choices.items():
        assert re.search(rf"<h3>{name}<", page), name
        for action in parser._actions:
            for option in action.option_strings:
                assert option in page, f"{name} {option}"


COURSE = sorted((REPO / "notebooks").glob("*.ipynb"))


@pytest.mark.parametrize("notebook", COURSE, ids=[p.stem for p in COURSE])
def test_every_course_page_links_the_liegeo_names_its_code_uses(site, notebook):
    links = [h for h in _parsed(_page(notebook)).links if "/api/liegeo" in h]
    assert links, f"{notebook.name}: no link from its code to the API reference"


def test_the_course_links_its_code_to_the_api(site):
    page = _page(REPO / "notebooks" / "03_nelder_mead_step_by_step.ipynb")
    links = set(_parsed(page).links)
    assert any("api/liegeo.nelder_mead.html#liegeo.nelder_mead.nelder_mead" in h for h in links)
    assert any(h.endswith("api/liegeo.widgets.html#liegeo.widgets.SimplexPlayer")
               for h in links), sorted(h for h in links if "api/" in h)[:20]


# ------------------------------------------------------------------ spelling
def test_codespell_finds_no_typo():
    if shutil.which("codespell", path=os.path.dirname(sys.executable)) is None:
        pytest.fail("codespell is not installed (requirements.lock pins it)")
    files = ["README.md", "docs", "notebooks", "liegeo"]
    out = subprocess.run([os.path.join(os.path.dirname(sys.executable), "codespell"),
                          "--toml", "pyproject.toml", "--skip", "docs/_build,docs/site/api",
                          *files], cwd=REPO, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


def test_codespell_would_catch_a_typo(tmp_path):
    (tmp_path / "x.md").write_text("The simplex is reflected accross the centroid.\n")
    out = subprocess.run([os.path.join(os.path.dirname(sys.executable), "codespell"),
                          "--toml", str(REPO / "pyproject.toml"), str(tmp_path / "x.md")],
                         capture_output=True, text=True)
    assert out.returncode != 0 and "accross" in out.stdout


# ------------------------------------------------------------------ in a browser
@pytest.fixture(scope="module")
def served(site):
    """The site over HTTP on a free localhost port: yields its base URL."""
    handler = functools.partial(_QuietHandler, directory=str(site))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()
        server.server_close()


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


@pytest.fixture(scope="module")
def browser(served):
    if not os.path.exists(CHROMIUM):
        message = f"Debian's Chromium is not at {CHROMIUM}: scripts/system-deps.sh browser"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
        yield b
        b.close()


@contextlib.contextmanager
def _page_at(browser, url):
    """A page at ``url``; yields (page, requests); every request must stay on localhost."""
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    requests = []
    page.on("request", lambda r: requests.append(r.url))
    try:
        page.goto(url, timeout=PAGE_TIMEOUT_MS, wait_until="load")
        yield page
        remote = [u for u in requests
                  if not u.startswith(("http://127.0.0.1:", "data:", "blob:", "about:"))]
        assert not remote, f"the page fetched from elsewhere: {remote}"
    finally:
        page.close()


#: MathJax has loaded and finished typesetting the page (it is loaded on every page).
MATHJAX_DONE = """async () => {
  if (!(window.MathJax && MathJax.startup && MathJax.startup.promise)) return false;
  await MathJax.startup.promise;
  return true;
}"""

#: Every formula MathJax was asked to typeset: (count, how many hold rendered output).
MATH_STATE = """() => {
  const spans = [...document.querySelectorAll('.math')];
  return [spans.length, spans.filter(s => s.querySelector('mjx-container')).length];
}"""

#: The output images of the notebook's cells: [count loaded with a size, count in all].
FIGURES = """() => {
  const imgs = [...document.querySelectorAll('.cell_output img')];
  return [imgs.filter(i => i.complete && i.naturalWidth > 50 && i.naturalHeight > 50).length,
          imgs.length];
}"""


def _formulas_are_typeset(page, at_least: int) -> None:
    page.wait_for_function(MATHJAX_DONE, timeout=PAGE_TIMEOUT_MS, polling=250)
    total, typeset = page.evaluate(MATH_STATE)
    assert total >= at_least and typeset == total, f"{typeset} of {total} formulas typeset"
    # no raw TeX left where a formula was: MathJax removes the delimiters it typesets
    body = page.inner_text("article")
    assert "\\(" not in body and "\\[" not in body and "$$" not in body
    if total:
        width = page.evaluate("() => document.querySelector('mjx-container')"
                              ".getBoundingClientRect().width")
        assert width > 0


def test_notebook_03_shows_its_figures_and_no_raw_tex(browser, served, png_dir):
    with _page_at(browser, f"{served}/notebooks/03_nelder_mead_step_by_step.html") as page:
        _formulas_are_typeset(page, at_least=0)   # the notebooks write formulas in Unicode
        for img in page.locator(".cell_output img").all():
            img.scroll_into_view_if_needed()            # lazy images load on the way down
        page.wait_for_function("() => [...document.querySelectorAll('.cell_output img')]"
                               ".every(i => i.complete)", timeout=PAGE_TIMEOUT_MS)
        loaded, count = page.evaluate(FIGURES)
        assert count > 0 and loaded == count, f"{loaded} of {count} figures drawn"
        page.locator(".cell_output img").nth(2).scroll_into_view_if_needed()
        page.screenshot(path=str(png_dir / "site_notebook_03.png"))


def test_the_course_page_formula_is_typeset_by_the_site_s_own_mathjax(browser, served, png_dir):
    with _page_at(browser, f"{served}/docs/site/course.html") as page:
        _formulas_are_typeset(page, at_least=2)
        page.locator("mjx-container").first.scroll_into_view_if_needed()
        page.screenshot(path=str(png_dir / "site_course_formula.png"))


def test_the_api_entry_of_register_shows_its_signature(browser, served, png_dir):
    with _page_at(browser, f"{served}/docs/site/api/liegeo.html#liegeo.register") as page:
        entry = page.locator('dt[id="liegeo.register"]')
        entry.wait_for(state="visible", timeout=PAGE_TIMEOUT_MS)
        assert entry.locator(".sig-name").inner_text() == "register"
        shown = [p.inner_text() for p in entry.locator(".sig-param .n").all()]
        wanted = list(inspect.signature(liegeo.register).parameters)
        assert [s for s in shown if s in wanted] == wanted, shown
        description = page.locator('dt[id="liegeo.register"] + dd')
        assert "Parameters" in description.inner_text()
        page.screenshot(path=str(png_dir / "site_api_register.png"))


# ------------------------------------------------------------------ CI for forks
def test_the_fork_workflow_runs_the_suite_and_the_site_and_ci_run_is_unchanged():
    import yaml

    flow = yaml.safe_load((REPO / ".github" / "workflows" / "ci.yml").read_text())
    runs = [step.get("run", "") for job in flow["jobs"].values() for step in job["steps"]]
    assert "make test" in runs and "make docs" in runs
    assert runs.index("make test") < runs.index("make docs")
    ci_run = (REPO / ".ci" / "run").read_text().strip().splitlines()
    assert ci_run[-1] == "make test"     # this repository's CI: the suite, nothing else
