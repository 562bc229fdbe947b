"""Benchmark (issue 41): how fast a gait is solved, cold and warm, on both transcriptions.

Each measurement runs in a new process on the compiled library with the cache warm (the first round of each
structure compiles it, outside the table), IPOPT's ``print_timing_statistics`` on (an output option: the iterates
are the same), under ``taskset -c CPU`` when given. Per robot (base, 10 kg point mass, 10 kg wheel with eta_neg 1;
N = 60, N_h = 20):

- contact-implicit cold: the built-in seed at v* 0.18 (the cold plan, three stages);
- contact-implicit warm: from the v* 0.20 optimum with its multipliers (Start.DUAL) to 0.18;
- hybrid from the contact-implicit optimum at 0.18 (the one-off ``--transcription hybrid``'s refinement);
- hybrid from a hybrid neighbour (the optimum refined at v* 0.20) to 0.18: cold (primal, StageKind.REFINE) and warm
  (its multipliers, StageKind.REFINE_WARM), from the same point;
- the one-off command ``ernie-rws optimize --robot wheel --wheel-mass 10 --regen 1 --speed 0.18 --transcription
  hybrid`` from start to exit (wall).

(A stage-wise hybrid form under Fatrop and IPOPT was measured on the hybrid transcription before its stance foot
was pinned at every point, docs/benchmarks/fast_solve.md of that commit: Fatrop never returned, IPOPT took 121
iterations against the full form's 46; it was removed, the git history keeps it.)

Writes ``docs/benchmarks/fast_solve.md`` (``--out``) with a generated header (commit, date, CPU, cores, load).

    python benchmarks/fast_solve.py [--rounds 3] [--cpu 1]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = {"base": "base", "point mass": "point-mass", "wheel": "wheel"}
TIMERS = {"overall": "OverallAlgorithm", "linear": "PDSystemSolverTotal", "functions": "Function Evaluations"}

CHILD = r"""
import dataclasses, json, sys, time
from ernie_rws.config import ProblemConfig
from ernie_rws.solve import refine_gait, solve_gait, solve_hybrid
TIMING = (("print_level", 3), ("print_timing_statistics", "yes"))
cfg = ProblemConfig(robot={robot!r}, added_mass=10.0, eta_neg_wheel=1.0, speed=0.18, N=60, ipopt=TIMING)
def mark(name):
    print("MARK", name, flush=True)
def record(name, r, **extra):
    print("RESULT", json.dumps(dict(name=name, success=bool(r.success), iterations=int(r.iterations),
          seconds=float(r.solve_time), cpu=float(sum(st["cpu_seconds"] for st in r.stages)), c_et=float(r.cost_of_transport),
          **extra)), flush=True)
mark("ci_cold"); ci = solve_gait(cfg, wait=True); record("ci_cold", ci)
mark("ci_020"); ci20 = solve_gait(cfg.replace(speed=0.20), ci, wait=True); record("ci_020", ci20)
mark("ci_warm"); warm = solve_gait(cfg, ci20, wait=True); record("ci_warm", warm)
if {robot!r} != "base":
    mark("hy_refine"); hy = refine_gait(ci, 20, wait=True); record("hy_refine", hy)
    mark("hy_020"); hy20 = solve_hybrid(hy.config.replace(speed=0.20), hy, wait=True); record("hy_020", hy20)
    mark("hy_cold"); cold = solve_hybrid(hy.config, dataclasses.replace(hy20, duals=None), wait=True); record("hy_cold", cold)
    mark("hy_warm"); w = solve_hybrid(hy.config, hy20, wait=True); record("hy_warm", w)
mark("end")
"""


def _timers(text: str) -> dict:
    sums = dict.fromkeys(TIMERS, 0.0)
    for line in text.splitlines():
        for key, label in TIMERS.items():
            m = re.match(rf"\s*{re.escape(label)}\.*:\s+[\d.]+ \(sys:\s+[\d.]+ wall:\s+([\d.]+)\)", line)
            if m:
                sums[key] += float(m.group(1))
    sums["rest"] = sums["overall"] - sums["linear"] - sums["functions"]
    return sums


def _taskset(cpu: int | None) -> list[str]:
    return ["taskset", "-c", str(cpu)] if cpu is not None else []


def run_robot(robot: str, cpu: int | None) -> dict[str, dict]:
    """One process: every solve of ``robot``; name -> its result and IPOPT's summed timers."""
    proc = subprocess.run([*_taskset(cpu), sys.executable, "-c", CHILD.format(robot=robot)], capture_output=True, text=True,
                          check=False, cwd=ROOT)
    if proc.returncode != 0:
        raise RuntimeError(f"{robot}: exit code {proc.returncode}: {proc.stderr[-800:]}")
    chunks = re.split(r"^MARK (\S+)$", proc.stdout, flags=re.M)
    out = {}
    for name, text in zip(chunks[1::2], chunks[2::2]):
        line = next((row for row in text.splitlines() if row.startswith("RESULT ")), None)
        if line is not None:
            out[name] = {**json.loads(line[7:]), **_timers(text)}
    return out


def one_off(cpu: int | None) -> float:
    """Wall seconds of the one-off hybrid command from start to exit."""
    with tempfile.TemporaryDirectory() as folder:
        cmd = [*_taskset(cpu), str(Path(sys.executable).with_name("ernie-rws")), "optimize", "--robot", "wheel", "--wheel-mass",
               "10", "--regen", "1", "--speed", "0.18", "--transcription", "hybrid", "--out", str(Path(folder) / "one_off.npz")]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False, cwd=ROOT)
    if proc.returncode != 0:
        raise RuntimeError(f"one-off: exit code {proc.returncode}: {proc.stderr[-800:]}")
    return time.perf_counter() - t0


def header() -> str:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT, capture_output=True, text=True).stdout
    cpu = next((line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                if line.startswith("model name")), platform.processor())
    load = " ".join(f"{v:.2f}" for v in os.getloadavg())
    return (f"<!-- generated by benchmarks/fast_solve.py; do not edit -->\n# Fast solves (issue 41)\n\n"
            f"- commit: {commit}{' (with uncommitted changes)' if dirty else ''}\n"
            f"- date: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}\n- CPU: {cpu}; cores: {os.cpu_count()}\n"
            f"- load average (1, 5, 15 min) at the end: {load}\n")


def _table(head: list[str], rows: list[list]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    return "\n".join(lines + ["| " + " | ".join(str(c) for c in row) + " |" for row in rows])


LABELS = {"ci_cold": "contact-implicit, cold (built-in seed)", "ci_warm": "contact-implicit, warm (v* 0.20 optimum + duals)",
          "hy_refine": "hybrid from the contact-implicit optimum", "hy_cold": "hybrid from a hybrid neighbour, cold (primal)",
          "hy_warm": "hybrid from a hybrid neighbour, warm (primal-dual)"}


def solve_table(runs: dict[str, list[dict]]) -> str:
    rows = []
    for robot, rounds in runs.items():
        for name, label in LABELS.items():
            rs = [r[name] for r in rounds if name in r]
            if not rs:
                continue
            med = {k: statistics.median(r[k] for r in rs) for k in ("seconds", "cpu", "linear", "functions", "rest")}
            its = sorted({r["iterations"] for r in rs})
            rows.append([robot, label, " ".join(f"{r['seconds']:.2f}" for r in rs), f"{med['seconds']:.2f}", f"{med['cpu']:.2f}",
                         " ".join(map(str, its)), f"{1000 * med['seconds'] / max(its[0], 1):.1f}",
                         f"{med['linear']:.2f} / {med['functions']:.2f} / {med['rest']:.2f}",
                         " ".join(sorted({f"{r['c_et']:.9f}" for r in rs})), " ".join(sorted({str(r["success"]) for r in rs}))])
    return _table(["robot", "solve", "wall s (each round)", "median wall s", "median CPU s", "iterations", "ms / iteration (wall)",
                   "IPOPT: MUMPS / functions / rest [s]", "c_et", "converged"], rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--cpu", type=int, default=1, help="taskset -c CPU for every child (-1: none)")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "benchmarks" / "fast_solve.md")
    args = ap.parse_args(argv)
    cpu = None if args.cpu < 0 else args.cpu
    for robot in ROBOTS.values():
        run_robot(robot, cpu)  # warms the compile cache (compiles each structure's library once if missing)
    runs: dict[str, list[dict]] = {label: [] for label in ROBOTS}
    one_off(cpu)  # warms the command's own caches
    offs = []
    for k in range(args.rounds):
        for label, robot in ROBOTS.items():
            runs[label].append(run_robot(robot, cpu))
            print(k, label, {n: (r["iterations"], round(r["seconds"], 2)) for n, r in runs[label][-1].items()}, file=sys.stderr, flush=True)
        offs.append(one_off(cpu))
    text = header() + REPORT.format(rounds=args.rounds, cpu=cpu, table=solve_table(runs),
                                    offs=" ".join(f"{s:.2f}" for s in offs), off=statistics.median(offs))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(text)
    return 0


REPORT = """
Every child process under `taskset -c {cpu}` (one core; the machine's other core runs other engineers' work, so the
times are noisy: medians of {rounds} rounds, each round a new process per robot). N = 60, N_h = 20, v* 0.18, 10 kg
added mass, eta_neg 1 for the wheel; compiled libraries, cache warm. "seconds" is the solve's own wall time
(`GaitResult.solve_time`: the IPOPT stages, not the process start), its CPU time beside it (hardly depends on the
load); the IPOPT columns sum its timing statistics (wall) over the stages.

## Solves

{table}

## The one-off hybrid command

`ernie-rws optimize --robot wheel --wheel-mass 10 --regen 1 --speed 0.18 --transcription hybrid`, start to exit,
cache warm: {offs} s (median {off:.2f} s).

"""


if __name__ == "__main__":
    raise SystemExit(main())
