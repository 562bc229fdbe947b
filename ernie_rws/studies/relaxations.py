"""Relaxations cost no more (issue 20, item 4): the ordering pass's counterpart for a relaxed constraint.

A relaxation widens the feasible set: with no minimum normal force (``lambda_min`` 0 instead of 10 N,
eq. (7)) or a lower clearance parabola (``clearance_scale`` k = 1 instead of 2, eq. (11); c_1(s) <=
c_2(s) at every s), every gait of the default problem is a gait of the relaxed one, at the same cost.
A relaxed optimum dearer than its default is therefore a local optimum. The pass re-solves the
relaxed point from the default's optimum, started at the final relaxation (``"feasible"``: the point
satisfies the problem as it is), keeps the cheaper, and any excess left above ``ORDERING_RTOL`` is
reported (:func:`relaxation_violations`).

A relaxation has a direction (:data:`DIRECTIONS`): the minimum force and the clearance scale relax
downwards, the time step's upper bound ``h_max`` upwards (issue 20, item 2: a longer half step
(N - 1) h is admitted, every shorter one still is). ``h_max``'s relaxed value is 0.1 s on Table I's grid
N = 60, scaled with the grid as :func:`~ernie_rws.studies.convergence.time_step_bounds` scales Table I's
bounds (the half step's longest duration, 5.9 s, the same on every grid).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from ..config import ProblemConfig
from ..errors import ConfigError
from ..model import model_of
from ..result import GaitResult
from ..transcription.seeds import FEASIBLE, Seed, seed_from_result
from .convergence import scale_time_step
from .execution.continuation import Solve, cost_or_inf, solve_best
from .ordering import ORDERING_RTOL
from .seed_labels import SeedKind, seed_label
from .storage.store import ResultStore
from .study import Study

RELAXATIONS: dict[str, float] = {"lambda_min": 0.0, "clearance_scale": 1.0, "h_max": 0.1}  # field -> its relaxed value
DIRECTIONS: dict[str, int] = {"lambda_min": -1, "clearance_scale": -1, "h_max": +1}  # -1: relaxes downwards, +1: upwards
GRID_SCALED = frozenset({"h_max"})  # fields whose value in RELAXATIONS holds at N = 60 and scales with the grid
NAMES = {"lambda_min": "lambda_min = 0", "clearance_scale": "clearance k = 1", "h_max": "h_max = 0.1 s (N = 60)"}


def _beyond(parameter: str, value: float, reference: float) -> bool:
    """Whether ``value`` lies strictly beyond ``reference`` in ``parameter``'s direction of relaxation."""
    return value < reference if DIRECTIONS[parameter] < 0 else value > reference


def is_relaxation(parameter: str, value: object) -> bool:
    """Whether setting ``parameter`` to ``value`` only widens the default problem's feasible set.

    The minimum normal force and the clearance scale relax downwards (from their defaults, 10 N and 2),
    the time step's upper bound upwards (from 0.05 s).
    """
    default = getattr(ProblemConfig(), parameter, None)
    return (parameter in RELAXATIONS and isinstance(value, (int, float)) and not isinstance(value, bool)
            and isinstance(default, (int, float)) and _beyond(parameter, value, default))


def relaxed_value(parameter: str, N: int) -> float:
    """:data:`RELAXATIONS`'s value of ``parameter`` on a grid of ``N`` waypoints (h_max: scaled by 59 / (N - 1))."""
    value = RELAXATIONS[parameter]
    return scale_time_step(value, N) if parameter in GRID_SCALED else value


def relaxed(config: ProblemConfig, parameter: str, value: float | None = None) -> ProblemConfig:
    """``config`` with ``parameter`` relaxed (to ``value``, default :func:`relaxed_value` at the config's N)."""
    if value is None and parameter in RELAXATIONS:
        value = relaxed_value(parameter, config.N)
    if not is_relaxation(parameter, value) or not _beyond(parameter, value, getattr(config, parameter)):
        side = {-1: "below", 1: "above"}.get(DIRECTIONS.get(parameter, 0), "beyond")
        raise ConfigError(parameter, value, f"a relaxation: a field of {sorted(RELAXATIONS)} {side} its default and "
                          f"{side} the configuration's value {getattr(config, parameter, None)!r}")
    return config.replace(**{parameter: value})


def relaxation_seed(default: GaitResult, target: ProblemConfig) -> tuple[Seed, str]:
    """The default's optimum as a seed of its relaxed problem, at the final relaxation, and its label."""
    seed = seed_from_result(default, target, model_of(target))
    seed.start = FEASIBLE
    return seed, seed_label(SeedKind.FEASIBLE, default.config.key())


def relaxation_pairs(configs: Sequence[ProblemConfig]) -> list[list[ProblemConfig]]:
    """``[default, relaxed]`` of each relaxed point among ``configs`` (a field of :data:`RELAXATIONS`
    beyond its default in its direction): the default is the same configuration with that field at its default."""
    defaults = ProblemConfig()
    pairs = []
    for config in configs:
        for parameter in RELAXATIONS:
            if is_relaxation(parameter, getattr(config, parameter)):
                pairs.append([config.replace(**{parameter: getattr(defaults, parameter)}), config])
    return pairs


def relaxation_groups(studies: Sequence[Study]) -> list[list[ProblemConfig]]:
    """The pairs of :func:`relaxation_pairs` among every point of ``studies``, each once."""
    seen, configs = set(), []
    for study in studies:
        for chain in study.chains():
            for config in chain:
                if config.key() not in seen:
                    seen.add(config.key())
                    configs.append(config)
    return relaxation_pairs(configs)


def relaxation_pass(pair: Sequence[ProblemConfig], store: ResultStore, solve: Solve) -> list[dict]:
    """Re-solve the relaxed point ``pair[1]`` from the stored optimum of its default ``pair[0]``; keep the
    cheaper of that and the stored relaxed optimum (the shape of :func:`~ernie_rws.studies.ordering.ordering_pass`)."""
    default, target = pair
    source = store.get(default)
    if source is None:
        return []
    record = store.record(target) or {}
    attempts = list(record.get("attempts", []))
    seed, label = relaxation_seed(source, target)
    if label in {str(a.get("seed", "")) for a in attempts}:
        return []  # tried in an earlier run
    current = store.get(target)
    found = solve_best(target, [(label, seed)], solve, attempts, current=current)
    if found.best is not None:
        store.put(found.best, attempts=attempts)
    else:
        store.put_infeasible(target, record.get("status", "not converged"), last_iterate=found.last, attempts=attempts)
    return [{"key": target.key(), "outcome": "improved", "status": status, "seed": s} for s, status in found.improved]


@dataclass(frozen=True)
class RelaxationCheck:
    """A relaxed point against its default: c_et of each [-], and whether the relaxed one is dearer."""

    default: ProblemConfig
    relaxed: ProblemConfig
    default_cost: float
    relaxed_cost: float
    rtol: float = ORDERING_RTOL

    @property
    def excess(self) -> float:
        """(c_relaxed - c_default) / c_default [-]; > rtol breaks the ordering."""
        return self.relaxed_cost / self.default_cost - 1.0

    @property
    def violated(self) -> bool:
        return math.isfinite(self.excess) and self.excess > self.rtol


def relaxation_checks(store: ResultStore, pairs: Sequence[Sequence[ProblemConfig]], rtol: float = ORDERING_RTOL) -> list[RelaxationCheck]:
    """Each pair with both points converged in ``store``."""
    out = []
    for default, target in pairs:
        c0, c1 = cost_or_inf(store.get(default)), cost_or_inf(store.get(target))
        if math.isfinite(c0) and math.isfinite(c1):
            out.append(RelaxationCheck(default, target, c0, c1, rtol))
    return out


def relaxation_violations(store: ResultStore, pairs: Sequence[Sequence[ProblemConfig]], rtol: float = ORDERING_RTOL) -> list[RelaxationCheck]:
    """The pairs whose relaxed optimum costs more than its default's (beyond ``rtol``)."""
    return [c for c in relaxation_checks(store, pairs, rtol) if c.violated]


def _relaxed_field(check: RelaxationCheck) -> str:
    return next(p for p in RELAXATIONS if getattr(check.relaxed, p) != getattr(check.default, p))


def relaxation_section(store: ResultStore, pairs: Sequence[Sequence[ProblemConfig]], rtol: float = ORDERING_RTOL) -> str:
    """Markdown: each relaxed point's c_et against its default's, and the pairs where the ordering breaks."""
    checks = relaxation_checks(store, pairs, rtol)
    if not checks:
        return "No relaxed point and its default are both stored."
    rows = ["| point | relaxation | default c_et | relaxed c_et | relaxed - default |", "|---|---|---|---|---|"]
    for c in checks:
        point = (f"{c.default.robot}, {c.default.added_mass:g} kg, eta_neg {c.default.eta_neg_wheel:g}, "
                 f"speed {c.default.speed}, d_s/l {c.default.step_length}, {c.default.rate_rule}, N = {c.default.N}")
        rows.append(f"| {point} | {NAMES[_relaxed_field(c)]} | {c.default_cost:.5f} | {c.relaxed_cost:.5f} | {100 * c.excess:+.3f} % |")
    broken = [c for c in checks if c.violated]
    verdict = (f"Every relaxed point costs no more than its default (to a relative {rtol:g})." if not broken else
               f"{len(broken)} of {len(checks)} relaxed points cost more than their default beyond a relative {rtol:g}: "
               "local optima the relaxation pass (re-solved from the default's optimum) did not leave.")
    return verdict + "\n\n" + "\n".join(rows)
