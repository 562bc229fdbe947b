"""The seeded cases keep their optima across refactorings: c_et to 1e-9 and IPOPT's iteration count as
recorded by ``tools/seeded_baseline.py`` on the commit named in the file (before the transcriptions were
put behind one interface). A change of the formulation that moves them must re-record the file and say so."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ernie_rws.solve import refine_gait

from conftest import solved

DATA = Path(__file__).parent / "data"


def _baseline(name: str) -> dict:
    return json.loads((DATA / name).read_text())


def _check(recorded, result) -> None:
    cet, iterations, success = recorded
    assert result.success is success
    assert result.cost_of_transport == pytest.approx(cet, rel=0, abs=1e-9)
    assert result.iterations == iterations


@pytest.mark.parametrize("name", ["base", "point_mass", "wheel"])
def test_contact_implicit_seeded_cases_keep_their_optima(name):
    """Base, point mass and wheel at v* 0.18 (N = 20, built-in seed): the recorded c_et to 1e-9, the same iterations."""
    data = _baseline("seeded_cases.json")
    _check(data["cases"][name], solved(name, data["N"]))


@pytest.mark.parametrize("name", ["point_mass", "wheel"])
def test_hybrid_seeded_cases_keep_their_optima(name):
    """The point mass and the wheel refined on N_h = 10 intervals from their N = 20 optima: the recorded c_et to
    1e-9, the same iterations."""
    data = _baseline("seeded_cases.json")
    _check(data["cases"][f"hybrid_{name}"], refine_gait(solved(name, data["N"]), data["N_h"]))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["base", "point_mass", "wheel"])
def test_seeded_cases_on_the_paper_grid_keep_their_optima(name):
    """The same on the paper's grid (N = 60) and its hybrid counterpart (N_h = 20) where recorded."""
    data = _baseline("seeded_cases_paper.json")
    source = solved(name, data["N"])
    _check(data["cases"][name], source)
    if f"hybrid_{name}" in data["cases"]:
        _check(data["cases"][f"hybrid_{name}"], refine_gait(source, data["N_h"]))
