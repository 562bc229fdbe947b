"""Benchmark: IPOPT options against the cold solve's cost and the optimum it reaches.

Each variant of ``--variants`` (``default``, or ``NAME=VALUE[,NAME=VALUE]`` of IPOPT options, which
override every stage's) solves the base biped, the 10 kg point mass and the 10 kg wheel (eta_neg 1)
cold from the built-in seed at each speed of ``--speeds`` (N = 60, compiled library). Per variant it
prints the total CPU seconds (and of them IPOPT's own, nearly all MUMPS), iterations and inertia
corrections over all problems, how many converged, and how many optima are lower / higher than the
default's by more than ``--same`` (relative); then one row per problem. An option that saves time by
reaching other local optima shows it here: the sum of c_et over the problems is printed too.

    python benchmarks/ipopt_options.py --variants default perturb_dec_fact=0.1 [--speeds 0.14 0.18 0.24]
"""

from __future__ import annotations

import argparse
import os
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


def parse_variant(text: str) -> tuple:
    if text == "default":
        return ()
    pairs = []
    for item in text.split(","):
        name, _, value = item.partition("=")
        try:
            parsed: object = int(value)
        except ValueError:
            try:
                parsed = float(value)
            except ValueError:
                parsed = value
        pairs.append((name, parsed))
    return tuple(pairs)


def solve_once(case: str, speed: float, options: tuple) -> dict:
    cfg = ProblemConfig(speed=speed, **CASES[case], ipopt=options)
    solver = solve_module.build_solver(cfg, wait=True)
    t0 = time.process_time()
    result = solver.solve(cfg)
    cpu = time.process_time() - t0
    fn = sum(st["function_cpu_seconds"] for st in result.stages)
    return {"cpu": cpu, "ipopt": cpu - fn, "iterations": result.iterations,
            "inertia": sum(st["inertia_corrections"] for st in result.stages),
            "c_et": result.cost_of_transport, "ok": result.is_optimal(), "status": result.status}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", nargs="+", default=["default"])
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--speeds", nargs="+", type=float, default=[0.14, 0.18, 0.24])
    ap.add_argument("--same", type=float, default=1e-4, help="relative c_et difference counted as the same optimum")
    args = ap.parse_args(argv)
    variants = ["default", *[v for v in args.variants if v != "default"]]
    runs: dict[tuple, dict] = {}
    for case in args.cases:
        for speed in args.speeds:
            for v in variants:
                run = solve_once(case, speed, parse_variant(v))
                runs[case, speed, v] = run
                print(case, speed, v, run, file=sys.stderr, flush=True)
    print(f"load average {os.getloadavg()[0]:.2f}, CPU affinity {sorted(os.sched_getaffinity(0))}, CasADi {ca.__version__}, "
          f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; cold solves, N = 60, CPU s")
    problems = [(c, s) for c in args.cases for s in args.speeds]
    rows = []
    for v in variants:
        rs = [runs[c, s, v] for c, s in problems]
        ref = [runs[c, s, "default"] for c, s in problems]
        lower = sum(r["c_et"] < d["c_et"] * (1 - args.same) for r, d in zip(rs, ref))
        higher = sum(r["c_et"] > d["c_et"] * (1 + args.same) for r, d in zip(rs, ref))
        rows.append([v, f"{sum(r['cpu'] for r in rs):.1f}", f"{sum(r['ipopt'] for r in rs):.1f}", sum(r["iterations"] for r in rs),
                     sum(r["inertia"] for r in rs), f"{sum(r['ok'] for r in rs)}/{len(rs)}", lower, higher,
                     f"{sum(r['c_et'] for r in rs):.6f}"])
    print(markdown_table(["variant", "CPU s", "IPOPT s", "iterations", "inertia corrections", "converged",
                          "lower c_et", "higher c_et", "sum c_et"], rows))
    print()
    rows = [[c, f"{s:g}", v, f"{r['cpu']:.2f}", r["iterations"], r["inertia"], f"{r['c_et']:.7f}", r["status"]]
            for (c, s, v), r in runs.items()]
    print(markdown_table(["case", "v*", "variant", "CPU s", "iterations", "inertia corrections", "c_et", "status"], rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
