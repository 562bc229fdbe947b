"""Sweeps with continuation: a study is a set of cases, each swept along one axis.

Along the axis each optimisation is seeded from its converged neighbour. A point whose c_et
jumps away from its neighbours' trend is re-solved from several nearby seeds (the neighbours on
both sides, the built-in seed, and - for a wheel - seeds in which the wheel is actually used) and
the lowest-cost converged result is kept; every attempt is recorded in the store. A point that
does not converge is stored as infeasible with the solver's status.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

from ..config import ProblemConfig, mass_for_ratio
from ..errors import ConfigError
from ..model import model_of
from ..result import GaitResult
from ..robot import BODY_MASS, LEG_MASS
from ..seed import FEASIBLE, seed_from_result
from .search import idle_wheel_seed, wheel_seeds
from .store import ResultStore, attempt_record

AXES = ("speed", "step-length", "mass-ratio", "wheel-mass")
JUMP_TOLERANCE = 0.05  # a point more than 5 % off its neighbours' trend is re-solved from other seeds

Solve = Callable[..., GaitResult]


def apply_axis(config: ProblemConfig, axis: str, value: float) -> ProblemConfig:
    """The configuration at ``value`` along ``axis``.

    speed: fixed normalized speed (step length free); step-length: fixed normalized step length
    (speed free); mass-ratio: body-to-leg mass ratio (a point mass at the hip on the base biped,
    Fig. 4); wheel-mass: the added mass of the wheel or point mass [kg].
    """
    if axis == "speed":
        return replace(config, speed=float(value), step_length=None)
    if axis == "step-length":
        return replace(config, step_length=float(value), speed=None)
    if axis == "mass-ratio":
        mass = round(mass_for_ratio(float(value)), 9)  # [kg]; 23.6 / 5 gives 10 kg, not 10.000000000000002
        if mass < -1e-9:
            raise ConfigError("mass-ratio", value, f">= {BODY_MASS / LEG_MASS:.2f} (the base biped's ratio)")
        return replace(config, robot="point-mass", added_mass=max(mass, 0.0) + 0.0)  # + 0.0: never -0.0 (another key)
    if axis == "wheel-mass":
        return replace(config, added_mass=float(value))
    raise ConfigError("axis", axis, f"one of {list(AXES)}")


@dataclass(frozen=True)
class Case:
    """One curve of a figure: a label, a configuration template and, for a reduction, its baseline."""

    label: str
    config: ProblemConfig
    baseline: str | None = None


@dataclass(frozen=True)
class Study:
    """Cases swept along one axis; each case is one continuation chain."""

    name: str
    axis: str
    values: tuple[float, ...]
    cases: tuple[Case, ...]
    title: str = ""

    def __post_init__(self):
        if self.axis not in AXES:
            raise ConfigError("axis", self.axis, f"one of {list(AXES)}")
        if len(self.values) == 0:
            raise ConfigError("values", self.values, "at least one value along the axis")

    def config(self, case: Case, value: float) -> ProblemConfig:
        return apply_axis(case.config, self.axis, value)

    def chains(self) -> list[list[ProblemConfig]]:
        """One chain per case, ordered along the axis from the start value."""
        return [[self.config(case, v) for v in self.values] for case in self.cases]

    def case(self, label: str) -> Case:
        for c in self.cases:
            if c.label == label:
                return c
        raise ConfigError("case", label, f"one of {[c.label for c in self.cases]}")


# ----------------------------------------------------------------------------- continuation


def _cost(result: GaitResult | None) -> float:
    return result.cost_of_transport if (result is not None and result.success) else math.inf


def _solve_best(config: ProblemConfig, seeds: Sequence[tuple[str, GaitResult | object | None]], solve: Solve,
                attempts: list[dict]) -> GaitResult | None:
    """Solve from each seed, record every attempt, return the converged result of lowest c_et."""
    best, last = None, None
    for label, seed in seeds:
        result = solve(config, seed=seed)
        attempts.append(attempt_record(result, seed=label))
        last = result
        if result.success and _cost(result) < _cost(best):
            best = result
    return best if best is not None else last


def _trend(costs: list[tuple[float, float]], x: float) -> float | None:
    """Linear extrapolation of the last two converged (axis value, c_et) pairs to ``x``."""
    if len(costs) < 2:
        return None
    (x0, c0), (x1, c1) = costs[-2], costs[-1]
    return c1 + (c1 - c0) * (x - x1) / (x1 - x0) if x1 != x0 else c1


def _axis_value(config: ProblemConfig) -> float:
    # position along whichever axis the chain varies; only used for the trend, so any monotone one does
    if config.speed is not None:
        return config.speed
    if config.step_length is not None:
        return config.step_length
    return config.added_mass


def continuation_chain(chain: Sequence[ProblemConfig], store: ResultStore, solve: Solve,
                       extra_wheel_seeds: bool = True) -> list[dict]:
    """Solve a chain with continuation, jump detection and retries (the study's ``solve_chain``).

    Forward pass: each point from its converged predecessor (built-in seed for the first, and also
    for any point whose predecessor failed); a wheel point also from wheel-torque seeds when it is
    the first of its chain; a point off its predecessors' trend by more than JUMP_TOLERANCE is
    re-solved from the built-in seed (and wheel seeds). Backward pass: each point is re-solved from
    its successor when that is cheaper to reach. The lowest-cost converged result is kept, every
    attempt is recorded; a point with no converged attempt is stored as infeasible.
    """
    outcomes: list[dict] = []
    results: list[GaitResult | None] = []
    costs: list[tuple[float, float]] = []
    for config in chain:
        if store.has(config):
            stored = store.get(config)
            results.append(stored)
            if stored is not None:
                costs.append((_axis_value(config), stored.cost_of_transport))
            outcomes.append({"key": config.key(), "outcome": "skipped", "status": store.status(config)})
            continue
        prev = next((r for r in reversed(results) if r is not None), None)
        attempts: list[dict] = []
        seeds: list[tuple[str, object]] = [("neighbour-before" if prev is not None else "built-in", prev)]
        if prev is None and config.has_wheel and extra_wheel_seeds:
            seeds += wheel_seeds(config)
        best = _solve_best(config, seeds, solve, attempts)
        predicted = _trend(costs, _axis_value(config))
        off_trend = best is not None and best.success and predicted is not None and \
            abs(best.cost_of_transport - predicted) > JUMP_TOLERANCE * abs(predicted)
        if (best is None or not best.success or off_trend) and prev is not None:
            retry = [("built-in", None)] + (wheel_seeds(config, from_result=prev) if config.has_wheel and extra_wheel_seeds else [])
            candidate = _solve_best(config, retry, solve, attempts)
            if candidate is not None and candidate.success and _cost(candidate) < _cost(best):
                best = candidate
        if best is not None and best.success:
            store.put(best, attempts=attempts)
            results.append(best)
            costs.append((_axis_value(config), best.cost_of_transport))
            outcomes.append({"key": config.key(), "outcome": "solved", "status": best.status, "seed": best.seed})
        else:
            status = best.status if best is not None else "no attempt"
            store.put_infeasible(config, status, last_iterate=best, attempts=attempts)
            results.append(None)
            outcomes.append({"key": config.key(), "outcome": "infeasible", "status": status})

    # backward pass: a point off its neighbours' trend, or infeasible beside a converged successor,
    # is re-solved from that successor (the neighbour on the other side)
    for n in range(len(chain) - 2, -1, -1):
        after = results[n + 1]
        if after is None or not after.success or not _suspicious(results, chain, n):
            continue
        record = store.record(chain[n]) or {}
        attempts = list(record.get("attempts", []))
        if any(a.get("seed") == "neighbour-after" for a in attempts):
            continue  # tried in an earlier run
        current = results[n]
        candidate = solve(chain[n], seed=after)
        attempts.append(attempt_record(candidate, seed="neighbour-after"))
        if candidate.success and _cost(candidate) < _cost(current):
            store.put(candidate, attempts=attempts)
            results[n] = candidate
            outcomes[n] = {"key": chain[n].key(), "outcome": "improved", "status": candidate.status, "seed": "neighbour-after"}
        elif current is not None:
            store.put(current, attempts=attempts)
        else:
            last = store.get(chain[n], infeasible=True)
            store.put_infeasible(chain[n], record.get("status", candidate.status), last_iterate=last, attempts=attempts)
    return outcomes


def _suspicious(results: list[GaitResult | None], chain: Sequence[ProblemConfig], n: int) -> bool:
    """Whether point n is infeasible, or costs more than its neighbours' interpolation by JUMP_TOLERANCE."""
    current = results[n]
    if current is None or not current.success:
        return True
    after = results[n + 1]
    before = results[n - 1] if n > 0 else (results[n + 2] if n + 2 < len(results) else None)
    if before is None or not before.success:
        return False
    x, xa, xb = _axis_value(chain[n]), _axis_value(after.config), _axis_value(before.config)
    if xa == xb:
        return False
    interp = before.cost_of_transport + (after.cost_of_transport - before.cost_of_transport) * (x - xb) / (xa - xb)
    return current.cost_of_transport > interp * (1 + JUMP_TOLERANCE)


def without_covered(groups: Sequence[Sequence[ProblemConfig]]) -> list[list[ProblemConfig]]:
    """``groups`` without any whose points another group holds (for equal ones, the later), in order."""
    keys = [frozenset(c.key() for c in g) for g in groups]
    return [list(g) for i, g in enumerate(groups)
            if not any(keys[i] < keys[j] or (keys[i] == keys[j] and j < i) for j in range(len(groups)) if j != i)]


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
        for base in dict.fromkeys(c.baseline for c in study.cases if c.baseline is not None):
            members = [study.case(base)] + [c for c in study.cases if c.baseline == base and c.config.has_wheel]
            if len(members) < 2:
                continue
            for value in study.values:
                groups.append(sorted((study.config(c, value) for c in members), key=_ordering_rank))
    return without_covered(groups)


def _cross_seed(source: GaitResult, target: ProblemConfig) -> tuple[object, str]:
    """The seed ``source`` (another case's optimum at the same axis value) gives ``target``, and its label.

    A gait of the same robot (another regeneration or rate rule) satisfies the target's constraints
    as it is: it starts at the final relaxation (``"feasible"``), so that the solve ends no dearer than
    the bound it is. A point-mass gait seeds a wheel with the wheel idling (:func:`idle_wheel_seed`,
    exactly its cost) on the neighbour plan: measured, the final relaxation straight from it took
    500-3000 iterations against about 150. A wheel gait seeds the point mass with the wheel dropped.
    """
    key = source.config.key()
    if target.has_wheel and not source.config.has_wheel:
        return idle_wheel_seed(source, target), f"idle-wheel:{key}"
    if source.config.robot != target.robot:
        return source, f"cross:{key}"
    robot = model_of(target)
    seed = seed_from_result(source, target, robot)
    seed.start = FEASIBLE
    return seed, f"feasible:{key}"


def ordering_pass(group: Sequence[ProblemConfig], store: ResultStore, solve: Solve) -> list[dict]:
    """The final pass over one group (:func:`ordering_groups`): make the orderings physics guarantees hold.

    - A wheel point costs no more than its point mass: the point-mass gait with the wheel idling is a
      feasible wheel gait of exactly its cost.
    - A wheel point costs no more with more regeneration (eta_neg higher): the gait is feasible there
      and its regenerated energy only grows with eta_neg.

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
        for other in group:
            if other is target:
                continue
            source = store.get(other)
            if source is None:
                continue
            seed, label = _cross_seed(source, target)
            if label in tried:
                continue
            tried.add(label)
            candidate = solve(target, seed=seed)
            attempts.append(attempt_record(candidate, seed=label))
            if candidate.success and _cost(candidate) < _cost(current):
                current = candidate
                outcomes.append({"key": target.key(), "outcome": "improved", "status": candidate.status, "seed": label})
        if len(attempts) == len(record.get("attempts", [])):
            continue  # nothing tried
        if current is not None:
            store.put(current, attempts=attempts)
        else:
            last = store.get(target, infeasible=True)
            store.put_infeasible(target, record.get("status", "not converged"), last_iterate=last, attempts=attempts)
    return outcomes


ORDERING_RTOL = 1e-5  # [-] a bound counts as broken above this relative excess (final relaxation ~1e-6; claims print 0.1 %)


@dataclass(frozen=True)
class OrderingViolation:
    """A point where an ordering physics guarantees does not hold in the store."""

    study: str
    value: float  # on the study's axis
    point: ProblemConfig
    bound: ProblemConfig  # the point whose cost bounds it
    cost: float  # c_et of ``point`` [-]
    bound_cost: float  # c_et of ``bound`` [-]
    rule: str  # "wheel above its point mass" or "more regeneration costs more"


def ordering_violations(store: ResultStore, studies: Sequence[Study], rtol: float = ORDERING_RTOL) -> list[OrderingViolation]:
    """Every wheel point costing more than its point mass, or than the same wheel with less regeneration."""
    found = []
    for study in studies:
        for base in dict.fromkeys(c.baseline for c in study.cases if c.baseline is not None):
            wheels = sorted((c for c in study.cases if c.baseline == base and c.config.has_wheel),
                            key=lambda c: c.config.eta_neg_wheel)
            for value in study.values:
                pm = study.config(study.case(base), value)
                configs = [study.config(c, value) for c in wheels]
                costs = {c.key(): _cost(store.get(c)) for c in [pm, *configs]}
                for k, w in enumerate(configs):
                    bounds = [(pm, "wheel above its point mass")] + [
                        (lo, "more regeneration costs more") for lo in configs[:k] if lo.eta_neg_wheel < w.eta_neg_wheel]
                    for bound, rule in bounds:
                        c, b = costs[w.key()], costs[bound.key()]
                        if math.isfinite(c) and math.isfinite(b) and c > b * (1 + rtol):
                            found.append(OrderingViolation(study.name, value, w, bound, c, b, rule))
    return found
