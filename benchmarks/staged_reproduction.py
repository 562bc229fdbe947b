"""A reproduction in stages of one's choosing, for a machine that cannot run the whole of it: contact-implicit
chains and ordering passes of the paper's studies (the trapezoid rule, no search) and the refine pass,
each stage over the studies it names, in the order given, into OUT/store (one worker).

    python benchmarks/staged_reproduction.py OUT "chains:optimal+fig5,refine:optimal+fig5,chains:fig8,refine:fig8"

A stage is ``kind:studies``: kind ``chains`` (continuation chains), ``ordering`` (the ordering pass) or
``refine`` (the refine pass, N_h = 20); studies joined by ``+`` (``optimal``, ``fig5``, ``fig7``, ``fig8``;
``fig7@1`` the study with its point mass and the eta_neg 1 wheel only; ``variants`` the formulation
variants (a) and (b)). Every stage resumes like ``ernie-rws reproduce``; ``ernie-rws reproduce --only
refine --out OUT`` afterwards refines whatever is still unrefined and writes OUT/hybrid-claims.md.
"""
import dataclasses
import sys
import time

from ernie_rws.studies.execution.continuation import continuation_chain
from ernie_rws.studies.execution.runner import run_chains
from ernie_rws.studies.ordering import ordering_groups, ordering_pass
from ernie_rws.studies.refinement import REFINE_INTERVALS, hybrid_solve, refine_pass_tasks, rule_pairs
from ernie_rws.studies.reproduce import reproduction_plan, rule_studies, unique_chains

PLAN = reproduction_plan(False)
BY = {s.name: s for s in PLAN.studies}
CHOSEN = {v.label for v in PLAN.hybrid_variants()}
VARIANTS = [s for v in PLAN.refine_formulation if v.label in CHOSEN for s in v.studies]
KW = dict(workers=1, progress=False, raise_on_error=False)


def _subset(name):
    """``fig7@0+1``: the study with its point mass and the wheels of those eta_neg only."""
    if "@" not in name:
        return BY[name]
    name, regens = name.split("@")
    keep = {float(r) for r in regens.split("+")}
    study = BY[name]
    return dataclasses.replace(study, cases=tuple(c for c in study.cases if not c.config.has_wheel or c.config.eta_neg_wheel in keep))


def studies(names):
    return VARIANTS if names == "variants" else [_subset(n) for n in names.split("+")]


def main():
    store = f"{sys.argv[1]}/store"
    for stage in sys.argv[2].split(","):
        kind, names = stage.split(":")
        t0 = time.time()
        ss = studies(names)
        if kind == "chains":
            r = run_chains(unique_chains(ss), store, solve_chain=continuation_chain, **KW)
        elif kind == "ordering":
            r = run_chains(ordering_groups(ss), store, solve_chain=ordering_pass, skip_stored=False, **KW)
        else:
            pairs = [(s, [s]) for s in ss] if names == "variants" else rule_pairs(ss, rule_studies(False))
            groups, task = refine_pass_tasks(pairs, REFINE_INTERVALS)
            r = run_chains(groups, store, solve=hybrid_solve, solve_chain=task, skip_stored=False, **KW)
        print(time.strftime("%H:%M:%S"), stage, f"{time.time()-t0:.0f} s", r.n_points, r.n_solved, r.n_infeasible,
              [e[1][-300:] for e in r.errors[:1]], flush=True)


if __name__ == "__main__":
    main()
