"""The package's structure, from its source: no import cycle, no deferred import of the package, short functions, unique module names,
and a code stamp that tells edited sources apart."""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

import pytest

from ernie_rws.errors import ClusterError
from ernie_rws.studies.execution import workers
from ernie_rws.version import STAMP, source_hash

TOOL = Path(__file__).resolve().parents[1] / "tools" / "check_structure.py"


def _tool():
    spec = importlib.util.spec_from_file_location("check_structure", TOOL)
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("check_structure", module)
    spec.loader.exec_module(module)
    return module


def test_no_import_cycle_in_the_package():
    """No two modules of ernie_rws import each other, directly or round a loop (imports in functions included)."""
    assert _tool().find_cycles(_tool().import_graph()) == []


def test_no_import_of_the_package_inside_a_function_outside_the_command_line():
    """Every module of ernie_rws/ but the commands of cli/ imports the package's modules it needs at its top."""
    assert _tool().lazy_imports() == []


def test_no_function_over_sixty_lines():
    """Every function of ernie_rws/ is at most 60 lines long: no exemption list."""
    tool = _tool()
    assert tool.long_functions() == [] and not hasattr(tool, "ALLOWED")


def test_no_two_modules_share_a_name():
    """No two modules of ernie_rws/ (but the commands of cli/, which mirror them) have the same file name."""
    assert _tool().same_names() == []


def test_the_structure_checks_find_what_they_check(tmp_path, monkeypatch):
    """The checks are not vacuous: a deferred package import, a 61-line function and a duplicate module name in a
    scratch package are each found."""
    tool = _tool()
    pkg = tmp_path / "ernie_rws"
    (pkg / "a").mkdir(parents=True)
    (pkg / "cli").mkdir()
    body = "\n".join(f"    x{i} = {i}" for i in range(60))
    (pkg / "x.py").write_text(f"def f():\n    from . import y\n{body}\n")
    (pkg / "a" / "x.py").write_text("import math\n")
    (pkg / "cli" / "x.py").write_text("def g():\n    from .. import x\n")
    monkeypatch.setattr(tool, "PACKAGE", pkg)
    monkeypatch.setattr(tool, "ROOT", tmp_path)
    monkeypatch.setattr(tool, "LAZY_ALLOWED", pkg / "cli")
    assert tool.lazy_imports() == ["ernie_rws/x.py:2"]
    assert tool.long_functions() == [("x.py:f", 62)]
    assert tool.same_names() == [["a/x.py", "x.py"]]


def test_the_source_hash_changes_with_any_source_file(tmp_path):
    """Editing, adding or renaming a .py file changes the hash; other files do not."""
    (tmp_path / "a.py").write_text("x = 1\n")
    before = source_hash(tmp_path)
    (tmp_path / "notes.txt").write_text("not source")
    assert source_hash(tmp_path) == before
    (tmp_path / "a.py").write_text("x = 2\n")
    edited = source_hash(tmp_path)
    (tmp_path / "a.py").rename(tmp_path / "b.py")
    assert len({before, edited, source_hash(tmp_path)}) == 3


def test_a_worker_refuses_a_client_of_other_code_naming_both_stamps():
    """A task stamped with another version or source hash is refused with a ClusterError naming both stamps."""
    workers.check_stamp(STAMP)  # the same code: accepted
    other = STAMP.split("+")[0] + "+0123456789abcdef"
    with pytest.raises(ClusterError, match=re.escape(f"runs ernie-rws {STAMP}, the client {other}")):
        workers.check_stamp(other)


def test_no_branch_on_the_transcription_outside_its_registry():
    """Every difference between the transcriptions is a method of the transcription: no module of ernie_rws/ but the
    registry (transcription/__init__.py) compares ``transcription ==`` or ``!=``."""
    package = TOOL.parents[1] / "ernie_rws"
    found = [f"{path.relative_to(package)}:{n}" for path in sorted(package.rglob("*.py"))
             for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
             if re.search(r"transcription\s*[!=]=", line) and path != package / "transcription" / "__init__.py"]
    assert found == []
