"""Grid convergence: c_et and the wheel's reduction of the headline configurations as the grid refines.

The 10 kg point mass and the 10 kg wheel (eta_neg 1), at v* = 0.18 and at the optimal gait (speed and
step free), optimised under each rate rule of eq. (14) at N = 30, 60, 120 and 240 waypoints. Each
(case, rule) is one continuation chain along N: every grid is seeded from the converged coarser one
(resampled), so a chain follows one optimum as it refines; a second pass re-solves every point from
the built-in seed at its own N and from the other rule's and the other robot's optima at that N
(:func:`convergence_pass`), and keeps the cheapest. Every optimum carries its energy under both
rules, so the table shows what the other rule makes of it.

``ernie-rws convergence --out DIR`` runs it into ``DIR/store`` (resumable) and writes
``DIR/convergence.md`` and ``DIR/convergence.png`` (:func:`ernie_rws.studies.reproduce.run_convergence`).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..config import RATE_RULES, ProblemConfig
from .ordering import ordering_pass
from .seed_labels import SeedKind, seed_label
from .storage.readback import reduction_percent
from .storage.records import attempt_record
from .storage.store import ResultStore

GRIDS = (30, 60, 120, 240)  # waypoints N
QUICK_GRIDS = (20, 30)
TOLERANCE = 0.005  # "converged": within 0.5 % of the finest grid's value
CASES = {  # label: configuration template (N and the rate rule are set per point)
    "v* 0.18": {"speed": 0.18},
    "optimal gait": {"speed": None},
}
ROBOTS = {"point mass": {"robot": "point-mass"}, "wheel": {"robot": "wheel", "eta_neg_wheel": 1.0}}
MASS = 10.0  # [kg] the headline configurations' added mass


REFERENCE_N = 60  # waypoints at which Table I's time-step bounds h_min, h_max apply


def scale_time_step(h: float, N: int) -> float:
    """A time step ``h`` [s] of Table I's grid (N = 60) on a grid of ``N`` waypoints: h 59 / (N - 1), so that
    the half step's duration (N - 1) h is the same (``h`` itself at N = 60; 12 significant digits, for stable keys)."""
    if N == REFERENCE_N:
        return h
    return float(f"{h * (REFERENCE_N - 1) / (N - 1):.12g}")


def time_step_bounds(N: int) -> dict[str, float]:
    """h_min and h_max [s] at N waypoints: Table I's values at N = 60, scaled by 59 / (N - 1), so that the
    half step's duration T = (N - 1) h keeps the same bounds on every grid. Unscaled, h_min = 5 ms
    forces T >= 1.195 s at N = 240 (measured: every N = 240 optimum of the headline configurations sat
    on that bound, at c_et 25 % above N = 120), which is a different problem, not a finer grid."""
    default = ProblemConfig()
    return {"h_min": scale_time_step(default.h_min, N), "h_max": scale_time_step(default.h_max, N)}


def point_config(case: str, robot: str, rule: str, N: int) -> ProblemConfig:
    return ProblemConfig(added_mass=MASS, N=N, rate_rule=rule, **time_step_bounds(N), **CASES[case], **ROBOTS[robot])


def convergence_chains(grids=GRIDS, rules=RATE_RULES) -> list[list[ProblemConfig]]:
    """One chain along N per (case, robot, rate rule), coarse to fine."""
    return [[point_config(case, robot, rule, N) for N in grids] for case in CASES for robot in ROBOTS for rule in rules]


def convergence_groups(grids=GRIDS, rules=RATE_RULES) -> list[list[ProblemConfig]]:
    """The points of one (case, N) under every robot and rule: the point mass first (each rule), then the
    wheel - the group :func:`convergence_pass` re-solves from each other's optima."""
    return [[point_config(case, robot, rule, N) for robot in ROBOTS for rule in rules] for case in CASES for N in grids]


def convergence_pass(group, store: ResultStore, solve) -> list[dict]:
    """The second pass over one (case, N): every point also from the built-in seed at this N (a chain
    along N follows one optimum; a finer grid can hold a better one), then from every other member's
    optimum (the other rule's optimum is feasible under this rule; the point mass, with the wheel
    idling, bounds the wheel) - :func:`~ernie_rws.studies.ordering.ordering_pass`. The cheapest
    converged attempt is kept."""
    outcomes, built_in = [], seed_label(SeedKind.BUILT_IN)
    for config in group:
        record = store.record(config) or {}
        attempts = list(record.get("attempts", []))
        if any(a.get("seed") == built_in for a in attempts):
            continue
        current, candidate = store.get(config), solve(config, seed=None)
        attempts.append(attempt_record(candidate, seed=built_in))
        better = candidate.success and (current is None or candidate.cost_of_transport < current.cost_of_transport)
        if better or current is not None:
            store.put(candidate if better else current, attempts=attempts)
        else:
            store.put_infeasible(config, candidate.status, last_iterate=candidate, attempts=attempts)
        if better:
            outcomes.append({"key": config.key(), "outcome": "improved", "seed": built_in})
    return outcomes + ordering_pass(group, store, solve)


@dataclass(frozen=True)
class Row:
    """One grid of one (case, optimised rule): both robots' c_et under both rules, and the reduction."""

    case: str
    rule: str  # the rule optimised under
    N: int
    cost: dict  # (robot, rule) -> c_et [-], None where not converged
    reduction: float | None  # [%] wheel against point mass, under the optimised rule


def convergence_rows(store: ResultStore, grids=GRIDS, rules=RATE_RULES) -> list[Row]:
    """One :class:`Row` per (case, optimised rule, N), from the store (a figure not converged: None)."""
    rows = []
    for case in CASES:
        for rule in rules:
            for N in grids:
                cost = {}
                for robot in ROBOTS:
                    r = store.get(point_config(case, robot, rule, N))
                    by_rule = r.cost_of_transport_by_rule() if r is not None and r.is_optimal() else {}
                    for other in RATE_RULES:
                        cost[robot, other] = by_rule.get(other)
                pm, wh = cost["point mass", rule], cost["wheel", rule]
                red = reduction_percent(wh, pm) if pm and wh else None
                rows.append(Row(case, rule, N, cost, red))
    return rows


def converged_from(values: list[tuple[int, float | None]], tol: float = TOLERANCE, relative: bool = True) -> int | None:
    """The smallest N from which every finer grid is within ``tol`` of the finest (relative, or absolute
    in the value's own units); None if the finest is missing."""
    if not values or values[-1][1] is None:
        return None
    ref = values[-1][1]
    ok = None
    for N, v in reversed(values):
        if v is None or abs(v - ref) > (tol * abs(ref) if relative else tol):
            break
        ok = N
    return ok
