"""Benchmark: IPOPT iterations, homotopy stages and wall time of the gait optimiser, cold and warm.

For the base biped, the 10 kg point mass and the 10 kg wheel (eta_neg = 1) at v* = 0.18 it times

- the solver build (model, transcription, CasADi derivatives and the IPOPT instances; once per
  problem structure and process - a sweep pays it once);
- a cold solve from the built-in pendulum seed;
- a warm solve seeded from the optimum at v* = 0.20 (itself solved cold, not timed here), as in a
  continuation along speed, the neighbour read back from its gait file (what
  ``ernie-rws optimize --seed FILE`` does; a result in memory gives the same solve).

Every row reports the c_et of its optimum and whether it converged (IPOPT ``Solve_Succeeded`` in
every stage, complementarity residual <= 1e-6). The printed table is markdown.

Run on one core, e.g. ``taskset -c 1 python benchmarks/solve.py``; the CPU affinity and the load
average (other work on the machine slows every number) are printed with the table.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

from ernie_rws.config import ProblemConfig
from ernie_rws.result import load_gait, save_gait
from ernie_rws.solve import build_solver

CASES = {
    "base": ProblemConfig(robot="base", speed=0.18),
    "point mass 10 kg": ProblemConfig(robot="point-mass", added_mass=10.0, speed=0.18),
    "wheel 10 kg, eta_neg 1": ProblemConfig(robot="wheel", added_mass=10.0, eta_neg_wheel=1.0, speed=0.18),
}
NEIGHBOUR_SPEED = 0.20


def run(name: str, cfg: ProblemConfig, workdir: str) -> dict:
    t0 = time.perf_counter()
    solver = build_solver(cfg)
    build = time.perf_counter() - t0

    def timed(config, seed=None):
        t = time.perf_counter()
        r = solver.solve(config, seed)
        return r, time.perf_counter() - t

    cold, cold_s = timed(cfg)
    neighbour, _ = timed(cfg.replace(speed=NEIGHBOUR_SPEED))
    path = save_gait(neighbour, os.path.join(workdir, "neighbour.npz"))
    warm, warm_s = timed(cfg, load_gait(path))
    return {"name": name, "build": build, "neighbour_ok": neighbour.is_optimal(),
            "runs": [("cold (built-in seed)", cold, cold_s), (f"warm (from v* = {NEIGHBOUR_SPEED})", warm, warm_s)]}


def table(rows: list[dict]) -> str:
    lines = ["| robot | build [s] | start | converged | IPOPT iterations | stages (iterations) | wall [s] | c_et |",
             "|---|---|---|---|---|---|---|---|"]
    for row in rows:
        for k, (label, r, seconds) in enumerate(row["runs"]):
            stages = " + ".join(str(s["iterations"]) for s in r.stages)
            build = f"{row['build']:.1f}" if k == 0 else ""
            lines.append(f"| {row['name'] if k == 0 else ''} | {build} | {label} | "
                         f"{'yes' if r.is_optimal() else 'NO: ' + r.status} | {r.iterations} | {len(r.stages)}: {stages} | "
                         f"{seconds:.1f} | {r.cost_of_transport:.5f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="*", choices=list(CASES), default=list(CASES))
    args = parser.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as workdir:
        for name in args.cases:
            rows.append(run(name, CASES[name], workdir))
    print(table(rows))
    cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else "?"
    print(f"\nCPU affinity {cpus}; load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} (1, 5, 15 min).")
    print(f"Warm starts are seeded from the optimum at v* = {NEIGHBOUR_SPEED}; every solve ends at eps = 0.9e-6 and "
          f"the configured eta band.")
    return 0 if all(r.is_optimal() for row in rows for _, r, _ in row["runs"]) else 1


if __name__ == "__main__":
    raise SystemExit(main())
