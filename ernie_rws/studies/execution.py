"""Running a study: independent continuation chains in parallel, each worker writing to the store.

A *chain* is an ordered list of configurations solved with continuation (each seeded from its
converged predecessor); a *study* is a list of independent chains. :func:`run_chains` submits one
task per unfinished chain to a :mod:`concurrent.futures` executor - a local process pool by default,
or a Dask distributed cluster given its scheduler address - and shows a progress bar fed by polling
the store. Each task opens the store itself and stores every point as soon as it is solved, so a
worker that dies loses only its point in flight; a re-run skips every stored point.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import time
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path

from ..config import ProblemConfig
from ..errors import ConfigError, ErnieError
from ..result import GaitResult
from .store import ResultStore, attempt_record

POLL_INTERVAL = 0.5  # [s] between two looks at the store for the progress bar

Solve = Callable[..., GaitResult]  # solve(config, seed=GaitResult | None) -> GaitResult
SolveChain = Callable[[Sequence[ProblemConfig], ResultStore, Solve], object]


class ChainError(ErnieError, RuntimeError):
    """One or more chains raised (a bug, or a worker that died); every finished point is stored.

    ``report`` is the :class:`RunReport` of the run, ``report.errors`` the chains' tracebacks.
    """

    def __init__(self, report: RunReport):
        self.report = report
        first = report.errors[0]
        super().__init__(f"{len(report.errors)} of {report.n_chains} chains failed; first, chain {first[0]}:\n{first[1]}"
                         f"\n{report.n_stored} of {report.n_points} points are stored; re-run to resume")


@dataclass
class RunReport:
    """What a run did. Counts are of unique configurations; elapsed in [s]."""

    n_chains: int
    n_points: int
    n_done_before: int
    n_solved: int = 0  # converged and stored in this run
    n_infeasible: int = 0  # stored as infeasible in this run
    n_stored: int = 0  # stored after the run (converged or infeasible)
    n_failed: int = 0  # infeasible after the run, all runs together
    elapsed: float = 0.0
    pool_restarts: int = 0  # local pools replaced after a worker died
    chain_results: list = field(default_factory=list)  # what each submitted chain returned (None if it raised)
    errors: list[tuple[int, str]] = field(default_factory=list)  # (chain index, traceback)

    @property
    def complete(self) -> bool:
        return self.n_stored == self.n_points


def default_solve() -> Solve:
    """The optimiser, imported on first use (so that workers import it, and tests can do without)."""
    from ..solve import solve_gait

    return solve_gait


def seed_label(seed: GaitResult | None) -> str:
    """How an attempt was seeded: ``"built-in"`` or ``"previous:<key>"`` (its converged predecessor)."""
    return "built-in" if seed is None else f"previous:{seed.config.key()}"


def solve_chain(chain: Sequence[ProblemConfig], store: ResultStore, solve: Solve) -> list[dict]:
    """Solve a chain in order with continuation; the default ``solve_chain`` of :func:`run_chains`.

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
            record = store.record(config)
            if record is None:  # gait file written, record not yet: the gait file is the truth
                stored = store.get(config, infeasible=True)
                converged, status = bool(stored.success), stored.status
            else:
                converged, status = bool(record["success"]), record["status"]
            if converged:
                seed, seed_config = None, config
            outcomes.append({"key": key, "outcome": "skipped", "status": status})
            continue
        if seed is None and seed_config is not None:
            seed = store.get(seed_config)
        result = solve(config, seed=seed)
        attempts = [attempt_record(result, seed=seed_label(seed))]
        if result.success:
            store.put(result, attempts=attempts)
            seed, seed_config = result, None
            outcomes.append({"key": key, "outcome": "solved", "status": result.status})
        else:
            store.put_infeasible(config, result.status, last_iterate=result, attempts=attempts)
            outcomes.append({"key": key, "outcome": "infeasible", "status": result.status})
    return outcomes


def _run_chain(solve_chain: SolveChain, chain: list[ProblemConfig], root: str, solve: Solve | None):
    """The task a worker runs: open the store, then solve one chain into it."""
    return solve_chain(chain, ResultStore(root), solve if solve is not None else default_solve())


def run_chains(chains: Sequence[Sequence[ProblemConfig]], store: ResultStore | str | Path, *,
               solve: Solve | None = None, solve_chain: SolveChain = solve_chain, workers: int | None = None,
               scheduler: str | None = None, executor: cf.Executor | None = None, progress: bool = True,
               poll_interval: float = POLL_INTERVAL, pool_restarts: int = 2, raise_on_error: bool = True,
               skip_stored: bool = True) -> RunReport:
    """Run a study's chains in parallel into ``store``; re-running resumes point by point.

    chains: independent chains, each an ordered list of configurations (see :func:`solve_chain`).
    solve: ``solve(config, seed=...) -> GaitResult``, picklable (a top-level function); default
        :func:`ernie_rws.solve.solve_gait`, imported in the workers.
    solve_chain: ``solve_chain(chain, store, solve)``, run once per chain in a worker; replace it to
        change the continuation (seeding, retries). Picklable.
    workers: size of the local process pool (default: the number of CPUs, at most one per chain).
    scheduler: address of a Dask distributed scheduler (``"tcp://host:port"``) to run on instead.
    executor: any :class:`concurrent.futures.Executor` to run on instead (not shut down here).
    progress: show a tqdm bar on stderr: points done, failed (infeasible), time left.
    poll_interval: seconds between two looks at the store for the bar [s].
    pool_restarts: how many times a local pool broken by a dying worker is replaced, its unfinished
        chains resubmitted (they resume from the store). A Dask cluster retries on its own.
    raise_on_error: raise :class:`ChainError` after the run if a chain raised; else only report it.
    skip_stored: do not submit a chain whose points are all stored (False for a pass that revisits
        stored points, such as :func:`ernie_rws.studies.sweep.baseline_chain`).

    Chains whose points are all stored are not submitted. A chain that raises does not stop the
    others; what it stored before is kept. A worker that dies loses only its point in flight.
    """
    given = {name: value for name, value in (("workers", workers), ("scheduler", scheduler), ("executor", executor))
             if value is not None}
    if len(given) > 1:
        raise ConfigError("/".join(given), tuple(given.values()), "give at most one of workers, scheduler and executor")
    if workers is not None and not (isinstance(workers, int) and not isinstance(workers, bool) and workers >= 1):
        raise ConfigError("workers", workers, "a number of worker processes >= 1")
    if not (isinstance(pool_restarts, int) and pool_restarts >= 0):
        raise ConfigError("pool_restarts", pool_restarts, "a number of restarts >= 0")
    if scheduler is not None and not isinstance(scheduler, str):
        raise ConfigError("scheduler", scheduler, "a Dask scheduler address such as 'tcp://host:8786'")
    store = store if isinstance(store, ResultStore) else ResultStore(store)
    chains = [list(chain) for chain in chains]
    keys = {config.key() for chain in chains for config in chain}
    t0 = time.perf_counter()

    before = store.statuses()
    report = RunReport(n_chains=len(chains), n_points=len(keys), n_done_before=len(keys & before.keys()))
    todo = [i for i, chain in enumerate(chains) if not (skip_stored and all(store.has(config) for config in chain))]
    report.chain_results = [None] * len(chains)

    bar = _progress_bar(report, progress)
    _update_bar(bar, keys, before)
    try:
        if todo:
            _run(chains, todo, store, solve, solve_chain, workers, scheduler, executor, report, bar, keys, poll_interval,
                 pool_restarts)
    finally:
        after = store.statuses()
        _update_bar(bar, keys, after)
        bar.close()
    stored = {k: ok for k, ok in after.items() if k in keys}
    report.n_stored = len(stored)
    report.n_failed = sum(not ok for ok in stored.values())
    new = {k: ok for k, ok in stored.items() if k not in before}
    report.n_solved = sum(new.values())
    report.n_infeasible = len(new) - report.n_solved
    report.elapsed = time.perf_counter() - t0
    if report.errors and raise_on_error:
        raise ChainError(report)
    return report


def _run(chains, todo, store, solve, solve_chain, workers, scheduler, executor, report, bar, keys, poll_interval,
         pool_restarts):
    client = None
    if scheduler is not None:
        from distributed import Client

        client = Client(scheduler)
        executor = client.get_executor(pure=False)  # every run solves afresh; no cached results
    root = str(store.root.absolute())  # workers may run elsewhere (another cwd, another machine)
    try:
        while todo:
            pool = None
            if executor is None:
                n = min(workers or os.cpu_count() or 1, len(todo))
                # spawn, not fork: the parent runs threads (the bar's monitor) that fork would copy mid-state
                pool = cf.ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn"))
            broken, clean = [], False
            try:
                futures = {(executor or pool).submit(_run_chain, solve_chain, chains[i], root, solve): i for i in todo}
                pending = set(futures)
                while pending:
                    done, pending = cf.wait(pending, timeout=poll_interval, return_when=cf.FIRST_COMPLETED)
                    for future in done:
                        i = futures[future]
                        try:
                            report.chain_results[i] = future.result()
                        except BrokenProcessPool as exc:
                            # a worker died (OOM, segfault, kill) and the pool took every running chain with it
                            if pool is not None and report.pool_restarts < pool_restarts:
                                broken.append(i)
                            else:
                                report.errors.append((i, _format(exc)))
                        except Exception as exc:  # noqa: BLE001 - a bug in one chain must not stop the others
                            report.errors.append((i, _format(exc)))
                    _update_bar(bar, keys, store.statuses())
                clean = True
            finally:
                if pool is not None:
                    pool.shutdown(wait=clean, cancel_futures=not clean)
            if broken:
                report.pool_restarts += 1  # a fresh pool resumes the chains from the store
            todo = sorted(broken)
    finally:
        if client is not None:
            executor.shutdown(wait=True)
            client.close()


def _format(exc: BaseException) -> str:
    return "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))


def _progress_bar(report: RunReport, enabled: bool):
    from tqdm import tqdm  # not tqdm.auto: its notebook bar needs ipywidgets

    bar = tqdm(total=report.n_points, initial=report.n_done_before, desc="points", unit="pt",
               disable=not enabled, dynamic_ncols=True)
    return bar


def _update_bar(bar, keys: set[str], statuses: dict[str, bool]) -> None:
    done = [ok for k, ok in statuses.items() if k in keys]
    failed = sum(not ok for ok in done)
    if failed != getattr(bar, "_failed", None):
        bar._failed = failed
        bar.set_postfix(failed=failed, refresh=len(done) == bar.n)
    if len(done) != bar.n:
        bar.update(len(done) - bar.n)
