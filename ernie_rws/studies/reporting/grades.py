"""How settled a claim cell is, computed from a dataset: the grade shown beside every cell of the claims table.

A cell is read from some points (a reduction: a wheel and its point mass, at one axis value or along
an axis). It is **settled** when, at every one of its points,

- the multi-start search's best and the continuation chain's result agree within :data:`SEARCH_RTOL`
  (the attempts of the point whose seed label is a search seed, and the best of its own search records,
  against the other attempts);
- the point's c_et moves less than :data:`GRID_RTOL` on the next finer grid the dataset holds for the same
  configuration (the same half-step duration bounds; N_h 20 -> 40 on the hybrid transcription);
- the stored solves of the point (one per source store holding it) agree within :data:`SEARCH_RTOL`;
- the orderings physics guarantees hold (a wheel costs no more than its point mass, nor than the same
  wheel with less regeneration, at the same axis value) to :data:`~ernie_rws.studies.ordering.ORDERING_RTOL`.

Otherwise it is "not settled" with each failing check and at how many of the cell's points it fails;
a check the data cannot make (no search, no finer grid) fails, with that reason. A hybrid optimum is
never graded by its ratio to its contact-implicit source: under the trapezoid rule that source books
less work than its dynamics do, so the ratio says nothing about the hybrid optimum.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from dataclasses import dataclass

from ...config import ProblemConfig
from ...transcription import transcription_class
from ..ordering import ORDERING_RTOL
from ..refinement import CENSUS_LABEL
from ..seed_labels import SeedKind, label_kind
from .dataset import DatasetStore, Point

SEARCH_RTOL = 0.005  # [-] the multi-start's best and the chain's result agree within this
GRID_RTOL = 0.01  # [-] c_et moves less than this on the next finer grid
SETTLED = "settled"
NOT_SETTLED = "not settled: "
NO_DATA = "no data"
GRID_FIELDS = ("N", "h_min", "h_max")
# seed kinds of a multi-start search's results: a contact-implicit search's seeds, the hybrid census's re-solves
SEARCH_KINDS = (SeedKind.SEARCH.value, CENSUS_LABEL)


@dataclass(frozen=True)
class Pair:
    """A wheel point and the point mass it is measured against (``wheel`` None: a point read alone)."""

    baseline: ProblemConfig
    wheel: ProblemConfig | None = None

    def configs(self) -> list[ProblemConfig]:
        return [self.baseline] + ([self.wheel] if self.wheel is not None else [])


def grid_signature(config: ProblemConfig) -> str:
    """What a configuration is apart from its grid: every field but N and the time-step bounds, and the
    half step's duration bounds (intervals x h), so that a finer grid of the same problem has the same."""
    n = transcription_class(config).intervals(config)
    d = {k: v for k, v in config.to_dict().items() if k not in GRID_FIELDS}
    d["duration"] = [round(n * config.h_min, 9), round(n * config.h_max, 9)]
    return json.dumps(d, sort_keys=True)


class Grader:
    """Grades cells of one dataset (see the module docstring)."""

    def __init__(self, store: DatasetStore):
        self.store = store
        self._grids: dict[str, list[Point]] = {}
        for key in store.dataset.by_key():
            point = store.point(key)
            self._grids.setdefault(grid_signature(point.config), []).append(point)

    def finer(self, point: Point) -> Point | None:
        """The same configuration on the next finer grid the dataset holds, converged, or None."""
        same = [p for p in self._grids.get(grid_signature(point.config), [])
                if p.config.N > point.config.N and p.success and p.c_et is not None]
        return min(same, key=lambda p: p.config.N) if same else None

    def point_reasons(self, point: Point) -> list[str]:
        """The checks a solved point fails (names only: counted over a cell)."""
        out = []
        converged = [a for a in point.attempts if a.get("success") and a.get("cost_of_transport") is not None]
        search = [a["cost_of_transport"] for a in converged if label_kind(a.get("seed")) in SEARCH_KINDS]
        search += [point.search_best] if point.search_best is not None else []
        chain = [a["cost_of_transport"] for a in converged if label_kind(a.get("seed")) not in SEARCH_KINDS]
        if not search:
            out.append("no multi-start search")
        elif not chain:
            out.append("no continuation-chain result beside the search")
        elif abs(min(search) - min(chain)) > SEARCH_RTOL * min(min(search), min(chain)):
            out.append(f"multi-start best and chain differ by more than {100 * SEARCH_RTOL:g} %")
        fine = self.finer(point)
        if fine is None:
            out.append("no finer grid")
        elif abs(fine.c_et - point.c_et) >= GRID_RTOL * point.c_et:
            out.append(f"moves {100 * GRID_RTOL:g} % or more on the finer grid (N {point.config.N} -> {fine.config.N})")
        costs = [p.c_et for p in self.store.rows(point.key) if p.success and p.c_et is not None]
        if len(costs) > 1 and max(costs) - min(costs) > SEARCH_RTOL * min(costs):
            out.append(f"stored solves differ by more than {100 * SEARCH_RTOL:g} %")
        return out

    def ordering_broken(self, pair: Pair, lower: list[ProblemConfig]) -> bool:
        """Whether the pair's wheel costs more than its point mass or than a wheel of ``lower`` (less regeneration)."""
        wheel = self.cost(pair.wheel) if pair.wheel is not None else None
        if wheel is None:
            return False
        bounds = [self.cost(c) for c in [pair.baseline, *lower]]
        return any(b is not None and wheel > b * (1 + ORDERING_RTOL) for b in bounds)

    def cost(self, config: ProblemConfig) -> float | None:
        p = self.store.point(config)
        return p.c_et if p is not None and p.success else None

    def grade(self, pairs: list[Pair], lower: dict[str, list[ProblemConfig]] | None = None) -> str:
        """The grade of a cell read from ``pairs``; ``lower``: wheel key -> the same wheel with less
        regeneration at the same axis value (the ordering bounds)."""
        lower = lower or {}
        configs = list({c.key(): c for p in pairs for c in p.configs()}.values())
        if not configs:
            return f"not graded: {NO_DATA} (the claim reads no point)"
        points = [self.store.point(c) for c in configs]
        absent = sum(p is None for p in points)
        unsolved = sum(p is not None and not p.success for p in points)
        if absent == len(points):
            return f"{NO_DATA}: none of its {len(points)} points is in the dataset"
        counts: Counter = Counter()
        for p in points:
            if p is not None and p.success:
                counts.update(self.point_reasons(p))
        reasons = [f"{r} ({n} of {len(points)} points)" for r, n in counts.items()]
        broken = sum(self.ordering_broken(p, lower.get(p.wheel.key(), [])) for p in pairs if p.wheel is not None)
        if broken:
            reasons.append(f"an ordering physics guarantees is broken ({broken} of {len(pairs)} pairs)")
        if absent:
            reasons.append(f"{absent} of {len(points)} points not in the dataset")
        if unsolved:
            reasons.append(f"{unsolved} of {len(points)} points did not converge")
        return SETTLED if not reasons else NOT_SETTLED + "; ".join(reasons)


def is_settled(grade: str) -> bool:
    return grade == SETTLED


def finite(x: float | None) -> bool:
    return x is not None and math.isfinite(x)
