"""Benchmark: a 20-point speed chain warm-started point to point, under the primal-dual warm plan of
``ernie_rws.solve`` and under the plan it replaced (issue 21).

For each case the chain starts from one cold solve at v* = 0.10 and walks v* up in steps of 0.02 to 0.48,
each point seeded from its predecessor's optimum (primal and dual, as a sweep's continuation does). It
prints, per plan, how many points converged, the iterations and the CPU time of the chain, and per point
c_et under both plans. Markdown output. Run on one core: ``OMP_NUM_THREADS=1 python benchmarks/warm_chain.py``.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from ernie_rws import solve as solve_module
from ernie_rws.config import ProblemConfig
from ernie_rws.solve import build_solver

CASES = {
    "base": ProblemConfig(robot="base", speed=0.10),
    "point mass 10 kg": ProblemConfig(robot="point-mass", added_mass=10.0, speed=0.10),
    "wheel 10 kg, eta_neg 1": ProblemConfig(robot="wheel", added_mass=10.0, eta_neg_wheel=1.0, speed=0.10),
}
SPEEDS = tuple(round(0.10 + 0.02 * k, 2) for k in range(20))
PLANS = {  # the homotopy of a primal-dual warm start before its final stage
    "new": solve_module.PLANS["dual"],
    "before issue 21": (1e-5,),
}


def chain(solver, cfg: ProblemConfig, plan: str, start) -> list:
    solve_module.PLANS["dual"] = PLANS[plan]
    rows, seed = [], start
    for speed in SPEEDS[1:]:
        c = cfg.replace(speed=speed)
        t, cpu = time.perf_counter(), time.process_time()
        r = solver.solve(c, seed)
        rows.append((speed, r, time.perf_counter() - t, time.process_time() - cpu))
        if r.is_optimal():
            seed = r
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="*", choices=list(CASES), default=list(CASES))
    args = parser.parse_args(argv)
    saved = solve_module.PLANS["dual"]
    out = []
    try:
        for name in args.cases:
            cfg = CASES[name]
            solver = build_solver(cfg, wait=True)
            start = solver.solve(cfg)
            runs = {plan: chain(solver, cfg, plan, start) for plan in PLANS}
            out.append(f"\n### {name} (cold at v* = {SPEEDS[0]}: {start.iterations} iterations, c_et {start.cost_of_transport:.5f})\n")
            out.append("| plan | converged | iterations | wall [s] | CPU [s] |")
            out.append("|---|---|---|---|---|")
            for plan, rows in runs.items():
                out.append(f"| {plan} | {sum(r.is_optimal() for _, r, _, _ in rows)} of {len(rows)} | "
                           f"{sum(r.iterations for _, r, _, _ in rows)} | {sum(w for *_, w, _ in rows):.1f} | "
                           f"{sum(c for *_, c in rows):.1f} |")
            out.append("\n| v* | " + " | ".join(f"{p}: iterations, c_et" for p in PLANS) + " | relative c_et difference |")
            out.append("|---|" + "---|" * (len(PLANS) + 1))
            a, b = runs["new"], runs["before issue 21"]
            for (speed, ra, _, _), (_, rb, _, _) in zip(a, b):
                cells = [f"{r.iterations}, {r.cost_of_transport:.5f}{'' if r.is_optimal() else ' (NOT converged)'}" for r in (ra, rb)]
                diff = ra.cost_of_transport / rb.cost_of_transport - 1.0 if np.isfinite(rb.cost_of_transport) else np.nan
                out.append(f"| {speed:.2f} | " + " | ".join(cells) + f" | {diff:+.1e} |")
    finally:
        solve_module.PLANS["dual"] = saved
    print("\n".join(out))
    print(f"\nLoad average {' '.join(f'{x:.2f}' for x in os.getloadavg())} (1, 5, 15 min).")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
