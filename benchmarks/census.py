"""The census of local optima of issue 20, item 3: the headline configurations' multi-start searches
(``ernie_rws.studies.headline``) under each rate rule of eq. (14), with up to 64 seeds, into a results store;
then a markdown summary from that store.

    nice -n 19 python benchmarks/census.py run --store /tmp/census --rules backward-euler --cases optimal
    python benchmarks/census.py hybrid --store /tmp/census --rules trapezoid,backward-euler --cases optimal
    python benchmarks/census.py write --store /tmp/census --rules trapezoid,backward-euler --cases optimal \\
        --hybrid 20 --out docs/reproduction/census.md

``run`` searches one case after the other, the point mass first and then the wheels by rising eta_neg, each
wheel seeded after the built-in seed from the best optima of the variants before it (as the reproduction's
search part does), on one worker process unless ``--workers``; it prints each configuration's CPU time (this
process and its pool: ``os.times``) and wall time, and appends them to ``STORE/census-runs.jsonl``. Re-running
resumes: a stored seed is not solved again, and a later run with more seeds adds the seeds after the stored
ones (the first K seeds of a search do not depend on K). ``hybrid`` is the census on the hybrid transcription
(``refinement.refine_search``): each distinct local optimum a configuration's search found, under every rule
given, re-solved on the hybrid counterpart (N_h ``--intervals``; the point mass also from each wheel's optima
with the wheel dropped), every result a seed of the hybrid configuration's own search in the same store; it
appends its CPU time to ``STORE/census-hybrid-runs.jsonl``. ``write`` solves nothing: per rule and case the
report's table of the search (``search_section``), then per configuration the seeds at which its best optimum
was found and the best of the first 16 seeds (the committed report's count) against the best of all; with
``--index`` a reproduction store's ``index.csv`` (the committed one: ``docs/reproduction/index.csv``), the claims at
the searched configurations from that store's optima and the census's together.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
import time
from pathlib import Path

from ernie_rws.config import RATE_RULES, ProblemConfig
from ernie_rws.solve import hybrid_config
from ernie_rws.studies.headline import CASES, QUICK_CASES, by_case, run_headline_search
from ernie_rws.studies.optima import search_results, search_summary
from ernie_rws.studies.paper import QUICK_N
from ernie_rws.studies.refinement import refine_search
from ernie_rws.studies.reporting.markdown import markdown_table
from ernie_rws.studies.reporting.report import search_section
from ernie_rws.studies.seed_labels import SEARCH_SEEDS
from ernie_rws.studies.storage.readback import reduction_percent
from ernie_rws.studies.storage.store import ResultStore
from ernie_rws.transcription.hybrid import DEFAULT_INTERVALS

EARLIER_SEEDS = 16  # seeds per configuration of the committed report's search
RULE_NAMES = {"trapezoid": "the trapezoid rule (the paper's)", "backward-euler": "w_i = v_i"}


def _cpu() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def _labels(text: str, quick: bool = False) -> tuple[str, ...]:
    labels = tuple(label for label, _ in (CASES[:QUICK_CASES] if quick else CASES))
    return labels if text == "all" else tuple(t.strip() for t in text.split(";") if t.strip())


def run(args) -> None:
    store = ResultStore(args.store)
    for rule in args.rules.split(","):
        for case in _labels(args.cases, args.quick):
            t0, c0 = time.perf_counter(), _cpu()
            runs = run_headline_search(store, quick=args.quick, workers=args.workers, progress=not args.no_progress,
                                       seeds=args.seeds, rate_rule=rule, cases=(case,))
            row = {"rule": rule, "case": case, "seeds": args.seeds, "configurations": [r.key for r in runs],
                   "solved": sum(r.n_solved for r in runs), "converged": sum(r.n_converged for r in runs),
                   "errors": sum(len(r.errors) for r in runs), "cpu_s": round(_cpu() - c0, 1),
                   "wall_s": round(time.perf_counter() - t0, 1)}
            with (Path(args.store) / "census-runs.jsonl").open("a", encoding="utf-8") as f:
                f.write(json.dumps(row) + "\n")
            print(json.dumps(row), flush=True)


def hybrid(args) -> None:
    store = ResultStore(args.store)
    rules = args.rules.split(",")
    for case in _labels(args.cases, args.quick):
        t0, c0 = time.perf_counter(), _cpu()
        variants = list(zip(*(by_case(args.quick, rule)[case] for rule in rules), strict=True))  # each: one variant, every rule
        wheels = [item.config for variant in variants[1:] for item in variant]
        solved: dict[str, int] = {}
        for n, variant in enumerate(variants):
            solved.update(refine_search(store, [item.config for item in variant], args.intervals,
                                        cross=wheels if n == 0 else (), progress=None if args.no_progress else print))
        row = {"rules": ",".join(rules), "case": case, "intervals": args.intervals, "solved": sum(solved.values()),
               "cpu_s": round(_cpu() - c0, 1), "wall_s": round(time.perf_counter() - t0, 1)}
        with (Path(args.store) / "census-hybrid-runs.jsonl").open("a", encoding="utf-8") as f:
            f.write(json.dumps(row) + "\n")
        print(json.dumps(row), flush=True)


def hybrid_section(store: ResultStore, rules: list[str], cases: set[str], quick: bool, intervals: int) -> list[str]:
    """Markdown: per case, each variant's hybrid census (its seeds: the distinct contact-implicit optima of
    every rule's search), the distinct hybrid optima, the best and the reduction against the point mass's best."""
    parts = ["", f"## On the hybrid transcription (N_h = {intervals})", "",
             "Each distinct local optimum of each search above (the cheapest seed of each), under "
             + " and ".join(RULE_NAMES.get(r, r) for r in rules) + ", re-solved on the hybrid transcription "
             "(`refinement.refine_search`; the point mass also from every wheel's optima with the wheel dropped). "
             "The hybrid optima are clustered as the searches' are. Reduction: best wheel against best point mass."]
    for case, items in by_case(quick, rules[0]).items():
        if case not in cases:
            continue
        rows, pm_best = [], math.nan
        for n, item in enumerate(items):
            target = hybrid_config(item.config, intervals)
            s = search_summary(store, target)
            if not s.n_seeds:
                continue
            sources = {r["index"]: r["seed"]["params"] for r in store.search_records(target)}
            best_from = sources.get(s.best_index, {})
            own = [by_case(quick, r)[case][n].config for r in rules]  # this variant under each rule
            ci = [search_summary(store, c).best_cost for c in own]
            if n == 0:
                pm_best = s.best_cost
            red = 100 * (pm_best - s.best_cost) / pm_best if n and math.isfinite(pm_best) and math.isfinite(s.best_cost) else math.nan
            found = f"{best_from.get('rate_rule', '-')} seed {best_from.get('seed_index', '-')}"
            if best_from and best_from.get("source") not in {c.key() for c in own}:
                found = f"a wheel's optimum ({found})"
            rows.append([item.label, f"{s.n_converged}/{s.n_seeds}", str(s.n_optima),
                         f"{s.best_cost:.5f}" if math.isfinite(s.best_cost) else "-", found,
                         " / ".join(f"{c:.5f}" if math.isfinite(c) else "-" for c in ci),
                         f"{red:.1f} %" if math.isfinite(red) else ""])
        parts += ["", f"### {case}", "", markdown_table(
            ["variant", "converged/seeds", "distinct hybrid optima", "best hybrid c_et", "best found from",
             "best contact-implicit c_et (" + " / ".join(rules) + ")", "reduction best/best"], rows)]
    runs = Path(store.root) / "census-hybrid-runs.jsonl"
    if runs.exists():
        lines = [json.loads(x) for x in runs.read_text(encoding="utf-8").splitlines() if x.strip()]
        parts += ["", markdown_table(["rules", "case", "N_h", "solved", "CPU s", "wall s"],
                                     [[r["rules"], r["case"], str(r["intervals"]), str(r["solved"]), str(r["cpu_s"]),
                                       str(r["wall_s"])] for r in lines])]
    return parts


def _first_found(store: ResultStore, config, best_cost: float) -> tuple[list[int], float]:
    """The seed indices whose converged result is the best optimum (to 1e-6 of c_et), and the best c_et of
    the first :data:`EARLIER_SEEDS` seeds (NaN if none of them converged)."""
    items = [(r["index"], g) for r, g in search_results(store, config) if r["success"] and g is not None]
    at = [i for i, g in items if abs(g.cost_of_transport - best_cost) <= 1e-6 * best_cost]
    early = [g.cost_of_transport for i, g in items if i < EARLIER_SEEDS]
    return at, (min(early) if early else math.nan)


def chain_costs(index_csv: str | Path) -> dict[str, float]:
    """c_et of every converged configuration of a results store's ``index.csv`` (the report's kept optimum of
    each point: its chain's, the report's own search's and the ordering pass's cheapest), by key."""
    with Path(index_csv).open(encoding="utf-8", newline="") as f:
        return {r["key"]: float(r["cost_of_transport"]) for r in csv.DictReader(f)
                if r.get("success") == "True" and r.get("cost_of_transport")}


def _reduction(baseline: float, cost: float) -> str:
    value = reduction_percent(cost, baseline)
    return f"{value:.1f} %" if math.isfinite(value) else "-"


def claims_section(store: ResultStore, chains: dict[str, float], rules: list[str], cases: set[str], quick: bool,
                   source: str) -> list[str]:
    """Markdown: each searched configuration's optimum as the report kept it (``chains``: key -> c_et, from
    ``source``), the census's best, and the cheaper of the two, with each wheel's reduction against its point
    mass both ways: the claims columns taken from the chains and the census together."""
    rows = []
    for rule in rules:
        for case, items in by_case(quick, rule).items():
            if case not in cases:
                continue
            report = [chains.get(item.config.key(), math.nan) for item in items]
            census = [search_summary(store, item.config).best_cost for item in items]
            kept = [min((c for c in pair if math.isfinite(c)), default=math.nan) for pair in zip(report, census)]
            for n, item in enumerate(items):
                rows.append([RULE_NAMES.get(rule, rule), case, item.label,
                             *(f"{c:.5f}" if math.isfinite(c) else "-" for c in (report[n], census[n], kept[n])),
                             *(_reduction(costs[0], costs[n]) if n else "" for costs in (report, kept))])
    return ["", "## The claims at the searched configurations, from the chains and the census together", "",
            f"Each configuration's optimum as the committed report kept it (`{source}`: the cheapest of its chain, "
            f"the report's {EARLIER_SEEDS}-seed search and the ordering pass), the census's best, and the cheaper of the two "
            "(kept). Reductions: each wheel against its point mass, the report's optima and the kept ones; "
            "a dash: not in that source.", "",
            markdown_table(["rule", "case", "variant", "report c_et", "census best c_et", "kept c_et",
                            "reduction, report", "reduction, kept"], rows)]


def write(args) -> None:
    store = ResultStore(args.store)
    wanted = set(_labels(args.cases, args.quick))
    parts = ["# The census of local optima (issue 20, item 3)", "",
             f"Written by `python benchmarks/census.py write` from the store of `benchmarks/census.py run` "
             f"(N = {QUICK_N if args.quick else ProblemConfig().N}; "
             f"up to {SEARCH_SEEDS} seeds per configuration). Each wheel is seeded after the built-in seed from the best "
             "optima of the variants before it in its table."]
    for rule in args.rules.split(","):
        section = search_section(store, args.quick, rate_rule=rule).split("\n")
        body, keep = [], False
        for line in section[2:]:  # the per-case tables of the wanted cases (the method sentence once, below)
            if line.startswith("### "):
                keep = line[4:] in wanted
            if keep:
                body.append(line)
        rows = []
        for case, items in by_case(args.quick, rule).items():
            if case not in wanted:
                continue
            for item in items:
                s = search_summary(store, item.config)
                at, early = _first_found(store, item.config, s.best_cost) if s.best_index is not None else ([], math.nan)
                gain = 100 * (early - s.best_cost) / early if math.isfinite(early) and math.isfinite(s.best_cost) else math.nan
                rows.append([case, item.label, f"{s.n_converged}/{s.n_seeds}", str(s.n_optima),
                             f"{s.best_cost:.5f}" if math.isfinite(s.best_cost) else "-",
                             ", ".join(map(str, at[:8])) + (" ..." if len(at) > 8 else "") or "-",
                             f"{early:.5f}" if math.isfinite(early) else "-",
                             f"{gain:.2f} %" if math.isfinite(gain) else "-"])
        parts += ["", f"## Optimised under {RULE_NAMES.get(rule, rule)}", "", section[0], "", *body,
                  "### Where the best optimum was found", "",
                  markdown_table(["case", "variant", "converged/stored", "distinct optima", "best c_et",
                                  "seeds reaching it", f"best of seeds 0-{EARLIER_SEEDS - 1}",
                                  f"best of all below seeds 0-{EARLIER_SEEDS - 1}'s"], rows)]
    if args.index:
        parts += claims_section(store, chain_costs(args.index), args.rules.split(","), wanted, args.quick, args.index)
    if args.hybrid:
        parts += hybrid_section(store, args.rules.split(","), wanted, args.quick, args.hybrid)
    runs = Path(args.store) / "census-runs.jsonl"
    if runs.exists():
        lines = [json.loads(x) for x in runs.read_text(encoding="utf-8").splitlines() if x.strip()]
        parts += ["", "## The runs", "", markdown_table(
            ["rule", "case", "seeds", "solved", "converged", "errors", "CPU s", "wall s"],
            [[r["rule"], r["case"], str(r["seeds"]), str(r["solved"]), str(r["converged"]), str(r["errors"]),
              str(r["cpu_s"]), str(r["wall_s"])] for r in lines])]
    Path(args.out).write_text("\n".join(parts) + "\n", encoding="utf-8")
    print(args.out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    for name in ("run", "hybrid", "write"):
        p = sub.add_parser(name)
        p.add_argument("--store", required=True)
        p.add_argument("--rules", default=",".join(RATE_RULES))
        p.add_argument("--cases", default="all", help="all, or a ;-separated list of " + "; ".join(c for c, _ in CASES))
        p.add_argument("--quick", action="store_true", help="the quick plan (N = 30, its first two cases)")
    r = sub.choices["run"]
    r.add_argument("--seeds", type=int, default=SEARCH_SEEDS)
    r.add_argument("--workers", type=int, default=1)
    r.add_argument("--no-progress", action="store_true")
    h = sub.choices["hybrid"]
    h.add_argument("--intervals", type=int, default=DEFAULT_INTERVALS, help="N_h of the hybrid transcription")
    h.add_argument("--no-progress", action="store_true")
    w = sub.choices["write"]
    w.add_argument("--out", required=True)
    w.add_argument("--index", metavar="CSV", help="a reproduction store's index.csv (docs/reproduction/index.csv): "
                   "the claims from its optima and the census's together")
    w.add_argument("--hybrid", type=int, default=0, metavar="N_H", help="also the hybrid census on N_H intervals")
    args = ap.parse_args(argv)
    {"run": run, "hybrid": hybrid, "write": write}[args.cmd](args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
