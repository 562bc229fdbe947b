"""The touchdown-energy study (issue 37, item 5): its gaits, its document, and the check that the committed document is
what its committed gaits write."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from ernie_rws.cli import main
from ernie_rws.result import load_gait
from ernie_rws.studies.touchdown_losses import (
    CASES,
    FORMULATIONS,
    HYBRID,
    IMPACT,
    LANDING,
    PUSH_OFF,
    TouchdownStudy,
    check_document,
    document_text,
    gait_table,
    refusal_path,
    solve_study,
    study_figures,
    touchdown_table,
    write_document,
    write_manifest,
)
from ernie_rws.verify import booked_work, interval_energy

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "docs" / "reproduction" / "touchdown"
# the fixture study: one case, one step length, on small grids (each gait solves in about a second)
SMALL = TouchdownStudy(cases={"point-mass": CASES["point-mass"]}, steps=(0.6,), N=20, N_h=6)


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    folder = tmp_path_factory.mktemp("touchdown") / "store"
    solve_study(SMALL, folder, progress=lambda _: None)
    write_manifest(folder, SMALL, "ernie-rws touchdown store", "abc123", "2026-12-24")
    return folder


def test_the_committed_document_is_what_the_committed_gaits_write():
    """docs/reproduction/touchdown.md is exactly what docs/reproduction/touchdown's gait files and manifest write."""
    assert check_document(COMMITTED, COMMITTED.parent / "touchdown.md") == []


def test_the_check_names_the_file_and_the_first_line_a_changed_number_is_on(store, tmp_path):
    """A document with one number changed fails the check, which names the file and the line; the written one passes."""
    out = write_document(store, tmp_path / "touchdown.md")
    assert check_document(store, out) == []
    lines = out.read_text(encoding="utf-8").splitlines(keepends=True)
    k = next(i for i, line in enumerate(lines) if line.startswith("| point-mass | 0.6 | contact-implicit, trapezoid"))
    cells = lines[k].split(" | ")
    cells[5] = "9.9999"  # the c_et column
    lines[k] = " | ".join(cells)
    out.write_text("".join(lines), encoding="utf-8")
    problems = check_document(store, out)
    assert len(problems) == 1 and problems[0].startswith(f"{out}:{k + 1}: differs") and "9.9999" in problems[0]


def test_the_command_line_check_exits_1_on_a_changed_document(store, tmp_path, capsys):
    """``ernie-rws touchdown STORE --check`` exits 0 on the written document and 1, naming the file, once it is edited."""
    out = write_document(store, tmp_path / "doc.md")
    args = ["touchdown", str(store), "--out", str(out), "--check"]
    assert main(args) == 0
    out.write_text(out.read_text(encoding="utf-8").replace("at commit abc123", "at commit abc124"),
                   encoding="utf-8")
    assert main(args) == 1
    assert f"{out}:1: differs" in capsys.readouterr().err


def test_the_first_line_names_the_command_the_commit_and_the_date(store):
    """The document's first line is the manifest's command, commit and date."""
    first = document_text(store).splitlines()[0]
    assert "`ernie-rws touchdown store`" in first and "abc123" in first and "2026-12-24" in first


def test_the_tables_have_a_row_per_gait_and_two_touchdown_intervals_per_contact_implicit_gait(store):
    """One row per (case, step, formulation) in the c_et table; the touchdown table has the push-off and landing
    intervals of each contact-implicit gait and the hybrid gait's impact."""
    figures = study_figures(SMALL, store)
    rows = gait_table(SMALL, figures).splitlines()[2:]
    assert [r.split(" | ")[2] for r in rows] == [f.title for f in FORMULATIONS]
    where = [r.split(" | ")[3] for r in touchdown_table(SMALL, figures).splitlines()[2:]]
    assert where == [PUSH_OFF, LANDING, PUSH_OFF, LANDING, IMPACT]


def test_a_refused_refinement_is_named_in_its_row_and_in_the_findings(store, tmp_path):
    """A hybrid point the refinement refused shows its message in the table and the findings, and no numbers."""
    copy = tmp_path / "store"
    shutil.copytree(store, copy)
    hybrid = copy / SMALL.file_name("point-mass", 0.6, FORMULATIONS[2])
    hybrid.unlink()
    refusal_path(hybrid).write_text(json.dumps({"refused": "the swing foot carries load"}), encoding="utf-8")
    text = document_text(copy)
    assert "2 of 3 gaits converged" in text
    row = next(line for line in text.splitlines() if line.startswith("| point-mass | 0.6 | hybrid"))
    assert "refused: the swing foot carries load" in row and "." not in row.split("refused")[0].split(" | ", 3)[-1]


def test_over_a_periodic_contact_implicit_half_step_the_intervals_losses_add_up_to_the_motors_net_work(store):
    """Mechanical energy is periodic (leg swap), so the energy the contacts and the integration take in the N - 1
    intervals adds up to the net work the motors do at the dynamics' rates (to 1e-9 relative); the landing interval,
    where the landed foot is stopped, loses energy."""
    figures = study_figures(SMALL, store)
    for form in FORMULATIONS[:2]:
        g = load_gait(store / SMALL.file_name("point-mass", 0.6, form))
        lost = sum(interval_energy(g, i)["lost"] for i in range(1, g.N))
        assert lost == pytest.approx(booked_work(g)["dynamics_net"], rel=1e-9)
        assert figures["point-mass", 0.6, form.rule]["touchdown"][LANDING]["lost"] > 0.0
    assert figures["point-mass", 0.6, HYBRID]["touchdown"][IMPACT]["lost"] > 0.0


def test_a_second_run_solves_nothing_and_reads_its_grid_from_the_manifest(store):
    """The store resumes: every gait is there, so a second run writes no file; the manifest holds the study's grid."""
    from ernie_rws.studies.touchdown_losses import read_manifest

    assert solve_study(SMALL, store, progress=lambda _: None) == 0
    assert read_manifest(store)[0] == SMALL
