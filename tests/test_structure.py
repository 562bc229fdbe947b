"""The package's structure, from its source: no import cycle, no deferred import in studies/, short functions,
and a code stamp that tells edited sources apart."""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

import pytest

from ernie_rws.errors import ClusterError
from ernie_rws.studies import workers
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


def test_no_import_inside_a_function_in_studies():
    """Every module of ernie_rws/studies/ imports what it needs at its top."""
    assert _tool().lazy_imports() == []


def test_no_function_over_sixty_lines_but_the_named_exceptions():
    """Every function of ernie_rws/ is at most 60 lines long, but those listed with the reason they may be longer."""
    tool = _tool()
    assert [name for name, _ in tool.long_functions() if name not in tool.ALLOWED] == []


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
