"""The reports' markdown: every table and section, and ``report.md`` itself.

:func:`write_report` writes ``report.md``: the figures, one claims table (claim | paper | this
toolkit; every measured cell holds a number, or says "infeasible" or "not computed"), the optimal
gaits, the sensitivity table, the counts of the run and a data table per study. Everything is read
from a results store, so a report can be written from any store, complete or not. The further
studies' sections (search, wheel strategy, feasibility limit, grid convergence, formulation
variants) are built here too, from the data their modules return.
"""

from __future__ import annotations

import math
import os
from datetime import datetime, timezone
from pathlib import Path

from ...config import RATE_RULES
from ...solve.elastic import VIOLATION_TOL
from ...transcription import transcription_class
from ..binding import Binding, binding_summary
from ..convergence import CASES as CONVERGENCE_CASES
from ..convergence import GRIDS, converged_from, convergence_rows
from ..headline import by_case
from ..limits import FeasibilityLimit
from ..optima import COST_TOLERANCE, TRAJECTORY_TOLERANCE, search_summary
from ..ordering import ORDERING_RTOL, ordering_violations
from ..paper import LONG_STEP
from ..seed_labels import SeedKind, label_fields, label_kind
from ..sensitivity import NAMES, Variant, sensitivity_rows
from ..storage.readback import INFEASIBLE, MISSING, SOLVED, Point, Reduction, reduction_percent, study_points, study_reductions
from ..storage.store import ResultStore
from ..strategy import KICK_FRACTION, KICK_WINDOW, wheel_strategies
from ..study import AXES, Study
from .claims import (
    H_MAX_RTOL,
    NOT_COMPUTED,
    Claim,
    all_points,
    claims,
    count_points,
    reduction_text,
    seed_wins,
    time_step_census,
)
from .figures import figure_paths
from .markdown import markdown_table, number, percent

CAPTIONS = {
    "fig4": "Fig. 4: minimum c_et of the base biped (point mass at the hip) over the body-to-leg mass ratio, "
            "four constraint sets",
    "fig5": "Fig. 5: % reduction of c_et by a 10 kg RWS (eta_neg 0, 0.5, 1) against a 10 kg point mass, over speed",
    "fig6": "Fig. 6: positions, velocities and torques of the 10 kg, 100 % regenerative RWS gait at v* = 0.18",
    "fig7": "Fig. 7: c_et over normalized step length (top) and the wheels' % reduction (bottom)",
    "fig8": "Fig. 8: % reduction of c_et by wheels of several masses (eta_neg 1) against equal point masses",
}


RULE_COLUMNS = {"trapezoid": "this toolkit (optimised under eq. 14's trapezoid rates, as the paper)",
                "backward-euler": "this toolkit (optimised under w_i = v_i)"}


HYBRID_COLUMN = "hybrid (physically consistent)"
PAPER_FORMULATION_COLUMN = "contact-implicit, eq. 14's trapezoid rates (the paper's formulation)"


def claims_table(rows: list[Claim], other: list[Claim] | None = None, hybrid: list[Claim] | None = None) -> str:
    """The claims table; with ``other`` (the same claims from the studies optimised under w_i = v_i)
    a column for each rate rule; with ``hybrid`` (the same claims on the refined, hybrid optima) that
    column first, then the paper's formulation."""
    if other is None and hybrid is None:
        return markdown_table(["claim", "paper", "this toolkit"], [[c.claim, c.paper, c.measured] for c in rows])
    columns, cells = ["claim", "paper"], [[c.claim, c.paper] for c in rows]
    if hybrid is not None:
        by_claim = {c.claim: c.measured for c in hybrid}
        columns.append(HYBRID_COLUMN)
        for row, c in zip(cells, rows, strict=True):
            row.append(by_claim.get(c.claim, NOT_COMPUTED))
    columns.append(PAPER_FORMULATION_COLUMN if hybrid is not None else RULE_COLUMNS["trapezoid"])
    for row, c in zip(cells, rows, strict=True):
        row.append(c.measured)
    if other is not None:
        by_claim = {c.claim: c.measured for c in other}  # a study not run under the other rule: "not computed"
        columns.append(RULE_COLUMNS["backward-euler"])
        for row, c in zip(cells, rows, strict=True):
            row.append(by_claim.get(c.claim, NOT_COMPUTED))
    return markdown_table(columns, cells)


def hybrid_claims(store: ResultStore, hybrid_studies: list[Study]) -> list[Claim]:
    """The claims on the hybrid optima: the reductions at the optimal gait, over speed (Fig. 5), over step
    length (Fig. 7) and over wheel mass (Fig. 8); a point not refined is missing, never counted."""
    return [c for c in claims(store, hybrid_studies) if "reduction" in c.claim]


def ordering_table(store: ResultStore, studies: list[Study]) -> str:
    """The points where an ordering physics guarantees fails (wheel above its point mass, or above the
    same wheel with less regeneration), or a sentence saying there is none."""
    found = ordering_violations(store, studies)
    if not found:
        return (f"Every wheel point costs no more than its point mass and no more than the same wheel with less "
                f"regeneration (to a relative {ORDERING_RTOL:g}), at every axis value of every study.")
    rows = [[v.study, f"{_axis_symbol(studies, v.study)} {v.value:g}",
             v.rule, f"{v.cost:.5f}", f"{v.bound_cost:.5f}", f"{100 * (v.cost / v.bound_cost - 1):.2f} %",
             transcription_class(v.point).rate_label(v.point)] for v in found]
    return markdown_table(["study", "point", "ordering", "c_et", "bound's c_et", "excess", "rate rule"], rows)


def _axis_symbol(studies: list[Study], name: str) -> str:
    axis = next((s.axis for s in studies if s.name == name), "")
    return AXES[axis].symbol if axis in AXES else ""


def _state_text(p: Point) -> str:
    if p.solved:
        return f"{p.cost:.4f}"
    return f"infeasible ({p.status})" if p.state == INFEASIBLE else NOT_COMPUTED


def optimal_table(store: ResultStore, study: Study | None) -> str:
    """The optimal gaits: speed, step length, c_et, reduction against the baseline, kept seed."""
    if study is None:
        return f"*{NOT_COMPUTED}*"
    points = study_points(store, study)
    reds = study_reductions(store, study, points)
    rows = []
    for case in study.cases:
        p = points[case.label][0]
        red = reds[case.label][0] if case.label in reds else None
        red_text = "baseline" if red is None else (percent(red.percent) if red.state == SOLVED else red.state.replace(
            MISSING, NOT_COMPUTED))
        if p.solved:
            result = store.get(p.config)
            other = (result.cost_of_transport_by_rule() if result is not None else {}).get("backward-euler")
            rows.append([case.label, f"{p.speed:.3f}", f"{p.step_length:.3f}", f"{p.cost:.4f}",
                         "" if other is None else f"{other:.4f}", red_text, p.seed or "", p.attempts])
        else:
            rows.append([case.label, "", "", _state_text(p), "", red_text, "", p.attempts])
    return markdown_table(["case", "v*", "d_s/l", "c_et", "c_et of that gait, w_i = v_i", "reduction vs baseline",
                           "seed kept", "attempts"], rows)


def counts_table(store: ResultStore, studies: list[Study]) -> str:
    """Points and work per study, then over all (unique configurations)."""
    rows = []
    for s in studies:
        c = count_points(all_points(store, [s]))
        rows.append([s.name, c.points, c.solved, c.infeasible, c.missing, c.attempts, c.retries])
    c = count_points(all_points(store, studies))
    rows.append(["**all (unique configurations)**", c.points, c.solved, c.infeasible, c.missing, c.attempts, c.retries])
    return markdown_table(["study", "points", "solved", "infeasible", NOT_COMPUTED, "attempts", "retries"], rows)


def study_table(store: ResultStore, study: Study) -> str:
    """c_et of every case at every axis value (and its reduction against its baseline)."""
    points = study_points(store, study)
    reds = study_reductions(store, study, points)
    rows = []
    for k, v in enumerate(study.values):
        row = [f"{v:g}"]
        for case in study.cases:
            text = _state_text(points[case.label][k])
            red = reds.get(case.label, [None] * len(study.values))[k]
            if red is not None and red.state == SOLVED:
                text += f" ({percent(red.percent)})"
            row.append(text)
        rows.append(row)
    return markdown_table([AXES[study.axis].symbol] + [c.label for c in study.cases], rows)


def sensitivity_table(store: ResultStore, variants: list[Variant], studies: list[Study]) -> str:
    """The headline reductions per parameter set, and their range."""
    rows = sensitivity_rows(store, variants, studies)
    table = []
    for r in rows:
        opt, _ = reduction_text(r.optimal, detail=False)
        step, _ = reduction_text(r.long_step, detail=False)
        table.append([r.label] + [f"{r.parameters[p]:g}" for p in NAMES] + [opt, step])
    text = markdown_table(["variant"] + [f"{n}" for n in NAMES.values()] +
                          ["reduction at the optimal gait (eta_neg 1)", f"reduction at d_s/l {LONG_STEP:.1f} (eta_neg 1)"],
                          table)
    notes = []
    for name, get in (("at the optimal gait", lambda r: r.optimal), (f"at d_s/l {LONG_STEP:.1f}", lambda r: r.long_step)):
        values = [get(r).percent for r in rows if get(r) is not None and get(r).state == SOLVED]
        if len(values) > 1:
            notes.append(f"- reduction {name}: {min(values):.1f} to {max(values):.1f} % over {len(values)} parameter sets")
    return text + ("\n\n" + "\n".join(notes) if notes else "")


def _cost_text(red: Reduction | None) -> tuple[str, str, str]:
    """(reduction, point-mass c_et, wheel c_et) of a claim as table cells."""
    if red is None:
        return "not computed", "-", "-"
    cost = [f"{p.cost:.4f}" if p.solved else p.state for p in (red.baseline, red.point)]
    return (f"{red.percent:.1f} %" if red.state == "solved" else red.state), cost[0], cost[1]


def formulation_table(store: ResultStore, variants: list[Variant], studies: list[Study], *,
                      hybrid: list[Variant] | None = None, hybrid_studies: list[Study] | None = None) -> str:
    """Markdown: per formulation variant (and the default, from the paper's ``optimal`` and ``fig7``
    studies) the wheel's c_et reduction at the optimal gait and at d_s/l 1.0 (eta_neg 1), with the
    c_et of the point mass and of the wheel beside each; with ``hybrid`` (variants on the hybrid
    transcription, and the paper's studies there, ``hybrid_studies``) the same on the hybrid optima
    first ("not computed" for a variant not refined)."""
    rows = sensitivity_rows(store, variants, studies)
    header = ["variant", "reduction, optimal gait", "c_et point mass", "c_et RWS",
              f"reduction, d_s/l {LONG_STEP:.1f}", "c_et point mass", "c_et RWS"]
    if hybrid is None:
        return markdown_table(header, [[r.label, *_cost_text(r.optimal), *_cost_text(r.long_step)] for r in rows]) + "\n"
    refined = {r.label: r for r in sensitivity_rows(store, hybrid, hybrid_studies or [])}
    header = ["variant", "hybrid: reduction, optimal gait", f"hybrid: reduction, d_s/l {LONG_STEP:.1f}",
              *[f"contact-implicit: {h}" for h in header[1:]]]
    cells = []
    for r in rows:
        h = refined.get(r.label)
        hybrid_cells = [_hybrid_cell(h.optimal), _hybrid_cell(h.long_step)] if h is not None else ["not computed"] * 2
        cells.append([r.label, *hybrid_cells, *_cost_text(r.optimal), *_cost_text(r.long_step)])
    return markdown_table(header, cells) + "\n"


def _hybrid_cell(red: Reduction | None) -> str:
    """A hybrid reduction with the two c_et it is read from."""
    reduction, base, wheel = _cost_text(red)
    if red is None or red.state == MISSING:
        return NOT_COMPUTED
    return reduction if red.state != SOLVED else f"{reduction} ({base} / {wheel})"


def _reduction_cell(cost: float, baseline: float) -> str:
    if not (math.isfinite(cost) and math.isfinite(baseline)):
        return "-"
    return percent(reduction_percent(cost, baseline))


def search_section(store: ResultStore | str | Path, quick: bool = False, rate_rule: str = "trapezoid") -> str:
    """Markdown for the report: per case a table of the point mass and each wheel (best c_et,
    distinct optima, converged/total, median local optimum) and the wheel's reduction three ways, for the
    searches optimised under ``rate_rule``."""
    store = store if isinstance(store, ResultStore) else ResultStore(store)
    lines = ["Each configuration is solved from K seeds (the built-in seed, the best optima of the variants "
             "before it in the table, perturbed pendulum seeds and random wheel kicks; `ernie-rws search`). "
             f"Results within {100 * COST_TOLERANCE:g} % in c_et and {TRAJECTORY_TOLERANCE:g} rad RMS in the joint paths "
             "count as one local optimum. "
             "Reductions against the point mass, three ways: best wheel against best point mass (the claim), "
             "best wheel against the point mass's median local optimum, and median against median.", ""]
    for case, items in by_case(quick, rate_rule).items():
        summaries = {item.label: search_summary(store, item.config) for item in items}
        base = next(summaries[item.label] for item in items if not item.config.has_wheel)
        rows = []
        for item in items:
            s = summaries[item.label]
            row = [item.label, number(s.best_cost), str(s.n_optima), f"{s.n_converged}/{s.n_seeds} of {item.seeds}",
                   number(s.median_optimum_cost)]
            if not item.config.has_wheel:
                row += ["", "", ""]
            else:
                row += [_reduction_cell(s.best_cost, base.best_cost), _reduction_cell(s.best_cost, base.median_optimum_cost),
                        _reduction_cell(s.median_optimum_cost, base.median_optimum_cost)]
            rows.append(row)
        lines += [f"### {case}", "", markdown_table(
            ["variant", "best c_et", "distinct optima", "converged/stored", "median optimum c_et",
             "reduction best/best", "best/median", "median/median"], rows), ""]
    return "\n".join(lines)


def wheel_strategy_table(store: ResultStore | str | Path, quick: bool = False) -> str:
    """Markdown: per case the best optimum's c_et and shape, the best kick-shaped optimum's c_et, and
    how much more it costs, with a sentence on the rule."""
    rows = []
    for sc in wheel_strategies(store, quick):
        best = sc.best.cost_of_transport if sc.best is not None else math.nan
        kick = sc.kick.cost_of_transport if sc.kick is not None else math.nan
        extra = f"{100 * (kick - best) / best:+.1f} %" if math.isfinite(kick) and math.isfinite(best) else "-"
        rows.append([sc.case, number(best), sc.best_strategy or "-", number(kick), str(sc.n_kick), extra, str(sc.n_reversed)])
    rule = (f"A profile counts as a kick before touchdown when its largest positive wheel torque in the last "
            f"{int(round(100 * (1 - KICK_WINDOW)))} % of the step is at least {int(100 * KICK_FRACTION)} % of its "
            "largest |u_w| over the step (10 kg wheel, eta_neg 1). u_w is the motor's torque on the wheel about +y; "
            "the torso receives -u_w, so a torque that pitches the body forward over the stance foot (about +y) is "
            "u_w < 0, a reversed kick.")
    return "\n".join([rule, "", markdown_table(
        ["case", "best c_et", "best's shape", "best kick c_et", "kick-shaped results", "kick vs best",
         "reversed-kick results"], rows)])


def limits_section(store: ResultStore | str, limits: list[FeasibilityLimit], bindings: dict[str, list[Binding]] | None = None,
                   figure: str | None = None) -> str:
    """Markdown: per case the last feasible and first infeasible d_s / l, how the trials were decided
    (a converged energy problem, the elastic verdict, undecided), the elastic verdicts' CPU time and the
    binding constraint groups of the last feasible gait (``bindings`` by case label; see
    :func:`binding_constraints`, whose multipliers only a solve of this session carries)."""
    bindings = bindings or {}
    elastic = any(t.elastic for lim in limits for t in lim.trials)
    lines = ["## The feasibility limit", "",
             "Bisection on d_s / l (speed free)" + (f" from {limits[0].trials[0].step:.3g} to {limits[0].trials[1].step:.3g}"
                                                     if len(limits[0].trials) > 1 else "")
             + f" (the top at most Table I's 2.0 m step bound, d_s / l {limits[0].bound:.3g}), to a bracket of "
             f"{limits[0].tol:g}, N = {limits[0].config.N}. Seeds of a trial: the nearest feasible "
             "optimum, the built-in seed, and for a wheel the point-mass optimum with an idling wheel and the "
             "wheel-kick seeds. "
             + ("A trial is infeasible when the l1 elastic problem (the constraints' violation minimised, the "
                "objective off; `solve/elastic.py`) converges with a violation above "
                f"{VIOLATION_TOL:g} from every seed (at a trial with no nearby feasible optimum among its seeds, the "
                "first, a refusal is not trusted and the energy problem from every seed decides), feasible when the energy problem converges from a seed whose "
                "elastic optimum meets the constraints (or from that elastic optimum), undecided otherwise "
                "(counted as not feasible: the last feasible step is then a lower bound). The elastic problem is "
                "non-convex: an infeasible verdict is the same local answer from every seed, not a proof. "
                if elastic else "A trial step is infeasible only when every seed's energy problem fails. ")
             + "Binding: the active limits (not the contact model's complementarity) whose multipliers weigh most, "
             "as |multiplier| x |constraint gradient| / |objective gradient| (1: that one row alone balances the "
             "objective's gradient).", ""]
    rows = []
    for lim in limits:
        seeds = "/".join(str(len(t.seeds)) for t in lim.trials)
        first_trial = lim.trial_at(lim.first_infeasible) if lim.first_infeasible is not None else None
        first = number(lim.first_infeasible, ".4g") if lim.first_infeasible is not None else (
            "none (bound reached)" if lim.bound_reached and lim.complete else "-")
        if first_trial is not None and not first_trial.decided:
            first += " (undecided)"
        bind = binding_summary(bindings[lim.label]) if lim.label in bindings else "-"
        note = "" if lim.complete else " (incomplete)"
        decided = [t.verdict or "-" for t in lim.trials]
        counts = ", ".join(f"{decided.count(v)} {v}" for v in ("solved", "infeasible", "undecided") if v in decided)
        if lim.undecided:
            counts += " (at " + ", ".join(f"{s:.3g}" for s in lim.undecided) + ")"
        cpu = [c for t in lim.trials for _, _, _, c in t.elastic if c == c]
        verdict_cpu = f"{min(cpu):.1f}-{max(cpu):.1f} ({len(cpu)})" if cpu else "-"
        violations = [v for t in lim.trials if t.verdict == "infeasible" for _, v, _, _ in t.elastic]
        viol = f"{min(violations):.2g}-{max(violations):.2g}" if violations else "-"
        rows.append([f"{lim.label}{note}", number(lim.last_feasible, ".4g"), first, str(len(lim.trials)), counts, seeds,
                     verdict_cpu, viol, bind])
    lines.append(markdown_table(["case", "last feasible d_s/l", "first infeasible d_s/l", "trials", "decided",
                                 "attempts per trial (elastic and energy)", "elastic verdict CPU s, min-max (verdicts)",
                                 "elastic violation at infeasible trials", "binding constraints"], rows))
    if figure:
        lines += ["", f"![c_et of the trial optima over d_s/l]({figure})"]
    return "\n".join(lines) + "\n"


def convergence_report(store: ResultStore, grids=GRIDS, rules=RATE_RULES) -> str:
    """Markdown: the table of every grid and, per (case, rule), the N from which c_et and the reduction
    are within 0.5 % (c_et relative; the reduction within 0.5 percentage point) of the finest grid."""
    rows = convergence_rows(store, grids, rules)

    def f(x, fmt=".5f"):
        return "-" if x is None else format(x, fmt)

    lines = [markdown_table(["case", "optimised under", "N", "point mass c_et (trapezoid / backward-Euler)",
                             "wheel c_et (trapezoid / backward-Euler)", "reduction [%]"], [
        [r.case, r.rule, r.N, f"{f(r.cost['point mass', 'trapezoid'])} / {f(r.cost['point mass', 'backward-euler'])}",
         f"{f(r.cost['wheel', 'trapezoid'])} / {f(r.cost['wheel', 'backward-euler'])}", f(r.reduction, '.2f')] for r in rows])]
    table = []
    for case in CONVERGENCE_CASES:
        for rule in rules:
            sel = [r for r in rows if r.case == case and r.rule == rule]
            n_pm = converged_from([(r.N, r.cost["point mass", rule]) for r in sel])
            n_wh = converged_from([(r.N, r.cost["wheel", rule]) for r in sel])
            n_red = converged_from([(r.N, r.reduction) for r in sel], tol=0.5, relative=False)
            table.append([case, rule, f"{n_pm or 'not converged'} / {n_wh or 'not converged'}", n_red or "not converged"])
    lines += ["", markdown_table(["case", "optimised under", "c_et within 0.5 % of the finest grid from N = (point mass / wheel)",
                                  "reduction within 0.5 point from N ="], table)]
    return "\n".join(lines)


def write_report(store: ResultStore | str | Path, out_dir: str | Path, studies: list[Study],
                 sensitivity: list[Variant] | None = None, *, run=None, rule_studies: list[Study] | None = None,
                 sections: list[tuple[str, str]] = (), hybrid_studies: list[Study] | None = None,
                 name: str = "report.md") -> Path:
    """Write ``out_dir/<name>`` (default ``report.md``) from ``store``; figures already drawn into ``out_dir`` are linked.

    studies: the paper's studies (by name: optimal, fig4, fig5, fig7, fig8); sensitivity: the
    variants whose studies were run (None: no sensitivity table); rule_studies: the paper's studies
    optimised under w_i = v_i (a second column of the claims table); hybrid_studies: the refine pass's
    studies (the hybrid column, first in the claims table); sections: further (title,
    markdown) sections, written before the figures; run: the
    :class:`~ernie_rws.studies.execution.runner.RunReport` of the run, if any, for its timing.
    """
    store = store if isinstance(store, ResultStore) else ResultStore(store)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    every = (list(studies) + [s for v in (sensitivity or []) for s in v.studies] + list(rule_studies or [])
             + list(hybrid_studies or []))
    lines = _head(store, out_dir, run) + _claims_sections(store, studies, rule_studies, every, hybrid_studies)
    if sensitivity is not None:
        note = ("Each variant changes one number the paper leaves open (PROBLEM.md); the default row is the paper's "
                "studies above." + (" 'not computed' at d_s/l 1.0: that run recomputed the optimal-gait claim only."
                                    if any(v.long_step is None for v in sensitivity) else ""))
        lines += ["## Sensitivity of the headline claims", "", note, "", sensitivity_table(store, sensitivity, studies), ""]
    for title, body in sections:
        lines += [f"## {title}", "", body, ""]
    lines += _figures_section(out_dir) + _counts_section(store, every)
    lines += ["## Data", ""]
    for s in every:
        rule = _study_tag(s)
        lines += [f"### {s.name}{rule}: {s.title}", "", study_table(store, s), ""]
    path = out_dir / name
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


def _head(store: ResultStore, out_dir: Path, run) -> list[str]:
    intro = ("Energy-optimal gaits of ERNIE with and without a reaction wheel stabilizer (RWS), against the claims of "
             "Section III of the paper. Reductions are 100 (c_baseline - c_RWS) / c_baseline at the same axis value; "
             "an infeasible point (no converged gait) is never counted as a cost.")
    lines = ["# Reproduction report", "", intro, "",
             f"Store: `{os.path.relpath(store.root, out_dir)}` (relative to this report); written {datetime.now(timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}."]
    if run is not None:
        lines += ["", (f"Run: {run.n_points} points, {run.n_done_before} done before, {run.n_solved} solved and "
                       f"{run.n_infeasible} infeasible in this run, {run.elapsed:.0f} s wall time.")]
    return lines


def _study_tag(study: Study) -> str:
    """How a study's points were optimised, for its heading: nothing for the paper's formulation."""
    config = study.cases[0].config
    label = transcription_class(config).rate_label(config)
    if label not in RATE_RULES:  # a transcription without rate rules: its name and grid
        return f" [{label}, N_h = {config.N}]"
    return "" if label == "trapezoid" else f" [optimised under {label}]"


HYBRID_NOTE = ("The hybrid column: each point of the paper's studies re-optimised on the hybrid transcription "
               "(single support collocated by Hermite-Simpson, a rigid impact; no rate rule), refined from the stored "
               "contact-implicit optimum under each rate rule that was run, the cheaper converged result kept, the "
               "orderings physics guarantees checked on the hybrid results (`ernie_rws.studies.refinement`). A point "
               "not refined is counted as not computed, never as a cost.")


def _claims_sections(store: ResultStore, studies: list[Study], rule_studies: list[Study] | None,
                     every: list[Study], hybrid_studies: list[Study] | None = None) -> list[str]:
    """The claims table (the hybrid column first when there is one, then a column per rate rule), the
    orderings and the optimal gaits."""
    other = claims(store, rule_studies) if rule_studies else None
    hybrid = hybrid_claims(store, hybrid_studies) if hybrid_studies else None
    rule_note = ("Eq. (14) takes each motor's rate by the trapezoid rule, w_i = (v_{i-1} + v_i) / 2, while the "
                 "backward-Euler dynamics move the joints at v_i over interval i; the second column repeats every "
                 "study optimised under w_i = v_i (`rate_rule='backward-euler'`). Every gait's energy under both "
                 "rules is in the data tables' studies' gait files and in the optimal-gait table.")
    optimal = {s.name: s for s in studies}.get("optimal")
    return ["", "## Claims", "", claims_table(claims(store, studies), other, hybrid), "",
            *([HYBRID_NOTE, ""] if hybrid is not None else []),
            *([rule_note, ""] if other is not None else []),
            "## Orderings that physics guarantees", "", ordering_table(store, every), "",
            "## Optimal gaits (speed and step length free)", "", optimal_table(store, optimal), ""]

SCIENCE_LINK = ("Parametric sensitivities of c_et (wheel mass, gear ratio, R_a/k_t^2), the relaxations checked to cost "
                "no more, and Fig. 8's trend under the two rate rules explained: [science.md](science.md) "
                "(`python benchmarks/science.py`).")


def _figures_section(out_dir: Path) -> list[str]:
    lines = ["## Figures", ""]
    for name, caption in CAPTIONS.items():
        png, svg = figure_paths(out_dir, name)
        if png.is_file():
            lines += [f"![{caption}]({png.name})", "", f"*{caption}* ([SVG]({svg.name}))", ""]
        else:
            why = "no converged gait at v* = 0.18" if name == "fig6" else "no point of its study in the store"
            lines += [f"*{caption}: not drawn ({why}).*", ""]
    if (out_dir / "stability.md").is_file():
        lines += ["## Stability and robustness (beyond the paper)", "",
                  "The optimal gaits walked in MuJoCo under a feedback controller, their Floquet multipliers and "
                  "robustness margins: [stability.md](stability.md) (`ernie-rws simulate --report DIR`).", ""]
    if (out_dir / "science.md").is_file():
        lines += [SCIENCE_LINK, ""]
    return lines


def _counts_section(store: ResultStore, every: list[Study]) -> list[str]:
    wins = seed_wins(store, every)
    return ["## Counts", "", counts_table(store, every), "", "Seed of the kept result, wheel points:", "",
            markdown_table(["seed", "wheel points"], [[k, n] for k, n in wins.most_common()]) if wins
            else f"*{NOT_COMPUTED}*", ""]


def time_step_section(store: ResultStore, studies: list[Study]) -> str:
    """Markdown: the optima of every study whose time step sits on Table I's bound h_max, by axis value."""
    census = [c for c in time_step_census(store, studies) if c.n_on_bound]
    intro = (f"Optima whose time step h sits on its bound h_max (within a relative {H_MAX_RTOL:g}; Table I's "
             "0.05 s at N = 60, a half step of (N - 1) h_max = 2.95 s): there the optimum holds with that bound "
             "active, and a larger h_max could lower its c_et.")
    if not census:
        return intro + "\n\nNo optimum of the studies sits on h_max."
    rows = [[c.study.name + ("" if c.study.cases[0].config.rate_rule == "trapezoid"
                             else f" [{c.study.cases[0].config.rate_rule}]"),
             f"{c.n_on_bound} of {c.n_solved}",
             "; ".join(f"{AXES[c.study.axis].symbol} {v:g}: {', '.join(cases)}" for v, cases in c.on_bound.items())]
            for c in census]
    return "\n".join([intro, "", markdown_table(["study", "optima on h_max", "where (axis value: cases)"], rows), "",
                      "No other study's optimum sits on h_max."])


def hybrid_seed_table(store: ResultStore, hybrid_studies: list[Study]) -> str:
    """Markdown: what seeded the kept result of the hybrid points (unique configurations), by seed kind and
    rate rule, and how many points were refined from one or from two rate rules' optima."""
    unique = {p.config.key(): p for p in all_points(store, hybrid_studies)}.values()
    kept: dict[str, int] = {}
    sources: dict[int, int] = {}
    for p in unique:
        if p.state == MISSING:
            continue
        if p.solved:
            fields = label_fields(p.seed)
            name = ":".join(fields[:2]) if fields[0] == SeedKind.REFINED.value else fields[0]
            kept[name] = kept.get(name, 0) + 1
        record = store.record(p.config) or {}
        n = len({label_fields(str(a.get("seed", "")))[1] for a in record.get("attempts", [])
                 if label_kind(str(a.get("seed", ""))) == SeedKind.REFINED.value})
        sources[n] = sources.get(n, 0) + 1
    rows = [[f"kept result seeded from {k}", n] for k, n in sorted(kept.items())]
    rows += [["points without a contact-implicit source (solved by the ordering check from their bound's hybrid optimum)"
              if k == 0 else f"points refined from the optima of {k} rate rule{'s' if k != 1 else ''}", n]
             for k, n in sorted(sources.items())]
    return markdown_table(["", "hybrid points"], rows) if rows else f"*{NOT_COMPUTED}*"


def unconverged_table(store: ResultStore, studies: list[Study]) -> str:
    """Markdown: every stored point of ``studies`` that did not converge, with its status and attempts."""
    rows = []
    for s in studies:
        for pts in study_points(store, s).values():
            rows += [[s.name + _study_tag(s), p.case, f"{AXES[s.axis].symbol} {p.value:g}", p.status or "", p.attempts]
                     for p in pts if p.state == INFEASIBLE]
    if not rows:
        return "Every stored hybrid point converged."
    return markdown_table(["study", "case", "point", "status", "attempts"], rows)


def write_hybrid_report(store: ResultStore | str | Path, path: str | Path, studies: list[Study], hybrid_studies: list[Study],
                        rule_studies: list[Study] | None = None, formulation: list[Variant] | None = None,
                        hybrid_variants: list[Variant] | None = None, *, run=None, preface: str = "") -> Path:
    """Write the refine pass's report to ``path``: the claims table led by the hybrid column, the orderings
    on the hybrid results, what seeded them, the formulation variants (a), (b) refined, the points that did
    not converge, the counts and the data of each study on both transcriptions. ``preface``: markdown after
    the introduction (how the store was made)."""
    store = store if isinstance(store, ResultStore) else ResultStore(store)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    variant_studies = [s for v in (hybrid_variants or []) for s in v.studies]
    N_h = hybrid_studies[0].cases[0].config.N if hybrid_studies else None
    lines = ["# The paper's claims on physically consistent gaits (the refine pass)", "",
             "The refine pass of `ernie-rws reproduce` re-optimises every optimum of the paper's studies a reduction is "
             "read from (the optimal gait, Figs. 5, 7 and 8) and of the formulation variants (a) and (b) on the hybrid "
             f"transcription (N_h = {N_h}), warm from the stored contact-implicit optima; a point whose contact-implicit "
             "optimum the store does not hold is not computed (see the counts). Written from the store "
             f"`{os.path.relpath(store.root, path.parent)}` on {datetime.now(timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}."]
    if run is not None:
        lines += ["", (f"This run: {run.n_solved} new points converged and {run.n_infeasible} not, {run.elapsed:.0f} s wall "
                       "time (points stored before are revisited - new sources, cross seeds, orderings - and not counted "
                       "here; every attempt is in the points' records).")]
    if preface:
        lines += ["", preface]
    other = claims(store, rule_studies) if rule_studies else None
    lines += ["", "## Claims", "", claims_table(claims(store, studies), other, hybrid_claims(store, hybrid_studies)), "",
              HYBRID_NOTE, "",
              "## Orderings on the hybrid results", "", ordering_table(store, hybrid_studies + variant_studies), "",
              "## Seeds of the hybrid points", "", hybrid_seed_table(store, hybrid_studies + variant_studies), "",
              "## Hybrid points that did not converge", "", unconverged_table(store, hybrid_studies + variant_studies), ""]
    if hybrid_variants:
        chosen = [v for v in formulation or [] if v.label in {h.label for h in hybrid_variants}]
        lines += ["## Formulation variants (a) and (b) re-optimised", "",
                  "The wheel's reduction (c_et point mass / c_et RWS) at the optimal gait and at d_s/l 1.0 (eta_neg 1); "
                  "the default row is the paper's studies.", "",
                  formulation_table(store, chosen, studies, hybrid=hybrid_variants, hybrid_studies=hybrid_studies), ""]
    lines += ["## Counts", "", counts_table(store, hybrid_studies + variant_studies), "", "## Data", ""]
    by_name = {s.name: s for s in studies}
    for h in hybrid_studies + variant_studies:
        lines += [f"### {h.name}{_study_tag(h)}: {h.title}", "", study_table(store, h), ""]
        if h.name in by_name:
            lines += ["The same study, contact-implicit (the paper's formulation):", "", study_table(store, by_name[h.name]), ""]
    path.write_text("\n".join(lines), encoding="utf-8")
    return path
