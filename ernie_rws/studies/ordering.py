"""The ordering pass: make the orderings physics guarantees hold between the cases of one axis value.

- A wheel point costs no more than its point mass: the point-mass gait with the wheel idling is a
  feasible wheel gait of exactly its cost.
- A wheel point costs no more with more regeneration (eta_neg higher): the gait is feasible there
  and its regenerated energy only grows with eta_neg.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from ..config import ProblemConfig
from ..model import model_of
from ..result import GaitResult
from ..transcription.seeds import FEASIBLE, seed_from_result
from .execution.continuation import Solve, cost_or_inf, solve_best
from .seed_labels import SeedKind, idle_wheel_seed, seed_label
from .storage.store import ResultStore
from .study import Study, without_covered

ORDERING_RTOL = 1e-5  # [-] a bound counts as broken above this relative excess (final relaxation ~1e-6; claims print 0.1 %)
WHEEL_ABOVE_POINT_MASS = "wheel above its point mass"
REGENERATION_COSTS_MORE = "more regeneration costs more"


def _ordering_rank(config: ProblemConfig) -> tuple:
    return (config.has_wheel, config.eta_neg_wheel if config.has_wheel else 0.0)


def ordering_groups(studies: Sequence[Study]) -> list[list[ProblemConfig]]:
    """The points the ordering pass visits together: at each axis value of each study, a baseline case
    and the wheel cases measured against it, the point mass first, then the wheels by eta_neg rising.

    Groups whose points another group holds are left out (Fig. 8's 10 kg pair is Fig. 5's), so no
    point belongs to two groups and the groups can run in any order, in parallel.
    """
    groups = []
    for study in studies:
        for base in study.baselines():
            members = [study.case(base)] + study.wheels_against(base)
            if len(members) < 2:
                continue
            for value in study.values:
                groups.append(sorted((study.config(c, value) for c in members), key=_ordering_rank))
    return without_covered(groups)


def cross_seed(source: GaitResult, target: ProblemConfig) -> tuple[object, str]:
    """The seed ``source`` (another case's optimum at the same axis value) gives ``target``, and its label.

    A gait of the same robot (another regeneration or rate rule) satisfies the target's constraints
    as it is: it starts at the final relaxation (``"feasible"``), so that the solve ends no dearer than
    the bound it is. A point-mass gait seeds a wheel with the wheel idling (:func:`idle_wheel_seed`,
    exactly its cost) on the neighbour plan: measured, the final relaxation straight from it took
    500-3000 iterations against about 150. A wheel gait seeds the point mass with the wheel dropped.
    """
    key = source.config.key()
    if target.has_wheel and not source.config.has_wheel:
        return idle_wheel_seed(source, target), seed_label(SeedKind.IDLE_WHEEL, key)
    if source.config.robot != target.robot:
        return source, seed_label(SeedKind.CROSS, key)
    seed = seed_from_result(source, target, model_of(target))
    seed.start = FEASIBLE
    return seed, seed_label(SeedKind.FEASIBLE, key)


def _untried_seeds(group: Sequence[ProblemConfig], target: ProblemConfig, store: ResultStore, tried: set[str],
                   attempts: list[dict], current: GaitResult | None):
    """The cross seeds of every other member's stored optimum whose label ``tried`` does not hold (added to it).

    A wheel seeded from its point mass (the idle wheel, on the neighbour plan) can end in another local
    optimum above the point mass, its bound (measured: 0.10433 against 0.09673, quick mode, Fig. 7 at
    d_s/l 0.4). Then, and only then, the same seed is solved again from the final relaxation: it is a
    feasible point of the wheel's problem at exactly the bound's cost (slower: 500-3000 iterations).
    """
    for other in group:
        if other is target:
            continue
        source = store.get(other)
        if source is None:
            continue
        seed, label = cross_seed(source, target)
        if label not in tried:
            tried.add(label)
            yield label, seed
        if target.has_wheel and not source.config.has_wheel and source.success:
            label = seed_label(SeedKind.IDLE_WHEEL_FEASIBLE, source.config.key())
            if label not in tried and not _meets(source.cost_of_transport, attempts, current):
                tried.add(label)
                seed = idle_wheel_seed(source, target)
                seed.start = FEASIBLE
                yield label, seed


def _meets(bound: float, attempts: list[dict], current: GaitResult | None) -> bool:
    """Whether a converged attempt, or the current optimum, costs no more than ``bound`` (to 1e-9)."""
    costs = [a["cost_of_transport"] for a in attempts if a.get("success") and a.get("cost_of_transport") is not None]
    if current is not None and current.success:
        costs.append(current.cost_of_transport)
    return any(c <= bound * (1 + 1e-9) for c in costs)


def ordering_pass(group: Sequence[ProblemConfig], store: ResultStore, solve: Solve) -> list[dict]:
    """The final pass over one group (:func:`ordering_groups`): make the orderings physics guarantees hold.

    Every point of the group is re-solved from every other member's current optimum, in the group's
    order (the point mass first, from the wheel gaits with the wheel dropped; then each wheel from the
    point mass and the other wheels), and the cheapest converged result is kept; a wheel is so seeded
    from every bound of its orderings after that bound's own pass. Every attempt is recorded; a
    (point, source) pair tried in an earlier run is not tried again, so a resumed pass finishes the
    same way as an uninterrupted one. The group is visited in a fixed order by one task, so the result
    does not depend on scheduling.
    """
    outcomes = []
    for target in group:
        record = store.record(target) or {}
        attempts = list(record.get("attempts", []))
        tried = {str(a.get("seed", "")) for a in attempts}
        current = store.get(target)
        found = solve_best(target, _untried_seeds(group, target, store, tried, attempts, current), solve, attempts, current=current)
        outcomes += [{"key": target.key(), "outcome": "improved", "status": status, "seed": label}
                     for label, status in found.improved]
        if len(attempts) == len(record.get("attempts", [])):
            continue  # nothing tried
        if found.best is not None:
            store.put(found.best, attempts=attempts)
        else:
            last = store.get(target, infeasible=True)
            store.put_infeasible(target, record.get("status", "not converged"), last_iterate=last, attempts=attempts)
    return outcomes


@dataclass(frozen=True)
class OrderingViolation:
    """A point where an ordering physics guarantees does not hold in the store."""

    study: str
    value: float  # on the study's axis
    point: ProblemConfig
    bound: ProblemConfig  # the point whose cost bounds it
    cost: float  # c_et of ``point`` [-]
    bound_cost: float  # c_et of ``bound`` [-]
    rule: str  # WHEEL_ABOVE_POINT_MASS or REGENERATION_COSTS_MORE


def ordering_violations(store: ResultStore, studies: Sequence[Study], rtol: float = ORDERING_RTOL) -> list[OrderingViolation]:
    """Every wheel point costing more than its point mass, or than the same wheel with less regeneration."""
    found = []
    for study in studies:
        for base in study.baselines():
            wheels = sorted(study.wheels_against(base), key=lambda c: c.config.eta_neg_wheel)
            for value in study.values:
                found += _violations_at(store, study, value, study.config(study.case(base), value),
                                        [study.config(c, value) for c in wheels], rtol)
    return found


def _violations_at(store: ResultStore, study: Study, value: float, pm: ProblemConfig, configs: list[ProblemConfig],
                   rtol: float) -> list[OrderingViolation]:
    costs = {c.key(): cost_or_inf(store.get(c)) for c in [pm, *configs]}
    found = []
    for k, w in enumerate(configs):
        bounds = [(pm, WHEEL_ABOVE_POINT_MASS)] + [
            (lo, REGENERATION_COSTS_MORE) for lo in configs[:k] if lo.eta_neg_wheel < w.eta_neg_wheel]
        for bound, rule in bounds:
            c, b = costs[w.key()], costs[bound.key()]
            if math.isfinite(c) and math.isfinite(b) and c > b * (1 + rtol):
                found.append(OrderingViolation(study.name, value, w, bound, c, b, rule))
    return found
