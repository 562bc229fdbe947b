"""The reports of the maintained benchmarks: ``docs/benchmarks/<name>.md``, opening with the machine they ran on.

A benchmark prints its tables (markdown) as before; run as a script, it does so inside :func:`report`,
which passes the output through to the terminal and then writes it to the report, after a header
generated here, never typed: the commit (and whether the work tree had changes), the date, the CPU
model, the cores, the load average before and after, Python's and the key packages' versions, and the
command. ``ERNIE_RWS_BENCH_REPORTS=DIR`` writes the reports elsewhere; ``=-`` writes none.

    if __name__ == "__main__":
        from _report import report
        with report("dynamics"):
            main()
"""

from __future__ import annotations

import contextlib
import datetime
import importlib.metadata
import io
import os
import platform
import shlex
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REPORTS = ROOT / "docs" / "benchmarks"
PACKAGES = ("ernie-rws", "casadi", "pin", "numpy", "scipy", "mujoco", "dask")


def _git(*args: str) -> str:
    try:
        out = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return ""
    return out.stdout.strip() if out.returncode == 0 else ""


def commit() -> str:
    """The checked-out commit, with `` (work tree changed)`` when a tracked file differs from it, or ``unknown``.
    The reports themselves do not count: a run of several benchmarks rewrites them one after the other."""
    head = _git("rev-parse", "--short=12", "HEAD")
    if not head:
        return "unknown"
    changed = _git("status", "--porcelain", "--untracked-files=no", "--", ".", f":!{REPORTS.relative_to(ROOT).as_posix()}")
    return head + (" (work tree changed)" if changed else "")


def cpu_model(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    """The CPU's model name (Linux's /proc/cpuinfo), else what the platform module says."""
    try:
        for line in cpuinfo.read_text().splitlines():
            if line.lower().startswith("model name") and ":" in line:
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def cores() -> str:
    """The CPUs this process may run on, and of the machine."""
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return f"{usable} usable of {os.cpu_count()}"


def load_average() -> str:
    return " / ".join(f"{x:.2f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "unknown"


def versions() -> str:
    found = []
    for name in PACKAGES:
        try:
            found.append(f"{name} {importlib.metadata.version(name)}")
        except importlib.metadata.PackageNotFoundError:
            continue
    return ", ".join([f"Python {platform.python_version()}", *found])


def header(name: str, argv: list[str] | None = None, load_before: str | None = None) -> str:
    """The report's opening lines: what ran, where and when (every value read from the machine)."""
    argv = sys.argv if argv is None else argv
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    load = load_average()
    lines = [
        f"# Benchmark: {name}",
        "",
        "Written by the benchmark itself (`benchmarks/_report.py`); run it again to replace this file.",
        "",
        "| run | |",
        "|---|---|",
        f"| command | `python {shlex.join([os.path.relpath(argv[0], ROOT) if argv else name, *argv[1:]])}` |",
        f"| commit | {commit()} |",
        f"| date | {now} |",
        f"| CPU | {cpu_model()} |",
        f"| cores | {cores()} |",
        f"| load average (1, 5, 15 min) | {'before ' + load_before + ', ' if load_before else ''}after {load} |",
        f"| software | {versions()} |",
        "",
    ]
    return "\n".join(lines)


class _Tee(io.TextIOBase):
    def __init__(self, *streams):
        self.streams = streams

    def write(self, s: str) -> int:
        for st in self.streams:
            st.write(s)
        return len(s)

    def flush(self) -> None:
        for st in self.streams:
            st.flush()


def report_path(name: str) -> Path | None:
    """Where the report of ``name`` goes (None: ``ERNIE_RWS_BENCH_REPORTS=-``)."""
    folder = os.environ.get("ERNIE_RWS_BENCH_REPORTS")
    if folder == "-":
        return None
    return (Path(folder) if folder else REPORTS) / f"{name}.md"


@contextlib.contextmanager
def report(name: str, argv: list[str] | None = None) -> Iterator[Path | None]:
    """Pass stdout through, and write it after the header to ``docs/benchmarks/<name>.md`` when the block
    ends without an exception (a failed run leaves the last report as it was)."""
    path = report_path(name)
    load_before = load_average()
    captured = io.StringIO()
    with contextlib.redirect_stdout(_Tee(sys.stdout, captured)):
        yield path
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(header(name, argv, load_before) + "\n" + captured.getvalue().rstrip() + "\n")
        print(f"report written to {os.path.relpath(path)}", file=sys.stderr)
