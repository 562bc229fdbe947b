"""Running a study: independent continuation chains in parallel, every solved point into the store.

A *chain* is an ordered list of configurations solved with continuation (each seeded from its
converged predecessor); a *study* is a list of independent chains. :func:`run_chains` submits one
task per unfinished chain - to a local process pool by default, to any :mod:`concurrent.futures`
executor, or to a Dask distributed cluster given its scheduler address - and shows a progress bar
fed by the store. A re-run skips every stored point.

Local process pool (and a given executor): each task opens the store by its path and stores every
point as soon as it is solved, so a worker that dies loses only its point in flight. Pool workers
die with the process that started them (Linux ``prctl(PR_SET_PDEATHSIG)``, and a watchdog thread on
``os.getppid()`` everywhere), so a client killed with SIGKILL leaves no worker behind.

Dask cluster: the workers need not see the client's disk. A chain runs on one worker, with its
continuation, against a :class:`WorkerStore` - a private store in the worker's temporary directory
that is a cache of the client's: a point the chain reads is fetched from the client on first use
(the chain's own points in one request at its start), and every point the chain stores goes back to
the client as its gait file's bytes and its record's JSON, the client writing it into the store as
it arrives (:meth:`ResultStore.put_files`: atomic, checked against the record's SHA-256). Nothing of
the project is pickled across machines except the chain's functions, by reference; configurations
travel as :meth:`ProblemConfig.to_dict`, points as the gait-file format. A worker with another
``ernie-rws`` stamp (version and source hash, :data:`ernie_rws.version.STAMP`) is refused
(:class:`ClusterError`), and so is a local pool worker that imported other code than the client.

Why a :class:`distributed.Queue` rather than per-point futures: a chain is one task (its points are
sequential, and ``solve_chain`` is a plain function of the whole chain), so its points come into
being inside a running task, which cannot hand back several futures as it goes but can put messages
on a queue that the client reads as they arrive; and a chain must also *ask* the client for stored
points, which a future cannot. One queue per run carries the workers' messages to the client
(``get`` points, ``put`` a point); one queue per chain attempt carries the client's answers. A gait
file is tens of kB, which the scheduler relays without strain at a study's pace (a point every few
seconds); a pub/sub topic would drop messages while the client is busy, a queue keeps them.

Failures on Dask: a worker that dies (SIGKILL, OOM, a lost machine) loses its point in flight: the
scheduler reschedules the chain on another worker, and that new attempt asks the client for the
chain's points, so it resumes where the store stands; messages from a superseded attempt are
ignored, so no point is written by two attempts. A client killed mid-run keeps every point it
wrote; the scheduler cancels its chains, which stop at their next store access (their worker goes
back to idle), and a re-run resumes.

Every run counts what reached the store: a run whose points did not all get there raises
:class:`ChainError` naming how many are missing (unless ``raise_on_error=False``).
"""

from __future__ import annotations

import asyncio
import concurrent.futures as cf
import contextlib
import json
import time
import uuid
from collections.abc import Callable, Sequence
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path

import cloudpickle
import distributed
from tqdm import tqdm  # not tqdm.auto: its notebook bar needs ipywidgets

from ...config import ProblemConfig
from ...errors import ChainError, ClusterError, ConfigError, ErnieError
from ...version import STAMP
from ..storage.store import ResultStore
from .continuation import Solve, solve_chain
from .dask_worker import inbox_name, reply_name, run_chain_on_worker
from .workers import check_stamp, default_solve, format_exception, spawn_pool, validate_target

POLL_INTERVAL = 0.5  # [s] between two looks at the store (or the cluster) for the progress bar
CONNECT_TIMEOUT = 30.0  # [s] for the client to reach the scheduler
QUEUE_LOOK_INTERVAL = 0.05  # [s] between two looks of the client at its queue while no message comes

SolveChain = Callable[[Sequence[ProblemConfig], ResultStore, Solve], object]
_TIMEOUTS = (TimeoutError, asyncio.TimeoutError)  # distinct before Python 3.11

__all__ = ["CONNECT_TIMEOUT", "ChainError", "RunReport", "default_solve", "run_chains", "solve_chain"]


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
    passes: list[tuple[str, float]] = field(default_factory=list)  # (pass, wall time [s]) of a run of several passes

    @property
    def complete(self) -> bool:
        return self.n_stored == self.n_points

    @property
    def n_missing(self) -> int:
        """Points of the study that are not in the store after the run."""
        return self.n_points - self.n_stored

    def absorb(self, later: RunReport) -> None:
        """Add a later pass over the same store: its new points (those not stored before it), what it
        solved, its chains, its errors and its time; a pass that revisits stored points adds only its work."""
        self.n_chains += later.n_chains  # so that "k of n chains failed" counts the chains of every pass
        self.n_points += later.n_points - later.n_done_before
        self.n_stored += later.n_stored - later.n_done_before
        self.n_solved += later.n_solved
        self.n_infeasible += later.n_infeasible
        self.elapsed += later.elapsed
        self.pool_restarts += later.pool_restarts
        self.errors += later.errors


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
        change the continuation (seeding, retries). Picklable. On Dask, ``store`` is a
        :class:`WorkerStore`: read points by configuration or key (``has, get, record, status``).
    workers: size of the local process pool (default: the number of CPUs, at most one per chain).
    scheduler: address of a Dask distributed scheduler (``"tcp://host:port"``) to run on instead;
        its workers need the same ``ernie-rws`` version, not the client's disk.
    executor: any :class:`concurrent.futures.Executor` to run on instead (not shut down here); its
        workers must see the store's folder.
    progress: show a tqdm bar on stderr: points done, failed (infeasible), time left.
    poll_interval: seconds between two looks at the store (or the cluster) for the bar [s].
    pool_restarts: how many times a local pool broken by a dying worker is replaced, its unfinished
        chains resubmitted (they resume from the store). A Dask cluster reschedules on its own.
    raise_on_error: raise :class:`ChainError` after the run if a chain raised or a point of the
        study is not in the store; else only report it.
    skip_stored: do not submit a chain whose points are all stored (False for a pass that revisits
        stored points, such as :func:`ernie_rws.studies.ordering.ordering_pass`).

    Chains whose points are all stored are not submitted. A chain that raises does not stop the
    others; what it stored before is kept. A worker that dies loses only its point in flight.
    """
    validate_target(workers, scheduler, executor)
    if not (isinstance(pool_restarts, int) and pool_restarts >= 0):
        raise ConfigError("pool_restarts", pool_restarts, "a number of restarts >= 0")
    store = store if isinstance(store, ResultStore) else ResultStore(store)
    run = _Run([list(chain) for chain in chains], store, solve, solve_chain, poll_interval, progress)
    todo = [i for i, chain in enumerate(run.chains) if not (skip_stored and all(store.has(config) for config in chain))]
    try:
        if todo and scheduler is not None:
            run.on_dask(todo, scheduler)
        elif todo:
            run.local(todo, workers, executor, pool_restarts)
    finally:
        run.finish()
    if (run.report.errors or not run.report.complete) and raise_on_error:
        raise ChainError(run.report)
    return run.report


def _run_chain(solve_chain: SolveChain, chain: list[ProblemConfig], root: str, solve: Solve | None, stamp: str):
    """The task a local worker runs: check the client's code stamp, open the store, solve one chain into it."""
    check_stamp(stamp)
    return solve_chain(chain, ResultStore(root), solve if solve is not None else default_solve())


class _Run:
    """One run of :func:`run_chains`: its chains and store, the report it fills in, the progress bar."""

    def __init__(self, chains: list[list[ProblemConfig]], store: ResultStore, solve: Solve | None, solve_chain: SolveChain,
                 poll_interval: float, progress: bool):
        self.chains, self.store, self.solve, self.solve_chain = chains, store, solve, solve_chain
        self.poll_interval = poll_interval
        self.keys = {config.key() for chain in chains for config in chain}
        self.t0 = time.perf_counter()
        self.before = store.statuses()
        self.report = RunReport(n_chains=len(chains), n_points=len(self.keys), n_done_before=len(self.keys & self.before.keys()))
        self.report.chain_results = [None] * len(chains)
        self.bar = tqdm(total=self.report.n_points, initial=self.report.n_done_before, desc="points", unit="pt",
                        disable=not progress, dynamic_ncols=True)
        self.failed: int | None = None  # infeasible points shown on the bar
        self.update_bar(self.before)

    def update_bar(self, statuses: dict[str, bool] | None = None) -> None:
        """Show the points of this run that are stored, and how many of them are infeasible."""
        statuses = self.store.statuses() if statuses is None else statuses
        done = [ok for k, ok in statuses.items() if k in self.keys]
        failed = sum(not ok for ok in done)
        if failed != self.failed:
            self.failed = failed
            self.bar.set_postfix(failed=failed, refresh=len(done) == self.bar.n)
        if len(done) != self.bar.n:
            self.bar.update(len(done) - self.bar.n)

    def finish(self) -> None:
        """Count what reached the store (this run's points: solved, infeasible, missing) and close the bar."""
        after = self.store.statuses()
        self.update_bar(after)
        self.bar.close()
        report = self.report
        stored = {k: ok for k, ok in after.items() if k in self.keys}
        report.n_stored = len(stored)
        report.n_failed = sum(not ok for ok in stored.values())
        new = {k: ok for k, ok in stored.items() if k not in self.before}
        report.n_solved = sum(new.values())
        report.n_infeasible = len(new) - report.n_solved
        report.elapsed = time.perf_counter() - self.t0

    # -- local pool -----------------------------------------------------------------------------
    def local(self, todo: list[int], workers: int | None, executor: cf.Executor | None, pool_restarts: int) -> None:
        """Run the chains ``todo`` on a local pool (replaced up to ``pool_restarts`` times) or ``executor``."""
        root = str(self.store.root.absolute())  # workers may run in another cwd
        while todo:
            pool = spawn_pool(workers, len(todo)) if executor is None else None
            clean = False
            try:
                futures = {(executor or pool).submit(_run_chain, self.solve_chain, self.chains[i], root, self.solve, STAMP): i
                           for i in todo}
                broken = self._collect_local(futures, restartable=pool is not None and self.report.pool_restarts < pool_restarts)
                clean = True
            finally:
                if pool is not None:
                    pool.shutdown(wait=clean, cancel_futures=not clean)
            if broken:
                self.report.pool_restarts += 1  # a fresh pool resumes the chains from the store
            todo = sorted(broken)

    def _collect_local(self, futures: dict, restartable: bool) -> list[int]:
        """Wait for every chain; returns those a dying worker took with it (to resubmit when ``restartable``)."""
        broken, pending = [], set(futures)
        while pending:
            done, pending = cf.wait(pending, timeout=self.poll_interval, return_when=cf.FIRST_COMPLETED)
            for future in done:
                i = futures[future]
                try:
                    self.report.chain_results[i] = future.result()
                except BrokenProcessPool as exc:
                    # a worker died (OOM, segfault, kill) and the pool took every running chain with it
                    if restartable:
                        broken.append(i)
                    else:
                        self.report.errors.append((i, format_exception(exc)))
                except Exception as exc:  # noqa: BLE001 - a bug in one chain must not stop the others
                    self.report.errors.append((i, format_exception(exc)))
            self.update_bar()
        return broken

    # -- Dask cluster ---------------------------------------------------------------------------
    def on_dask(self, todo: list[int], scheduler: str) -> None:
        """Submit one task per chain and write the points they send into the store as they arrive."""
        run_id = uuid.uuid4().hex
        # the chain's functions as bytes, unpickled only on the worker: the scheduler, which deserialises
        # task graphs, needs ernie-rws but not the module of a custom solve (a test's fake, say)
        functions = cloudpickle.dumps((self.solve_chain, self.solve))
        try:
            client = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT)
        except (OSError, *_TIMEOUTS) as exc:
            raise ClusterError(f"scheduler={scheduler!r}: no Dask scheduler answered within {CONNECT_TIMEOUT:g} s ({exc}); "
                               "start one with `dask scheduler` and give its address, e.g. tcp://host:8786") from None
        with client:
            inbox = distributed.Queue(inbox_name(run_id), client=client)
            relay = _ClientRelay(self.store, client, run_id, self.report)
            futures = {client.submit(run_chain_on_worker, functions, [c.to_dict() for c in self.chains[i]], i, run_id,
                                     STAMP, key=f"ernie-rws-chain-{i}-{run_id}", pure=False): i for i in todo}
            try:
                self._serve(futures, relay, inbox)
            finally:
                for future in futures:
                    if not future.done():
                        future.cancel()  # interrupted: the chains stop at their next store access
                inbox.close()

    def _serve(self, futures: dict, relay: _ClientRelay, inbox) -> None:
        """Answer the chains' messages and collect their results until every chain has returned."""
        pending, shown = set(futures), time.monotonic()
        while pending:
            # a queue get that times out is logged as an error by the scheduler: look at the queue
            # (batch=True returns at once) and wait for the chains in between
            handled = relay.serve(inbox)
            if not handled:
                with contextlib.suppress(*_TIMEOUTS):  # no chain finished meanwhile
                    distributed.wait(pending, timeout=QUEUE_LOOK_INTERVAL, return_when="FIRST_COMPLETED")
            for future in [f for f in pending if f.done()]:
                pending.discard(future)
                i = futures[future]
                try:
                    self.report.chain_results[i] = future.result()
                except Exception as exc:  # noqa: BLE001 - a bug in one chain must not stop the others
                    self.report.errors.append((i, format_exception(exc)))
            if handled or time.monotonic() - shown > self.poll_interval:
                self.update_bar()
                shown = time.monotonic()
        relay.serve(inbox)  # what the last chains put before they returned


class _ClientRelay:
    """The client's end: answers the chains' reads from the store and writes the points they send."""

    def __init__(self, store: ResultStore, client, run_id: str, report: RunReport):
        self.store, self.client, self.run_id, self.report = store, client, run_id, report
        self.attempts: dict[int, str] = {}  # chain -> its latest attempt (a rescheduled chain starts another)
        self.known: set[str] = set()  # every attempt seen

    def serve(self, inbox) -> int:
        """Handle every waiting message (without waiting); returns how many there were."""
        messages = inbox.get(batch=True)
        for message in messages:
            try:
                self.handle(message)
            except ErnieError as exc:  # a point damaged on its way: that chain's error, the others go on
                self.report.errors.append((message.get("chain", -1), format_exception(exc)))
        return len(messages)

    def handle(self, message: dict) -> None:
        chain, attempt = message["chain"], message["attempt"]
        if message["op"] == "get":
            if attempt not in self.known:  # every attempt starts with a read of its chain; the last to start is current
                self.known.add(attempt)
                self.attempts[chain] = attempt
            points = [self._point(key) for key in message["keys"]]
            replies = distributed.Queue(reply_name(self.run_id, attempt), client=self.client)
            replies.put({"points": points})
            replies.close()
        elif message["op"] == "put":
            if self.attempts.get(chain) != attempt:
                return  # a superseded attempt (its worker was given up on): the new one stores the point
            record = json.loads(message["record"])
            self.store.put_files(record, message["gait"])
        else:
            raise ClusterError(f"message op={message['op']!r} from chain {chain}; allowed: 'get', 'put'")

    def _point(self, key: str) -> dict:
        """A stored point as raw file contents: the record's JSON text and the gait file's bytes (or None)."""
        point = {"key": key, "record": None, "gait": None}
        for name, path in (("record", self.store.record_path(key)), ("gait", self.store.gait_path(key))):
            try:
                point[name] = path.read_bytes()
            except FileNotFoundError:
                pass
        return point
