"""The documentation site (docs/site, `make docs`) as a reader's browser shows it: headless Chromium opens the
built index and the API page of ``solve_gait`` and finds the function's signature rendered.

The site is built into build/docs if it is not there (the command of `make docs`: Sphinx, every warning an
error). A clean build takes longer than the fast tier can spare (about a minute on two shared cores), so
this is in the slow tier; CI runs `make docs` just before `make test-slow`, and the test then only reads
it. Without Chromium the tests are skipped locally and fail under CI=true (as tests/test_browser.py).
"""

from __future__ import annotations

import html
import inspect
import re
import subprocess
import sys
from pathlib import Path

import pytest

from ernie_rws.playback.browser import FLAGS
from ernie_rws.solve import solve_gait

pytestmark = [pytest.mark.browser, pytest.mark.slow]

ROOT = Path(__file__).resolve().parents[1]
SITE = ROOT / "build" / "docs"  # make docs's DOCS_OUT



@pytest.fixture(scope="module")
def site() -> Path:
    """The built site, built here (as make docs does) when absent."""
    if not (SITE / "index.html").is_file():
        pytest.importorskip("sphinx", reason="the docs extra (pip install -e '.[docs]')")
        build = subprocess.run([sys.executable, "-m", "sphinx", "-b", "html", "-W", "--keep-going", "-q", str(ROOT / "docs" / "site"),
                                str(SITE)], capture_output=True, text=True, timeout=900)
        assert build.returncode == 0, f"the site did not build:\n{build.stderr[-4000:]}"
    return SITE


def rendered(chromium: str, page: Path, tmp_path: Path) -> str:
    """The page's DOM after Chromium has loaded it and run its scripts."""
    out = subprocess.run([chromium, *FLAGS, f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=3000", "--dump-dom",
                          page.resolve().as_uri()], capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    assert out.returncode == 0 and "<html" in out.stdout.lower(), out.stderr[-2000:]
    return out.stdout


def test_the_index_shows_the_toolkit_and_links_the_guide_and_the_api(chromium, site, tmp_path):
    """The index renders with its title, the gait picture, and links to the user guide and the API reference."""
    dom = rendered(chromium, site / "index.html", tmp_path)
    assert re.search(r"<title>[^<]*ernie-rws[^<]*</title>", dom)
    assert "What does a reaction wheel do to the energy cost of walking?" in dom
    assert re.search(r'<img[^>]+src="_images/gait\.png"', dom)
    links = set(re.findall(r'href="([^"#]+)', dom))
    assert {"guide/index.html", "api.html"} <= links
    assert (site / "guide" / "transcriptions.html").is_file() and (site / "results" / "report.html").is_file()


def test_the_api_page_of_solve_gait_renders_its_signature(chromium, site, tmp_path):
    """The API reference has a page with solve_gait's entry (wherever the module is), and in the browser that entry
    shows its name and every parameter of the function's real signature, and its docstring's first words."""
    target = f"{solve_gait.__module__}.solve_gait"
    pages = [p for p in (site / "api" / "generated").glob("*.html") if f'id="{target}"' in p.read_text()]
    assert len(pages) == 1, f"no single API page documents {target}"
    dom = rendered(chromium, pages[0], tmp_path)
    entry = re.search(rf'<dt[^>]*id="{re.escape(target)}"[^>]*>(.*?)</dt>\s*<dd>(.*?)</dd>', dom, re.S)
    assert entry, "the signature's <dt> is not in the rendered page"
    signature = html.unescape(re.sub(r"<[^>]+>", "", entry.group(1)))
    assert re.search(r"solve_gait\s*\(", signature)
    for name in inspect.signature(solve_gait).parameters:
        assert re.search(rf"\b{name}\b", signature), f"parameter {name} not rendered in {signature!r}"
    first_words = " ".join(inspect.getdoc(solve_gait).split()[:4])
    assert first_words in " ".join(html.unescape(re.sub(r"<[^>]+>", "", entry.group(2))).split())
