"""Issue 20, item 2: Fig. 7's long steps with the time-step bound raised from h_max 0.05 s to 0.1 s (Table I's
grid N = 60; on another grid both scaled by 59 / (N - 1)); writes docs/reproduction/hmax.md.

    nice -n 19 python benchmarks/hmax.py chains OUT [-N 60] [--rules trapezoid]  # Fig. 7's chains (0.2 upwards), into OUT/store
    nice -n 19 python benchmarks/hmax.py relax OUT [-N 60] [--rules trapezoid]   # each optimum from d_s/l 1.0 re-solved at h_max 0.1 s
    nice -n 19 python benchmarks/hmax.py both OUT [-N 60] [--rules trapezoid]    # the two, chain by chain
    nice -n 19 python benchmarks/hmax.py neighbours OUT [-N 60] [--rules ...]    # relaxed points from the next-longer one's
    nice -n 19 python benchmarks/hmax.py ordering OUT [-N 60] [--rules ...]      # the ordering pass over the relaxed points
    python benchmarks/hmax.py write OUT [-N 60]               # docs/reproduction/hmax.md from OUT/store

``chains`` runs the studies' continuation chains (``continuation_chain``, no ordering pass, no search);
``relax`` the relaxation pass (``relaxation_pass``: the relaxed point re-solved from its default's
optimum at the final relaxation); ``neighbours`` re-solves each relaxed point also from the relaxed
optimum of the next-longer step of its case (``relaxed_neighbour_pass``). One worker each, resumable (the store skips what it holds). Each
stage appends its wall and CPU time (the pool's, ``RUSAGE_CHILDREN``) to OUT/stages.jsonl.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import resource
import sys
import time
from pathlib import Path

from ernie_rws.config import RATE_RULES
from ernie_rws.studies.execution.continuation import continuation_chain
from ernie_rws.studies.execution.runner import run_chains
from ernie_rws.studies.ordering import ordering_groups, ordering_pass, ordering_violations
from ernie_rws.studies.paper import case_label
from ernie_rws.studies.relaxations import relaxation_pass
from ernie_rws.studies.reproduce import unique_chains
from ernie_rws.studies.storage.store import ResultStore
from ernie_rws.studies.time_step import (
    LONG_FROM,
    chain_then_relax,
    fig7_studies,
    hmax_pairs,
    hmax_rows,
    hmax_table,
    on_bound,
    relaxed_chains,
    relaxed_neighbour_pass,
    relaxed_studies,
)

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "reproduction" / "hmax.md"


def _range(xs: list[float], fmt: str) -> str:
    xs = [x for x in xs if x == x]
    return "-" if not xs else (format(min(xs), fmt) if len(xs) == 1 else f"{format(min(xs), fmt)} to {format(max(xs), fmt)}")


def _published(rows) -> str:
    """How the defaults compare with the report's store (docs/reproduction/index.csv: chains, ordering pass, search)."""
    index = ROOT / "docs" / "reproduction" / "index.csv"
    if not index.exists():
        return ""
    with index.open() as f:
        stored = {r["key"]: r for r in csv.DictReader(f)}
    diffs = [(r, float(stored[r.default.key()]["cost_of_transport"])) for r in rows
             if r.default.key() in stored and stored[r.default.key()]["success"] == "True" and r.costs[0] < float("inf")]
    if not diffs:
        return ""
    rel = [100 * (r.costs[0] / c - 1) for r, c in diffs]
    worst = max(diffs, key=lambda d: abs(d[0].costs[0] / d[1] - 1))[0].default
    return (f"- The defaults against the report's store (docs/reproduction/index.csv, the same configuration keys; its optima "
            f"also went through the ordering pass, and at d_s/l 1.0 and 1.25 the trapezoid ones through the multi-start "
            f"search): {len(diffs)} found, c_et here - there {_range(rel, '+.2f')} % (largest at {worst.rate_rule}, "
            f"d_s/l {worst.step_length:g}, {case_label(worst)}).")


def _orderings(store: ResultStore, N: int) -> str:
    """The orderings physics guarantees (a wheel no dearer than its point mass, nor than less regeneration) at each bound."""
    studies = fig7_studies(N)
    defaults = [dataclasses.replace(s, values=tuple(v for v in s.values if v >= LONG_FROM)) for s in studies]
    lines = []
    for name, ss in (("h_max 0.05 s", defaults), ("the raised h_max", relaxed_studies(studies))):
        found = ordering_violations(store, ss)
        where = "; ".join(f"{v.point.rate_rule} d_s/l {v.value:g}: {case_label(v.point)} {v.cost:.5f} above "
                          f"{case_label(v.bound)} {v.bound_cost:.5f}" for v in found)
        lines.append(f"- Orderings physics guarantees, at {name}: {len(found)} broken" + (f" ({where})." if found else "."))
    return "\n".join(lines)


def _summary(rows) -> str:
    """Data-derived sentences: per rate rule, which optima sat on h_max, what raising it did, the reductions."""
    lines = []
    for rule in dict.fromkeys(r.default.rate_rule for r in rows):
        mine = [r for r in rows if r.default.rate_rule == rule]
        solved = [r for r in mine if on_bound(r.default_result) is not None]
        on0 = [r for r in solved if on_bound(r.default_result)]
        relaxed = [r for r in mine if on_bound(r.relaxed_result) is not None]
        on1 = [r for r in relaxed if on_bound(r.relaxed_result)]
        dearer = [r for r in mine if r.excess > 1e-5]
        where = ", ".join(f"{r.default.step_length:g} ({r.default.robot}{'' if not r.default.has_wheel else f' {r.default.eta_neg_wheel:g}'})" for r in on0)
        lines.append(f"- {rule}: {len(solved)} of {len(mine)} default optima stored, {len(on0)} on h_max"
                     + (f" (d_s/l: {where})" if on0 else "") + f"; {len(relaxed)} relaxed optima, {len(on1)} on the raised h_max; "
                     f"relaxed - default over the {len(on0)} on the bound: {_range([100 * r.excess for r in on0], '+.1f')} %; "
                     f"over the others: {_range([100 * r.excess for r in solved if r not in on0], '+.4f')} %; "
                     f"relaxed dearer than default beyond 1e-5: {len(dearer)}.")
        for step in sorted({r.default.step_length for r in mine}):
            wheels = [r for r in mine if r.default.step_length == step and r.default.has_wheel]
            r0 = _range([r.reductions()[0] for r in wheels], ".1f")
            r1 = _range([r.reductions()[1] for r in wheels], ".1f")
            h0, h1 = mine[0].default.h_max, mine[0].relaxed_h_max
            lines.append(f"  - d_s/l {step:g}: the wheels' reductions {r0} % at h_max {h0:g} s, {r1} % at {h1:g} s.")
    return "\n".join(lines + [_published(rows)])


def _commands(out: Path, N: int) -> str:
    """The stages run into ``out``, in order, with their wall and CPU time (OUT/stages.jsonl)."""
    path = out / "stages.jsonl"
    rows = [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []
    lines = [f"{r['command']}    # {r['wall_s']:.0f} s wall, {r['cpu_children_s']:.0f} s CPU, {r['points']} points" for r in rows]
    return "\n".join(lines + [f"python benchmarks/hmax.py write OUT -N {N}"])


def write(out: Path, N: int) -> Path:
    rows = hmax_rows(ResultStore(out / "store"), hmax_pairs(fig7_studies(N)))
    grid = "Table I's grid, N = 60" if N == 60 else f"N = {N}, not the paper's N = 60 (h bounds scaled by 59 / (N - 1))"
    text = "\n".join([
        "# Fig. 7's long steps with the time-step bound raised (issue 20, item 2)", "",
        f"Grid: {grid}. Fig. 7's 10 kg cases (point mass; wheels eta_neg 0, 0.5, 1) at d_s/l >= {LONG_FROM:g}, "
        "optimised under each rate rule. 'h_max 0.05 s' is each point's optimum of the studies' continuation chain "
        "(from d_s/l 0.2, `continuation_chain`; no ordering pass, no search); the relaxed column re-solves it with "
        "h_max doubled (`ernie_rws.studies.relaxations.relaxed(config, \"h_max\")`) from itself at the final "
        "relaxation (`relaxation_pass`; 'kept from' own default), from the next-longer step's relaxed optimum of the "
        "same case (`ernie_rws.studies.time_step.relaxed_neighbour_pass`; neighbour-after) and, where the ordering "
        "pass ran over the relaxed points (`ordering_pass`), from the other cases' relaxed optima at the same point "
        "(cross, idle-wheel, feasible), the cheapest kept. h [ms] marked * sits on its h_max (within a relative 1e-6). Reduction: 100 (1 - c_wheel / c_point mass) at "
        "the same bound. 'relaxed - default' above 1e-5 would be a local optimum (the relaxed problem admits the "
        "default's optimum).", "",
        f"Made by (OUT: `{out}`, not committed; ERNIE_RWS_CACHE set to a cache of its own):", "", "```",
        _commands(out, N), "```", "",
        _summary(rows), _orderings(ResultStore(out / "store"), N), "", hmax_table(rows), ""])
    DOC.write_text(text)
    return DOC


def _stage(name: str, out: Path, fn) -> None:
    t0, c0 = time.time(), resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime
    report = fn()
    row = {"stage": name, "command": "nice -n 19 python benchmarks/hmax.py " + " ".join(sys.argv[1:]), "wall_s": time.time() - t0, "cpu_children_s": resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime - c0,
           "points": report.n_points, "solved": report.n_solved, "infeasible": report.n_infeasible,
           "errors": [e[1][-300:] for e in report.errors[:2]], "finished": time.strftime("%Y-%m-%dT%H:%M:%S")}
    with (out / "stages.jsonl").open("a") as f:
        f.write(json.dumps(row) + "\n")
    print(json.dumps(row), flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("part", choices=("chains", "relax", "both", "neighbours", "ordering", "write"))
    ap.add_argument("out")
    ap.add_argument("-N", type=int, default=60)
    ap.add_argument("--rules", default=",".join(RATE_RULES), help="rate rules to run, comma-separated (write: always both)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    store = out / "store"
    kw = dict(workers=1, progress=False, raise_on_error=False)
    studies = fig7_studies(args.N, tuple(args.rules.split(",")))
    if args.part == "chains":
        _stage(f"chains {args.rules}", out, lambda: run_chains(unique_chains(studies), store, solve_chain=continuation_chain, **kw))
    elif args.part == "both":  # chain by chain: the chain, then its long steps relaxed
        _stage(f"both {args.rules}", out, lambda: run_chains(unique_chains(studies), store, solve_chain=chain_then_relax,
                                                             skip_stored=False, **kw))
    elif args.part == "neighbours":  # each relaxed point also from its next-longer step's relaxed optimum
        chains = relaxed_chains(hmax_pairs(studies))
        _stage(f"neighbours {args.rules}", out, lambda: run_chains(chains, store, solve_chain=relaxed_neighbour_pass,
                                                                   skip_stored=False, **kw))
    elif args.part == "ordering":  # the ordering pass over the relaxed points (each case from the others' optima)
        groups = ordering_groups(relaxed_studies(studies))
        _stage(f"ordering {args.rules}", out, lambda: run_chains(groups, store, solve_chain=ordering_pass, skip_stored=False, **kw))
    elif args.part == "relax":
        pairs = hmax_pairs(studies)
        _stage(f"relax {args.rules}", out, lambda: run_chains(pairs, store, solve_chain=relaxation_pass, skip_stored=False, **kw))
    else:
        print(f"wrote {write(out, args.N)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
