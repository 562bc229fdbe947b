"""The headline configurations searched (issue 10, items 5 and 8): the plan and its run.

The plan: the 10 kg point mass and the 10 kg wheel at eta_neg 0, 0.5 and 1, each at the optimal
gait (speed and step free), at v* 0.18, and at d_s/l 1.0 and 1.25 (speed free), searched with
:data:`~ernie_rws.studies.seed_labels.SEARCH_SEEDS` seeds; the quick mode (CI) runs N = 30, a few
seeds, and only the optimal gait and v* 0.18. Each rate rule of eq. (14) has its own plan (``rate_rule``;
the configurations, hence keys, differ in it): the census of local optima under both energies.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..config import ProblemConfig
from ..errors import ConfigError
from ..result import GaitResult
from .optima import SearchSummary, search_summary
from .paper import FIG6_SPEED, QUICK_N, REGENS, case_label, point_mass, wheel
from .search import SearchRun, run_search
from .seed_labels import SEARCH_SEEDS
from .storage.store import ResultStore

QUICK_SEEDS = 4  # seeds per configuration in quick mode
# the cases of the search: label -> the fields that fix the gait (None: free)
CASES = (
    ("optimal", {"speed": None, "step_length": None}),
    (f"v* {FIG6_SPEED}", {"speed": FIG6_SPEED, "step_length": None}),
    ("d_s/l 1.0", {"speed": None, "step_length": 1.0}),
    ("d_s/l 1.25", {"speed": None, "step_length": 1.25}),
)
QUICK_CASES = 2  # quick mode: the first two cases only


@dataclass(frozen=True)
class SearchCase:
    """One searched configuration: its case (gait), its variant label, the configuration, its seeds."""

    case: str
    label: str
    config: ProblemConfig
    seeds: int


def headline_search_configs(quick: bool = False, rate_rule: str = "trapezoid") -> list[SearchCase]:
    """The searched configurations, case by case, the point mass first and the wheels by rising eta_neg,
    optimised under ``rate_rule``.

    That order matters: :func:`run_headline_search` seeds each variant from the best optima of the
    variants before it in the same case.
    """
    kw = {"rate_rule": rate_rule, **({"N": QUICK_N} if quick else {})}
    seeds = QUICK_SEEDS if quick else SEARCH_SEEDS
    out = []
    for case, fixed in CASES[:QUICK_CASES] if quick else CASES:
        for config in [point_mass(10.0, **fixed, **kw)] + [wheel(10.0, r, **fixed, **kw) for r in REGENS]:
            out.append(SearchCase(case, case_label(config), config, seeds))
    return out


def best_search_result(store: ResultStore, config: ProblemConfig) -> GaitResult | None:
    """The cheapest converged result of a configuration's stored search, or None."""
    summary = search_summary(store, config)
    return None if summary.best_index is None else store.search_result(config, summary.best_index)


def run_headline_search(store: ResultStore | str | Path, quick: bool = False, workers: int | None = None,
                        scheduler: str | None = None, progress: bool = True, solve=None, executor=None,
                        seeds: int | None = None, rate_rule: str = "trapezoid",
                        cases: tuple[str, ...] | None = None) -> list[SearchRun]:
    """Search every headline configuration (optimised under ``rate_rule``; of ``cases`` only, by their
    labels in :data:`CASES`, when given) into ``store``; re-running resumes.

    Within a case each variant is also seeded (after the built-in seed) from the best optimum found
    for each variant before it (the point mass's with the wheel idling, lower regenerations' as they
    are), so that the orderings physics guarantees (a wheel no dearer than the point mass, no dearer
    at more regeneration) can hold for the searches' best results. ``solve`` and ``executor`` as in
    :func:`~ernie_rws.studies.search.run_search`; ``seeds``: seeds per configuration instead of the
    plan's (the first K seeds of a search do not depend on K, so a later run with more resumes it).
    """
    labels = [label for label, _ in (CASES[:QUICK_CASES] if quick else CASES)]
    if cases is not None and (not cases or any(c not in labels for c in cases)):
        raise ConfigError("cases", cases, f"labels of the {'quick ' if quick else ''}search plan's cases: {labels}")
    store = store if isinstance(store, ResultStore) else ResultStore(store)
    runs, done = [], {}
    for item in headline_search_configs(quick, rate_rule):
        if cases is not None and item.case not in cases:
            continue
        others = [r for r in (best_search_result(store, c) for c in done.get(item.case, [])) if r is not None]
        runs.append(run_search(item.config, seeds or item.seeds, store, others=others, workers=workers, scheduler=scheduler,
                               executor=executor, progress=progress, solve=solve))
        done.setdefault(item.case, []).append(item.config)
    return runs


def by_case(quick: bool, rate_rule: str = "trapezoid") -> dict[str, list[SearchCase]]:
    """The searched configurations grouped by case, in the plan's order."""
    cases: dict[str, list[SearchCase]] = {}
    for item in headline_search_configs(quick, rate_rule):
        cases.setdefault(item.case, []).append(item)
    return cases


def summaries(store: ResultStore | str | Path, quick: bool = False,
              rate_rule: str = "trapezoid") -> dict[tuple[str, str], SearchSummary]:
    """``(case, variant) -> SearchSummary`` of every headline configuration (what the section shows)."""
    store = store if isinstance(store, ResultStore) else ResultStore(store)
    return {(i.case, i.label): search_summary(store, i.config) for i in headline_search_configs(quick, rate_rule)}
