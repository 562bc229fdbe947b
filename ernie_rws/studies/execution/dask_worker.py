"""What runs on a Dask worker: one chain against a :class:`WorkerStore`, a cache of the client's store.

See :mod:`ernie_rws.studies.execution.runner` for the protocol: the chain asks the client for stored points
and sends it every point it stores, over two :class:`distributed.Queue` (one per run, one per chain attempt).
"""

from __future__ import annotations

import asyncio
import contextlib
import shutil
import tempfile
import uuid
from collections.abc import Sequence
from pathlib import Path

import cloudpickle
import distributed

from ...config import ProblemConfig
from ...errors import ClusterError, StoreError
from ...files import atomic_write
from ..storage.records import store_key
from ..storage.store import ResultStore
from .workers import check_stamp, default_solve

REPLY_TIMEOUT = 120.0  # [s] a chain on a Dask worker waits this long for the client to answer a read
FETCH_BATCH = 8  # points per answer to a chain's read: a gait file is ~50-100 kB, and answers go through the scheduler
TIMEOUTS = (TimeoutError, asyncio.TimeoutError)  # distinct before Python 3.11


def inbox_name(run_id: str) -> str:
    """The name of a run's queue to the client."""
    return f"ernie-rws-{run_id}"


def reply_name(run_id: str, attempt: str) -> str:
    """The name of a chain attempt's queue of answers."""
    return f"ernie-rws-{run_id}-{attempt}"


def run_chain_on_worker(functions: bytes, chain_dicts: list[dict], index: int, run_id: str, version: str):
    """The task a Dask worker runs: one chain against a :class:`WorkerStore` in its own temporary folder.

    ``functions`` is the pickle of ``(solve_chain, solve)``, loaded once the versions are known to match.
    """
    check_stamp(version)
    solve_chain, solve = cloudpickle.loads(functions)
    chain = [ProblemConfig.from_dict(d) for d in chain_dicts]
    root = tempfile.mkdtemp(prefix="ernie-rws-chain-")
    channel = WorkerChannel(run_id, index)
    try:
        store = WorkerStore(root, channel)
        store.fetch(chain)
        return solve_chain(chain, store, solve if solve is not None else default_solve())
    finally:
        channel.close()
        shutil.rmtree(root, ignore_errors=True)


class WorkerChannel:
    """A chain attempt's end of the queues: asks the client for points, sends it the points solved."""

    def __init__(self, run_id: str, chain: int, timeout: float = REPLY_TIMEOUT):
        self.chain, self.attempt, self.timeout = chain, uuid.uuid4().hex, timeout
        self.replies = distributed.Queue(reply_name(run_id, self.attempt))  # before the first request: no answer is lost
        self.outbox = distributed.Queue(inbox_name(run_id))

    def fetch(self, keys: list[str]) -> list[dict]:
        stop_if_cancelled(self.chain)
        self.outbox.put({"op": "get", "chain": self.chain, "attempt": self.attempt, "keys": keys})
        try:
            return self.replies.get(timeout=self.timeout)["points"]
        except TIMEOUTS:
            raise ClusterError(f"chain {self.chain}: the client did not answer a read within {self.timeout:g} s "
                               "(is it still running?)") from None

    def send(self, record: bytes, gait: bytes | None) -> None:
        stop_if_cancelled(self.chain)
        self.outbox.put({"op": "put", "chain": self.chain, "attempt": self.attempt, "record": record, "gait": gait})

    def close(self) -> None:
        for queue in (self.replies, self.outbox):
            with contextlib.suppress(Exception):  # the scheduler may be gone: nothing to release then
                queue.close()


def stop_if_cancelled(chain: int) -> None:
    """Raise :class:`ClusterError` if the scheduler released this task (its client is gone)."""
    try:
        worker = distributed.get_worker()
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

    def __init__(self, root: str | Path, channel: WorkerChannel):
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
