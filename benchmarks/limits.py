"""The feasibility limit of issue 20, item 1: the bisections of ``limits_plan`` with the elastic verdict, one
case at a time, into a results store; then docs/reproduction/limits.md from that store.

    nice -n 19 python benchmarks/limits.py run --store /tmp/limits-store -N 30 --cases all   # the quick grid, 8 cases
    nice -n 19 python benchmarks/limits.py run --store /tmp/limits-store -N 60 --cases pm    # the paper grid, one case
    python benchmarks/limits.py write --store /tmp/limits-store -N 30 -N 60 --out docs/reproduction/limits.md

``--hybrid N_H`` (both commands): the same bisections on the hybrid transcription (N_H Hermite-Simpson intervals;
``limits.run_hybrid_limits``: no rate rule, so one case per robot, refined from the first rule's template; seeds:
the nearest hybrid optimum, the contact-implicit optimum at the step, the idle-wheel point mass), and ``write``'s
section of them names the constraint groups the elastic optimum leaves violated at the first infeasible step.

    nice -n 19 python benchmarks/limits.py run --store /tmp/limits-store -N 60 --rules trapezoid --cases all --hybrid 20

``run`` prints each case's verdict, its CPU time (this process, ``time.process_time``: the elastic and energy
solves, the code generation; a compiler's child process is not in it) and wall time, and appends them to
``STORE/limits-runs.jsonl``; then the cases again (``limits.pooled``), until a pass changes no case's trials: a
robot's cases share one feasible set, and a refusal that a later case's gait contradicts is re-examined from it
(``reexamined`` in the row). Re-running reads the stored trials and solves only what pooling adds. ``write`` replays the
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
from ernie_rws.solve.elastic import CONVERGED
from ernie_rws.studies.binding import limit_bindings
from ernie_rws.studies.limits import TOL, LimitPlan, limits_plan, pooled, run_hybrid_limits, run_limits, stored_limits
from ernie_rws.studies.paper import REGENS
from ernie_rws.studies.reporting.markdown import markdown_table
from ernie_rws.studies.reporting.report import limits_section
from ernie_rws.studies.storage.store import ResultStore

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
    pass_of: dict[str, int] = {}

    def run_case(case):  # one case's bisection, timed and logged (pooled passes: a later pass mostly replays)
        one = LimitPlan((case,), plan.lo, plan.hi, plan.tol, plan.neighbours)
        t0, c0 = time.perf_counter(), time.process_time()
        if args.hybrid:
            (lim,) = run_hybrid_limits(one, store, args.hybrid)
        else:
            (lim,) = run_limits(one, store)
        cpu, wall = time.process_time() - c0, time.perf_counter() - t0
        pass_of[lim.label] = pass_of.get(lim.label, 0) + 1
        trials = [(t.step, t.verdict, len(t.seeds), [round(c, 2) for _, _, _, c in t.elastic]) for t in lim.trials]
        row = {"case": lim.label, "N": args.N, "hybrid": args.hybrid, "pass": pass_of[lim.label],
               "last_feasible": lim.last_feasible, "first_infeasible": lim.first_infeasible, "settled": lim.settled,
               "reexamined": list(lim.reexamined), "cpu_s": round(cpu, 1), "wall_s": round(wall, 1), "trials": trials}
        print(json.dumps(row), flush=True)
        with open(Path(args.store) / "limits-runs.jsonl", "a", encoding="utf-8") as fh:
            fh.write(json.dumps(row) + "\n")
        return lim

    # the cases one after the other, again until a pass changes nothing: a later case's gait can contradict an
    # earlier case's refusal (the robot's cases share one feasible set), which the next pass re-examines
    pooled(run_case, plan.cases if not args.hybrid else plan.cases[: len(plan.cases) // len(rules)])


WORST_FLOOR = 1e-6  # [-] l1 violation of a group below which it is IPOPT's tolerance, not a violated group


def hybrid_section(store: ResultStore, limits, intervals: int) -> str:
    """Markdown: the bisections on the hybrid transcription, and the groups the elastic optimum leaves violated
    at each case's first infeasible step (its first seed's)."""
    rows = []
    for lim in limits:
        decided = [t.verdict for t in lim.trials]
        counts = ", ".join(f"{decided.count(v)} {v}" for v in ("solved", "infeasible", "undecided") if v in decided)
        last = lim.trial_at(lim.last_feasible) if lim.last_feasible is not None else None
        worst = "-"
        if lim.first_infeasible is not None:
            record = store.record(lim.trial_config(lim.first_infeasible)) or {}
            elastic = [a for a in record.get("attempts", []) if a.get("elastic")]
            if elastic:
                worst = ", ".join(f"{name} ({v:.2g})" for name, v in elastic[0].get("worst", []) if v > WORST_FLOOR) or "-"
        cpu = [c for t in lim.trials for _, _, _, c in t.elastic if c == c]
        violations = [v for t in lim.trials if t.verdict == "infeasible" for _, v, _, _ in t.elastic]
        rows.append([lim.label + ("" if lim.complete else " (incomplete)"),
                     "-" if lim.last_feasible is None else f"{lim.last_feasible:.4g}",
                     "-" if lim.first_infeasible is None else f"{lim.first_infeasible:.4g}", str(len(lim.trials)), counts,
                     "-" if last is None or last.cost_of_transport is None else f"{last.cost_of_transport:.4f}",
                     f"{min(cpu):.1f}-{max(cpu):.1f} ({len(cpu)})" if cpu else "-",
                     f"{min(violations):.2g}-{max(violations):.2g}" if violations else "-", worst])
    head = (f"## The limits on the hybrid transcription, N_h = {intervals}\n\n"
            "The same bisection (d_s/l from 1 to the 2.0 m step bound, to 0.05) on the physically consistent "
            "transcription. Seeds of a trial: the nearest feasible hybrid optimum, the contact-implicit optimum at the "
            "step (from the built-in seed at the first trial, else from the nearest contact-implicit optimum), and for "
            "a wheel the point mass's hybrid optimum with the wheel idling. The verdicts are the elastic ones above, on "
            "the hybrid NLP. Violated at the first infeasible step: the constraint groups the elastic optimum from the "
            "first seed leaves violated (above 1e-6), with their l1 violation (the multipliers' binding constraints are "
            "not computed on the hybrid transcription).\n\n")
    table = markdown_table(["case", "last feasible d_s/l", "first infeasible d_s/l", "trials", "decided",
                            "c_et at the last feasible step", "elastic verdict CPU s, min-max (verdicts)",
                            "elastic violation at infeasible trials", "violated at the first infeasible step"], rows)
    return head + table + "\n\n" + trial_list(limits)


def verdict_times(store: ResultStore, keys: set[str] | None = None) -> str:
    """Markdown: the CPU time of the store's elastic verdicts by grid and kind of seed (``keys``: of those trials'
    records only; a store may hold other cases' bisections)."""
    rows: dict[tuple[int, str], list[dict]] = {}
    for record in store.records():
        if keys is not None and record["key"] not in keys:
            continue
        for a in record.get("attempts", []):
            if a.get("elastic"):
                kind = str(a["seed"]).split("|", 1)[1].split(":")[0]
                rows.setdefault((record["config"].N, kind), []).append(a)
    out = []
    for (N, kind), attempts in sorted(rows.items()):
        cpu = sorted(float(a["cpu_time_s"]) for a in attempts)
        unconverged = sum(a["status"] not in CONVERGED for a in attempts)  # a feasible start solves nothing: converged
        out.append([str(N), kind, str(len(cpu)), f"{cpu[0]:.1f} / {statistics.median(cpu):.1f} / {cpu[-1]:.1f}",
                    str(sum(c > 30.0 for c in cpu)), str(max(int(a["iterations"]) for a in attempts)), str(unconverged)])
    return markdown_table(["N", "seed", "verdicts", "CPU s min / median / max", "over 30 s", "max iterations",
                           "stopped unconverged (1000 iterations)"], out)


def trial_list(limits) -> str:
    """Markdown: each case's trials in the order run, as ``step verdict`` (c_et where solved; a star where a
    sibling's gait was among the trial's seeds, the pooled seed of ``limits.sibling_optimum``)."""
    lines = []
    for lim in limits:
        trials = ", ".join(f"{t.step:.4g} {t.verdict}" + (f" ({t.cost_of_transport:.4f})" if t.cost_of_transport else "")
                           + ("*" if any(s.split("|")[-1].startswith("sibling:") for s in t.seeds) else "")
                           for t in lim.trials)
        lines.append(f"- {lim.label}: {trials}")
    return ("Trials in the order run (d_s/l, verdict, c_et; *: a sibling's gait - the same robot under another eta_neg "
            "or rate rule - was among its seeds):\n\n" + "\n".join(lines) + "\n")


def write(args) -> None:
    store = ResultStore(args.store)
    cases = list(CASES) if args.cases == "all" else args.cases.split(",")
    rules = tuple(args.rules.split(","))
    parts, keys = [], set()
    for N in args.N:
        plan = plan_of(N, rules, cases)
        if args.hybrid:
            found = [lim for lim in run_hybrid_limits(plan, store, args.hybrid, solve=None) if lim.trials]
            if found:
                parts.append(hybrid_section(store, found, args.hybrid))
        else:
            found = [lim for lim in stored_limits(plan, store) if lim.trials]
            if found:
                parts.append(f"## The limits, N = {N}\n\n" + limits_section(store, found, limit_bindings(found, resolve=True)).split("\n", 2)[2]
                             + "\n" + trial_list(found))
        keys |= {lim.trial_config(t.step).key() for lim in found for t in lim.trials}
    parts.insert(0, "## The elastic verdicts' CPU time, by seed\n\n" + verdict_times(store, keys))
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
    r.add_argument("--hybrid", type=int, default=0, metavar="N_H", help="on the hybrid transcription, N_H intervals")
    w = sub.add_parser("write")
    w.add_argument("--store", required=True)
    w.add_argument("-N", type=int, action="append", required=True)
    w.add_argument("--out", required=True)
    w.add_argument("--rules", default=",".join(RATE_RULES))
    w.add_argument("--cases", default="all", help="all, or a comma list of " + ", ".join(CASES))
    w.add_argument("--hybrid", type=int, default=0, metavar="N_H", help="the bisections on the hybrid transcription")
    args = ap.parse_args(argv)
    (run if args.cmd == "run" else write)(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
