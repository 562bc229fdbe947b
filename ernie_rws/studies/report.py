"""The reproduction report: the paper's quantitative claims beside what this toolkit measured.

:func:`write_report` writes ``report.md``: the figures, one claims table (claim | paper | this
toolkit; every measured cell holds a number, or says "infeasible" or "not computed"), the optimal
gaits, the sensitivity table, the counts of the run and a data table per study. Everything is read
from a results store, so a report can be written from any store, complete or not.
"""

from __future__ import annotations

import math
import os
from collections import Counter
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from .figures import INFEASIBLE, MISSING, SOLVED, Point, Reduction, figure_paths, study_points, study_reductions, wheel_case
from .sensitivity import LONG_STEP, NAMES, Variant, optimal_reduction, sensitivity_rows, step_reduction
from .store import ResultStore
from .sweep import ORDERING_RTOL, Study, ordering_violations

NOT_COMPUTED = "not computed"
SATURATION = 0.999  # |wheel rate| / wheel_rate_max at or above which the wheel is saturated
AXIS_SYMBOLS = {"speed": "v*", "step-length": "d_s/l", "mass-ratio": "body/leg", "wheel-mass": "mass"}
CAPTIONS = {
    "fig4": "Fig. 4: minimum c_et of the base biped (point mass at the hip) over the body-to-leg mass ratio, "
            "four constraint sets",
    "fig5": "Fig. 5: % reduction of c_et by a 10 kg RWS (eta_neg 0, 0.5, 1) against a 10 kg point mass, over speed",
    "fig6": "Fig. 6: positions, velocities and torques of the 10 kg, 100 % regenerative RWS gait at v* = 0.18",
    "fig7": "Fig. 7: c_et over normalized step length (top) and the wheels' % reduction (bottom)",
    "fig8": "Fig. 8: % reduction of c_et by wheels of several masses (eta_neg 1) against equal point masses",
}
STUDY_OF_FIGURE = {"fig4": "fig4", "fig5": "fig5", "fig6": "fig5", "fig7": "fig7", "fig8": "fig8"}


@dataclass(frozen=True)
class Claim:
    """One row of the claims table. ``measured`` is the cell's text (a number with its context,
    "infeasible ..." or "not computed"); ``value`` the number itself when there is one."""

    claim: str
    paper: str
    measured: str
    value: float | None = None


def _pct(x: float) -> str:
    return f"{x:.1f} %"


def _unsolved(states: list[str]) -> str:
    return "infeasible" if INFEASIBLE in states else NOT_COMPUTED


def _reduction_text(red: Reduction | None, detail: bool = True) -> tuple[str, float | None]:
    if red is None:
        return NOT_COMPUTED, None
    if red.state == SOLVED:
        text = _pct(red.percent)
        if detail:
            text += (f" (RWS v* {red.point.speed:.3f}, d_s/l {red.point.step_length:.3f}; "
                     f"point mass v* {red.baseline.speed:.3f}, d_s/l {red.baseline.step_length:.3f})")
        return text, red.percent
    if red.state == INFEASIBLE:
        sides = [name for name, p in (("RWS", red.point), ("point mass", red.baseline)) if p.state == INFEASIBLE]
        return f"infeasible ({' and '.join(sides)}: no converged gait)", None
    return NOT_COMPUTED, None


def _values(xs: list[float]) -> str:
    return ", ".join(f"{x:g}" for x in xs)


def _range_claim(claim: str, paper: str, reds: list[Reduction] | None, symbol: str) -> Claim:
    if reds is None:
        return Claim(claim, paper, NOT_COMPUTED)
    ok = [r for r in reds if r.state == SOLVED]
    bad = [r.value for r in reds if r.state == INFEASIBLE]
    if not ok:
        return Claim(claim, paper, _unsolved([r.state for r in reds]) + (f" (at {symbol} {_values(bad)})" if bad else ""))
    lo, hi = min(r.percent for r in ok), max(r.percent for r in ok)
    text = f"{lo:.1f} to {hi:.1f} % over {symbol} {min(r.value for r in ok):g}-{max(r.value for r in ok):g} " \
           f"({len(ok)} of {len(reds)} points)"
    if bad:
        text += f"; infeasible at {symbol} {_values(bad)}"
    return Claim(claim, paper, text, hi)


def longest_feasible(points: list[Point]) -> tuple[float | None, float | None]:
    """(largest axis value solved before the first infeasible one, that first infeasible value);
    points missing from the store are passed over."""
    best, first_fail = None, None
    for p in sorted(points, key=lambda p: p.value):
        if p.state == INFEASIBLE:
            first_fail = p.value
            break
        if p.solved:
            best = p.value
    return best, first_fail


def _longest_claim(label: str, paper: str, points: list[Point]) -> Claim:
    claim = f"longest feasible normalized step, {label} (Fig. 7)"
    best, fail = longest_feasible(points)
    if best is None:
        return Claim(claim, paper, f"infeasible (from d_s/l {fail:.2f})" if fail is not None else NOT_COMPUTED)
    text = f"{best:.2f}" + (f" (infeasible at {fail:g})" if fail is not None
                            else f" (every computed step up to {max(p.value for p in points if p.solved):g} converged)")
    return Claim(claim, paper, text, best)


def wheel_rate_ratio(store: ResultStore, points: list[Point]) -> list[tuple[float, float]]:
    """(axis value, max |wheel rate| / wheel_rate_max) of each solved wheel gait among ``points``."""
    out = []
    for p in points:
        if not p.solved:
            continue
        result = store.get(p.config)
        if result is None or "wheel" not in result.coordinate_names:
            continue
        rate = abs(result.v[:, result.coordinate_names.index("wheel")]).max()
        out.append((p.value, float(rate / result.config.wheel_rate_max)))
    return out


def claims(store: ResultStore, studies: list[Study]) -> list[Claim]:
    """The claims table: the paper's quantitative claims (Section III) and the measured values."""
    by_name = {s.name: s for s in studies}
    rows: list[Claim] = []

    text, value = _reduction_text(optimal_reduction(store, by_name.get("optimal")))
    rows.append(Claim("c_et reduction by a 10 kg RWS at the optimal gait, eta_neg 1 (speed and step free)",
                      "about 8 % (up to 8 %)", text, value))

    fig5 = by_name.get("fig5")
    reds5 = study_reductions(store, fig5) if fig5 is not None else {}
    for regen, paper in ((1.0, "4 to 12 %"), (0.5, "about 2 %"), (0.0, "about 2 %")):
        case = wheel_case(fig5, regen) if fig5 is not None else None
        rows.append(_range_claim(f"range of the c_et reduction over speed, 10 kg RWS, eta_neg {regen:g} (Fig. 5)", paper,
                                 reds5.get(case.label) if case is not None else None, "v*"))

    fig7 = by_name.get("fig7")
    case7 = wheel_case(fig7) if fig7 is not None else None
    reds7 = study_reductions(store, fig7)[case7.label] if case7 is not None else None
    claim = "c_et reduction at the longest step where point mass and RWS (eta_neg 1) both converge (Fig. 7)"
    if reds7 is None:
        rows.append(Claim(claim, "more than 20 % at long steps", NOT_COMPUTED))
    else:
        ok = [r for r in reds7 if r.state == SOLVED]
        if ok:
            r = max(ok, key=lambda r: r.value)
            rows.append(Claim(claim, "more than 20 % at long steps", f"{_pct(r.percent)} at d_s/l {r.value:.2f}", r.percent))
        else:
            rows.append(Claim(claim, "more than 20 % at long steps", _unsolved([r.state for r in reds7])))
    text, value = _reduction_text(step_reduction(store, fig7, LONG_STEP), detail=False)
    if fig7 is not None and value is None and text == NOT_COMPUTED and not any(math.isclose(v, LONG_STEP) for v in fig7.values):
        text = f"{NOT_COMPUTED} (d_s/l {LONG_STEP:.1f} is not on the grid)"
    rows.append(Claim(f"c_et reduction at d_s/l {LONG_STEP:.1f}, RWS eta_neg 1 (Fig. 7)", "more than 20 % at long steps",
                      text, value))

    if fig7 is not None:
        points7 = study_points(store, fig7)
        for case in fig7.cases:
            paper = "below 1.25 (infeasible at 1.25)" if not case.config.has_wheel else "beyond the point mass's"
            rows.append(_longest_claim(case.label, paper, points7[case.label]))
    else:
        rows.append(Claim("longest feasible normalized step (Fig. 7)", "point mass: infeasible at 1.25", NOT_COMPUTED))

    fig8 = by_name.get("fig8")
    if fig8 is None:
        rows.append(Claim("mean c_et reduction over speed by wheel mass (Fig. 8)", "no gain above 2.5 kg", NOT_COMPUTED))
        rows.append(Claim("1 kg RWS: peak |wheel rate| / its limit (Fig. 8)", "saturates", NOT_COMPUTED))
        return rows
    reds8 = study_reductions(store, fig8)
    for case in fig8.cases:
        if case.baseline is None:
            continue
        mass = case.config.added_mass
        paper = "smaller: the wheel saturates" if mass < 2.5 else "no gain above 2.5 kg (about equal)"
        reds = reds8[case.label]
        ok = [r.percent for r in reds if r.state == SOLVED]
        claim = f"mean c_et reduction over speed, {mass:g} kg RWS vs {mass:g} kg point mass, eta_neg 1 (Fig. 8)"
        if ok:
            rows.append(Claim(claim, paper, f"{_pct(sum(ok) / len(ok))} (mean over {len(ok)} of {len(reds)} speeds)",
                              sum(ok) / len(ok)))
        else:
            rows.append(Claim(claim, paper, _unsolved([r.state for r in reds])))
    small = wheel_case(fig8, 1.0, 1.0)
    claim = "1 kg RWS: peak |wheel rate| / wheel_rate_max over its gaits (Fig. 8)"
    paper = "saturates (reaches the 240 rpm limit)"
    if small is None:
        rows.append(Claim(claim, paper, NOT_COMPUTED))
    else:
        pts = study_points(store, fig8)[small.label]
        ratios = wheel_rate_ratio(store, pts)
        if ratios:
            top = max(r for _, r in ratios)
            n_sat = sum(r >= SATURATION for _, r in ratios)
            verdict = "saturated" if top >= SATURATION else "below the limit"
            rows.append(Claim(claim, paper, f"{top:.3f}: {verdict} (saturated at {n_sat} of {len(ratios)} converged speeds)",
                              top))
        else:
            rows.append(Claim(claim, paper, _unsolved([p.state for p in pts])))
    return rows


# ----------------------------------------------------------------------------- tables


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    def cell(x) -> str:
        return str(x).replace("|", "\\|").replace("\n", " ")

    lines = ["| " + " | ".join(map(cell, header)) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(map(cell, row)) + " |" for row in rows]
    return "\n".join(lines)


RULE_COLUMNS = {"trapezoid": "this toolkit (optimised under eq. 14's trapezoid rates, as the paper)",
                "backward-euler": "this toolkit (optimised under w_i = v_i)"}


def claims_table(rows: list[Claim], other: list[Claim] | None = None) -> str:
    """The claims table; with ``other`` (the same claims from the studies optimised under w_i = v_i)
    a column for each rate rule."""
    if other is None:
        return markdown_table(["claim", "paper", "this toolkit"], [[c.claim, c.paper, c.measured] for c in rows])
    by_claim = {c.claim: c.measured for c in other}  # a study not run under the other rule: "not computed"
    return markdown_table(["claim", "paper", RULE_COLUMNS["trapezoid"], RULE_COLUMNS["backward-euler"]],
                          [[c.claim, c.paper, c.measured, by_claim.get(c.claim, NOT_COMPUTED)] for c in rows])


def ordering_table(store: ResultStore, studies: list[Study]) -> str:
    """The points where an ordering physics guarantees fails (wheel above its point mass, or above the
    same wheel with less regeneration), or a sentence saying there is none."""
    found = ordering_violations(store, studies)
    if not found:
        return (f"Every wheel point costs no more than its point mass and no more than the same wheel with less "
                f"regeneration (to a relative {ORDERING_RTOL:g}), at every axis value of every study.")
    rows = [[v.study, f"{AXIS_SYMBOLS.get(next((s.axis for s in studies if s.name == v.study), ''), '')} {v.value:g}",
             v.rule, f"{v.cost:.5f}", f"{v.bound_cost:.5f}", f"{100 * (v.cost / v.bound_cost - 1):.2f} %",
             v.point.rate_rule] for v in found]
    return markdown_table(["study", "point", "ordering", "c_et", "bound's c_et", "excess", "rate rule"], rows)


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
        red_text = "baseline" if red is None else (_pct(red.percent) if red.state == SOLVED else red.state.replace(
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


@dataclass(frozen=True)
class Counts:
    """Points of a set of studies (unique configurations) and the work spent on them."""

    points: int
    solved: int
    infeasible: int
    missing: int
    attempts: int
    retries: int  # attempts beyond the first per stored point


def count_points(points: list[Point]) -> Counts:
    unique = {p.config.key(): p for p in points}.values()
    stored = [p for p in unique if p.state != MISSING]
    return Counts(len(unique), sum(p.solved for p in unique), sum(p.state == INFEASIBLE for p in unique),
                  sum(p.state == MISSING for p in unique), sum(p.attempts for p in stored),
                  sum(max(p.attempts - 1, 0) for p in stored))


def all_points(store: ResultStore, studies: list[Study]) -> list[Point]:
    return [p for s in studies for pts in study_points(store, s).values() for p in pts]


def counts_table(store: ResultStore, studies: list[Study]) -> str:
    rows = []
    for s in studies:
        c = count_points(all_points(store, [s]))
        rows.append([s.name, c.points, c.solved, c.infeasible, c.missing, c.attempts, c.retries])
    c = count_points(all_points(store, studies))
    rows.append(["**all (unique configurations)**", c.points, c.solved, c.infeasible, c.missing, c.attempts, c.retries])
    return markdown_table(["study", "points", "solved", "infeasible", NOT_COMPUTED, "attempts", "retries"], rows)


def seed_wins(store: ResultStore, studies: list[Study]) -> Counter:
    """How often each seed label produced the kept result of a wheel point (unique configurations)."""
    unique = {p.config.key(): p for p in all_points(store, studies) if p.config.has_wheel and p.solved}
    return Counter((p.seed or "unknown").split(":")[0] for p in unique.values())  # the kind, not the source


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
                text += f" ({_pct(red.percent)})"
            row.append(text)
        rows.append(row)
    return markdown_table([AXIS_SYMBOLS[study.axis]] + [c.label for c in study.cases], rows)


def sensitivity_table(store: ResultStore, variants: list[Variant], studies: list[Study]) -> str:
    rows = sensitivity_rows(store, variants, studies)
    table = []
    for r in rows:
        opt, _ = _reduction_text(r.optimal, detail=False)
        step, _ = _reduction_text(r.long_step, detail=False)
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


# ----------------------------------------------------------------------------- the report


def write_report(store: ResultStore | str | Path, out_dir: str | Path, studies: list[Study],
                 sensitivity: list[Variant] | None = None, *, run=None, rule_studies: list[Study] | None = None,
                 sections: list[tuple[str, str]] = ()) -> Path:
    """Write ``out_dir/report.md`` from ``store``; figures already drawn into ``out_dir`` are linked.

    studies: the paper's studies (by name: optimal, fig4, fig5, fig7, fig8); sensitivity: the
    variants whose studies were run (None: no sensitivity table); rule_studies: the paper's studies
    optimised under w_i = v_i (a second column of the claims table); sections: further (title,
    markdown) sections, written before the figures; run: the
    :class:`~ernie_rws.studies.execution.RunReport` of the run, if any, for its timing.
    """
    store = store if isinstance(store, ResultStore) else ResultStore(store)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    by_name = {s.name: s for s in studies}
    every = list(studies) + [s for v in (sensitivity or []) for s in v.studies] + list(rule_studies or [])
    intro = ("Energy-optimal gaits of ERNIE with and without a reaction wheel stabilizer (RWS), against the claims of "
             "Section III of the paper. Reductions are 100 (c_baseline - c_RWS) / c_baseline at the same axis value; "
             "an infeasible point (no converged gait) is never counted as a cost.")
    lines = ["# Reproduction report", "", intro, "",
             f"Store: `{os.path.relpath(store.root, out_dir)}` (relative to this report); written {datetime.now(timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}."]
    if run is not None:
        lines += ["", (f"Run: {run.n_points} points, {run.n_done_before} done before, {run.n_solved} solved and "
                       f"{run.n_infeasible} infeasible in this run, {run.elapsed:.0f} s wall time.")]
    other = claims(store, rule_studies) if rule_studies else None
    rule_note = ("Eq. (14) takes each motor's rate by the trapezoid rule, w_i = (v_{i-1} + v_i) / 2, while the "
                 "backward-Euler dynamics move the joints at v_i over interval i; the second column repeats every "
                 "study optimised under w_i = v_i (`rate_rule='backward-euler'`). Every gait's energy under both "
                 "rules is in the data tables' studies' gait files and in the optimal-gait table.")
    lines += ["", "## Claims", "", claims_table(claims(store, studies), other), "",
              *([rule_note, ""] if other is not None else []),
              "## Orderings that physics guarantees", "", ordering_table(store, every), "",
              "## Optimal gaits (speed and step length free)", "", optimal_table(store, by_name.get("optimal")), ""]
    if sensitivity is not None:
        note = ("Each variant changes one number the paper leaves open (PROBLEM.md); the default row is the paper's "
                "studies above. 'not computed' at d_s/l 1.0: that run recomputed the optimal-gait claim only.")
        lines += ["## Sensitivity of the headline claims", "", note, "", sensitivity_table(store, sensitivity, studies), ""]
    for title, body in sections:
        lines += [f"## {title}", "", body, ""]
    lines += ["## Figures", ""]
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
    lines += ["## Counts", "", counts_table(store, every), ""]
    wins = seed_wins(store, every)
    lines += ["Seed of the kept result, wheel points:", "",
              markdown_table(["seed", "wheel points"], [[k, n] for k, n in wins.most_common()]) if wins
              else f"*{NOT_COMPUTED}*", ""]
    lines += ["## Data", ""]
    for s in every:
        rule = "" if s.cases[0].config.rate_rule == "trapezoid" else f" [optimised under {s.cases[0].config.rate_rule}]"
        lines += [f"### {s.name}{rule}: {s.title}", "", study_table(store, s), ""]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path
