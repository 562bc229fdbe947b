"""What identifies the code a process runs: the package version and a hash of its source files.

``__version__`` is the same on every commit; :data:`SOURCE_HASH` tells two checkouts (or one checkout
edited meanwhile) apart. Both are fixed when the package is imported, so a process's stamp describes
the code it loaded, not what its files hold later. Workers of a study compare their stamp with the
client's and refuse to run under another (:func:`ernie_rws.studies.execution.workers.check_stamp`).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

__version__ = "0.1.0"

PACKAGE_DIR = Path(__file__).resolve().parent


def source_hash(root: Path = PACKAGE_DIR) -> str:
    """SHA-256 over every ``.py`` file below ``root`` (relative path and bytes, in sorted order), hex."""
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


SOURCE_HASH = source_hash()
STAMP = f"{__version__}+{SOURCE_HASH[:16]}"  # what a worker must match: version and source


def git_commit() -> str:
    """The checkout's commit (12 hex digits), with " (work tree changed)" when tracked files differ from it, or
    "unknown (not a git checkout)": what a generated document's header names."""
    import subprocess

    def git(*args: str) -> str:
        return subprocess.run(["git", *args], capture_output=True, text=True, check=True, cwd=PACKAGE_DIR).stdout.strip()

    try:
        head, dirty = git("rev-parse", "--short=12", "HEAD"), git("status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.CalledProcessError):
        return "unknown (not a git checkout)"
    return head + (" (work tree changed)" if dirty else "")
