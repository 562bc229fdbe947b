"""The optimize command: JSON summary, exit codes, the unconverged last iterate."""

from __future__ import annotations

import json

import pytest

from ernie_rws.cli import main
from ernie_rws.result import load_gait


def test_optimize_prints_json_summary_and_saves(tmp_path, capsys, point_mass_gait, monkeypatch):
    """--json ends with one JSON object holding the required keys; --out writes a loadable gait; the
    command waits for its background compilations before it exits."""
    from ernie_rws import codegen

    finished = []
    monkeypatch.setattr(codegen, "finish_background", lambda: finished.append(True))
    seed = tmp_path / "seed.npz"
    from ernie_rws.result import save_gait

    save_gait(point_mass_gait, seed)
    out = tmp_path / "pm.npz"
    code = main(["optimize", "--robot", "point-mass", "--speed", "0.19", "-N", str(point_mass_gait.N), "--seed", str(seed),
                 "--out", str(out), "--json"])  # the fixture's grid: its solver is built already
    last = capsys.readouterr().out.strip().splitlines()[-1]
    summary = json.loads(last)
    for key in ("success", "status", "cost_of_transport", "speed", "step_length", "iterations", "solve_time_s",
                "complementarity_residual", "max_constraint_violation"):
        assert key in summary
    assert code == 0 and summary["success"] is True
    assert summary["speed"] == pytest.approx(0.19, abs=1e-9)
    assert load_gait(out).cost_of_transport == pytest.approx(summary["cost_of_transport"])
    assert finished == [True]


def test_failed_solve_exits_nonzero_and_marks_the_file(tmp_path, capsys, monkeypatch):
    """A solve that does not converge exits 1, writes the last iterate marked unsuccessful, prints no optimum."""
    import ernie_rws.config as config
    import ernie_rws.solve.solver as solve

    monkeypatch.setattr(config, "DEFAULT_IPOPT", config.DEFAULT_IPOPT + (("max_iter", 2),))
    monkeypatch.setattr(solve, "_SOLVERS", {})  # the crippled solver must not outlive this test in the cache
    monkeypatch.setenv("ERNIE_RWS_COMPILE", "0")  # a new structure: its library is not what this test is about
    out = tmp_path / "fail.npz"
    code = main(["optimize", "--robot", "base", "--speed", "0.18", "--out", str(out), "--json"])
    text = capsys.readouterr().out
    assert code == 1
    assert "NOT CONVERGED" in text and "OPTIMAL:" not in text
    assert json.loads(text.strip().splitlines()[-1])["success"] is False
    assert not load_gait(out).success



def test_background_compilations_are_finished_before_a_one_off_command_exits(capsys, monkeypatch, tmp_path):
    """codegen.finish_background waits for a still-running background compilation (here a stand-in
    process that writes its file after 1 s), saying so on stderr: at exit it would be stopped, and the
    next run of the same problem would compile again."""
    import subprocess
    import sys

    from ernie_rws import codegen

    done = tmp_path / "library"
    proc = subprocess.Popen([sys.executable, "-c", f"import time, pathlib; time.sleep(1); pathlib.Path({str(done)!r}).touch()"])
    monkeypatch.setattr(codegen, "_BACKGROUND", [proc])
    codegen.finish_background()
    assert done.exists() and proc.returncode == 0
    assert "finishing the compiled library" in capsys.readouterr().err


@pytest.mark.slow
def test_the_demo_saves_an_optimal_gait_and_its_playback_and_caches_its_library(tmp_path, capsys, monkeypatch):
    """The README's main command (``make demo`` runs ``ernie-rws demo --out out``) from an empty cache: an
    optimal 10 kg wheel gait at v* 0.18 and its hybrid refinement, their gait files and one self-contained
    playback page showing both (each label naming its transcription), and both compiled libraries left in
    the cache for the next run."""
    import ernie_rws.solve.solver as solve

    monkeypatch.setenv("ERNIE_RWS_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(solve, "_SOLVERS", {})  # one cache for both transcriptions' solvers
    assert main(["demo", "--out", str(tmp_path / "out")]) == 0
    gait = load_gait(tmp_path / "out" / "wheel_gait.npz")
    assert gait.success and gait.speed == pytest.approx(0.18, abs=1e-9)
    hybrid = load_gait(tmp_path / "out" / "wheel_gait_hybrid.npz")
    assert hybrid.success and hybrid.config.transcription == "hybrid" and hybrid.speed == pytest.approx(0.18, abs=1e-9)
    printed = capsys.readouterr().out
    assert f"contact-implicit {gait.cost_of_transport:.4f}, hybrid {hybrid.cost_of_transport:.4f}" in printed
    html = (tmp_path / "out" / "wheel_gait.html").read_text()
    assert "<html" in html.lower()  # its self-containment: tests/test_playback.py
    assert len(list((tmp_path / "cache").glob("nlp_*.so"))) == 2
