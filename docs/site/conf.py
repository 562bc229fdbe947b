"""Sphinx configuration of the ernie-rws documentation site (``make docs``).

Why Sphinx and not MkDocs: the package's docstrings are written for Sphinx (``:class:``, ``:func:`` and
``:mod:`` roles, reST emphasis), autosummary's ``:recursive:`` option documents every module of the
package without a hand-kept list (so a module that is renamed or added needs no edit here), and myst-nb
renders the committed notebooks and lets the guide pages be Markdown. The theme is PyData's.
"""

from __future__ import annotations

import importlib.util
import re
import shutil
import sys
import types
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]

project = "ernie-rws"
author = "the ernie-rws authors"
copyright = "the ernie-rws authors, BSD-3-Clause"

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.viewcode",
    "myst_nb",
]

# the notebooks live in notebooks/ (the tests run them there); the site renders copies, never executes them
NOTEBOOKS = HERE / "notebooks"
NOTEBOOKS.mkdir(exist_ok=True)
for nb in sorted((ROOT / "notebooks").glob("*.ipynb")):
    target = NOTEBOOKS / nb.name
    if not target.exists() or target.read_bytes() != nb.read_bytes():
        shutil.copyfile(nb, target)
for copy in NOTEBOOKS.glob("*.ipynb"):
    if not (ROOT / "notebooks" / copy.name).exists():
        copy.unlink()  # its notebook is gone
nb_execution_mode = "off"

# the generated results (docs/reproduction, written by the studies' commands) are rendered as they are, from a
# mirror: a figure the mirror's page names but the repository no longer holds (a superseded run, deleted, in the
# git history) is replaced by a line saying so, so that the page still builds
RESULTS = HERE / "results"
IMAGE = re.compile(r"!\[([^\]]*)\]\(([^)\s]+)\)")


def _mirror_results(source: Path = ROOT / "docs" / "reproduction", target: Path = RESULTS) -> None:
    for out in sorted(target.rglob("*"), reverse=True) if target.exists() else ():
        if not (source / out.relative_to(target)).exists():  # deleted from the repository: gone from the site too
            shutil.rmtree(out) if out.is_dir() else out.unlink()
    for path in sorted(source.rglob("*")):
        if path.is_dir():
            continue
        out = target / path.relative_to(source)
        out.parent.mkdir(parents=True, exist_ok=True)
        if path.suffix == ".md":
            def keep_or_note(m, folder=path.parent):
                return m.group(0) if (folder / m.group(2)).is_file() else f"*(figure `{m.group(2)}`: not kept, see the git history)*"
            text = IMAGE.sub(keep_or_note, path.read_text())
            if not out.exists() or out.read_text() != text:
                out.write_text(text)
        elif not out.exists() or out.stat().st_size != path.stat().st_size or out.stat().st_mtime < path.stat().st_mtime:
            shutil.copy2(path, out)


_mirror_results()
_mirror_results(ROOT / "docs" / "benchmarks", HERE / "benchmarks")  # the maintained benchmarks' reports, likewise
suppress_warnings = ["myst.header"]  # some generated result pages open at H2


def _cli_reference(target: Path = HERE / "cli-reference.md") -> None:
    """Every subcommand's --help, from the parser itself, so that the page lists every option there is."""
    import argparse
    import os

    from ernie_rws.cli import build_parser

    os.environ["COLUMNS"] = "80"  # argparse's wrapping, the same on every machine
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    parts = ["# Command reference", "",
             "Generated from the command line's own parser when the site is built (`ernie-rws COMMAND --help`).", "",
             "```text", parser.format_help().rstrip(), "```", ""]
    for name, command in sub.choices.items():
        parts += [f"## `ernie-rws {name}`", "", "```text", command.format_help().rstrip(), "```", ""]
    text = "\n".join(parts)
    if not target.exists() or target.read_text() != text:
        target.write_text(text)


_cli_reference()
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3

source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
templates_path = ["_templates"]
exclude_patterns = ["_build", "api/generated/*.md"]

autosummary_generate = True
# autosummary imports every submodule to list it, and importing ernie_rws.__main__ runs the command line
# (python -m ernie_rws): an empty module stands in for it (it holds nothing to document)
sys.modules.setdefault("ernie_rws.__main__", types.ModuleType("ernie_rws.__main__"))
# autosummary writes a stub per module and never deletes one: a stub of a module renamed or removed since the last
# build would be a page outside every toctree (a warning, so an error), and is deleted here
API_STUBS = HERE / "api" / "generated"
for stub in API_STUBS.glob("ernie_rws*.rst"):
    try:
        found = importlib.util.find_spec(stub.stem) is not None
    except ImportError:
        found = False
    if not found:
        stub.unlink()
autosummary_imported_members = False
autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "signature"
autodoc_preserve_defaults = True
napoleon_google_docstring = False
napoleon_numpy_docstring = True

html_theme = "pydata_sphinx_theme"
html_title = "ernie-rws"
html_static_path: list[str] = []
html_theme_options = {
    "navbar_align": "left",
    "show_toc_level": 2,
    "navigation_with_keys": False,
}
html_show_sourcelink = False


# The docstrings are written as plain text with reST roles: "name: what it is" lines whose continuation is
# indented (a hanging indent), and |x| for a norm. reST reads a hanging indent inside a paragraph as an
# error and |x| as a substitution, so before autodoc renders a docstring this hook puts a blank line
# before each line that a deeper-indented one follows (it becomes a definition-list term) and after each
# indented run, and escapes a bar outside inline literals. Literal blocks (after "::") are left as written.
# The docstrings themselves stay as they are; real reST errors in them (and in these pages) still fail -W.
def _indent(line: str) -> int:
    return len(line) - len(line.lstrip())


def _escape_bars(line: str) -> str:
    parts = line.split("``")
    return "``".join(p if i % 2 else p.replace("|", "\\|") for i, p in enumerate(parts))


def plain_text_docstring(app, what, name, obj, options, lines: list[str]) -> None:
    out: list[str] = []
    literal_indent = None  # the indent of the line that opened a literal block, while inside it
    for i, line in enumerate(lines):
        blank = not line.strip()
        if literal_indent is not None and (blank or _indent(line) > literal_indent):
            out.append(line)
            continue
        literal_indent = None
        if blank:
            out.append(line)
            continue
        prev = out[-1] if out else ""
        nxt = lines[i + 1] if i + 1 < len(lines) else ""
        if prev.strip() and _indent(line) < _indent(prev):
            out.append("")  # the end of an indented run
        if prev.strip() and nxt.strip() and _indent(nxt) > _indent(line) and _indent(line) <= _indent(prev):
            out.append("")  # a term of a hanging indent starts a block of its own
        out.append(_escape_bars(line))
        if line.rstrip().endswith("::"):
            literal_indent = _indent(line)
    lines[:] = out


def setup(app):
    app.connect("autodoc-process-docstring", plain_text_docstring, priority=600)  # after napoleon's (500)
