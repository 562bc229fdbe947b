"""The points each row of the claims table is read from (:func:`~ernie_rws.studies.reporting.claims.claims`),
by the row's claim text, so that every cell can be graded (:mod:`~ernie_rws.studies.reporting.grades`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ...config import ProblemConfig
from ..paper import LONG_STEP
from ..storage.readback import study_points, wheel_case
from ..study import Case, Study
from .grades import Pair

LIMIT = "not graded: a feasibility limit read off the step grid (the dataset holds no bisection)"
FROM_GAITS = "not graded: read from gait files, and the dataset lacks some or all of them"


@dataclass
class ClaimPoints:
    """The pairs a claim is read from, the ordering bounds of its wheels, or why it is not graded."""

    pairs: list[Pair] = field(default_factory=list)
    lower: dict[str, list[ProblemConfig]] = field(default_factory=dict)
    ungraded: str | None = None


def _pairs(study: Study, case: Case, values) -> ClaimPoints:
    base = study.case(case.baseline)
    out = ClaimPoints()
    for v in values:
        wheel = study.config(case, v)
        out.pairs.append(Pair(study.config(base, v), wheel))
        out.lower[wheel.key()] = [study.config(c, v) for c in study.wheels_against(case.baseline)
                                  if c.config.eta_neg_wheel < case.config.eta_neg_wheel]
    return out


def claim_points(store, studies: list[Study]) -> dict[str, ClaimPoints]:
    """Claim text -> its points, for the rows :func:`claims` builds from ``studies`` (the same texts)."""
    by_name = {s.name: s for s in studies}
    out: dict[str, ClaimPoints] = {}
    optimal = by_name.get("optimal")
    if optimal is not None and wheel_case(optimal) is not None:
        out["c_et reduction by a 10 kg RWS at the optimal gait, eta_neg 1 (speed and step free)"] = _pairs(
            optimal, wheel_case(optimal), optimal.values[:1])
    fig5 = by_name.get("fig5")
    for regen in (1.0, 0.5, 0.0):
        case = wheel_case(fig5, regen) if fig5 is not None else None
        if case is not None:
            out[f"range of the c_et reduction over speed, 10 kg RWS, eta_neg {regen:g} (Fig. 5)"] = _pairs(
                fig5, case, fig5.values)
    out.update(_fig7_points(store, by_name.get("fig7")))
    fig8 = by_name.get("fig8")
    for case in fig8.cases if fig8 is not None else ():
        if case.baseline is not None:
            mass = case.config.added_mass
            out[f"mean c_et reduction over speed, {mass:g} kg RWS vs {mass:g} kg point mass, eta_neg 1 (Fig. 8)"] = \
                _pairs(fig8, case, fig8.values)
    out["1 kg RWS: peak |wheel rate| / wheel_rate_max over its gaits (Fig. 8)"] = _gait_points(store, fig8)
    return out


def _gait_points(store, fig8: Study | None) -> ClaimPoints:
    """The 1 kg wheel's points, graded as points when the dataset holds the gait of every converged one."""
    small = wheel_case(fig8, 1.0, 1.0) if fig8 is not None else None
    if small is None:
        return ClaimPoints()
    points = study_points(store, fig8)[small.label]
    if any(p.solved and store.get(p.config) is None for p in points):
        return ClaimPoints(ungraded=FROM_GAITS)
    return ClaimPoints([Pair(p.config) for p in points])


def _fig7_points(store, fig7: Study | None) -> dict[str, ClaimPoints]:
    case = wheel_case(fig7) if fig7 is not None else None
    if case is None:
        return {}
    points = study_points(store, fig7)
    both = [v for v, p, b in zip(fig7.values, points[case.label], points[case.baseline]) if p.solved and b.solved]
    out = {"c_et reduction at the longest step where point mass and RWS (eta_neg 1) both converge (Fig. 7)":
           _pairs(fig7, case, [max(both)] if both else [])}
    at = [v for v in fig7.values if math.isclose(v, LONG_STEP, abs_tol=1e-9)]
    out[f"c_et reduction at d_s/l {LONG_STEP:.1f}, RWS eta_neg 1 (Fig. 7)"] = _pairs(fig7, case, at)
    for c in fig7.cases:
        out[f"longest feasible normalized step, {c.label} (Fig. 7)"] = ClaimPoints(ungraded=LIMIT)
    return out
