"""A seeded multi-start ("global") search of one configuration: K seeds, each solved to convergence.

Every result is kept in the store (``search/<key>/<index>``) and the best converged one is offered as
the key's main gait. :func:`~ernie_rws.studies.seed_labels.search_seeds` draws the seeds;
:mod:`~ernie_rws.studies.optima` tells the distinct local optima apart.
"""

from __future__ import annotations

import concurrent.futures as cf
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from ..config import ProblemConfig
from ..errors import StoreError
from ..result import GaitResult
from ..transcription.seeds import Seed
from ..version import STAMP
from .execution.continuation import Solve
from .execution.runner import CONNECT_TIMEOUT
from .execution.workers import check_stamp, default_solve, format_exception, task_pool, validate_target
from .seed_labels import SearchSeed, SeedKind, search_seeds, seed_label
from .storage.records import attempt_record
from .storage.store import ResultStore


@dataclass(frozen=True)
class SearchRun:
    """What :func:`run_search` did: seeds in the search, solved now, stored before, converged now; [s]."""

    key: str
    n_seeds: int
    n_solved: int
    n_done_before: int
    n_converged: int
    elapsed: float
    errors: tuple[tuple[int, str], ...] = ()  # (seed index, traceback) of the seeds that raised; a re-run retries them


def _solve_seed(solve: Solve | None, config_dict: dict, index: int, seed: Seed, stamp: str) -> tuple[int, GaitResult]:
    """The task a worker runs: one seed solved (the configuration travels as its dict)."""
    check_stamp(stamp)
    solve = solve if solve is not None else default_solve()
    return index, solve(ProblemConfig.from_dict(config_dict), seed=seed)


def _store_seed(store: ResultStore, seed: SearchSeed, result: GaitResult) -> None:
    store.put_search(result, seed.index, seed.record())
    if result.success:
        store.offer(result, attempt_record(result, seed=seed_label(SeedKind.SEARCH, seed.index, seed.label)))


def run_search(config: ProblemConfig, K: int, store: ResultStore | str | Path, seed: int = 0,
               others: Sequence[GaitResult] = (), workers: int | None = None, scheduler: str | None = None, *,
               executor: cf.Executor | None = None, solve: Solve | None = None, progress: bool = True) -> SearchRun:
    """Solve every seed of :func:`search_seeds` and keep every result in ``store``; re-running resumes.

    A seed whose index is already stored is skipped (its stored label must be this seed's: a search
    re-run with other ``others`` or ``seed`` is refused rather than mixed). Each result goes into
    ``search/<key>/<index>`` as it arrives, and a converged one becomes the key's main gait when it is
    the cheapest the store holds (:meth:`ResultStore.offer`). Seeds run in parallel on a local process
    pool (``workers``, default the CPUs), a given ``executor``, or a Dask cluster (``scheduler``);
    the client writes the store, so workers need not see its disk. ``solve(config, seed=Seed)`` is
    the optimiser (default :func:`ernie_rws.solve.solve_gait`), picklable for a pool.
    """
    validate_target(workers, scheduler, executor)
    store = store if isinstance(store, ResultStore) else ResultStore(store)
    seeds = search_seeds(config, K, seed, others)
    t0 = time.perf_counter()
    stored = {r["index"]: r for r in store.search_records(config)}
    _refuse_other_seeds(store, config, seeds, stored)
    todo = [s for s in seeds if s.index not in stored]
    bar = tqdm(total=len(seeds), initial=len(seeds) - len(todo), desc="seeds", unit="seed", disable=not progress,
               dynamic_ncols=True)
    try:
        n_converged, errors = _solve_seeds(store, config, seeds, todo, solve, bar, (workers, scheduler, executor))
    finally:
        bar.close()
    return SearchRun(config.key(), len(seeds), len(todo) - len(errors), len(seeds) - len(todo), n_converged,
                     time.perf_counter() - t0, tuple(errors))


def _refuse_other_seeds(store: ResultStore, config: ProblemConfig, seeds: list[SearchSeed], stored: dict) -> None:
    """A stored seed whose label is not this search's: another ``seed=`` or ``others``, refused rather than mixed."""
    for s in seeds:
        if s.index in stored and stored[s.index]["seed"]["label"] != s.label:
            raise StoreError(f"{store.search_dir(config)}: seed {s.index} is stored as {stored[s.index]['seed']['label']!r}, "
                             f"this search's is {s.label!r}; allowed: the same seed= and others as the stored search, "
                             "or another store")


def _solve_seeds(store: ResultStore, config: ProblemConfig, seeds: list[SearchSeed], todo: list[SearchSeed],
                 solve: Solve | None, bar, target: tuple) -> tuple[int, list[tuple[int, str]]]:
    """Solve the seeds ``todo`` on ``target`` (workers, scheduler, executor), storing each as it arrives;
    returns how many converged and the (index, traceback) of those that raised."""
    n_converged, errors = 0, []
    by_index = {s.index: s for s in seeds}
    config_dict = config.to_dict()
    with task_pool(*target, len(todo), CONNECT_TIMEOUT) as (submit, as_completed):
        futures = {submit(_solve_seed, solve, config_dict, s.index, s.seed, STAMP): s.index for s in todo}
        for future in as_completed(list(futures)):
            try:
                index, result = future.result()
            except Exception as exc:  # noqa: BLE001 - one failing seed (or a dead worker) must not stop the others
                errors.append((futures[future], format_exception(exc)))
                continue
            _store_seed(store, by_index[index], result)
            n_converged += bool(result.success)
            bar.set_postfix(converged=n_converged, refresh=False)
            bar.update(1)
    return n_converged, errors
