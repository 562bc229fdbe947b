"""A results store: one gait file per solved problem, one record per configuration, one index table.

Layout of a store folder::

    gaits/<key>.npz     the gait (load_gait); for an infeasible point, its last iterate if one was kept
    records/<key>.json  the point's record: configuration, status, every attempt, timestamp, and the
                        SHA-256 of its gait file (``gait_sha256``; absent in stores written before it)
                        and the stamp of the code that wrote it (``code``, likewise)
    index.csv           one row per configuration: flattened config, summary() figures, status, attempts
    .lock               the lock every writer holds (filelock)
    damaged/<stamp>/    files :meth:`ResultStore.repair_damage` moved aside (never deleted)
    search/<key>/<i>.npz, <i>.json
                        a multi-start search of one configuration (:mod:`ernie_rws.studies.search`):
                        every seed's result (converged or not) and its record (seed index, label and
                        parameters, status, cost, SHA-256 of the gait file); the best converged one is
                        also the key's main gait above when it is the cheapest the store knows

``<key>`` is :meth:`ProblemConfig.key`. The gait and record files are the truth; ``index.csv`` is
derived from them and rebuilt by :meth:`ResultStore.reindex` whenever it misses one (a writer killed
between its writes). Every file is written atomically (temporary file in the same folder, fsync,
``os.replace``), and a writer holds the lock for the whole of a put, so a SIGKILL at any moment
loses at most the put in progress and never leaves a partial file under a final name. Readers take
no lock: they see each file either before or after a write, never in between.

Damage after the fact (a truncated copy, a full disk, bit rot) is found by :meth:`ResultStore.check`,
which compares every gait file with the hash in its record (``ernie-rws store check DIR``);
:meth:`ResultStore.repair_damage` moves damaged files aside so that a re-run re-solves those points.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import time
from datetime import datetime, timezone
from pathlib import Path

import filelock
import pandas as pd

from ...config import ProblemConfig
from ...errors import GaitFileError, StoreError
from ...files import atomic_write, file_sha256
from ...result import GaitResult, load_gait, save_gait
from ...result import json_default as json_default
from .integrity import CheckReport, check_store, repair_damage
from .records import (
    DIAGNOSTICS,
    GAITS_DIR,
    INDEX_NAME,
    LOCK_NAME,
    LOCK_TIMEOUT,
    RECORDS_DIR,
    SEARCH_DIR,
    STALE_TEMP_AGE,
    attempt_record,
    index_row,
    is_finite,
    keys_in,
    point_record,
    rows_to_csv,
    search_record,
    standard_columns,
    store_key,
)

__all__ = ["INDEX_NAME", "CheckReport", "ResultStore", "atomic_write", "attempt_record", "file_sha256"]


class ResultStore:
    """A folder of solved gait problems keyed by :meth:`ProblemConfig.key` (see the module docstring).

    Opening a store creates the folder if needed and, with ``repair=True``, rebuilds the index when
    it misses a record or a gait file. Safe to share between processes and machines that see one
    file system with working ``flock``. Pickles as its path, so it can be handed to workers.
    """

    def __init__(self, root: str | Path, *, repair: bool = True, lock_timeout: float = LOCK_TIMEOUT):
        self.root = Path(root)
        self.lock_timeout = lock_timeout
        self.gaits_dir = self.root / GAITS_DIR
        self.records_dir = self.root / RECORDS_DIR
        self.index_path = self.root / INDEX_NAME
        for folder in (self.gaits_dir, self.records_dir):
            folder.mkdir(parents=True, exist_ok=True)
        self._lock = filelock.FileLock(str(self.root / LOCK_NAME), timeout=lock_timeout)
        if repair and not self.is_consistent():
            self.repair()

    def __repr__(self) -> str:
        return f"ResultStore({str(self.root)!r})"

    def __reduce__(self):
        return (type(self), (str(self.root),), None)

    # -- paths -------------------------------------------------------------------------------
    def gait_path(self, config: ProblemConfig | str) -> Path:
        return self.gaits_dir / f"{store_key(config)}.npz"

    def record_path(self, config: ProblemConfig | str) -> Path:
        return self.records_dir / f"{store_key(config)}.json"

    # -- reading -------------------------------------------------------------------------------
    def has(self, config: ProblemConfig | str) -> bool:
        """Whether the point is done: solved, or recorded as infeasible."""
        return self.record_path(config).is_file() or self.gait_path(config).is_file()

    def get(self, config: ProblemConfig | str, *, infeasible: bool = False) -> GaitResult | None:
        """The converged gait of a point, or None if it is not stored or did not converge.

        With ``infeasible=True`` an infeasible point's last iterate (``success=False``) is returned
        when one was kept.
        """
        record = self.record(config)
        path = self.gait_path(config)
        if record is None:
            if not path.is_file():
                return None
            result = load_gait(path)  # gait written, record not yet (writer killed between the two)
            return result if (result.success or infeasible) else None
        if not record["has_gait"] or not (record["success"] or infeasible):
            return None
        if not path.is_file():
            raise StoreError(f"{self.root}: record {record['key']} names a gait file but {path.name} is missing")
        return load_gait(path)

    def record(self, config: ProblemConfig | str) -> dict | None:
        """The stored record of a point (``key, config, status, success, has_gait, timestamp, attempts,
        figures``), or None."""
        path = self.record_path(config)
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            return None
        try:
            return json.loads(text)
        except json.JSONDecodeError as exc:
            raise StoreError(f"{path}: not a readable record ({exc})") from None

    def status(self, config: ProblemConfig | str) -> str | None:
        """The solver status stored for a point, or None if it is not stored."""
        record = self.record(config)
        if record is not None:
            return record["status"]
        path = self.gait_path(config)
        return load_gait(path).status if path.is_file() else None

    def keys(self) -> list[str]:
        """Keys of every stored point (from the record and gait files, not the index)."""
        return sorted(keys_in(self.records_dir, ".json") | keys_in(self.gaits_dir, ".npz"))

    def records(self) -> list[dict]:
        """Every stored record, oldest first; ``config`` as a :class:`ProblemConfig`."""
        out = []
        for key in keys_in(self.records_dir, ".json"):
            record = self.record(key)
            if record is not None:
                out.append({**record, "config": ProblemConfig.from_dict(record["config"])})
        return sorted(out, key=lambda r: (r["timestamp"], r["key"]))

    def index_rows(self) -> list[dict[str, str]]:
        """The rows of ``index.csv`` as strings, as written (an empty list before the first put)."""
        try:
            with open(self.index_path, encoding="utf-8", newline="") as fh:
                return list(csv.DictReader(fh))
        except FileNotFoundError:
            return []

    def statuses(self) -> dict[str, bool]:
        """``key -> success`` of every point in the index (cheap: one file read)."""
        return {row["key"]: row["success"] == "True" for row in self.index_rows()}

    def table(self):
        """The index as a :class:`pandas.DataFrame`, one row per configuration.

        Columns: ``key, status, success, has_gait, timestamp, n_attempts, attempts`` (JSON), then
        ``config.<field>`` for every field of :class:`ProblemConfig`, then the figures of
        :meth:`GaitResult.summary` (``energy_per_motor.<motor>`` flattened). An infeasible point has
        NaN figures: its cost is never reported.
        """
        try:
            text = self.index_path.read_text(encoding="utf-8")
        except FileNotFoundError:
            text = ""
        if not text.strip():
            return pd.DataFrame(columns=standard_columns())
        df = pd.read_csv(io.StringIO(text), dtype={"key": str, "status": str, "attempts": str})
        for column in ("success", "has_gait"):
            df[column] = df[column].astype(str) == "True"
        return df

    # -- writing -------------------------------------------------------------------------------
    def put(self, result: GaitResult, attempts: list[dict] | None = None) -> Path:
        """Store a solved gait (its gait file, its record and its index row); returns the gait path.

        ``attempts`` (every try at this point: seed label, success, cost, ...) replaces any stored
        before; by default the single attempt that produced ``result``. A result with
        ``success=False`` is stored as infeasible (:meth:`put_infeasible`).
        """
        if not result.success:
            self.put_infeasible(result.config, result.status, result, attempts=attempts)
            return self.gait_path(result.config)
        attempts = [attempt_record(result)] if attempts is None else list(attempts)
        record = point_record(result.config, result.status, True, True, attempts, result.summary())
        path = self.gait_path(result.config)
        with self._locked():
            save_gait(result, path)
            record["gait_sha256"] = file_sha256(path)
            self._write_record(record)
            self._write_index_row(record)
        self._stored(record)
        return path

    def put_infeasible(self, config: ProblemConfig, status: str, last_iterate: GaitResult | None = None,
                       attempts: list[dict] | None = None) -> None:
        """Record that a point did not converge, with the solver's status (never dropped).

        ``last_iterate`` (an unconverged result) is kept as the point's gait file when given, for
        inspection; :meth:`get` does not return it unless asked (``infeasible=True``). A last iterate
        holding NaN or inf (a diverged solve) is not kept: a gait file must load.
        """
        if last_iterate is not None and last_iterate.config.key() != config.key():
            raise StoreError(f"last iterate of configuration {last_iterate.config.key()} given for {config.key()}")
        if attempts is None and last_iterate is not None:
            attempts = [attempt_record(last_iterate)]
        if last_iterate is not None and not is_finite(last_iterate):
            last_iterate = None
        if attempts is None:
            attempts = [{"seed": None, "success": False, "status": status, "cost_of_transport": None}]
        figures = {}
        if last_iterate is not None:
            summary = last_iterate.summary()
            figures = {k: summary[k] for k in DIAGNOSTICS}
        record = point_record(config, status, False, last_iterate is not None, list(attempts), figures)
        with self._locked():
            path = self.gait_path(config)
            if last_iterate is not None:
                save_gait(last_iterate, path)
                record["gait_sha256"] = file_sha256(path)
            elif path.is_file():
                path.unlink()  # a gait of an earlier solve of this point no longer describes it
            self._write_record(record)
            self._write_index_row(record)
        self._stored(record)

    def put_files(self, record: dict, gait: bytes | None) -> None:
        """Store a point given as its record and its gait file's bytes (from a worker that shares no disk).

        ``record`` is a record as :meth:`record` returns it; ``gait`` the bytes of its gait file, or
        None when the record has no gait file. The bytes must match the record's ``gait_sha256``, so
        a point damaged on its way is refused (:class:`StoreError`) rather than stored. Atomic like
        :meth:`put`; a point stored again replaces its files and its index row.
        """
        key = store_key(str(record.get("key")))
        if bool(record.get("has_gait")) != (gait is not None):
            raise StoreError(f"point {key}: has_gait={record.get('has_gait')!r} but gait file bytes "
                             f"{'given' if gait is not None else 'not given'}; allowed: bytes exactly when has_gait")
        if gait is not None:
            digest = hashlib.sha256(gait).hexdigest()
            if digest != record.get("gait_sha256"):
                raise StoreError(f"point {key}: gait file bytes have SHA-256 {digest}, the record says "
                                 f"{record.get('gait_sha256')!r}; the point was damaged on its way and is not stored")
        with self._locked():
            path = self.gait_path(key)
            if gait is not None:
                atomic_write(path, lambda fh: fh.write(gait), binary=True)
            elif path.is_file():
                path.unlink()
            self._write_record(record)
            self._write_index_row(record)

    # -- multi-start searches ---------------------------------------------------------------------
    def search_dir(self, config: ProblemConfig | str) -> Path:
        """The folder of a configuration's multi-start search (``search/<key>/``)."""
        return self.root / SEARCH_DIR / store_key(config)

    def put_search(self, result: GaitResult, index: int, seed: dict) -> Path:
        """Store one seed's result of a multi-start search, converged or not; returns its record's path.

        ``index`` is the seed's place in the search (>= 0), ``seed`` its label and parameters (JSON-able:
        ``{"label": str, "params": {...}}``). A last iterate holding NaN or inf keeps only its record.
        Atomic like :meth:`put`; the key's main gait is not touched (see :meth:`offer`).
        """
        if not (isinstance(index, int) and index >= 0):
            raise StoreError(f"search index {index!r} is not allowed; allowed: an integer >= 0")
        folder = self.search_dir(result.config)
        record = search_record(result, index, seed)
        with self._locked():
            gait = folder / f"{index}.npz"
            if record["has_gait"]:
                save_gait(result, gait)
                record["gait_sha256"] = file_sha256(gait)
            elif gait.is_file():
                gait.unlink()
            text = json.dumps(record, indent=1, default=json_default)
            return atomic_write(folder / f"{index}.json", lambda fh: fh.write(text))

    def search_records(self, config: ProblemConfig | str) -> list[dict]:
        """The records of a configuration's search, by seed index (an empty list if there is none)."""
        folder = self.search_dir(config)
        out = []
        for path in folder.glob("*.json") if folder.is_dir() else ():
            if path.stem.isdigit():
                try:
                    out.append(json.loads(path.read_text(encoding="utf-8")))
                except json.JSONDecodeError as exc:
                    raise StoreError(f"{path}: not a readable search record ({exc})") from None
        return sorted(out, key=lambda r: r["index"])

    def search_result(self, config: ProblemConfig | str, index: int) -> GaitResult | None:
        """The gait of seed ``index`` of a configuration's search (converged or not), or None."""
        path = self.search_dir(config) / f"{int(index)}.npz"
        return load_gait(path) if path.is_file() else None

    def offer(self, result: GaitResult, attempt: dict) -> bool:
        """Make a converged ``result`` the key's main gait if the store holds none cheaper; True if it did.

        ``attempt`` (see :func:`attempt_record`) is appended to the point's attempts either way.
        """
        with self._locked():
            record = self.record(result.config) or {}
            attempts = [*record.get("attempts", []), attempt]
            current = self.get(result.config)
            better = result.success and (current is None or result.cost_of_transport < current.cost_of_transport)
            if better:
                self.put(result, attempts=attempts)
            elif record:
                record["attempts"] = attempts
                self._write_record(record)
                self._write_index_row(record)
            return better

    def _stored(self, record: dict) -> None:
        """Called after every put with the point's record (a hook: a worker's store sends the point on)."""

    # -- consistency ----------------------------------------------------------------------------
    def is_consistent(self) -> bool:
        """Whether the index holds exactly one row per stored point and every gait file has its record
        (no lock; a quick check that lists the folders, reads no gait file: see :meth:`check`)."""
        try:
            rows = self.index_rows()
        except (OSError, csv.Error, UnicodeDecodeError):
            return False
        keys = [row.get("key") for row in rows]
        gait_keys, record_keys = keys_in(self.gaits_dir, ".npz"), keys_in(self.records_dir, ".json")
        return len(keys) == len(set(keys)) and set(keys) == gait_keys | record_keys and gait_keys <= record_keys

    def repair(self) -> bool:
        """Rebuild the index if, under the lock, it is still inconsistent; returns whether it was."""
        with self._locked():
            if self.is_consistent():
                return False
            self.reindex()
            return True

    def check(self) -> CheckReport:
        """Verify every gait file against its record's SHA-256 and list what is damaged or missing
        (:func:`~ernie_rws.studies.storage.integrity.check_store`; reads only, takes no lock)."""
        return check_store(self)

    def repair_damage(self, report: CheckReport | None = None) -> list[Path]:
        """Move every damaged file aside into ``damaged/<UTC time>/`` and rebuild the index
        (:func:`~ernie_rws.studies.storage.integrity.repair_damage`); returns the paths moved aside."""
        return repair_damage(self, report)

    def reindex(self) -> int:
        """Rebuild ``index.csv`` from the record and gait files; returns the number of rows.

        A gait file without a record (a writer killed between the two writes) gets its record back,
        built from the gait file. Stale temporary files of killed writers are removed.
        """
        with self._locked():
            self._remove_stale_temporaries()
            gait_keys = keys_in(self.gaits_dir, ".npz")
            record_keys = keys_in(self.records_dir, ".json")
            records = []
            for key in sorted(gait_keys | record_keys):
                record = self.record(key)
                if record is None:
                    record = self._record_from_gait(key)
                    self._write_record(record)
                elif record["has_gait"] and key not in gait_keys:
                    raise StoreError(f"{self.root}: record {key} names a gait file but gaits/{key}.npz is missing")
                records.append(record)
            records.sort(key=lambda r: (r["timestamp"], r["key"]))
            self._write_index([index_row(r) for r in records])
            return len(records)

    # -- internals -------------------------------------------------------------------------------
    def _locked(self):
        try:
            return self._lock.acquire()
        except filelock.Timeout:
            raise StoreError(f"{self.root}: could not take {LOCK_NAME} within {self.lock_timeout} s "
                             "(another writer holds it)") from None

    def _record_from_gait(self, key: str) -> dict:
        path = self.gaits_dir / f"{key}.npz"
        try:
            result = load_gait(path)
        except GaitFileError as exc:
            raise StoreError(f"{self.root}: unreadable gait file without a record ({exc}); "
                             f"`ernie-rws store check {self.root} --repair` moves it aside") from None
        if result.config.key() != key:
            raise StoreError(f"{path}: holds configuration {result.config.key()}, not {key}")
        attempt = {**attempt_record(result), "note": "record rebuilt from the gait file; earlier attempts unknown"}
        summary = result.summary()
        figures = summary if result.success else {k: summary[k] for k in DIAGNOSTICS}
        timestamp = datetime.fromtimestamp(path.stat().st_mtime, timezone.utc).isoformat()
        record = point_record(result.config, result.status, bool(result.success), True, [attempt], figures, timestamp)
        record["gait_sha256"] = file_sha256(path)
        return record

    def _write_record(self, record: dict) -> None:
        text = json.dumps(record, indent=1, default=json_default)
        atomic_write(self.record_path(record["key"]), lambda fh: fh.write(text))

    def _write_index_row(self, record: dict) -> None:
        """Replace the point's row (or append it) and rewrite the index atomically; hold the lock."""
        rows = [row for row in self.index_rows() if row["key"] != record["key"]]
        rows.append(index_row(record))
        self._write_index(rows)

    def _write_index(self, rows: list[dict]) -> None:
        text = rows_to_csv(rows)
        atomic_write(self.index_path, lambda fh: fh.write(text))

    def _remove_stale_temporaries(self) -> None:
        now = time.time()
        for folder in (self.root, self.gaits_dir, self.records_dir):
            for path in folder.glob(".*.tmp*"):
                try:
                    if now - path.stat().st_mtime > STALE_TEMP_AGE:
                        path.unlink()
                except FileNotFoundError:
                    pass

