"""Benchmark: MUMPS's fill-reducing ordering (IPOPT's ``mumps_pivot_order``) and the cold solve.

For the base biped, the 10 kg point mass and the 10 kg wheel (eta_neg = 1) at v* = 0.18 (N = 60), a
cold solve from the built-in seed on the compiled library under each ordering of ``--orders``
(MUMPS: 0 AMD, 2 AMF, 4 PORD, 5 METIS, 6 QAMD, 7 automatic, IPOPT's default), ``--rounds`` times,
the orderings interleaved within each round so that the machine's drift hits all alike. Per case and
ordering it prints the median CPU seconds of the solve, of it in the NLP's functions and in IPOPT
(nearly all of it MUMPS), the iterations and inertia corrections of each stage, c_et and the status.

    python benchmarks/mumps_ordering.py [--cases wheel] [--orders 7 0 2 5] [--rounds 3]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import casadi as ca

from ernie_rws import solve as solve_module
from ernie_rws.config import ProblemConfig
from ernie_rws.studies.markdown import markdown_table

CASES = {
    "base": dict(robot="base"),
    "point-mass": dict(robot="point-mass", added_mass=10.0),
    "wheel": dict(robot="wheel", added_mass=10.0, eta_neg_wheel=1.0),
}
NAMES = {0: "AMD", 2: "AMF", 4: "PORD", 5: "METIS", 6: "QAMD", 7: "auto"}


def solve_once(case: str, order: int) -> dict:
    cfg = ProblemConfig(speed=0.18, **CASES[case], ipopt=(("mumps_pivot_order", order),))
    solver = solve_module.build_solver(cfg, wait=True)
    t0 = time.process_time()
    result = solver.solve(cfg)
    cpu = time.process_time() - t0
    fn = sum(st["function_cpu_seconds"] for st in result.stages)
    return {"cpu": cpu, "fn": fn, "ipopt": cpu - fn, "iterations": "/".join(str(st["iterations"]) for st in result.stages),
            "inertia": "/".join(str(st["inertia_corrections"]) for st in result.stages),
            "c_et": result.cost_of_transport, "status": result.status}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--orders", nargs="+", type=int, default=[7, 0, 2, 4, 5, 6], choices=sorted(NAMES))
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    runs: dict[tuple, list[dict]] = {}
    for case in args.cases:
        for order in args.orders:  # build (and compile once) before timing
            solve_module.build_solver(ProblemConfig(speed=0.18, **CASES[case], ipopt=(("mumps_pivot_order", order),)), wait=True)
    for k in range(args.rounds):
        for case in args.cases:
            for order in args.orders:
                run = solve_once(case, order)
                runs.setdefault((case, order), []).append(run)
                print(k, case, order, run, file=sys.stderr, flush=True)
    print(f"load average {os.getloadavg()[0]:.2f}, CPU affinity {sorted(os.sched_getaffinity(0))}, CasADi {ca.__version__}, "
          f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {args.rounds} rounds (medians of CPU s)")
    cols = ["case", "ordering", "solve s", "fn s", "IPOPT s", "iterations", "inertia corrections", "c_et", "status"]
    rows = []
    for (case, order), rs in runs.items():
        its = sorted({r["iterations"] for r in rs})
        rows.append([case, f"{order} {NAMES[order]}", *(f"{statistics.median(r[c] for r in rs):.2f}" for c in ("cpu", "fn", "ipopt")),
                     " ".join(its), " ".join(sorted({r["inertia"] for r in rs})),
                     " ".join(sorted({f"{r['c_et']:.7f}" for r in rs})), " ".join(sorted({r["status"] for r in rs}))])
    print(markdown_table(cols, rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
