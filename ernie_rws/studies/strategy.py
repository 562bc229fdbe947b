"""The paper's wheel strategy: a wheel gait's torque profile told apart as a kick before touchdown or not.

The paper describes "a strong positive wheel torque shortly before touchdown"; :func:`wheel_strategy`
classifies a gait by that rule and :func:`wheel_strategies` finds, among the searched optima of the
eta_neg 1 wheel, the best one and the best of the kick shape.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import ProblemConfig
from ..result import GaitResult
from ..robot import WHEEL
from .headline import headline_search_configs
from .optima import search_results
from .paper import FIG6_SPEED
from .storage.store import ResultStore

KICK_WINDOW = 0.8  # [-] the kick must peak after this fraction of the step (its last 20 %)
KICK_FRACTION = 0.5  # [-] ... above this fraction of the profile's max |u_w|
IDLE_TORQUE = 1e-3  # [-] of the wheel's torque limit: below it everywhere, the wheel idles
KICK, REVERSED, IDLE, OTHER = "kick before touchdown", "reversed kick before touchdown", "idle", "other"


def wheel_torque(result: GaitResult) -> tuple[np.ndarray, np.ndarray]:
    """Normalised time s = t / T [-] and the wheel motor's torque u_w [N m] of a wheel gait."""
    s = (result.t - result.t[0]) / (result.t[-1] - result.t[0])
    return s, result.u[:, result.actuator_names.index(WHEEL)]


def wheel_strategy(result: GaitResult) -> str:
    """The shape of a wheel gait's torque profile: :data:`KICK`, :data:`REVERSED`, :data:`IDLE` or :data:`OTHER`.

    The rule (the paper's "strong positive wheel torque shortly before touchdown"): the largest
    positive u_w in the last 20 % of the step (s >= :data:`KICK_WINDOW`, touchdown at s = 1) is at
    least :data:`KICK_FRACTION` of the profile's max |u_w| over the whole step. The same with the
    sign flipped (the largest negative u_w there) is a reversed kick: the paper's sign convention
    for the wheel torque is not stated, ours is the joint's (torque on the wheel about +y, reacting
    on the torso). Both at once (a positive and a negative peak late in the step) count as a kick.
    A profile below :data:`IDLE_TORQUE` of the torque limit everywhere is ``"idle"`` (the point-mass gait).
    """
    s, u_w = wheel_torque(result)
    peak = float(np.max(np.abs(u_w)))
    if peak < IDLE_TORQUE * result.config.wheel_torque_max:
        return IDLE
    late = u_w[s >= KICK_WINDOW]
    if late.size and float(late.max()) >= KICK_FRACTION * peak:
        return KICK
    if late.size and float(-late.min()) >= KICK_FRACTION * peak:
        return REVERSED
    return OTHER


STRATEGY_CASES = (f"v* {FIG6_SPEED}", "d_s/l 1.0")  # where the paper describes the wheel's strategy


def _strategy_config(case: str, quick: bool) -> ProblemConfig | None:
    for item in headline_search_configs(quick):
        if item.case == case and item.config.has_wheel and item.config.eta_neg_wheel == 1.0:
            return item.config
    return None


@dataclass(frozen=True)
class StrategyCase:
    """At one case, the eta_neg = 1 wheel's best optimum and its best of the kick shape (None if none)."""

    case: str
    config: ProblemConfig
    best: GaitResult | None
    best_index: int | None
    best_strategy: str | None
    kick: GaitResult | None
    kick_index: int | None
    n_kick: int  # converged results of the kick shape
    n_reversed: int = 0  # converged results of the reversed kick shape


def wheel_strategies(store: ResultStore | str | Path, quick: bool = False,
                     cases: Sequence[str] = STRATEGY_CASES) -> list[StrategyCase]:
    """The best optimum and the best kick-shaped optimum of the eta_neg = 1 wheel at each case searched."""
    store = store if isinstance(store, ResultStore) else ResultStore(store)
    out = []
    for case in cases:
        config = _strategy_config(case, quick)
        if config is None:
            continue
        converged = [(r["index"], g) for r, g in search_results(store, config) if r["success"] and g is not None]
        converged.sort(key=lambda p: (p[1].cost_of_transport, p[0]))
        kicks = [(i, g) for i, g in converged if wheel_strategy(g) == KICK]
        best = converged[0] if converged else (None, None)
        kick = kicks[0] if kicks else (None, None)
        n_reversed = sum(wheel_strategy(g) == REVERSED for _, g in converged)
        out.append(StrategyCase(case, config, best[1], best[0], wheel_strategy(best[1]) if best[1] is not None else None,
                                kick[1], kick[0], len(kicks), n_reversed))
    return out
