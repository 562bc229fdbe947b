"""The feasibility limit of issue 20, item 1: the bisections of ``limits_plan`` with the elastic verdict, one
case at a time, into a results store; then docs/reproduction/limits.md from that store.

    nice -n 19 python benchmarks/limits.py run --store /tmp/limits-store -N 30 --cases all   # the quick grid, 8 cases
    nice -n 19 python benchmarks/limits.py run --store /tmp/limits-store -N 60 --cases pm    # the paper grid, one case
    python benchmarks/limits.py write --store /tmp/limits-store -N 30 -N 60 --out docs/reproduction/limits.md

``run`` prints each case's verdict, its CPU time (this process, ``time.process_time``: the elastic and energy
solves, the code generation; a compiler's child process is not in it) and wall time, and appends them to
``STORE/limits-runs.jsonl``; re-running reads the stored trials and solves nothing new. ``write`` replays the
bisections from the store (no solve) and re-solves each last feasible optimum from itself for its multipliers
(the binding constraints; gait files keep no multipliers).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

from ernie_rws.config import RATE_RULES
from ernie_rws.studies.binding import limit_bindings
from ernie_rws.studies.limits import TOL, LimitPlan, limits_plan, run_limits, stored_limits
from ernie_rws.studies.markdown import markdown_table
from ernie_rws.studies.paper import REGENS
from ernie_rws.studies.report import limits_section
from ernie_rws.studies.store import ResultStore

CASES = {"pm": None, "0": 0.0, "0.5": 0.5, "1": 1.0}  # the point mass and the wheels by eta_neg


def plan_of(N: int, rules: tuple[str, ...], cases: list[str]) -> LimitPlan:
    """The full bracket [1, step_max / l] to 0.05 at grid N for the chosen cases (a wheel keeps its point mass
    as the baseline whose optima seed it, whether or not the point mass runs here)."""
    full = limits_plan(N=N, rules=rules, regens=REGENS, hi=math.inf, tol=TOL)
    want = {CASES[c] for c in cases}
    keep = tuple(c for c in full.cases if (None if not c.config.has_wheel else c.config.eta_neg_wheel) in want)
    return LimitPlan(keep, full.lo, full.hi, full.tol, full.neighbours)


def run(args) -> None:
    store = ResultStore(args.store)
    rules = tuple(args.rules.split(","))
    cases = list(CASES) if args.cases == "all" else args.cases.split(",")
    plan = plan_of(args.N, rules, cases)
    for case in plan.cases:
        one = LimitPlan((case,), plan.lo, plan.hi, plan.tol, plan.neighbours)
        t0, c0 = time.perf_counter(), time.process_time()
        (lim,) = run_limits(one, store)
        cpu, wall = time.process_time() - c0, time.perf_counter() - t0
        trials = [(t.step, t.verdict, len(t.seeds), [round(c, 2) for _, _, _, c in t.elastic]) for t in lim.trials]
        row = {"case": lim.label, "N": args.N, "last_feasible": lim.last_feasible, "first_infeasible": lim.first_infeasible,
               "settled": lim.settled, "cpu_s": round(cpu, 1), "wall_s": round(wall, 1), "trials": trials}
        print(json.dumps(row), flush=True)
        with open(Path(args.store) / "limits-runs.jsonl", "a", encoding="utf-8") as fh:
            fh.write(json.dumps(row) + "\n")


def verdict_times(store: ResultStore) -> str:
    """Markdown: the CPU time of the store's elastic verdicts by grid and kind of seed."""
    rows: dict[tuple[int, str], list[dict]] = {}
    for record in store.records():
        for a in record.get("attempts", []):
            if a.get("elastic"):
                kind = str(a["seed"]).split("|", 1)[1].split(":")[0]
                rows.setdefault((record["config"].N, kind), []).append(a)
    out = []
    for (N, kind), attempts in sorted(rows.items()):
        cpu = sorted(float(a["cpu_time_s"]) for a in attempts)
        unconverged = sum(a["status"] not in ("Solve_Succeeded", "Solved_To_Acceptable_Level") for a in attempts)
        out.append([str(N), kind, str(len(cpu)), f"{cpu[0]:.1f} / {statistics.median(cpu):.1f} / {cpu[-1]:.1f}",
                    str(sum(c > 30.0 for c in cpu)), str(max(int(a["iterations"]) for a in attempts)), str(unconverged)])
    return markdown_table(["N", "seed", "verdicts", "CPU s min / median / max", "over 30 s", "max iterations",
                           "stopped unconverged (1000 iterations)"], out)


def trial_list(limits) -> str:
    """Markdown: each case's trials in the order run, as ``step verdict`` (c_et where solved)."""
    lines = []
    for lim in limits:
        trials = ", ".join(f"{t.step:.4g} {t.verdict}" + (f" ({t.cost_of_transport:.4f})" if t.cost_of_transport else "")
                           for t in lim.trials)
        lines.append(f"- {lim.label}: {trials}")
    return "Trials in the order run (d_s/l, verdict, c_et):\n\n" + "\n".join(lines) + "\n"


def write(args) -> None:
    store = ResultStore(args.store)
    parts = ["## The elastic verdicts' CPU time, by seed\n\n" + verdict_times(store)]
    for N in args.N:
        cases = list(CASES) if args.cases == "all" else args.cases.split(",")
        found = [lim for lim in stored_limits(plan_of(N, tuple(args.rules.split(",")), cases), store) if lim.trials]
        if found:
            parts.append(f"## The limits, N = {N}\n\n" + limits_section(store, found, limit_bindings(found, resolve=True)).split("\n", 2)[2]
                         + "\n" + trial_list(found))
    Path(args.out).write_text("\n\n".join(parts), encoding="utf-8")
    print(args.out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--store", required=True)
    r.add_argument("-N", type=int, default=30)
    r.add_argument("--rules", default=",".join(RATE_RULES))
    r.add_argument("--cases", default="all", help="all, or a comma list of " + ", ".join(CASES))
    w = sub.add_parser("write")
    w.add_argument("--store", required=True)
    w.add_argument("-N", type=int, action="append", required=True)
    w.add_argument("--out", required=True)
    w.add_argument("--rules", default=",".join(RATE_RULES))
    w.add_argument("--cases", default="all", help="all, or a comma list of " + ", ".join(CASES))
    args = ap.parse_args(argv)
    (run if args.cmd == "run" else write)(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
