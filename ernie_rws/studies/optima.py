"""Local optima of a multi-start search: distances between gaits, clusters of one optimum, summaries as data."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import ProblemConfig
from ..result import GaitResult
from .reporting.markdown import markdown_table
from .storage.store import ResultStore

COST_TOLERANCE = 1e-3  # [-] relative c_et difference below which two results may be one optimum
# [rad] RMS distance of the joint angles (torso pitch, hips, knees) over a common phase grid below
# which two results are one optimum. Measured (wheel, v* 0.18): seeds that reach the same optimum
# agree to 1e-11 rad (N = 20, three seeds; N = 30, two seeds), while the closest two distinct optima
# of the K = 4 smoke search at N = 30 are 0.0155 rad apart (and 0.11 % in c_et), the others 0.057 rad.
# 5e-3 rad (0.3 deg) sits between: eight orders above the solver's agreement, a third of the
# smallest distance between distinct optima seen.
TRAJECTORY_TOLERANCE = 5e-3
JOINTS = ("pitch", "left_hip", "left_knee", "right_hip", "right_knee")  # compared in trajectory_distance
PHASE_POINTS = 101  # points of the common normalised phase grid


def trajectory_distance(a: GaitResult, b: GaitResult) -> float:
    """RMS distance [rad] of the joint angles (:data:`JOINTS`) of two gaits, each resampled on a
    common normalised phase grid s = t / T in [0, 1] (so that gaits of other durations or N compare)."""
    s = np.linspace(0.0, 1.0, PHASE_POINTS)

    def path(r: GaitResult) -> np.ndarray:
        phase = (r.t - r.t[0]) / (r.t[-1] - r.t[0])
        return np.column_stack([np.interp(s, phase, r.q[:, r.coordinate_names.index(j)]) for j in JOINTS])

    return float(np.sqrt(np.mean((path(a) - path(b)) ** 2)))


def same_optimum(a: GaitResult, b: GaitResult, cost_tolerance: float = COST_TOLERANCE,
                 trajectory_tolerance: float = TRAJECTORY_TOLERANCE) -> bool:
    """Whether two converged gaits are one local optimum: c_et within ``cost_tolerance`` (relative)
    and joint paths within ``trajectory_tolerance`` [rad] RMS (:func:`trajectory_distance`)."""
    ca, cb = a.cost_of_transport, b.cost_of_transport
    if abs(ca - cb) > cost_tolerance * max(abs(ca), abs(cb)):
        return False
    return trajectory_distance(a, b) < trajectory_tolerance


@dataclass(frozen=True)
class LocalOptimum:
    """One distinct local optimum: its c_et [-] (its cheapest member's), how many seeds reached it, which."""

    cost: float
    count: int
    indices: tuple[int, ...]  # seed indices, the cheapest (the representative) first


def cluster_optima(results: Sequence[tuple[int, GaitResult]], cost_tolerance: float = COST_TOLERANCE,
                   trajectory_tolerance: float = TRAJECTORY_TOLERANCE) -> list[LocalOptimum]:
    """Group converged ``(index, result)`` pairs into distinct local optima, cheapest first.

    Deterministic: results are taken by (c_et, index); each joins the first optimum whose
    representative (its cheapest member) it matches (:func:`same_optimum`), else starts one.
    """
    ordered = sorted(((i, r) for i, r in results if r.success), key=lambda p: (p[1].cost_of_transport, p[0]))
    groups: list[list[tuple[int, GaitResult]]] = []
    for i, r in ordered:
        for group in groups:
            if same_optimum(group[0][1], r, cost_tolerance, trajectory_tolerance):
                group.append((i, r))
                break
        else:
            groups.append([(i, r)])
    return [LocalOptimum(float(g[0][1].cost_of_transport), len(g), tuple(i for i, _ in g)) for g in groups]


@dataclass(frozen=True)
class SearchSummary:
    """A configuration's search as stored: the best, the distinct optima, the spread of converged c_et [-]."""

    key: str
    n_seeds: int  # seeds stored (converged or not)
    n_converged: int
    best_cost: float  # NaN when nothing converged
    best_index: int | None
    best_label: str | None
    optima: tuple[LocalOptimum, ...]
    spread: tuple[float, float, float]  # (min, median, max) of the converged c_et; NaN when none

    @property
    def n_optima(self) -> int:
        return len(self.optima)

    @property
    def median_optimum_cost(self) -> float:
        """Median c_et over the distinct local optima (each counted once) [-]; NaN when none."""
        return float(np.median([o.cost for o in self.optima])) if self.optima else math.nan

    def table(self) -> str:
        """The summary as markdown: one row per local optimum, then the totals."""
        rows = [[str(n + 1), f"{o.cost:.5f}", str(o.count), ", ".join(map(str, o.indices))] for n, o in enumerate(self.optima)]
        lo, med, hi = self.spread
        text = markdown_table(["optimum", "c_et", "seeds", "seed indices"], rows)
        return (f"{text}\nconfiguration {self.key}: {self.n_converged} of {self.n_seeds} seeds converged, "
                f"{self.n_optima} distinct optima; best c_et {self.best_cost:.5f} (seed {self.best_index}, "
                f"{self.best_label}); converged c_et min {lo:.5f}, median {med:.5f}, max {hi:.5f}")


def search_results(store: ResultStore, config: ProblemConfig | str) -> list[tuple[dict, GaitResult | None]]:
    """Every stored seed of a configuration's search: ``(record, gait or None)``, by index."""
    return [(r, store.search_result(config, r["index"]) if r["has_gait"] else None) for r in store.search_records(config)]


def search_summary(store: ResultStore | str | Path, config: ProblemConfig | str) -> SearchSummary:
    """The summary of a configuration's stored search (:class:`SearchSummary`)."""
    store = store if isinstance(store, ResultStore) else ResultStore(store)
    items = search_results(store, config)
    converged = [(r["index"], g) for r, g in items if r["success"] and g is not None]
    key = config.key() if isinstance(config, ProblemConfig) else str(config)
    optima = tuple(cluster_optima(converged))
    if not converged:
        return SearchSummary(key, len(items), 0, math.nan, None, None, (), (math.nan,) * 3)
    costs = np.array([g.cost_of_transport for _, g in converged])
    best_index = optima[0].indices[0]
    best_label = next(r["seed"]["label"] for r, _ in items if r["index"] == best_index)
    return SearchSummary(key, len(items), len(converged), float(optima[0].cost), best_index, best_label, optima,
                         (float(costs.min()), float(np.median(costs)), float(costs.max())))
