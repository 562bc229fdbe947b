"""Benchmark: build time, IPOPT iterations and wall time of the gait optimiser, cold and warm.

For the base biped, the 10 kg point mass and the 10 kg wheel (eta_neg = 1) at v* = 0.18 (N = 60) it
times

- the solver build with an empty compiled-library cache (model, transcription, code generation and
  the C compiler) and with a warm cache (the library loaded from disk);
- a cold solve from the built-in pendulum seed;
- a warm solve seeded from the optimum at v* = 0.20 (itself solved cold, not timed here), read back
  from its gait file (what ``ernie-rws optimize --seed FILE`` and a sweep's continuation do);

and splits each solve's wall and CPU time between the NLP's function evaluations and IPOPT's own
work (nearly all of it the KKT factorizations, "linear algebra"), with the number of iterations whose
KKT matrix IPOPT had to regularize (inertia corrections). It then times one whole ``ernie-rws optimize``
process (start to exit, cache warm). Every row reports c_et and whether it converged. Markdown output.

``--levers`` adds the table of issue 21's alternatives (the stage-wise form under Fatrop and under
IPOPT, the velocity-eliminated form) on the same cases, cold, beside the default's
(``benchmarks/levers.py``; none of them is the default, see README).

Run on one core, e.g. ``OMP_NUM_THREADS=1 taskset -c 1 python benchmarks/solve.py``; the CPU
affinity and the load average are printed with the table.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

from ernie_rws.config import ProblemConfig
from ernie_rws.result import load_gait, save_gait
from ernie_rws.solve import build_solver
from ernie_rws.solve import solver as solve_module

CASES = {
    "base": ProblemConfig(robot="base", speed=0.18),
    "point mass 10 kg": ProblemConfig(robot="point-mass", added_mass=10.0, speed=0.18),
    "wheel 10 kg, eta_neg 1": ProblemConfig(robot="wheel", added_mass=10.0, eta_neg_wheel=1.0, speed=0.18),
}
NEIGHBOUR_SPEED = 0.20
CLI = ["optimize", "--robot", "wheel", "--wheel-mass", "10", "--regen", "1", "--speed", "0.18"]


def _build(cfg: ProblemConfig) -> float:
    solve_module._SOLVERS.clear()
    t0 = time.perf_counter()
    build_solver(cfg)
    return time.perf_counter() - t0


def run(name: str, cfg: ProblemConfig, workdir: str) -> dict:
    build_cold = _build(cfg)  # the cache folder is empty for the first case of each robot kind
    build_warm = _build(cfg)
    solver = build_solver(cfg)

    def timed(config, seed=None):
        t = time.perf_counter()
        r = solver.solve(config, seed)
        return r, time.perf_counter() - t

    cold, cold_s = timed(cfg)
    neighbour, _ = timed(cfg.replace(speed=NEIGHBOUR_SPEED))
    path = save_gait(neighbour, os.path.join(workdir, "neighbour.npz"))
    warm, warm_s = timed(cfg, load_gait(path))
    return {"name": name, "build": (build_cold, build_warm), "library": solver.library is not None,
            "runs": [("cold (built-in seed)", cold, cold_s), (f"warm (from v* = {NEIGHBOUR_SPEED})", warm, warm_s)]}


def table(rows: list[dict]) -> str:
    lines = ["| robot | build [s] cold / warm cache | start | converged | IPOPT iterations | stages | wall [s] | "
             "functions [s] | IPOPT [s] | CPU [s] | functions CPU [s] | linear algebra CPU [s] | inertia-corrected iterations | c_et |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for row in rows:
        cold_s = row["runs"][0][2]
        cold_cpu = sum(s.get("cpu_seconds", 0.0) for s in row["runs"][0][1].stages)
        for k, (label, r, seconds) in enumerate(row["runs"]):
            stages = " + ".join(str(s["iterations"]) for s in r.stages)
            functions = sum(s.get("function_seconds", 0.0) for s in r.stages)
            ipopt = sum(s["seconds"] for s in r.stages) - functions
            cpu = sum(s.get("cpu_seconds", 0.0) for s in r.stages)
            functions_cpu = sum(s.get("function_cpu_seconds", 0.0) for s in r.stages)
            corrections = sum(s.get("inertia_corrections", 0) for s in r.stages)
            build = f"{row['build'][0]:.1f} / {row['build'][1]:.2f}" if k == 0 else ""
            ratio = f" ({seconds / cold_s:.2f} of cold)" if k == 1 else ""
            cpu_ratio = f" ({sum(s.get('cpu_seconds', 0.0) for s in r.stages) / cold_cpu:.2f} of cold)" if k == 1 and cold_cpu else ""
            lines.append(f"| {row['name'] if k == 0 else ''} | {build} | {label} | "
                         f"{'yes' if r.is_optimal() else 'NO: ' + r.status} | {r.iterations} | {stages} | "
                         f"{seconds:.2f}{ratio} | {functions:.2f} | {ipopt:.2f} | {cpu:.2f}{cpu_ratio} | {functions_cpu:.2f} | "
                         f"{cpu - functions_cpu:.2f} | {corrections} | {r.cost_of_transport:.5f} |")
    return "\n".join(lines)


def time_cli(workdir: str) -> tuple[float, int]:
    exe = os.path.join(os.path.dirname(sys.executable), "ernie-rws")
    env = {k: v for k, v in os.environ.items() if k != "ERNIE_RWS_COMPILE"}
    t0 = time.perf_counter()
    proc = subprocess.run([exe, *CLI, "--out", os.path.join(workdir, "cli.npz")], capture_output=True, text=True, check=False,
                          env=env)
    return time.perf_counter() - t0, proc.returncode


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="*", choices=list(CASES), default=list(CASES))
    parser.add_argument("--keep-cache", action="store_true", help="use the user's compiled-library cache (build times: warm only)")
    parser.add_argument("--levers", action="store_true", help="also measure issue 21's alternatives (benchmarks/levers.py)")
    args = parser.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as workdir:
        if not args.keep_cache:
            os.environ["ERNIE_RWS_CACHE"] = os.path.join(workdir, "cache")
        os.environ["ERNIE_RWS_COMPILE"] = "wait"  # the cold-cache build includes the compilation
        for name in args.cases:
            rows.append(run(name, CASES[name], workdir))
        cli_s, cli_rc = time_cli(workdir)
    print(table(rows))
    cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else "?"
    print(f"\n`ernie-rws {' '.join(CLI)}`: {cli_s:.2f} s from process start to exit (compiled cache warm), exit code {cli_rc}.")
    print(f"Compiled NLP library: {'yes' if all(r['library'] for r in rows) else 'no (virtual machine)'}; "
          f"CPU affinity {cpus}; OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}; "
          f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} (1, 5, 15 min).")
    print(f"Warm starts are seeded from the optimum at v* = {NEIGHBOUR_SPEED} (primal and dual); every solve ends at eps = 0.9e-6.")
    if args.levers:
        import levers  # benchmarks/levers.py, beside this file

        print("\nIssue 21's alternatives, cold from the built-in seed (the first row of each case is the default above, "
              "rerun by the same harness):\n")
        levers.main(["--cases", *args.cases])
    return 0 if all(r.is_optimal() for row in rows for _, r, _ in row["runs"]) and cli_rc == 0 else 1


if __name__ == "__main__":
    from _report import report  # the script's folder, benchmarks/, is sys.path[0]

    with report("solve"):
        code = main()
    raise SystemExit(code)
