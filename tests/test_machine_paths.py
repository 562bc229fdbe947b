"""No committed text file holds an absolute path of one machine (a checkout, a home, a scratch folder).

Every file `git ls-files` lists is read as text (binary files are skipped); a path that starts at one of
the folders of MACHINE_ROOTS, in a path-like context (not inside a longer path or a URL), fails the test
with the file and line. A file whose paths another issue removes is listed in EXEMPT with the reason, and
an exemption that no longer matches anything fails too, so the list only shrinks.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MACHINE_ROOTS = ("work", "root", "home", "tmp")
# "/" + a root + "/" + a path character, not preceded by a character of a longer path, a URL or a variable
PATTERN = re.compile(r"(?<![\w.~$/:-])/(?:" + "|".join(MACHINE_ROOTS) + r")/[\w.$-]")

# files another issue rewrites (their paths are commands as they were run): remove an entry when its file is clean
EXEMPT = {
    "benchmarks/census.py": "study generator (usage lines), owned by issue 36",
    "benchmarks/limits.py": "study generator (usage lines), owned by issue 36",
}


def machine_paths(text: str) -> list[tuple[int, str]]:
    """(line number, line) of every line of ``text`` with an absolute machine path."""
    return [(n, line.strip()) for n, line in enumerate(text.splitlines(), 1) if PATTERN.search(line)]


def _committed_text_files() -> dict[str, str]:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    names = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout.decode().split("\0")
    files = {}
    for name in filter(None, names):
        path = ROOT / name
        if not path.is_file():
            continue  # deleted in the work tree, not yet committed
        data = path.read_bytes()
        if b"\0" in data[:8192]:
            continue  # binary
        try:
            files[name] = data.decode("utf-8")
        except UnicodeDecodeError:
            continue
    return files


def test_the_pattern_finds_machine_paths_and_only_those():
    """The pattern catches a checkout's, a home's and a scratch folder's path, not a relative path or a URL."""
    sep = "/"
    found = [sep + "work" + sep + "wt-robust/docs", "cp a " + sep + "tmp" + sep + "store b", 'Path("' + sep + "root" + sep + '.cache")',
             "--store=" + sep + "home" + sep + "me/x"]
    clean = ["docs/reproduction/robustness_full/x.md", "ernie_rws" + sep + "tmp" + sep + "x", "https://example.org" + sep + "home" + sep + "x",
             "a work" + sep + "b", "$TMPDIR" + sep + "tmp" + sep + "x"]
    assert [bool(machine_paths(s)) for s in found] == [True] * len(found)
    assert [bool(machine_paths(s)) for s in clean] == [False] * len(clean)


def test_no_committed_file_holds_a_machine_path():
    """Every committed text file is free of absolute machine paths, but the exempted ones (which must still need it)."""
    files = _committed_text_files()
    assert len(files) > 50  # the listing worked
    offenders = {name: hits for name, text in files.items() if (hits := machine_paths(text))}
    new = [f"{name}:{n}: {line[:160]}" for name, hits in sorted(offenders.items()) if name not in EXEMPT for n, line in hits]
    assert not new, "absolute machine paths in committed files (make them relative to the repository):\n" + "\n".join(new)
    stale = sorted(name for name in EXEMPT if name not in offenders)
    assert not stale, f"these files are clean now: remove them from EXEMPT in {Path(__file__).name}: {stale}"
