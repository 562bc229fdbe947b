"""Benchmark: where the one-off solve's time goes, from IPOPT's own timing statistics.

Runs the solve of issue 16's one-off (``ernie-rws optimize --robot wheel --wheel-mass 10 --regen 1
--speed 0.18``: the cold plan, three IPOPT stages) ``--rounds`` times, each in a new process with the
compiled cache warm, IPOPT's ``print_timing_statistics`` on (an output option: the iterates are the
same), and sums over the stages IPOPT's wall seconds of

- the NLP's functions ("Function Evaluations": the compiled library),
- the linear algebra ("PDSystemSolverTotal": MUMPS' factorizations and solves of the KKT system,
  with the inertia corrections' extra factorizations and the adaptive barrier update's extra solves),
- the rest of IPOPT's algorithm ("OverallAlgorithm" less the two),

with the process's wall time and what lies outside IPOPT (imports, the restored solver, the seed, the
result). ``--cases`` adds the base biped and the 10 kg point mass at the same speed.

    python benchmarks/solve_breakdown.py [--rounds 5] [--cases wheel base point-mass] [-N 60]
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import time

from ernie_rws.studies.reporting.markdown import markdown_table

CHILD = """
import sys, time
t0 = time.perf_counter()
from ernie_rws.config import ProblemConfig
from ernie_rws.solve import solve_gait
cfg = ProblemConfig(robot={robot!r}, added_mass=10.0, eta_neg_wheel=1.0, speed=0.18, step_length=None, N={N},
                    ipopt=(("print_level", 3), ("print_timing_statistics", "yes")))
r = solve_gait(cfg, wait=True)
print("RESULT", r.success, r.iterations, repr(float(r.cost_of_transport)), time.perf_counter() - t0, flush=True)
"""
TIMERS = {"overall": "OverallAlgorithm", "linear": "PDSystemSolverTotal", "functions": "Function Evaluations"}


def run_once(robot: str, N: int = 60) -> dict:
    """One process solving ``robot``'s one-off problem on ``N`` waypoints: the summed timers, the process's wall
    time, the iterations and c_et."""
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", CHILD.format(robot=robot, N=N)], capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"the solve of {robot} failed (exit code {proc.returncode}): {proc.stderr[-500:]}")
    sums = dict.fromkeys(TIMERS, 0.0)
    found = dict.fromkeys(TIMERS, 0)
    for line in proc.stdout.splitlines():
        for key, label in TIMERS.items():
            m = re.match(rf"\s*{re.escape(label)}\.*:\s+[\d.]+ \(sys:\s+[\d.]+ wall:\s+([\d.]+)\)", line)
            if m:
                sums[key] += float(m.group(1))
                found[key] += 1
    if len(set(found.values())) != 1 or not found["overall"]:
        raise RuntimeError(f"IPOPT's timing statistics of {robot} not read (timers found per stage: {found})")
    result = next(line.split() for line in proc.stdout.splitlines() if line.startswith("RESULT"))
    return {"wall": wall, **sums, "rest": sums["overall"] - sums["linear"] - sums["functions"],
            "outside": wall - sums["overall"], "success": result[1], "iterations": int(result[2]), "c_et": float(result[3])}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--cases", nargs="+", default=["wheel"], choices=["wheel", "base", "point-mass"])
    ap.add_argument("-N", "--waypoints", type=int, default=60)
    args = ap.parse_args(argv)
    runs: dict[str, list[dict]] = {case: [] for case in args.cases}
    for case in args.cases:
        run_once(case, args.waypoints)  # warms the compile cache (compiles the library once if it is missing)
    for k in range(args.rounds):
        for case in args.cases:
            run = run_once(case, args.waypoints)
            runs[case].append(run)
            print(k, case, {key: round(v, 3) if isinstance(v, float) else v for key, v in run.items()}, file=sys.stderr, flush=True)
    print(f"v* 0.18, 10 kg, N = {args.waypoints}, cold plan, compiled cache warm; {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
          f"load average {os.getloadavg()[0]:.2f}; medians of {args.rounds} processes, wall seconds (share of the process)\n")
    rows = []
    for case, rs in runs.items():
        med = {key: statistics.median(r[key] for r in rs) for key in ("wall", "functions", "linear", "rest", "outside")}
        share = {key: f"{med[key]:.2f} ({100 * med[key] / med['wall']:.0f} %)" for key in med}
        rows.append([case, " ".join(f"{r['wall']:.2f}" for r in rs), f"{med['wall']:.2f}", share["linear"], share["functions"],
                     share["rest"], share["outside"], " ".join(sorted({str(r["iterations"]) for r in rs})),
                     " ".join(sorted({f"{r['c_et']:.9f}" for r in rs})), " ".join(sorted({r["success"] for r in rs}))])
    print(markdown_table(["robot", "process wall s (each)", "median", "linear algebra (MUMPS)", "NLP functions",
                          "rest of IPOPT", "outside IPOPT", "iterations", "c_et", "converged"], rows))
    return 0


if __name__ == "__main__":
    from _report import report  # the script's folder, benchmarks/, is sys.path[0]

    with report("solve_breakdown"):
        code = main()
    raise SystemExit(code)
