"""A study read back from a results store: its points, their reductions, the headline claims' pairs.

A study's points are read from the store (:func:`study_points`): each is *solved* (a converged
gait), *infeasible* (stored with success False: never counted as a cost) or *missing* (not in the
store). A reduction of c_et, :func:`reduction_percent` - the one home of that formula - is computed
only where both sides converged (:func:`study_reductions`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...config import ProblemConfig
from ...result import GaitResult
from ..paper import FIG6_SPEED, LONG_STEP
from ..study import Case, Study
from .store import ResultStore

SOLVED, INFEASIBLE, MISSING = "solved", "infeasible", "missing"


@dataclass(frozen=True)
class Point:
    """One point of a study as the store holds it.

    state: ``"solved"``, ``"infeasible"`` or ``"missing"``; cost, speed, step_length: c_et [-],
    v* [-] and d_s / l [-] of a solved point (None otherwise); status: the solver's status;
    seed: the label of the attempt whose result was kept; attempts: the number of tries;
    h: the time step of a solved point [s].
    """

    case: str
    value: float
    config: ProblemConfig
    state: str
    cost: float | None = None
    speed: float | None = None
    step_length: float | None = None
    status: str | None = None
    seed: str | None = None
    attempts: int = 0
    h: float | None = None

    @property
    def solved(self) -> bool:
        return self.state == SOLVED


def kept_seed(record: dict) -> str | None:
    """The seed label of the attempt whose result a solved record keeps (its cost matches best)."""
    cost = record.get("figures", {}).get("cost_of_transport")
    tries = [a for a in record.get("attempts", []) if a.get("success") and a.get("cost_of_transport") is not None]
    if not record.get("success") or not tries:
        return record.get("figures", {}).get("seed") if record.get("success") else None
    if cost is None or not math.isfinite(cost):
        return tries[-1].get("seed")
    return min(tries, key=lambda a: abs(a["cost_of_transport"] - cost)).get("seed")


def read_point(store: ResultStore, case: Case, value: float, config: ProblemConfig) -> Point:
    """The stored state of one configuration (a record, or a gait file whose record is not written)."""
    record = store.record(config)
    if record is None:
        if not store.has(config):
            return Point(case.label, value, config, MISSING)
        result = store.get(config, infeasible=True)  # gait written, record not yet
        if result is None or not result.success:
            return Point(case.label, value, config, INFEASIBLE, status=None if result is None else result.status, attempts=1)
        return Point(case.label, value, config, SOLVED, float(result.cost_of_transport), float(result.speed),
                     float(result.step_length_normalized), result.status, result.seed, 1, float(result.h))
    attempts = len(record.get("attempts", []))
    if not record["success"]:
        return Point(case.label, value, config, INFEASIBLE, status=record["status"], attempts=attempts)
    fig = record["figures"]
    return Point(case.label, value, config, SOLVED, float(fig["cost_of_transport"]), float(fig["speed"]),
                 float(fig["step_length"]), record["status"], kept_seed(record), attempts,
                 None if fig.get("h") is None else float(fig["h"]))


def study_points(store: ResultStore, study: Study) -> dict[str, list[Point]]:
    """Every point of ``study``, by case label, in the order of the axis values."""
    return {case.label: [read_point(store, case, v, study.config(case, v)) for v in study.values] for case in study.cases}


def reduction_percent(cost: float, baseline: float) -> float:
    """c_et reduction of ``cost`` relative to ``baseline`` [%]: 100 (c_baseline - c) / c_baseline."""
    return 100.0 * (baseline - cost) / baseline


@dataclass(frozen=True)
class Reduction:
    """The c_et reduction of a case against its baseline at one axis value.

    state: ``"solved"`` (both converged: ``percent`` holds the reduction), ``"infeasible"``
    (either side stored as infeasible) or ``"missing"`` (either side not in the store).
    """

    case: str
    value: float
    state: str
    percent: float | None
    point: Point
    baseline: Point


def pair_reduction(point: Point, baseline: Point) -> Reduction:
    """The reduction of ``point`` against ``baseline`` (solved only when both are)."""
    if point.solved and baseline.solved:
        return Reduction(point.case, point.value, SOLVED, reduction_percent(point.cost, baseline.cost), point, baseline)
    state = INFEASIBLE if INFEASIBLE in (point.state, baseline.state) else MISSING
    return Reduction(point.case, point.value, state, None, point, baseline)


def study_reductions(store: ResultStore, study: Study, points: dict[str, list[Point]] | None = None
                     ) -> dict[str, list[Reduction]]:
    """The reduction of every case that names a ``baseline``, by case label, along the axis."""
    points = study_points(store, study) if points is None else points
    out = {}
    for case in study.cases:
        if case.baseline is None:
            continue
        out[case.label] = [pair_reduction(p, b) for p, b in zip(points[case.label], points[case.baseline])]
    return out


def wheel_case(study: Study, regen: float = 1.0, mass: float = 10.0) -> Case | None:
    """The case of a study whose robot is a wheel of ``mass`` [kg] with eta_neg ``regen``, if any."""
    for case in study.cases:
        cfg = case.config
        if cfg.has_wheel and math.isclose(cfg.eta_neg_wheel, regen) and math.isclose(cfg.added_mass, mass):
            return case
    return None


def fig6_result(store: ResultStore, study: Study, speed: float = FIG6_SPEED) -> GaitResult | None:
    """The Fig. 6 gait: the fig5 study's 10 kg, 100 % regenerative wheel at v* = ``speed``, if solved."""
    case = wheel_case(study, 1.0, 10.0)
    if case is None:
        return None
    value = min(study.values, key=lambda v: abs(v - speed))
    if not math.isclose(value, speed, abs_tol=1e-9):
        return None
    return store.get(study.config(case, value))


def optimal_reduction(store: ResultStore, study: Study | None) -> Reduction | None:
    """Claim (a): the wheel's reduction at the optimal gait; None if the study has no such case."""
    if study is None or wheel_case(study) is None:
        return None
    case = wheel_case(study)
    base = study.case(case.baseline)
    value = study.values[0]
    return pair_reduction(read_point(store, case, value, study.config(case, value)),
                          read_point(store, base, value, study.config(base, value)))


def step_reduction(store: ResultStore, study: Study | None, step: float = LONG_STEP) -> Reduction | None:
    """Claim (b): the wheel's reduction at normalized step ``step``; None if the study does not
    hold that step (or that wheel)."""
    if study is None or wheel_case(study) is None or study.axis != "step-length":
        return None
    value = next((v for v in study.values if math.isclose(v, step, abs_tol=1e-9)), None)
    if value is None:
        return None
    case = wheel_case(study)
    base = study.case(case.baseline)
    return pair_reduction(read_point(store, case, value, study.config(case, value)),
                          read_point(store, base, value, study.config(base, value)))
