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
``ernie-rws`` version is refused (:class:`ClusterError`).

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
import functools
import json
import multiprocessing
import os
import shutil
import tempfile
import time
import traceback
import uuid
from collections.abc import Callable, Sequence
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path

from ..config import ProblemConfig
from ..errors import ChainError, ClusterError, ConfigError, ErnieError, StoreError
from ..files import atomic_write
from ..processes import die_with_parent
from ..result import GaitResult
from .records import attempt_record, store_key
from .store import ResultStore

POLL_INTERVAL = 0.5  # [s] between two looks at the store (or the cluster) for the progress bar
CONNECT_TIMEOUT = 30.0  # [s] for the client to reach the scheduler
REPLY_TIMEOUT = 120.0  # [s] a chain on a Dask worker waits this long for the client to answer a read
FETCH_BATCH = 8  # points per answer to a chain's read: a gait file is ~50-100 kB, and answers go through the scheduler
QUEUE_LOOK_INTERVAL = 0.05  # [s] between two looks of the client at its queue while no message comes

Solve = Callable[..., GaitResult]  # solve(config, seed=GaitResult | None) -> GaitResult
SolveChain = Callable[[Sequence[ProblemConfig], ResultStore, Solve], object]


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

    @property
    def n_missing(self) -> int:
        """Points of the study that are not in the store after the run."""
        return self.n_points - self.n_stored


def default_solve() -> Solve:
    """The optimiser, imported on first use (so that workers import it, and tests can do without).

    It waits for the compiled library of a new problem structure rather than solving on CasADi's
    virtual machine meanwhile: the two agree to about 1e-9, not bit for bit, and over a study's
    hundreds of solves such a difference can tip a solve into another local optimum - the kept
    results would then depend on which worker happened to solve first.
    """
    from ..solve import solve_gait

    return functools.partial(solve_gait, wait=True)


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
        if todo and scheduler is not None:
            _run_on_dask(chains, todo, store, solve, solve_chain, scheduler, report, bar, keys, poll_interval)
        elif todo:
            _run_local(chains, todo, store, solve, solve_chain, workers, executor, report, bar, keys, poll_interval,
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
    if (report.errors or not report.complete) and raise_on_error:
        raise ChainError(report)
    return report


# ----------------------------------------------------------------------------- local pool


def _run_chain(solve_chain: SolveChain, chain: list[ProblemConfig], root: str, solve: Solve | None):
    """The task a local worker runs: open the store, then solve one chain into it."""
    return solve_chain(chain, ResultStore(root), solve if solve is not None else default_solve())


def _run_local(chains, todo, store, solve, solve_chain, workers, executor, report, bar, keys, poll_interval,
               pool_restarts):
    root = str(store.root.absolute())  # workers may run in another cwd
    while todo:
        pool = None
        if executor is None:
            n = min(workers or os.cpu_count() or 1, len(todo))
            # spawn, not fork: the parent runs threads (the bar's monitor) that fork would copy mid-state
            pool = cf.ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn"),
                                          initializer=die_with_parent, initargs=(os.getpid(),))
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


# ----------------------------------------------------------------------------- Dask cluster

_TIMEOUTS = (TimeoutError, asyncio.TimeoutError)  # distinct before Python 3.11


def _inbox_name(run_id: str) -> str:
    return f"ernie-rws-{run_id}"


def _reply_name(run_id: str, attempt: str) -> str:
    return f"ernie-rws-{run_id}-{attempt}"


def _run_on_dask(chains, todo, store, solve, solve_chain, scheduler, report, bar, keys, poll_interval):
    """Submit one task per chain and write the points they send into ``store`` as they arrive."""
    import cloudpickle
    from distributed import Client, Queue
    from distributed import wait as distributed_wait

    from .. import __version__

    run_id = uuid.uuid4().hex
    # the chain's functions as bytes, unpickled only on the worker: the scheduler, which deserialises
    # task graphs, needs ernie-rws but not the module of a custom solve (a test's fake, say)
    functions = cloudpickle.dumps((solve_chain, solve))
    try:
        client = Client(scheduler, timeout=CONNECT_TIMEOUT)
    except (OSError, *_TIMEOUTS) as exc:
        raise ClusterError(f"scheduler={scheduler!r}: no Dask scheduler answered within {CONNECT_TIMEOUT:g} s ({exc}); "
                           "start one with `dask scheduler` and give its address, e.g. tcp://host:8786") from None
    with client:
        inbox = Queue(_inbox_name(run_id), client=client)
        relay = _ClientRelay(store, client, run_id, report)
        futures = {}
        for i in todo:
            future = client.submit(_run_chain_on_worker, functions, [c.to_dict() for c in chains[i]], i, run_id,
                                   __version__, key=f"ernie-rws-chain-{i}-{run_id}", pure=False)
            futures[future] = i
        try:
            pending, shown = set(futures), time.monotonic()
            while pending:
                # a queue get that times out is logged as an error by the scheduler: look at the queue
                # (batch=True returns at once) and wait for the chains in between
                handled = relay.serve(inbox)
                if not handled:
                    with contextlib.suppress(*_TIMEOUTS):  # no chain finished meanwhile
                        distributed_wait(pending, timeout=QUEUE_LOOK_INTERVAL, return_when="FIRST_COMPLETED")
                for future in [f for f in pending if f.done()]:
                    pending.discard(future)
                    i = futures[future]
                    try:
                        report.chain_results[i] = future.result()
                    except Exception as exc:  # noqa: BLE001 - a bug in one chain must not stop the others
                        report.errors.append((i, _format(exc)))
                if handled or time.monotonic() - shown > poll_interval:
                    _update_bar(bar, keys, store.statuses())
                    shown = time.monotonic()
            relay.serve(inbox)  # what the last chains put before they returned
        finally:
            for future in futures:
                if not future.done():
                    future.cancel()  # interrupted: the chains stop at their next store access
            inbox.close()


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
                self.report.errors.append((message.get("chain", -1), _format(exc)))
        return len(messages)

    def handle(self, message: dict) -> None:
        from distributed import Queue

        chain, attempt = message["chain"], message["attempt"]
        if message["op"] == "get":
            if attempt not in self.known:  # every attempt starts with a read of its chain; the last to start is current
                self.known.add(attempt)
                self.attempts[chain] = attempt
            points = [self._point(key) for key in message["keys"]]
            replies = Queue(_reply_name(self.run_id, attempt), client=self.client)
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


def _run_chain_on_worker(functions: bytes, chain_dicts: list[dict], index: int, run_id: str, version: str):
    """The task a Dask worker runs: one chain against a :class:`WorkerStore` in its own temporary folder.

    ``functions`` is the pickle of ``(solve_chain, solve)``, loaded once the versions are known to match.
    """
    import socket

    import cloudpickle

    from .. import __version__

    if version != __version__:
        raise ClusterError(f"worker {socket.gethostname()} runs ernie-rws {__version__}, the client {version}; "
                           "install the client's version on every worker")
    solve_chain, solve = cloudpickle.loads(functions)
    chain = [ProblemConfig.from_dict(d) for d in chain_dicts]
    root = tempfile.mkdtemp(prefix="ernie-rws-chain-")
    channel = _WorkerChannel(run_id, index)
    try:
        store = WorkerStore(root, channel)
        store.fetch(chain)
        return solve_chain(chain, store, solve if solve is not None else default_solve())
    finally:
        channel.close()
        shutil.rmtree(root, ignore_errors=True)


class _WorkerChannel:
    """A chain attempt's end of the queues: asks the client for points, sends it the points solved."""

    def __init__(self, run_id: str, chain: int, timeout: float = REPLY_TIMEOUT):
        from distributed import Queue

        self.chain, self.attempt, self.timeout = chain, uuid.uuid4().hex, timeout
        self.replies = Queue(_reply_name(run_id, self.attempt))  # before the first request: no answer is lost
        self.outbox = Queue(_inbox_name(run_id))

    def fetch(self, keys: list[str]) -> list[dict]:
        _stop_if_cancelled(self.chain)
        self.outbox.put({"op": "get", "chain": self.chain, "attempt": self.attempt, "keys": keys})
        try:
            return self.replies.get(timeout=self.timeout)["points"]
        except _TIMEOUTS:
            raise ClusterError(f"chain {self.chain}: the client did not answer a read within {self.timeout:g} s "
                               "(is it still running?)") from None

    def send(self, record: bytes, gait: bytes | None) -> None:
        _stop_if_cancelled(self.chain)
        self.outbox.put({"op": "put", "chain": self.chain, "attempt": self.attempt, "record": record, "gait": gait})

    def close(self) -> None:
        for queue in (self.replies, self.outbox):
            with contextlib.suppress(Exception):  # the scheduler may be gone: nothing to release then
                queue.close()


def _stop_if_cancelled(chain: int) -> None:
    """Raise :class:`ClusterError` if the scheduler released this task (its client is gone)."""
    try:
        from distributed import get_worker

        worker = get_worker()
        state = worker.state.tasks[worker.get_current_task()].state
    except Exception:  # noqa: BLE001 - not in a task, or a distributed without this state: go on
        return
    if state == "cancelled":
        raise ClusterError(f"chain {chain} was cancelled (its client is gone); a re-run resumes from the store")


class WorkerStore(ResultStore):
    """The store a chain sees on a Dask worker: a private folder filled from the client's store on demand.

    ``has``, ``get``, ``record`` and ``status`` of a point not yet seen fetch it from the client
    first (its record and gait file, as stored there); every ``put`` and ``put_infeasible`` writes
    here and sends the point's record and gait file to the client. Listing methods (``keys``,
    ``records``, ``table``) see only the points this chain has read or stored.
    """

    def __init__(self, root: str | Path, channel: _WorkerChannel):
        super().__init__(root, repair=False)
        self._channel = channel
        self._seen: set[str] = set()

    def fetch(self, configs: Sequence[ProblemConfig | str]) -> None:
        """Copy the points not seen yet from the client's store (FETCH_BATCH points per request)."""
        wanted = [k for k in dict.fromkeys(store_key(c) for c in configs) if k not in self._seen]
        for start in range(0, len(wanted), FETCH_BATCH):
            batch = wanted[start:start + FETCH_BATCH]
            for point in self._channel.fetch(batch):
                key = store_key(point["key"])
                for name, path in (("record", self.record_path(key)), ("gait", self.gait_path(key))):
                    data = point[name]
                    if data is not None:
                        atomic_write(path, lambda fh, data=data: fh.write(data), binary=True)
            self._seen.update(batch)

    def has(self, config):
        self.fetch([config])
        return super().has(config)

    def get(self, config, *, infeasible: bool = False):
        self.fetch([config])
        return super().get(config, infeasible=infeasible)

    def record(self, config):
        self.fetch([config])
        return super().record(config)

    def status(self, config):
        self.fetch([config])
        return super().status(config)

    def _stored(self, record: dict) -> None:
        key = record["key"]
        self._seen.add(key)
        gait = self.gait_path(key).read_bytes() if record["has_gait"] else None
        if gait is not None and record.get("gait_sha256") is None:
            raise StoreError(f"point {key}: stored without the hash of its gait file")
        self._channel.send(self.record_path(key).read_bytes(), gait)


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
