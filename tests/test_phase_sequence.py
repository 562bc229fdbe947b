"""The phase-sequence study's page (docs/reproduction/phase_sequence.md) is written by code from its committed gait
files: regenerating it changes nothing, a changed number is found, and the row logic keeps the cheaper converged sequence."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from ernie_rws.cli import main
from ernie_rws.studies import phase_sequence as ps

ROOT = Path(__file__).resolve().parents[1]
FOLDER = ROOT / "docs" / "reproduction" / "phase_sequence"
DOCUMENT = ROOT / "docs" / "reproduction" / "phase_sequence.md"


def test_the_committed_page_is_what_the_committed_gaits_write(monkeypatch):
    monkeypatch.chdir(ROOT)  # the page's header names the folder as the command was given
    assert main(["phases", "docs/reproduction/phase_sequence", "--check"]) == 0


def test_a_changed_number_is_found(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    page = tmp_path / "phase_sequence.md"
    text = DOCUMENT.read_text(encoding="utf-8")
    lines = text.splitlines()
    row = next(i for i, line in enumerate(lines) if line.startswith("| point mass"))
    cells = lines[row].split(" | ")
    cells[2] = "0.99999"  # the single-support c_et
    lines[row] = " | ".join(cells)
    page.write_text("\n".join(lines) + "\n", encoding="utf-8")
    assert main(["phases", "docs/reproduction/phase_sequence", "--document", str(page), "--check"]) == 1
    assert f"{page}:{row + 1}: differs" in capsys.readouterr().err


class _Gait:
    """What case_row reads of a gait: converged or not, its cost, its phases."""

    def __init__(self, cost, ok=True, status="Solve_Succeeded"):
        self.cost_of_transport, self._ok, self.status = cost, ok, status
        self.impact, self.t, self.config = None, [0.0], None

    def is_optimal(self):
        return self._ok


def test_the_cheaper_converged_sequence_is_kept_and_an_unconverged_one_is_named(monkeypatch):
    monkeypatch.setattr(ps, "single_support_points", lambda g: 1)
    case = ps.Case("point mass", "v* 0.18")

    class _Double(_Gait):
        def __init__(self, cost, ok=True, status="Solve_Succeeded"):
            super().__init__(cost, ok, status)
            self.t, self.v = [0.0, 0.05, 0.1], np.array([[1.0], [0.0], [0.0]])
            self.config = type("C", (), {"double_support": 4, "h_min": 0.01})()

    row = ps.case_row(case, {"single": _Gait(0.2), "double-from-ci": _Double(0.1), "double-from-single": _Double(0.3)})
    assert row["kept"] == "double support" and row["double c_et"] == 0.1 and row["double / single"] == pytest.approx(0.5)
    assert row["at its shortest"] is False and row["at rest"] is True  # 0.05 s > 4 x 0.01 s; still after the touchdown
    row = ps.case_row(case, {"single": _Gait(0.2), "double-from-ci": _Double(0.1, ok=False, status="Maximum_Iterations_Exceeded")})
    assert row["kept"].startswith("single support (double support did not converge)") and math.isinf(row["double c_et"])
    assert "Maximum_Iterations_Exceeded" in row["double not converged"]
    assert "did not converge at: point mass at v* 0.18" in ps._verdict([row])


def test_the_study_folder_copies_and_regenerates_alike(tmp_path):
    """The page depends on the gait files and the manifest only (not on where the folder is)."""
    copy = tmp_path / "phase_sequence"
    shutil.copytree(FOLDER, copy)
    assert ps.sequence_document(copy, "cmd") == ps.sequence_document(FOLDER, "cmd")
