"""Continuation along a chain: each point seeded from its converged neighbour, retried where it jumps.

Along a study's axis each optimisation is seeded from its converged neighbour. A point whose c_et
jumps away from its neighbours' trend is re-solved from several nearby seeds (the neighbours on
both sides, the built-in seed, and - for a wheel - seeds in which the wheel is actually used) and
the lowest-cost converged result is kept; every attempt is recorded in the store. A point that
does not converge is stored as infeasible with the solver's status. :func:`solve_best` is the one
"solve from each seed, keep the cheapest" of the studies.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

from ...config import ProblemConfig
from ...result import GaitResult
from ..seed_labels import SeedKind, seed_label, wheel_seeds
from ..storage.records import attempt_record
from ..storage.store import ResultStore
from ..study import axis_position

JUMP_TOLERANCE = 0.05  # a point more than 5 % off its neighbours' trend is re-solved from other seeds

Solve = Callable[..., GaitResult]  # solve(config, seed=GaitResult | Seed | None) -> GaitResult


def cost_or_inf(result: GaitResult | None) -> float:
    """c_et of a converged result [-], inf for anything else (so that any converged result is cheaper)."""
    return result.cost_of_transport if (result is not None and result.success) else math.inf


@dataclass(frozen=True)
class BestOf:
    """What :func:`solve_best` found: the cheapest converged result (or the ``current`` one none beat),
    the last attempt, and ``(label, status)`` of each seed whose result beat the best so far, in order."""

    best: GaitResult | None
    last: GaitResult | None
    improved: tuple[tuple[str, str], ...] = ()

    @property
    def kept(self) -> GaitResult | None:
        """The best result, else the last attempt (an unconverged one, for its status and last iterate)."""
        return self.best if self.best is not None else self.last


def solve_best(config: ProblemConfig, seeds: Iterable[tuple[str, object]], solve: Solve, attempts: list[dict], *,
               current: GaitResult | None = None, first_success: bool = False) -> BestOf:
    """Solve ``config`` from each labelled seed, append every attempt to ``attempts``, keep the cheapest.

    ``current``: a result to beat (a stored optimum); ``first_success``: stop at the first seed that
    converges (a feasibility trial), else try them all.
    """
    best, last, improved = current, None, []
    for label, seed in seeds:
        result = solve(config, seed=seed)
        attempts.append(attempt_record(result, seed=label))
        last = result
        if result.success and cost_or_inf(result) < cost_or_inf(best):
            best = result
            improved.append((label, result.status))
        if first_success and best is not None and best is not current:
            break
    return BestOf(best, last, tuple(improved))


def chain_seed_label(seed: GaitResult | None) -> str:
    """How an attempt of :func:`solve_chain` was seeded: ``"built-in"`` or ``"previous:<key>"``."""
    return seed_label(SeedKind.BUILT_IN) if seed is None else seed_label(SeedKind.PREVIOUS, seed.config.key())


def solve_chain(chain: Sequence[ProblemConfig], store: ResultStore, solve: Solve) -> list[dict]:
    """Solve a chain in order with continuation; the default ``solve_chain`` of :func:`~ernie_rws.studies.execution.runner.run_chains`.

    A stored point is skipped (and, if converged, seeds the next one); any other point is solved
    from the last converged result of the chain (the built-in seed for the first) and stored at
    once - converged, or infeasible with its status. Returns one ``{key, outcome, status}`` per point,
    ``outcome`` one of ``"skipped"``, ``"solved"``, ``"infeasible"``.
    """
    outcomes = []
    seed: GaitResult | None = None
    seed_config: ProblemConfig | None = None  # a stored converged predecessor, loaded only if needed
    for config in chain:
        key = config.key()
        if store.has(config):
            converged, status = _stored_status(store, config)
            if converged:
                seed, seed_config = None, config
            outcomes.append({"key": key, "outcome": "skipped", "status": status})
            continue
        if seed is None and seed_config is not None:
            seed = store.get(seed_config)
        result = solve(config, seed=seed)
        attempts = [attempt_record(result, seed=chain_seed_label(seed))]
        if result.success:
            store.put(result, attempts=attempts)
            seed, seed_config = result, None
            outcomes.append({"key": key, "outcome": "solved", "status": result.status})
        else:
            store.put_infeasible(config, result.status, last_iterate=result, attempts=attempts)
            outcomes.append({"key": key, "outcome": "infeasible", "status": result.status})
    return outcomes


def _stored_status(store: ResultStore, config: ProblemConfig) -> tuple[bool, str]:
    """(converged, status) of a stored point, from its record or - written before it - its gait file."""
    record = store.record(config)
    if record is None:  # gait file written, record not yet: the gait file is the truth
        stored = store.get(config, infeasible=True)
        return bool(stored.success), stored.status
    return bool(record["success"]), record["status"]


def _trend(costs: list[tuple[float, float]], x: float) -> float | None:
    """Linear extrapolation of the last two converged (axis value, c_et) pairs to ``x``."""
    if len(costs) < 2:
        return None
    (x0, c0), (x1, c1) = costs[-2], costs[-1]
    return c1 + (c1 - c0) * (x - x1) / (x1 - x0) if x1 != x0 else c1


@dataclass
class _ChainState:
    """A chain's results so far (None where a point is infeasible), its converged costs along the axis
    and one outcome per point."""

    results: list[GaitResult | None] = field(default_factory=list)
    costs: list[tuple[float, float]] = field(default_factory=list)
    outcomes: list[dict] = field(default_factory=list)

    def previous(self) -> GaitResult | None:
        return next((r for r in reversed(self.results) if r is not None), None)

    def add(self, config: ProblemConfig, result: GaitResult | None, outcome: dict) -> None:
        self.results.append(result)
        if result is not None:
            self.costs.append((axis_position(config), result.cost_of_transport))
        self.outcomes.append(outcome)


def continuation_chain(chain: Sequence[ProblemConfig], store: ResultStore, solve: Solve,
                       extra_wheel_seeds: bool = True) -> list[dict]:
    """Solve a chain with continuation, jump detection and retries (the studies' ``solve_chain``).

    Forward pass: each point from its converged predecessor (built-in seed for the first, and also
    for any point whose predecessor failed); a wheel point also from wheel-torque seeds when it is
    the first of its chain; a point off its predecessors' trend by more than JUMP_TOLERANCE is
    re-solved from the built-in seed (and wheel seeds). Backward pass: each point is re-solved from
    its successor when that is cheaper to reach. The lowest-cost converged result is kept, every
    attempt is recorded; a point with no converged attempt is stored as infeasible.
    """
    state = _ChainState()
    for config in chain:
        if store.has(config):
            state.add(config, store.get(config), {"key": config.key(), "outcome": "skipped", "status": store.status(config)})
        else:
            _forward(config, store, solve, state, extra_wheel_seeds)
    _backward_pass(chain, store, solve, state)
    return state.outcomes


def _forward(config: ProblemConfig, store: ResultStore, solve: Solve, state: _ChainState, extra_wheel_seeds: bool) -> None:
    """One point of the forward pass: from its predecessor, again from other seeds if it jumps; stored."""
    prev = state.previous()
    wheel = config.has_wheel and extra_wheel_seeds
    attempts: list[dict] = []
    seeds: list[tuple[str, object]] = [(seed_label(SeedKind.NEIGHBOUR_BEFORE if prev is not None else SeedKind.BUILT_IN), prev)]
    if prev is None and wheel:
        seeds += wheel_seeds(config)
    best = solve_best(config, seeds, solve, attempts).kept
    predicted = _trend(state.costs, axis_position(config))
    off_trend = best is not None and best.success and predicted is not None and \
        abs(best.cost_of_transport - predicted) > JUMP_TOLERANCE * abs(predicted)
    if (best is None or not best.success or off_trend) and prev is not None:
        retry = [(seed_label(SeedKind.BUILT_IN), None)] + (wheel_seeds(config, from_result=prev) if wheel else [])
        candidate = solve_best(config, retry, solve, attempts).kept
        if candidate is not None and candidate.success and cost_or_inf(candidate) < cost_or_inf(best):
            best = candidate
    if best is not None and best.success:
        store.put(best, attempts=attempts)
        state.add(config, best, {"key": config.key(), "outcome": "solved", "status": best.status, "seed": best.seed})
    else:
        status = best.status if best is not None else "no attempt"
        store.put_infeasible(config, status, last_iterate=best, attempts=attempts)
        state.add(config, None, {"key": config.key(), "outcome": "infeasible", "status": status})


def _backward_pass(chain: Sequence[ProblemConfig], store: ResultStore, solve: Solve, state: _ChainState) -> None:
    """A point off its neighbours' trend, or infeasible beside a converged successor, is re-solved from
    that successor (the neighbour on the other side)."""
    results, after_label = state.results, seed_label(SeedKind.NEIGHBOUR_AFTER)
    for n in range(len(chain) - 2, -1, -1):
        after = results[n + 1]
        if after is None or not after.success or not _suspicious(results, chain, n):
            continue
        record = store.record(chain[n]) or {}
        attempts = list(record.get("attempts", []))
        if any(a.get("seed") == after_label for a in attempts):
            continue  # tried in an earlier run
        current = results[n]
        candidate = solve(chain[n], seed=after)
        attempts.append(attempt_record(candidate, seed=after_label))
        if candidate.success and cost_or_inf(candidate) < cost_or_inf(current):
            store.put(candidate, attempts=attempts)
            results[n] = candidate
            state.outcomes[n] = {"key": chain[n].key(), "outcome": "improved", "status": candidate.status, "seed": after_label}
        elif current is not None:
            store.put(current, attempts=attempts)
        else:
            last = store.get(chain[n], infeasible=True)
            store.put_infeasible(chain[n], record.get("status", candidate.status), last_iterate=last, attempts=attempts)


def _suspicious(results: list[GaitResult | None], chain: Sequence[ProblemConfig], n: int) -> bool:
    """Whether point n is infeasible, or costs more than its neighbours' interpolation by JUMP_TOLERANCE."""
    current = results[n]
    if current is None or not current.success:
        return True
    after = results[n + 1]
    before = results[n - 1] if n > 0 else (results[n + 2] if n + 2 < len(results) else None)
    if before is None or not before.success:
        return False
    x, xa, xb = axis_position(chain[n]), axis_position(after.config), axis_position(before.config)
    if xa == xb:
        return False
    interp = before.cost_of_transport + (after.cost_of_transport - before.cost_of_transport) * (x - xb) / (xa - xb)
    return current.cost_of_transport > interp * (1 + JUMP_TOLERANCE)
