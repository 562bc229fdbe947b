"""The whole reproduction: every study of the paper and the sensitivity variants, solved into one
store with continuation, then the figures, the store's report, the run's dataset and the documents
written from it (``ernie-rws report``).

Re-running :func:`reproduce` on the same folder resumes: the store skips every point it holds.
"""

from __future__ import annotations

import dataclasses
import os
import resource
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from ..config import ProblemConfig
from ..errors import ConfigError
from ..solve import hybrid_config
from ..version import STAMP
from .binding import limit_bindings
from .convergence import GRIDS, QUICK_GRIDS, convergence_chains, convergence_groups, convergence_pass
from .execution.continuation import continuation_chain
from .execution.runner import ChainError, RunReport, default_solve, run_chains
from .headline import headline_search_configs, run_headline_search
from .limits import LimitPlan, default_elastic, limits_plan, run_limits, stored_limits
from .ordering import ordering_groups, ordering_pass
from .paper import paper_studies
from .refinement import (
    QUICK_REFINE_INTERVALS,
    REFINE_INTERVALS,
    hybrid_solve,
    refine_pass_tasks,
    refine_search,
    refined_studies,
    refined_variants,
    rule_pairs,
)
from .relaxations import relaxation_groups, relaxation_pass, relaxation_section
from .reporting.dataset import DatasetStore, build_dataset, copy_gaits, load_dataset
from .reporting.documents import REPORT_NAME, gait_keys, write_documents
from .reporting.figures import draw_figures, plot_convergence, plot_limits, plot_search_histograms, plot_wheel_strategies
from .reporting.findings import why_section
from .reporting.report import (
    convergence_report,
    formulation_table,
    limits_section,
    search_section,
    time_step_section,
    wheel_strategy_table,
    write_hybrid_report,
    write_report,
)
from .sensitivity import Variant, formulation_variants, sensitivity_rows, sensitivity_studies, sensitivity_variants
from .storage.readback import SOLVED
from .storage.records import attempt_record
from .storage.store import ResultStore
from .study import Study, without_covered

STORE_DIR = "store"
DATA_DIR = "data"  # the run's dataset (reporting/dataset.py), built from its store
STORE_REPORT = "store-report.md"  # the store's report: the sections a dataset does not yet carry (searches, limits, ...)
FIGURE_DPI = 120
OTHER_RULE = "backward-euler"  # the rate rule the studies are also optimised under (w_i = v_i)
QUICK_RULE_STUDIES = ("optimal", "fig5")  # in quick mode only the headline studies are repeated under it
HYBRID_REPORT = "hybrid-claims.md"
# the parts of a reproduction (``ernie-rws reproduce --only``): the paper's studies (and their ordering
# pass), the same optimised under w_i = v_i, the sensitivity variants, the formulation variants, the
# multi-start search, the feasibility limit, the grid convergence, the refine pass, the hybrid points on a
# grid twice as fine (from the refine pass's optima: what grades a hybrid cell's grid convergence)
# the multi-start search's distinct optima re-solved on the hybrid transcription (hybrid-search, after refine)
PARTS = ("paper", "rules", "sensitivity", "formulation", "search", "limits", "convergence", "refine", "hybrid-grid",
         "hybrid-search")
HYBRID_GRID_STUDIES = ("optimal", "fig5", "fig7", "fig8")  # the refined studies re-solved at 2 N_h (full run)
QUICK_HYBRID_GRID_STUDIES = ("optimal",)  # quick mode: the optimal gaits only


def unique_chains(studies: list[Study]) -> list[list[ProblemConfig]]:
    """Every study's chains, without a chain whose points another chain holds (e.g. Fig. 8's 10 kg
    chains are Fig. 5's), longest first so that the longest work starts first."""
    return sorted(without_covered([chain for s in studies for chain in s.chains()]), key=len, reverse=True)


def rule_studies(quick: bool = False, rule: str = OTHER_RULE) -> list[Study]:
    """The paper's studies optimised under another rate rule of eq. (14), with the same names (their
    configurations, hence keys, differ in ``rate_rule``); quick mode: the headline studies only."""
    studies = paper_studies(quick, rate_rule=rule)
    return [s for s in studies if s.name in QUICK_RULE_STUDIES] if quick else studies


@dataclass(frozen=True)
class Plan:
    """What a reproduction runs: the paper's studies (the paper's trapezoid rule), the sensitivity
    variants, the paper's studies again under w_i = v_i (``rule_studies``), the grid convergence
    of the headline configurations (``grids``), the formulation variants and the feasibility limit."""

    studies: list[Study]
    variants: list[Variant]
    rule_studies: list[Study]
    grids: tuple[int, ...]
    formulation: list[Variant] = dataclasses.field(default_factory=list)
    limits: LimitPlan | None = None
    quick: bool = False
    search_seeds: int | None = None  # seeds per searched configuration (None: the search plan's)
    parts: frozenset[str] = frozenset(PARTS)  # what runs (see PARTS); the report reads whatever is stored
    refine: int | None = None  # N_h of the refine pass (None: no refine pass)
    refine_formulation: list[Variant] = dataclasses.field(default_factory=list)  # variants the refine pass covers

    def runs(self) -> list[Study]:
        """Every study to solve."""
        studies = self.studies if "paper" in self.parts else []
        return studies + sensitivity_studies(self.variants) + self.rule_studies + sensitivity_studies(self.formulation)

    def hybrid_studies(self) -> list[Study]:
        """The paper's studies the refine pass covers, on the hybrid transcription (empty without the pass)."""
        return refined_studies(self.studies, self.refine) if self.refine is not None else []

    def hybrid_grid_studies(self) -> list[Study]:
        """The refined studies the hybrid-grid pass re-solves at 2 N_h (empty without the refine pass or that part)."""
        if self.refine is None or "hybrid-grid" not in self.parts:
            return []
        names = QUICK_HYBRID_GRID_STUDIES if self.quick else HYBRID_GRID_STUDIES
        return [s for s in self.hybrid_studies() if s.name in names]

    def hybrid_variants(self) -> list[Variant]:
        """The formulation variants the refine pass covers, on the hybrid transcription."""
        return refined_variants(self.refine_formulation, self.refine) if self.refine is not None else []

    def chains(self) -> list[list[ProblemConfig]]:
        return unique_chains(self.runs())

    def convergence_groups(self) -> list[list[ProblemConfig]]:
        """The convergence study's second-pass groups, without those whose points the studies hold (their
        N = 60 points are the paper's; the ordering pass of the studies takes care of them)."""
        studied = {c.key() for chain in self.chains() for c in chain}
        return [g for g in convergence_groups(self.grids) if not any(c.key() in studied for c in g)]


def parse_parts(only: str | None) -> frozenset[str]:
    """The parts of ``--only`` (comma-separated names of :data:`PARTS`; None: all)."""
    if only is None:
        return frozenset(PARTS)
    names = [n.strip() for n in only.split(",") if n.strip()]
    bad = [n for n in names if n not in PARTS]
    if bad or not names:
        raise ConfigError("only", only, f"comma-separated parts of {list(PARTS)}")
    return frozenset(names)


def reproduction_plan(quick: bool = False, parts: frozenset[str] | None = None) -> Plan:
    """The studies of a (quick) reproduction; ``parts`` (default: all of :data:`PARTS`) what runs.

    A part left out runs nothing, and the report leaves out its sections (the paper's studies are
    always the report's subject: left out, they are read from the store as they stand). The refine
    pass covers the paper's studies of :data:`~ernie_rws.studies.refinement.REFINED_STUDIES` and the
    formulation variants (a) and (b), whichever of their contact-implicit optima the store holds.
    """
    parts = frozenset(PARTS) if parts is None else frozenset(parts)
    bad = sorted(parts - set(PARTS))
    if bad:
        raise ConfigError("parts", bad, f"names of {list(PARTS)}")
    return Plan(paper_studies(quick), sensitivity_variants(quick, long_step=not quick) if "sensitivity" in parts else [],
                rule_studies(quick) if "rules" in parts else [], (QUICK_GRIDS if quick else GRIDS) if "convergence" in parts else (),
                formulation_variants(quick) if "formulation" in parts else [],
                limits_plan(quick) if "limits" in parts else None, quick, parts=parts,
                refine=(QUICK_REFINE_INTERVALS if quick else REFINE_INTERVALS) if "refine" in parts else None,
                refine_formulation=formulation_variants(quick))


def _save(fig, out_dir: Path, name: str) -> str:
    fig.savefig(out_dir / f"{name}.png", dpi=FIGURE_DPI)
    fig.savefig(out_dir / f"{name}.svg")
    return f"{name}.png"


def extra_sections(store: ResultStore, out_dir: Path, plan: Plan) -> list[tuple[str, str]]:
    """The report's sections beyond the paper's claims: (title, markdown), figures drawn into ``out_dir``;
    a part the plan leaves out (:data:`PARTS`) has no section."""
    sections = []
    if plan.grids:
        _save(plot_convergence(store, plan.grids), out_dir, "convergence")
        convergence = (f"c_et of the 10 kg point mass and the 10 kg wheel (eta_neg 1) at N = {', '.join(map(str, plan.grids))}, "
                       "optimised under each rate rule, both energies of each optimum, and the N from which each figure is "
                       "within 0.5 % of the finest grid (the reduction: within 0.5 point). `ernie-rws convergence --out DIR` "
                       "runs this study alone.\n\n" + convergence_report(store, plan.grids) +
                       "\n\n![Grid convergence](convergence.png)")
        sections.append(("Grid convergence", convergence))
    if plan.formulation or plan.hybrid_variants():
        formulation = ("Each variant changes one modelling choice (issue 10, item 7); the point mass is re-solved only "
                       "where the change applies to it. The default row is the paper's studies."
                       + (" The hybrid columns: the same configurations re-optimised on the hybrid transcription "
                          "(refined from their contact-implicit optima)." if plan.hybrid_variants() else "") + "\n\n"
                       + formulation_table(store, plan.formulation or _refined(plan), plan.studies,
                                           hybrid=plan.hybrid_variants(), hybrid_studies=plan.hybrid_studies()))
        sections.append(("Formulation variants", formulation))
    sections.append(("The time-step bound", time_step_section(store, plan.runs())))
    sections.append(("Relaxations cost no more", relaxation_section(store, relaxation_groups(plan.runs()))))
    found = stored_limits(plan.limits, store) if plan.limits is not None else []
    if found:
        figure = _save(plot_limits(found), out_dir, "limits")
        body = limits_section(store, found, limit_bindings(found, resolve=False), figure)
        sections.append(("The feasibility limit", body.split("\n", 2)[2] if body.startswith("## ") else body))
    if "search" in plan.parts:
        search = (search_section(store, plan.quick)
                  + f"\n\n![Local optima]({_save(plot_search_histograms(store, plan.quick), out_dir, 'search')})")
        strategy = ("The paper describes a strong positive wheel torque shortly before touchdown. Among the searched "
                    "optima of the eta_neg 1 wheel:\n\n" + wheel_strategy_table(store, plan.quick)
                    + f"\n\n![Wheel torque]({_save(plot_wheel_strategies(store, plan.quick), out_dir, 'wheel_strategy')})")
        sections += [("Multi-start search of the headline configurations", search), ("The paper's wheel strategy", strategy)]
    return [("Why these numbers differ from the paper", _why(store, plan, found)), *sections]


def _refined(plan: Plan) -> list[Variant]:
    """The formulation variants the refine pass covers, as the contact-implicit variants they are refined from."""
    chosen = {v.label for v in plan.hybrid_variants()}
    return [v for v in plan.refine_formulation if v.label in chosen]


def _why(store: ResultStore, plan: Plan, found: list) -> str:
    """The findings, from the formulation variants' headline reductions and the complete bisections."""
    # a variant that is the rule studies' setting (optimised under w_i = v_i) is that setting, not another
    rows = zip(sensitivity_rows(store, plan.formulation, plan.studies)[1:], plan.formulation)
    variants = [(r.label, r.optimal.percent if r.optimal is not None and r.optimal.state == SOLVED else None,
                 r.long_step.percent if r.long_step is not None and r.long_step.state == SOLVED else None)
                for r, v in rows if not (plan.rule_studies and v.parameter == "rate_rule")]
    extra = [f"{lim.label}: longest feasible d_s/l {lim.last_feasible:.3g}"
             + (f", infeasible at {lim.first_infeasible:.3g} with every seed" if lim.first_infeasible is not None
                else " (every trial feasible, up to the bracket's top)") + " (feasibility limit)."
             for lim in found if lim.last_feasible is not None and lim.complete]
    return why_section(store, plan.studies, plan.rule_studies, plan.grids, plan.quick, variants=variants, extra=extra)


def redraw_studies(store: ResultStore | None = None) -> list[Study]:
    """The paper's studies of the grid (full or quick) of which ``store`` holds more points.

    The two grids differ in their configurations (quick mode also uses fewer waypoints), so a store
    from either kind of run is redrawn with its own; missing points are left out.
    """
    full, quick = paper_studies(False), paper_studies(True)
    if store is None:
        return full
    return quick if _held(store, quick) > _held(store, full) else full


def _held(store: ResultStore, studies: list[Study]) -> int:
    return sum(store.has(c) for s in studies for chain in s.chains() for c in chain)


def write_reproduction_report(store: ResultStore, out_dir: str | Path, plan: Plan, run=None, figures: bool = True) -> Path:
    """Draw Figs. 4-8 (unless ``figures`` is False: the caller has drawn them) and the further figures into
    ``out_dir`` and write its :data:`STORE_REPORT` from ``store`` (any store: missing points are reported as such);
    returns that report's path."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if figures:
        draw_figures(store, out_dir, plan.studies)
    path = write_report(store, out_dir, plan.studies, plan.variants, run=run, rule_studies=plan.rule_studies,
                        sections=extra_sections(store, out_dir, plan), hybrid_studies=plan.hybrid_studies(),
                        name=STORE_REPORT)
    if plan.refine is not None:
        write_hybrid_report(store, out_dir / HYBRID_REPORT, plan.studies, plan.hybrid_studies(), plan.rule_studies,
                            plan.refine_formulation, plan.hybrid_variants(), run=run)
    return path


def reproduce(out_dir: str | Path, workers: int | None = None, scheduler: str | None = None, quick: bool = False,
              progress: bool = True, solve=None, search_seeds: int | None = None, parts: frozenset[str] | None = None,
              refine_solve=None) -> Path:
    """Run every study into ``out_dir/store``, draw the figures into ``out_dir``, write the store's report
    (:data:`STORE_REPORT`), build the run's dataset ``out_dir/data`` from the store and write ``out_dir/report.md``
    from it (:func:`write_run_documents`); returns ``report.md``'s path.

    Passes: every chain with continuation (:func:`continuation_chain`), the multi-start search of the
    headline configurations (:func:`run_headline_search`; ``search_seeds`` per configuration, default
    the search plan's), then the ordering pass
    (:func:`ordering_pass`) over every group of cases at one axis value; then the grid convergence's
    chains along N and its second pass (:func:`convergence_pass`). Each chain and each group is one
    task whose seeds depend only on its own points and on the earlier passes' results, and no point
    belongs to two tasks of a pass, so the kept results do not depend on the number of workers or
    on which task ran first.

    workers: local worker processes (default: one per CPU); scheduler: a Dask scheduler address
    instead; quick: the coarse grids (CI); solve: the optimiser (default ``solve_gait``); parts: what runs
    (:data:`PARTS`, default all); refine_solve: the refine pass's optimiser (default
    :func:`~ernie_rws.studies.refinement.hybrid_solve`). With the refine pass, ``out_dir/hybrid-claims.md``
    is written too. Raises :class:`ChainError` after writing the report if a chain raised (a bug or a dead worker);
    re-run to resume.
    """
    t0, cpu0 = time.perf_counter(), cpu_seconds()
    out_dir = Path(out_dir)
    plan = dataclasses.replace(reproduction_plan(quick, parts), search_seeds=search_seeds)
    store = ResultStore(out_dir / STORE_DIR)
    run = run_passes(plan, store, solve=solve, workers=workers, scheduler=scheduler, progress=progress,
                     refine_solve=refine_solve)
    write_reproduction_report(store, out_dir, plan, run=run)
    path = write_run_documents(store, out_dir, run_summary(run, t0, cpu0, quick))
    if run.errors:
        raise ChainError(run)
    return path


def cpu_seconds() -> float:
    """CPU time [s] of this process and of its child processes that have been reaped."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def run_summary(run: RunReport, t0: float, cpu0: float, quick: bool) -> dict:
    """What a dataset's manifest records of the run that made it (:func:`~ernie_rws.studies.reporting.documents.run_lines`)."""
    return {"command": "ernie-rws reproduce" + (" --quick" if quick else ""), "wall_s": time.perf_counter() - t0,
            "cpu_s": cpu_seconds() - cpu0, "cores": os.cpu_count(), "passes": [list(p) for p in run.passes]}


def write_run_documents(store: ResultStore, out_dir: str | Path, run: dict | None = None) -> Path:
    """Build the run's dataset (``out_dir/data``, from ``store``) and write the documents from it into ``out_dir``
    (:func:`~ernie_rws.studies.reporting.documents.write_documents`); returns ``report.md``'s path. The dataset's
    manifest names the code's stamp (version and source hash) where a committed dataset names its commit."""
    out_dir = Path(out_dir)
    build_dataset(out_dir / DATA_DIR, {STORE_DIR: store.root}, command=f"ernie-rws reproduce --out {out_dir}",
                  commit=STAMP, date=datetime.now(timezone.utc).strftime("%Y-%m-%d"), code=STAMP, run=run)
    copy_gaits(out_dir / DATA_DIR, {STORE_DIR: store}, gait_keys(DatasetStore(load_dataset(out_dir / DATA_DIR))))
    write_documents(out_dir / DATA_DIR, out_dir)
    return out_dir / REPORT_NAME


def run_passes(plan: Plan, store: ResultStore, *, solve=None, workers: int | None = None, scheduler: str | None = None,
               progress: bool = True, refine_solve=None) -> RunReport:
    """Every pass of a reproduction into ``store`` (see :func:`reproduce`), those of the plan's parts; returns
    one report of them all (:meth:`RunReport.absorb`: the later passes' new points, solves, errors and time
    added to the first's), with each pass's wall time in ``passes``."""
    target = {"solve": solve, "workers": workers, "scheduler": scheduler, "progress": progress, "raise_on_error": False}
    timings: list[tuple[str, float]] = []

    def timed(name: str, work):
        t0 = time.perf_counter()
        out = work()
        timings.append((name, time.perf_counter() - t0))
        return out

    run = timed("studies' chains", lambda: run_chains(plan.chains(), store, solve_chain=continuation_chain, **target))
    # the multi-start search of the headline configurations (points of the studies): each point keeps the
    # cheapest of its chain's result and the search's; the ordering pass then starts from those
    if "search" in plan.parts:
        timed("multi-start search", lambda: run_headline_search(store, plan.quick, workers=workers, scheduler=scheduler,
                                                                progress=progress, solve=solve, seeds=plan.search_seeds))
    later = [timed("ordering", lambda: run_chains(ordering_groups(plan.runs()), store, solve_chain=ordering_pass,
                                                  skip_stored=False, **target))]
    # relaxations cost no more: each relaxed point (lambda_min 0, clearance k 1) from its default's ordered optimum
    later.append(timed("relaxations", lambda: run_chains(relaxation_groups(plan.runs()), store, solve_chain=relaxation_pass,
                                                         skip_stored=False, **target)))
    # the feasibility limit beyond Fig. 7, from the ordered Fig. 7 optima: the point mass first (its optima
    # seed the wheels' trials with the wheel idling), one case after the other; the elastic verdict decides the
    # trials the energy problem cannot (it judges the real NLP, so a substituted optimiser - a fake - runs without)
    if plan.limits is not None:
        timed("feasibility limits", lambda: run_limits(plan.limits, store, solve=solve if solve is not None else default_solve(),
                                                       elastic=default_elastic if solve is None else None))
    # the grid convergence, after the studies: its N = 60 points are theirs, already stored
    later.append(timed("grid convergence, chains", lambda: run_chains(convergence_chains(plan.grids), store,
                                                                      solve_chain=continuation_chain, **target)))
    later.append(timed("grid convergence, second pass", lambda: run_chains(plan.convergence_groups(), store,
                                                                           solve_chain=convergence_pass, skip_stored=False, **target)))
    hybrid_target = {**target, "solve": refine_solve if refine_solve is not None else hybrid_solve}
    # the hybrid search before the refine pass: the pass keeps the cheaper of its refinements and the search's
    # best, then makes the orderings hold on the hybrid results (as the ordering pass does after the search)
    if plan.refine is not None and {"search", "hybrid-search"} <= plan.parts:
        timed("hybrid search (the search's optima refined)", lambda: run_hybrid_search(plan, store, hybrid_target["solve"]))
    if plan.refine is not None:
        later += timed("refine (hybrid)", lambda: run_refine_pass(plan, store, hybrid_target))
    if plan.hybrid_grid_studies():
        later.append(timed("hybrid grid (2 N_h)", lambda: run_hybrid_grid_pass(plan, store, hybrid_target)))
    for report in later:
        run.absorb(report)
    run.passes = timings
    return run


def run_hybrid_search(plan: Plan, store: ResultStore, solve) -> dict[str, int]:
    """Each headline configuration's multi-start search on the hybrid transcription: every distinct local optimum
    of its stored search re-solved on its hybrid counterpart (:func:`~ernie_rws.studies.refinement.refine_search`,
    stored as that point's own search), the cheapest offered as the point's gait (as the contact-implicit search's
    are), so that a hybrid cell's multi-start check has data. In this process, one solve after the other;
    returns the solves made, by hybrid key."""
    done: dict[str, int] = {}
    for item in headline_search_configs(plan.quick):
        done.update(refine_search(store, [item.config], plan.refine, solve=solve))
        offer_search_best(store, hybrid_config(item.config, plan.refine))
    return done


def offer_search_best(store: ResultStore, config: ProblemConfig) -> bool:
    """Offer the cheapest converged seed of ``config``'s stored search as its main gait (kept if cheaper than the
    stored one, :meth:`ResultStore.offer`; the attempt is recorded either way); False if none converged."""
    records = [r for r in store.search_records(config) if r.get("success") and r.get("cost_of_transport") is not None]
    if not records:
        return False
    best = min(records, key=lambda r: r["cost_of_transport"])
    result = store.search_result(config, best["index"])
    if result is None:
        return False
    store.offer(result, attempt_record(result, seed=best["seed"]["label"]))
    return True


def run_hybrid_grid_pass(plan: Plan, store: ResultStore, target: dict) -> RunReport:
    """The hybrid points of :meth:`Plan.hybrid_grid_studies` on 2 N_h intervals, each refined from its N_h optimum
    (the refine pass's task with the hybrid study as the source; the orderings checked as there)."""
    groups, task = refine_pass_tasks([(s, [s]) for s in plan.hybrid_grid_studies()], 2 * plan.refine)
    return run_chains(groups, store, solve_chain=task, skip_stored=False, **target)


def run_refine_pass(plan: Plan, store: ResultStore, target: dict) -> list[RunReport]:
    """The refine pass (:mod:`~ernie_rws.studies.refinement`): the paper's studies' points, each from its
    stored contact-implicit optimum under every rate rule, then the formulation variants' (after them: a
    variant's point mass may be the paper's); ``target``: run_chains's keywords (solve: the hybrid optimiser)."""
    reports = []
    refined = {s.name for s in plan.hybrid_studies()}
    paper = rule_pairs([s for s in plan.studies if s.name in refined], rule_studies(plan.quick))
    variants = [(s, [s]) for v in _refined(plan) for s in v.studies]
    for pairs in (paper, variants):
        groups, task = refine_pass_tasks(pairs, plan.refine)
        reports.append(run_chains(groups, store, solve_chain=task, skip_stored=False, **target))
    return reports


def run_convergence(out_dir: str | Path, workers: int | None = None, scheduler: str | None = None, quick: bool = False,
                    progress: bool = True, solve=None) -> Path:
    """The grid convergence alone: every chain into ``out_dir/store``, then ``convergence.md`` and ``convergence.png``."""
    out_dir = Path(out_dir)
    grids = QUICK_GRIDS if quick else GRIDS
    store = ResultStore(out_dir / STORE_DIR)
    target = {"solve": solve, "workers": workers, "scheduler": scheduler, "progress": progress, "raise_on_error": False}
    run_chains(convergence_chains(grids), store, solve_chain=continuation_chain, **target)
    run_chains(convergence_groups(grids), store, solve_chain=convergence_pass, skip_stored=False, **target)
    plot_convergence(store, grids).savefig(out_dir / "convergence.png", dpi=FIGURE_DPI)
    path = out_dir / "convergence.md"
    path.write_text("# Grid convergence\n\n" + convergence_report(store, grids) + "\n")
    return path
