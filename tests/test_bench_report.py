"""The maintained benchmarks' reports (benchmarks/_report.py): a generated header of the machine, then the
benchmark's own output; every maintained benchmark writes through it."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"
sys.path.insert(0, str(BENCH))
import _report  # noqa: E402

MAINTAINED = ("dynamics", "solve", "compile", "reproduce", "solve_breakdown", "hybrid_accuracy", "hybrid_simulation")


def test_the_report_opens_with_the_machine_and_holds_the_output(tmp_path, monkeypatch, capsys):
    """The header carries the commit, date, CPU model, cores, load, Python and package versions and the command,
    read from the machine; the printed table follows it, and is still printed."""
    monkeypatch.setenv("ERNIE_RWS_BENCH_REPORTS", str(tmp_path))
    with _report.report("toy", argv=[str(BENCH / "toy.py"), "--rounds", "2"]) as path:
        print("| a | b |\n|---|---|\n| 1 | 2 |")
    assert "| 1 | 2 |" in capsys.readouterr().out
    text = path.read_text()
    assert path == tmp_path / "toy.md" and text.startswith("# Benchmark: toy\n")
    fields = dict(re.findall(r"^\| ([^|]+?) \| (.+) \|$", text.split("\n\n| a |")[0], re.M))
    assert fields["command"] == "`python benchmarks/toy.py --rounds 2`"
    assert re.fullmatch(r"([0-9a-f]{12}( \(work tree changed\))?|unknown)", fields["commit"])
    assert re.fullmatch(r"\d{4}-\d\d-\d\d \d\d:\d\d UTC", fields["date"])
    assert fields["CPU"] == _report.cpu_model() and fields["CPU"] != ""
    assert re.fullmatch(r"\d+ usable of \d+", fields["cores"])
    assert re.fullmatch(r"before [\d.]+ / [\d.]+ / [\d.]+, after [\d.]+ / [\d.]+ / [\d.]+", fields["load average (1, 5, 15 min)"])
    assert fields["software"].startswith(f"Python {sys.version_info.major}.{sys.version_info.minor}.") and "casadi " in fields["software"]
    assert text.rstrip().endswith("| a | b |\n|---|---|\n| 1 | 2 |")


def test_a_failed_run_leaves_no_report(tmp_path, monkeypatch):
    """An exception in the benchmark writes nothing (the last report stays as it was)."""
    monkeypatch.setenv("ERNIE_RWS_BENCH_REPORTS", str(tmp_path))
    try:
        with _report.report("toy"):
            print("half a table")
            raise RuntimeError("boom")
    except RuntimeError:
        pass
    assert not (tmp_path / "toy.md").exists()


def test_the_cpu_model_is_read_from_cpuinfo(tmp_path):
    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text("processor\t: 0\nvendor_id\t: X\nmodel name\t: Example CPU 9000 @ 3.0GHz\n")
    assert _report.cpu_model(cpuinfo) == "Example CPU 9000 @ 3.0GHz"


def test_every_maintained_benchmark_writes_its_report_and_nothing_else_is_left():
    """Each maintained benchmark, run as a script, writes through _report under its own name; benchmarks/ holds
    those, the study generators and the helpers only (the one-day experiments are in the history)."""
    for name in MAINTAINED:
        source = (BENCH / f"{name}.py").read_text()
        main_block = source.split('if __name__ == "__main__":', 1)[1]
        assert "from _report import report" in main_block and f'with report("{name}"):' in main_block, name
    for gone in ("ipopt_options", "mumps_ordering", "one_off", "warm_chain", "hybrid_speed_sweep"):
        assert not (BENCH / f"{gone}.py").exists(), gone


def test_a_benchmark_that_exits_early_writes_no_report(tmp_path):
    """Run as a script, a benchmark finds _report in its own folder; ``--help`` (argparse's exit, inside the
    report's block) is no finished run, so no report is written."""
    env = {"ERNIE_RWS_BENCH_REPORTS": str(tmp_path), "PATH": "/usr/bin:/bin"}
    out = subprocess.run([sys.executable, str(BENCH / "reproduce.py"), "--help"], capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 0 and "usage" in out.stdout
    assert not list(tmp_path.iterdir())  # argparse's exit is no finished run


def test_the_commit_ignores_the_reports_a_batch_rewrites(tmp_path, monkeypatch):
    """A tracked file changed marks the commit; a report rewritten by an earlier benchmark of the batch does not."""
    def git(*args):
        subprocess.run(["git", *args], cwd=tmp_path, check=True, capture_output=True)

    git("init", "-q")
    (tmp_path / "docs" / "benchmarks").mkdir(parents=True)
    (tmp_path / "code.py").write_text("x = 1\n")
    (tmp_path / "docs" / "benchmarks" / "a.md").write_text("old\n")
    git("add", "-A")
    git("-c", "user.name=t", "-c", "user.email=t@example.org", "commit", "-qm", "first")
    monkeypatch.setattr(_report, "ROOT", tmp_path)
    monkeypatch.setattr(_report, "REPORTS", tmp_path / "docs" / "benchmarks")
    assert re.fullmatch(r"[0-9a-f]{12}", _report.commit())
    (tmp_path / "docs" / "benchmarks" / "a.md").write_text("new\n")
    assert re.fullmatch(r"[0-9a-f]{12}", _report.commit())
    (tmp_path / "code.py").write_text("x = 2\n")
    assert _report.commit().endswith(" (work tree changed)")
