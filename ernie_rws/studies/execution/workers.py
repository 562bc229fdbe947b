"""What every worker of a study shares: the code stamp it must match, the default optimiser, the pools.

A local pool's workers are spawned processes that import the package anew, so a long run started
from a checkout edited meanwhile would mix code versions in one store: every task therefore carries
the client's :data:`~ernie_rws.version.STAMP` (version and a hash of the package source) and a worker
whose own stamp differs refuses it (:func:`check_stamp`), as a Dask worker does.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import functools
import multiprocessing
import os
import socket
import traceback

import distributed

from ...errors import ClusterError, ConfigError
from ...processes import die_with_parent
from ...solve import solve_gait
from ...version import STAMP
from .continuation import Solve


def check_stamp(client_stamp: str) -> None:
    """Refuse to run a task of a client whose code stamp differs from this process's (naming both)."""
    if client_stamp != STAMP:
        raise ClusterError(f"worker {socket.gethostname()} (pid {os.getpid()}) runs ernie-rws {STAMP}, the client "
                           f"{client_stamp} (version+source hash); run every worker from the client's code")


def default_solve() -> Solve:
    """The optimiser of the studies: :func:`~ernie_rws.solve.solve_gait` waiting for compiled libraries.

    It waits for the compiled library of a new problem structure rather than solving on CasADi's
    virtual machine meanwhile: the two agree to about 1e-9, not bit for bit, and over a study's
    hundreds of solves such a difference can tip a solve into another local optimum - the kept
    results would then depend on which worker happened to solve first.
    """
    return functools.partial(solve_gait, wait=True)


def validate_target(workers: int | None, scheduler: str | None, executor: cf.Executor | None) -> None:
    """Refuse more than one of ``workers``, ``scheduler`` and ``executor``, and a bad value of either."""
    given = {name: value for name, value in (("workers", workers), ("scheduler", scheduler), ("executor", executor))
             if value is not None}
    if len(given) > 1:
        raise ConfigError("/".join(given), tuple(given.values()), "give at most one of workers, scheduler and executor")
    if workers is not None and not (isinstance(workers, int) and not isinstance(workers, bool) and workers >= 1):
        raise ConfigError("workers", workers, "a number of worker processes >= 1")
    if scheduler is not None and not isinstance(scheduler, str):
        raise ConfigError("scheduler", scheduler, "a Dask scheduler address such as 'tcp://host:8786'")


def spawn_pool(workers: int | None, n_tasks: int) -> cf.ProcessPoolExecutor:
    """A local process pool of ``workers`` (default: the CPUs, at most one per task) that die with this process.

    Spawn, not fork: the parent runs threads (a progress bar's monitor) that fork would copy mid-state.
    """
    n = min(workers or os.cpu_count() or 1, n_tasks)
    return cf.ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn"),
                                  initializer=die_with_parent, initargs=(os.getpid(),))


@contextlib.contextmanager
def task_pool(workers: int | None, scheduler: str | None, executor: cf.Executor | None, n_tasks: int,
              connect_timeout: float):
    """``(submit, as_completed)`` of a local spawn pool, a given executor, or a Dask client (independent tasks)."""
    if not n_tasks:
        yield (lambda *a: None), (lambda fs: [])
    elif scheduler is not None:
        with distributed.Client(scheduler, timeout=connect_timeout) as client:
            yield (lambda f, *a: client.submit(f, *a, pure=False)), distributed.as_completed
    elif executor is not None:
        yield executor.submit, cf.as_completed
    else:
        pool = spawn_pool(workers, n_tasks)
        clean = False
        try:
            yield pool.submit, cf.as_completed
            clean = True
        finally:
            pool.shutdown(wait=clean, cancel_futures=not clean)


def format_exception(exc: BaseException) -> str:
    """The traceback of ``exc`` as text (what a run reports of a task that raised)."""
    return "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
