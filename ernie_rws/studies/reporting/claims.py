"""The paper's quantitative claims (Section III) beside what a store holds, and the counts of a run, as data.

Each :class:`Claim` holds the measured cell's text (a number with its context, "infeasible ..." or
"not computed") and the number itself; :mod:`~ernie_rws.studies.reporting.report` lays them out as tables.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

from ...robot import WHEEL
from ..paper import LONG_STEP
from ..seed_labels import label_kind
from ..storage.readback import (
    INFEASIBLE,
    MISSING,
    SOLVED,
    Point,
    Reduction,
    optimal_reduction,
    step_reduction,
    study_points,
    study_reductions,
    wheel_case,
)
from ..storage.store import ResultStore
from ..study import Study

NOT_COMPUTED = "not computed"
H_MAX_RTOL = 1e-6  # [-] an optimum's time step this close to h_max sits on the bound
SATURATION = 0.999  # |wheel rate| / wheel_rate_max at or above which the wheel is saturated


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


def reduction_text(red: Reduction | None, detail: bool = True) -> tuple[str, float | None]:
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
    missing = [r.value for r in reds if r.state == MISSING]
    if missing:
        text += f"; {NOT_COMPUTED} at {symbol} {_values(missing)}"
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
        if result is None or WHEEL not in result.coordinate_names:
            continue
        rate = abs(result.v[:, result.coordinate_names.index(WHEEL)]).max()
        out.append((p.value, float(rate / result.config.wheel_rate_max)))
    return out


def claims(store: ResultStore, studies: list[Study]) -> list[Claim]:
    """The claims table: the paper's quantitative claims (Section III) and the measured values."""
    by_name = {s.name: s for s in studies}
    text, value = reduction_text(optimal_reduction(store, by_name.get("optimal")))
    rows = [Claim("c_et reduction by a 10 kg RWS at the optimal gait, eta_neg 1 (speed and step free)",
                  "about 8 % (up to 8 %)", text, value)]
    rows += _fig5_claims(store, by_name.get("fig5"))
    rows += _fig7_claims(store, by_name.get("fig7"))
    return rows + _fig8_claims(store, by_name.get("fig8"))


def _fig5_claims(store: ResultStore, fig5: Study | None) -> list[Claim]:
    reds5 = study_reductions(store, fig5) if fig5 is not None else {}
    rows = []
    for regen, paper in ((1.0, "4 to 12 %"), (0.5, "about 2 %"), (0.0, "about 2 %")):
        case = wheel_case(fig5, regen) if fig5 is not None else None
        rows.append(_range_claim(f"range of the c_et reduction over speed, 10 kg RWS, eta_neg {regen:g} (Fig. 5)", paper,
                                 reds5.get(case.label) if case is not None else None, "v*"))
    return rows


def _fig7_claims(store: ResultStore, fig7: Study | None) -> list[Claim]:
    case7 = wheel_case(fig7) if fig7 is not None else None
    reds7 = study_reductions(store, fig7)[case7.label] if case7 is not None else None
    claim, paper = "c_et reduction at the longest step where point mass and RWS (eta_neg 1) both converge (Fig. 7)", \
        "more than 20 % at long steps"
    ok = [r for r in reds7 if r.state == SOLVED] if reds7 is not None else []
    if reds7 is None:
        rows = [Claim(claim, paper, NOT_COMPUTED)]
    elif ok:
        r = max(ok, key=lambda r: r.value)
        rows = [Claim(claim, paper, f"{_pct(r.percent)} at d_s/l {r.value:.2f}", r.percent)]
    else:
        rows = [Claim(claim, paper, _unsolved([r.state for r in reds7]))]
    text, value = reduction_text(step_reduction(store, fig7, LONG_STEP), detail=False)
    if fig7 is not None and value is None and text == NOT_COMPUTED and not any(math.isclose(v, LONG_STEP) for v in fig7.values):
        text = f"{NOT_COMPUTED} (d_s/l {LONG_STEP:.1f} is not on the grid)"
    rows.append(Claim(f"c_et reduction at d_s/l {LONG_STEP:.1f}, RWS eta_neg 1 (Fig. 7)", paper, text, value))
    if fig7 is None:
        return rows + [Claim("longest feasible normalized step (Fig. 7)", "point mass: infeasible at 1.25", NOT_COMPUTED)]
    points7 = study_points(store, fig7)
    for case in fig7.cases:
        paper = "below 1.25 (infeasible at 1.25)" if not case.config.has_wheel else "beyond the point mass's"
        rows.append(_longest_claim(case.label, paper, points7[case.label]))
    return rows


def _fig8_claims(store: ResultStore, fig8: Study | None) -> list[Claim]:
    if fig8 is None:
        return [Claim("mean c_et reduction over speed by wheel mass (Fig. 8)", "no gain above 2.5 kg", NOT_COMPUTED),
                Claim("1 kg RWS: peak |wheel rate| / its limit (Fig. 8)", "saturates", NOT_COMPUTED)]
    reds8 = study_reductions(store, fig8)
    rows = []
    for case in fig8.cases:
        if case.baseline is None:
            continue
        mass = case.config.added_mass
        paper = "smaller: the wheel saturates" if mass < 2.5 else "no gain above 2.5 kg (about equal)"
        reds = reds8[case.label]
        ok = [r.percent for r in reds if r.state == SOLVED]
        claim = f"mean c_et reduction over speed, {mass:g} kg RWS vs {mass:g} kg point mass, eta_neg 1 (Fig. 8)"
        missing = [r.value for r in reds if r.state == MISSING]
        if ok:
            rows.append(Claim(claim, paper, f"{_pct(sum(ok) / len(ok))} (mean over {len(ok)} of {len(reds)} speeds)"
                              + (f"; {NOT_COMPUTED} at v* {_values(missing)}" if missing else ""), sum(ok) / len(ok)))
        else:
            rows.append(Claim(claim, paper, _unsolved([r.state for r in reds])))
    return rows + [_saturation_claim(store, fig8)]


def _saturation_claim(store: ResultStore, fig8: Study) -> Claim:
    small = wheel_case(fig8, 1.0, 1.0)
    claim = "1 kg RWS: peak |wheel rate| / wheel_rate_max over its gaits (Fig. 8)"
    paper = "saturates (reaches the 240 rpm limit)"
    if small is None:
        return Claim(claim, paper, NOT_COMPUTED)
    pts = study_points(store, fig8)[small.label]
    ratios = wheel_rate_ratio(store, pts)
    if not ratios:
        return Claim(claim, paper, _unsolved([p.state for p in pts]))
    top = max(r for _, r in ratios)
    n_sat = sum(r >= SATURATION for _, r in ratios)
    verdict = "saturated" if top >= SATURATION else "below the limit"
    return Claim(claim, paper, f"{top:.3f}: {verdict} (saturated at {n_sat} of {len(ratios)} converged speeds)", top)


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
    """The counts of ``points`` (each configuration once)."""
    unique = {p.config.key(): p for p in points}.values()
    stored = [p for p in unique if p.state != MISSING]
    return Counts(len(unique), sum(p.solved for p in unique), sum(p.state == INFEASIBLE for p in unique),
                  sum(p.state == MISSING for p in unique), sum(p.attempts for p in stored),
                  sum(max(p.attempts - 1, 0) for p in stored))


def all_points(store: ResultStore, studies: list[Study]) -> list[Point]:
    """Every point of every study (a configuration in two studies twice)."""
    return [p for s in studies for pts in study_points(store, s).values() for p in pts]


def seed_wins(store: ResultStore, studies: list[Study]) -> Counter:
    """How often each seed label produced the kept result of a wheel point (unique configurations)."""
    unique = {p.config.key(): p for p in all_points(store, studies) if p.config.has_wheel and p.solved}
    return Counter(label_kind(p.seed) for p in unique.values())  # the kind, not the source


def h_on_bound(h: float, h_max: float, rtol: float = H_MAX_RTOL) -> bool:
    """Whether a time step ``h`` sits on its bound ``h_max`` (within the relative ``rtol``)."""
    return h >= h_max * (1 - rtol)


def on_time_step_bound(point: Point, rtol: float = H_MAX_RTOL) -> bool:
    """Whether a solved point's time step sits on its configuration's h_max (Table I's bound on h)."""
    return point.solved and point.h is not None and h_on_bound(point.h, point.config.h_max, rtol)


@dataclass(frozen=True)
class BoundCensus:
    """The solved points of one study and, by axis value, those on h_max: ``{value: [case labels]}``."""

    study: Study
    n_solved: int
    on_bound: dict[float, list[str]]

    @property
    def n_on_bound(self) -> int:
        return sum(len(cases) for cases in self.on_bound.values())


def time_step_census(store: ResultStore, studies: list[Study]) -> list[BoundCensus]:
    """Per study, which optima sit on the time-step bound h_max (their c_et holds with that bound active)."""
    out = []
    for study in studies:
        points = [p for pts in study_points(store, study).values() for p in pts]
        on = {}
        for p in sorted((p for p in points if on_time_step_bound(p)), key=lambda p: p.value):
            on.setdefault(p.value, []).append(p.case)
        out.append(BoundCensus(study, sum(p.solved for p in points), on))
    return out
