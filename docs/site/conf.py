"""Sphinx configuration of liegeo's site: ``make docs`` → ``docs/_build/html/index.html``.

The source directory is the repository itself (``sphinx-build -c docs/site . docs/_build/html``),
so every relative link of the README, ``docs/*.md`` and the notebooks resolves on the site as it
does in the repository. Which files become pages is a set of globs (:data:`include_patterns`):
a notebook or document added later gets its page without a change here.

* the home page is ``README.md`` (a hidden table of contents is added to it when it is read);
* the course: ``notebooks/*.ipynb`` in file-name order, executed by myst-nb with
  ``LIEGEO_FAST=1`` and cached by jupyter-cache in ``docs/_build/.jupyter_cache`` (a rebuild
  without changes executes nothing); the solutions in their own section;
* the API reference: one page per public module of liegeo, written by :func:`write_api_pages`
  into ``docs/site/api/`` (generated, not stored); each object once, at its most public name;
* the command line: sphinx-argparse on ``liegeo.__main__.build_parser``;
* MathJax 3 from the npm registry, copied into the site (nothing is fetched at view time).
"""

from __future__ import annotations

import importlib
import inspect
import os
import pathlib
import pkgutil
import re
import shutil
import subprocess
import sys

REPO = pathlib.Path(__file__).resolve().parents[2]
BUILD = REPO / "docs" / "_build"
API_DIR = REPO / "docs" / "site" / "api"
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "docs" / "site"))  # cli_help
# The notebooks' kernels inherit this: fast mode (small images, few trials), one BLAS thread.
os.environ["LIEGEO_FAST"] = "1"
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

import liegeo  # noqa: E402

project = "liegeo"
author = "the liegeo authors"
copyright = "liegeo authors, BSD-3-Clause"
release = version = liegeo.__version__

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "numpydoc",
    "sphinxarg.ext",
    "sphinx_codeautolink",
]

root_doc = "README"
include_patterns = [
    "*.md",           # README.md (the home page), and CHANGELOG.md or the like
    "docs/*.md",
    "docs/site/*.md",
    "docs/site/api/*.rst",
    "notebooks/*.ipynb",
    "notebooks/solutions/*.ipynb",
]
exclude_patterns = [".venv", ".lock-venv", "docs/_build", "**/.ipynb_checkpoints",
                    "test-output", "demo-output", "reproduce-output", "node_modules"]

# Text as written: "--help" stays two hyphens, 'x' keeps straight quotes (option names, code).
smartquotes = False

# ---------------------------------------------------------------- checks
# Every reference to liegeo's own names must resolve; other projects' names (numpy, scipy,
# the builtins) have no inventory here (no network), so they are not checked.
nitpicky = True
# Private names (a ``_`` part, e.g. a private base class in a signature) have no page either.
nitpick_ignore_regex = [(r"py:.*", r"(?!liegeo\b).*"), (r"py:.*", r"liegeo\..*\b_\w+.*")]
suppress_warnings = [
    # codeautolink cannot match a docstring's ``>>> ...  # doctest: +SKIP`` line to its HTML,
    # where Sphinx trims the flag; those examples are simply not linked
    "codeautolink.match_block",
    # codeautolink stores its IPython cleaner (a function) in the configuration
    "config.cache",
]

# ---------------------------------------------------------------- notebooks (myst-nb)
nb_execution_mode = "cache"
nb_execution_cache_path = str(BUILD / ".jupyter_cache")
#: Seconds for one notebook (fast mode): the longest, 04, took 27 s in a build here; 900
#: leaves room for a machine busy with other jobs (a hung kernel still fails the build).
nb_execution_timeout = 900
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_merge_streams = True
# Widgets need a kernel: the site loads no widget JavaScript (myst-nb's default comes from a
# CDN) and shows what else a widget's output carries — its still picture (image/png, the
# course's widgets add one), else its text.
nb_ipywidgets_js: dict = {}
nb_mime_priority_overrides = [("html", "application/vnd.jupyter.widget-view+json", None)]
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence"]
myst_heading_anchors = 4
# Markdown links that are not files are looked up among labels and Python objects only.
myst_ref_domains = ["std", "py", "math"]
#: A markdown link to a folder (``[solutions](solutions/)``, fine in the repository and in
#: Jupyter) leads on the site to the page that lists that folder's pages.
FOLDER_PAGES = {"notebooks": "docs/site/course", "notebooks/solutions": "docs/site/solutions",
                "docs": "docs/site/documents"}

# ---------------------------------------------------------------- API
autodoc_member_order = "bysource"
# The docstrings give every type (with shapes and units); numpy's ArrayLike written out in
# full would fill a screen per signature.
autodoc_typehints = "none"
numpydoc_show_class_members = False
codeautolink_concat_default = True
# Notebook cells are highlighted as "python" but hold IPython (``%matplotlib inline``).
codeautolink_custom_blocks = {"python": "sphinx_codeautolink.clean_ipython"}
# Names from numpy, matplotlib, ... have no inventory here: they stay plain text, silently.
codeautolink_warn_on_failed_resolve = False

# ---------------------------------------------------------------- HTML
html_theme = "pydata_sphinx_theme"
html_title = "liegeo"
html_static_path = [str(BUILD / "static")]
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "header_links_before_dropdown": 6,
    "secondary_sidebar_items": ["page-toc"],
}
html_last_updated_fmt = None
html_show_sourcelink = False
html_copy_source = False

#: MathJax 3 from the npm registry (its fonts are in the package): version and where it goes.
MATHJAX = "mathjax@3.2.2"
mathjax_path = "mathjax/tex-chtml.js"


def install_mathjax() -> None:
    """Copy MathJax's ``es5/`` into the site's static files, from npm once per build folder."""
    target = BUILD / "static" / "mathjax"
    if (target / "tex-chtml.js").exists():
        return
    npm = shutil.which("npm")
    if npm is None:
        raise RuntimeError("liegeo docs: MathJax comes from the npm registry and `npm` is not "
                           "installed (Debian: apt-get install npm)")
    prefix = BUILD / "npm"
    subprocess.run([npm, "install", "--no-save", "--no-audit", "--no-fund", "--silent",
                    "--prefix", str(prefix), MATHJAX], check=True)
    target.parent.mkdir(parents=True, exist_ok=True)
    shutil.copytree(prefix / "node_modules" / "mathjax" / "es5", target)


# ---------------------------------------------------------------- the API pages
def public_modules() -> list[str]:
    """Every importable module of liegeo without a ``_`` in its dotted name, parents first."""
    names = ["liegeo"]
    for info in pkgutil.walk_packages(liegeo.__path__, "liegeo."):
        if not any(part.startswith("_") for part in info.name.split(".")):
            names.append(info.name)
    return sorted(names, key=lambda n: (n.count("."), n))


def public_names(module) -> list[str]:
    """``__all__`` (or the functions and classes the module defines), then its ``#:`` data."""
    from sphinx.pycode import ModuleAnalyzer

    try:
        documented = [name for (owner, name) in ModuleAnalyzer.for_module(module.__name__)
                      .find_attr_docs() if not owner and not name.startswith("_")]
    except Exception:  # no source to read (PycodeError and others): no documented data
        documented = []
    if hasattr(module, "__all__"):
        out = list(module.__all__)
    else:
        out = [name for name, obj in vars(module).items()
               if not name.startswith("_") and (inspect.isfunction(obj) or inspect.isclass(obj))
               and getattr(obj, "__module__", None) == module.__name__]
    constants = _constants(module)
    return list(dict.fromkeys(out + [n for n in documented + constants if hasattr(module, n)]))


def _constants(module) -> list[str]:
    """Module-level ``UPPER_CASE = ...`` names assigned in the module's own source."""
    import ast

    try:
        tree = ast.parse(inspect.getsource(module))
    except (OSError, TypeError):
        return []
    out = []
    for node in tree.body:
        targets = (node.targets if isinstance(node, ast.Assign)
                   else [node.target] if isinstance(node, ast.AnnAssign) else [])
        for t in targets:
            if isinstance(t, ast.Name) and t.id.isupper() and not t.id.startswith("_"):
                out.append(t.id)
    return out


#: ``id(object)`` → the name it is documented under (functions and classes only).
HOME: dict[int, str] = {}
#: ``liegeo.warp`` (a module, and the function the package re-exports) → the function's name,
#: for the links codeautolink puts on ``warp(...)`` in the course's code cells.
CLASHES: dict[str, str] = {}


def _directive(module, name: str) -> str:
    obj = getattr(module, name)
    if inspect.isclass(obj):
        kind = "exception" if issubclass(obj, BaseException) else "class"
    elif inspect.ismodule(obj):
        return ""  # a submodule: it has its own page
    elif callable(obj):
        kind = "function"
    else:
        kind = "data"
    options = "   :members:\n   :show-inheritance:\n" if kind in ("class", "exception") else ""
    return f".. auto{kind}:: {module.__name__}.{name}\n{options}"


def write_api_pages() -> list[str]:
    """Write ``docs/site/api/<module>.rst`` for every public module; return the modules.

    A function or class re-exported by several modules is documented once, under the first
    of them in :func:`public_modules`' order (``liegeo.register`` before
    ``liegeo.registration.register``); the others are resolved to it (:func:`resolve_alias`).
    """
    API_DIR.mkdir(parents=True, exist_ok=True)
    modules = public_modules()
    wanted = set()
    for name in modules:
        text = _api_page(name, importlib.import_module(name), modules)
        path = API_DIR / f"{name}.rst"
        wanted.add(path.name)
        if not path.exists() or path.read_text() != text:   # unchanged: not rewritten
            path.write_text(text)
    for stale in API_DIR.glob("*.rst"):
        if stale.name not in wanted:
            stale.unlink()
    return modules


def _api_page(name: str, module, modules: list[str]) -> str:
    """One module's page: its docstring, its names, then those documented elsewhere."""
    lines, elsewhere = [name, "=" * len(name), "", f".. automodule:: {name}", ""], []
    for attr in public_names(module):
        obj = getattr(module, attr)
        if inspect.isfunction(obj) or inspect.isclass(obj):
            if f"{name}.{attr}" in modules:
                # ``liegeo.warp`` is a module and the function it defines: documented there
                CLASHES[f"{name}.{attr}"] = f"{obj.__module__}.{obj.__qualname__}"
                elsewhere.append(f"* ``{attr}``: :py:obj:`{CLASHES[f'{name}.{attr}']}`")
                continue
            if id(obj) in HOME:
                elsewhere.append(f"* ``{attr}``: :py:obj:`{HOME[id(obj)]}`")
                continue
            HOME[id(obj)] = f"{name}.{attr}"
        directive = _directive(module, attr)
        if directive:
            lines.append(directive)
    if elsewhere:
        lines += [".. rubric:: Also here, documented under another name", "", *elsewhere, ""]
    return "\n".join(lines)


def _documented_name(target: str) -> str | None:
    """``liegeo.groups.base.LieGroup.matrix`` → ``liegeo.LieGroup.matrix``: the name under
    which the object the dotted path ends at (or its nearest documented owner) is documented."""
    parts = target.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
            break
        except ImportError:
            continue
    else:
        return None
    found = None
    for i, attr in enumerate(parts[cut:], start=cut):
        obj = getattr(obj, attr, None)
        if obj is None:
            break
        if id(obj) in HOME:
            found = (HOME[id(obj)], parts[i + 1:])
    if found is None:
        return None
    return ".".join([found[0], *found[1]])


def resolve_alias(app, env, node, contnode):
    """A reference to a re-exported name (``liegeo.registration.register``) → its page."""
    target = node.get("reftarget", "")
    if node.get("refdomain") != "py" or not target.startswith("liegeo"):
        return None
    home = _documented_name(target)
    if home is None or home == target:
        return None
    domain = env.get_domain("py")
    node = node.deepcopy()
    node["reftarget"] = home
    return domain.resolve_xref(env, node["refdoc"], app.builder, node["reftype"], home,
                               node, contnode)


HOME_TOC = """

```{toctree}
:hidden:
:maxdepth: 2

docs/site/course
docs/site/solutions
docs/site/api
docs/site/cli
docs/site/documents
```
"""


def add_home_toc(app, docname, source):
    """The README is the home page; its table of contents is added here, not in the file."""
    if docname == root_doc:
        source[0] += HOME_TOC


def documents() -> list[str]:
    """The documents page's entries: ``docs/*.md``, then the other ``*.md`` at the top."""
    names = [p.relative_to(REPO).with_suffix("").as_posix()
             for p in sorted((REPO / "docs").glob("*.md")) + sorted(REPO.glob("*.md"))]
    return [n for n in names if n != root_doc]


def add_documents_toc(app, docname, source):
    """The documents page lists what exists (a glob that matches nothing would warn)."""
    if docname == "docs/site/documents":
        entries = "\n".join(f"/{n}" for n in documents())
        source[0] += f"\n```{{toctree}}\n:maxdepth: 1\n\n{entries}\n```\n"


def write_index(app, exception):
    """``index.html``, the site's entry point, forwards to the home page."""
    if exception is None and app.builder.format == "html":
        (pathlib.Path(app.outdir) / "index.html").write_text(
            '<!DOCTYPE html><meta charset="utf-8"><title>liegeo</title>'
            f'<meta http-equiv="refresh" content="0; url={root_doc}.html">'
            f'<a href="{root_doc}.html">liegeo</a>\n')


def link_folders(app, doctree):
    """Point markdown links to a folder of :data:`FOLDER_PAGES` at that folder's page."""
    from sphinx import addnodes

    here = (REPO / app.env.docname).parent
    for node in doctree.findall(addnodes.pending_xref):
        if node.get("reftype") != "myst" or node.get("refdomain") == "doc":
            continue
        folder = (here / node["reftarget"]).resolve()
        if folder.is_dir() and folder.is_relative_to(REPO):
            page = FOLDER_PAGES.get(folder.relative_to(REPO).as_posix())
            if page:
                node["refdomain"], node["reftarget"], node["reftargetid"] = "doc", page, None


def html_anchors_as_labels(app, docname, source):
    """``<a id="x"></a>`` at a line's start (GitHub's anchors in docs/*.md) → a MyST label, so
    ``GLOSSARY.md#x`` links are checked and resolved like any other."""
    if str(app.env.doc2path(docname)).endswith(".md"):
        source[0] = re.sub(r'^<a id="([^"]+)"></a>', r"(\1)=\n", source[0], flags=re.M)


def public_bases(app, name, obj, options, bases):
    """A class's private bases (``_SpecialOrthogonal``) are shown as their public bases."""
    def expand(base):
        if base.__name__.startswith("_") and base.__module__.startswith("liegeo"):
            return [b for parent in base.__bases__ for b in expand(parent)]
        return [base]
    new = []
    for base in bases:
        for b in expand(base):
            if b not in new:
                new.append(b)
    bases[:] = new


write_api_pages()
codeautolink_inventory_map = CLASHES


def setup(app):
    install_mathjax()
    # MathJax on every page, not only where Sphinx saw a formula: TeX in a notebook's output
    # is typeset too, and the browser test can tell that MathJax ran on any page.
    app.set_html_assets_policy("always")
    app.connect("source-read", add_home_toc)
    app.connect("source-read", add_documents_toc)
    app.connect("source-read", html_anchors_as_labels)
    app.connect("doctree-read", link_folders)
    app.connect("autodoc-process-bases", public_bases)
    app.connect("missing-reference", resolve_alias)
    app.connect("build-finished", write_index)
