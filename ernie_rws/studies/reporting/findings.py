"""The report's answer to "why do these numbers differ from the paper?", computed from the store.

Every sentence of :func:`why_section` is built from numbers the other sections show (the claims under
both rate rules, the grid convergence, the multi-start search, the feasibility limit, the formulation
variants) and names the command that recomputes them; a piece whose data is not in the store is left
out, never guessed. The sentences state measurements; what they mean is for the reader (and the
closing notes) to argue.
"""

from __future__ import annotations

from collections.abc import Sequence

from ..convergence import convergence_rows
from ..headline import by_case, summaries
from ..paper import LONG_STEP
from ..storage.readback import SOLVED, optimal_reduction, reduction_percent, step_reduction
from ..storage.store import ResultStore
from ..study import Study
from .claims import claims, time_step_census
from .markdown import percent

PAPER_OPTIMAL = 8.0  # [%] the paper's reduction at the optimal gait (eta_neg 1), "about 8 %"
PAPER_LONG_STEP = 20.0  # [%] the paper's reduction at long steps, "more than 20 %"
PAPER_POINT_MASS_LIMIT = 1.25  # [-] d_s/l at which the paper's point mass is infeasible


def _headline(store: ResultStore, studies: Sequence[Study]) -> tuple[float | None, float | None]:
    """(reduction at the optimal gait, at d_s/l 1.0) [%] of the 10 kg, eta_neg 1 wheel, or None."""
    by_name = {s.name: s for s in studies}
    opt = optimal_reduction(store, by_name.get("optimal"))
    step = step_reduction(store, by_name.get("fig7"), LONG_STEP)
    return (opt.percent if opt is not None and opt.state == SOLVED else None,
            step.percent if step is not None and step.state == SOLVED else None)


def rule_sentences(store: ResultStore, studies: Sequence[Study], rule_studies: Sequence[Study]) -> list[str]:
    """The two headline reductions under each rate rule, and what the trapezoid rule leaves out."""
    out = []
    trap, be = _headline(store, studies), _headline(store, rule_studies)
    if trap[0] is not None or trap[1] is not None:
        text = (f"Optimised under eq. (14)'s trapezoid rates, as in the paper, the 10 kg wheel (eta_neg 1) saves "
                f"{percent(trap[0])} at the optimal gait and {percent(trap[1])} at d_s/l {LONG_STEP:.1f}")
        if be[0] is not None or be[1] is not None:
            text += (f"; optimised under w_i = v_i, the rates at which the backward-Euler dynamics move the joints, "
                     f"{percent(be[0])} and {percent(be[1])}")
        out.append(text + " (claims table; `ernie-rws reproduce`).")
    by_name = {s.name: s for s in studies}
    opt = by_name.get("optimal")
    if opt is not None:
        base = opt.case(next(c.baseline for c in opt.cases if c.baseline is not None))
        result = store.get(opt.config(base, opt.values[0]))
        if result is not None and result.energy_by_rule.get("trapezoid"):
            e = result.energy_by_rule
            hidden = 100.0 * (e["backward-euler"] / e["trapezoid"] - 1.0)
            out.append(f"The point mass's optimal gait does {e['backward-euler']:.1f} J per half step at w_i = v_i, "
                       f"{hidden:.0f} % more than the {e['trapezoid']:.1f} J the trapezoid rule books for the same "
                       "gait (optimal-gait table).")
    return out


def convergence_sentences(store: ResultStore, grids: Sequence[int]) -> list[str]:
    """How far c_et and the reduction at v* 0.18 and at the optimal gait move from N = 60 to the finest grid
    (nothing without grids: a run without the convergence study)."""
    if not grids:
        return []
    rows = convergence_rows(store, tuple(grids))
    out = []
    finest = max(grids)
    for case in dict.fromkeys(r.case for r in rows):
        for rule in dict.fromkeys(r.rule for r in rows):
            sel = {r.N: r for r in rows if r.case == case and r.rule == rule}
            if 60 not in sel or finest not in sel or finest == 60:
                continue
            a, b = sel[60], sel[finest]
            pm60, pmf = a.cost["point mass", rule], b.cost["point mass", rule]
            if pm60 is None or pmf is None or a.reduction is None or b.reduction is None:
                continue
            out.append(f"{case}, optimised under {rule}: from N = 60 to N = {finest} the point mass's c_et moves "
                       f"{100 * (pmf / pm60 - 1):+.1f} % ({pm60:.4f} to {pmf:.4f}) and the wheel's reduction from "
                       f"{a.reduction:.1f} to {b.reduction:.1f} % (grid convergence; `ernie-rws convergence`).")
    return out


def search_sentences(store: ResultStore, quick: bool = False) -> list[str]:
    """The reduction three ways at each searched case, for the eta_neg 1 wheel."""
    found = summaries(store, quick)
    out = []
    for case, items in by_case(quick).items():
        base = next((found[case, i.label] for i in items if not i.config.has_wheel), None)
        wheel = next((found[case, i.label] for i in items if i.config.has_wheel and i.config.eta_neg_wheel == 1.0), None)
        if base is None or wheel is None or not (base.n_converged and wheel.n_converged):
            continue
        out.append(f"{case}: over {base.n_seeds} and {wheel.n_seeds} seeds the point mass has {base.n_optima} and the "
                   f"eta_neg 1 wheel {wheel.n_optima} distinct local optima; the reduction is "
                   f"{percent(reduction_percent(wheel.best_cost, base.best_cost))} best against best, "
                   f"{percent(reduction_percent(wheel.best_cost, base.median_optimum_cost))} against the point mass's median optimum, "
                   f"{percent(reduction_percent(wheel.median_optimum_cost, base.median_optimum_cost))} median against median "
                   "(multi-start search; `ernie-rws search`).")
    return out


def paper_sizes_sentence(store: ResultStore, studies: Sequence[Study], rule_studies: Sequence[Study],
                         variants: Sequence[tuple[str, float | None, float | None]]) -> str:
    """Whether any computed setting reaches the paper's sizes (8 % at the optimal gait, > 20 % at long
    steps); ``variants``: (label, reduction at the optimal gait, at d_s/l 1.0) of each formulation variant."""
    settings = [("the default formulation", *_headline(store, studies))]
    if rule_studies:
        settings.append(("optimised under w_i = v_i", *_headline(store, rule_studies)))
    settings += list(variants)
    reach_opt = [label for label, o, _ in settings if o is not None and o >= PAPER_OPTIMAL]
    reach_step = [label for label, _, s in settings if s is not None and s >= PAPER_LONG_STEP]
    best_opt = max((o for _, o, _ in settings if o is not None), default=None)
    best_step = max((s for _, _, s in settings if s is not None), default=None)
    return (f"Of the {len(settings)} settings computed, {', '.join(reach_opt) if reach_opt else 'none'} reach the paper's "
            f"{PAPER_OPTIMAL:g} % at the optimal gait (largest: {percent(best_opt)}) and "
            f"{', '.join(reach_step) if reach_step else 'none'} its {PAPER_LONG_STEP:g} % at d_s/l {LONG_STEP:.1f} "
            f"(largest: {percent(best_step)}).")


def longest_step_sentence(store: ResultStore, studies: Sequence[Study]) -> str | None:
    """The point mass's longest feasible step on the Fig. 7 grid against the paper's limit."""
    row = next((c for c in claims(store, list(studies)) if "longest feasible normalized step, 10 kg point mass" in c.claim), None)
    if row is None or row.value is None:
        return None
    return (f"The 10 kg point mass's longest feasible step on the Fig. 7 grid: d_s/l {row.measured} (the paper's is "
            f"infeasible at {PAPER_POINT_MASS_LIMIT:g}).")


def time_step_sentences(studies: Sequence[Study], rule_studies: Sequence[Study], store: ResultStore) -> list[str]:
    """Where Fig. 7's optima sit on the time-step bound h_max, under each rate rule."""
    out = []
    for group in (studies, rule_studies):
        fig7 = next((s for s in group if s.name == "fig7"), None)
        census = time_step_census(store, [fig7])[0] if fig7 is not None else None
        if census is None or not census.n_on_bound:
            continue
        where = ", ".join(f"{v:g} ({len(cases)} of {len(fig7.cases)} cases)" for v, cases in census.on_bound.items())
        out.append(f"Fig. 7, optimised under {fig7.cases[0].config.rate_rule}: the optima at d_s/l {where} sit on the "
                   f"time-step bound h_max = {fig7.cases[0].config.h_max:g} s; the long-step costs and reductions there "
                   "hold with that bound active (time-step bound section).")
    return out


def why_section(store: ResultStore, studies: Sequence[Study], rule_studies: Sequence[Study], grids: Sequence[int],
                quick: bool = False, variants: Sequence[tuple[str, float | None, float | None]] = (),
                extra: Sequence[str] = ()) -> str:
    """Markdown: the findings, one bullet each, from the store (see the module's docstring)."""
    bullets = [*rule_sentences(store, studies, rule_studies), *convergence_sentences(store, grids),
               *search_sentences(store, quick), *time_step_sentences(studies, rule_studies, store)]
    step = longest_step_sentence(store, studies)
    if step is not None:
        bullets.append(step)
    bullets += list(extra)
    bullets.append(paper_sizes_sentence(store, studies, rule_studies, variants))
    return "\n".join(f"- {b}" for b in bullets)
