"""A results store: one gait file per solved problem, one record per configuration, one index table.

Layout of a store folder::

    gaits/<key>.npz     the gait (load_gait); for an infeasible point, its last iterate if one was kept
    records/<key>.json  the point's record: configuration, status, every attempt, timestamp, and the
                        SHA-256 of its gait file (``gait_sha256``; absent in stores written before it)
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
import dataclasses
import hashlib
import io
import json
import math
import os
import re
import tempfile
import time
import zipfile
from collections.abc import Callable, Iterable
from datetime import datetime, timezone
from pathlib import Path
from typing import IO

import filelock
import numpy as np

from ..config import ProblemConfig
from ..errors import GaitFileError, StoreError
from ..result import ARRAYS, GaitResult, load_gait, save_gait
from ..result import json_default as _json_default

INDEX_NAME = "index.csv"
LOCK_NAME = ".lock"
GAITS_DIR, RECORDS_DIR, DAMAGED_DIR, SEARCH_DIR = "gaits", "records", "damaged", "search"
LOCK_TIMEOUT = 300.0  # [s] a put holds the lock for milliseconds; this only guards against a hung writer
STALE_TEMP_AGE = 3600.0  # [s] temporary files older than this are leftovers of a killed writer
_KEY = re.compile(r"^[0-9a-f]{20}$")

# leading index columns; then config.<field>, then the figures of GaitResult.summary()
BASE_COLUMNS = ("key", "status", "success", "has_gait", "timestamp", "n_attempts", "attempts")
# GaitResult.summary() figures, always present as columns (NaN for an infeasible point)
FIGURE_COLUMNS = ("robot", "added_mass", "cost_of_transport", "cost_of_transport_smooth", "energy", "speed",
                  "step_length", "step_length_m", "h", "total_mass", "iterations", "solve_time_s",
                  "complementarity_residual", "max_constraint_violation", "seed")
# figures an infeasible point keeps from its last iterate: solver diagnostics, never a cost
DIAGNOSTICS = ("iterations", "solve_time_s", "complementarity_residual", "max_constraint_violation", "seed")


def atomic_write(path: str | Path, write: Callable[[IO], None], *, binary: bool = False) -> Path:
    """Write ``path`` through ``write(fh)`` atomically: temporary file in the same folder, fsync, rename.

    If ``write`` raises (or the process dies) the final name keeps its previous content, or stays
    absent; the temporary file is removed on an exception.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb" if binary else "w", **({} if binary else {"encoding": "utf-8", "newline": ""})) as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp creates 0600; a store's files are ordinary files
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    _fsync_dir(path.parent)
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _fsync_dir(folder: Path) -> None:
    """Make a rename durable (POSIX); a no-op where directories cannot be opened."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def file_sha256(path: str | Path) -> str:
    """The SHA-256 of a file's bytes, as hex."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


@dataclasses.dataclass
class CheckReport:
    """What :meth:`ResultStore.check` found. Each problem is ``(key, what is wrong)``.

    damaged: a gait file whose SHA-256 differs from its record's, or (where no hash is known) that
        does not load or holds another configuration; also a record that does not parse.
    missing: a record names a gait file that is not there; an index row names a point with no files.
    unverified: keys of gait files whose record has no hash (a store written before hashes): each was
        checked by loading it instead, and it loads.
    rebuilt: keys of gait files without a record that load (a writer killed between its two writes):
        :meth:`ResultStore.reindex` rebuilds their records, nothing is re-solved.
    search_damaged: seeds of multi-start searches, as ``("<key>/<index>", what is wrong)``: a record
        that does not parse, or names a gait file that is missing or whose SHA-256 differs.
    """

    n_points: int = 0
    damaged: list[tuple[str, str]] = dataclasses.field(default_factory=list)
    missing: list[tuple[str, str]] = dataclasses.field(default_factory=list)
    unverified: list[str] = dataclasses.field(default_factory=list)
    rebuilt: list[str] = dataclasses.field(default_factory=list)
    search_damaged: list[tuple[str, str]] = dataclasses.field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Nothing damaged or missing (unverified and rebuildable points are fine)."""
        return not self.damaged and not self.missing and not self.search_damaged


def attempt_record(result: GaitResult, seed: str | None = None) -> dict:
    """One attempt at a point, as stored in its record: seed label, success, status, cost, effort."""
    return {
        "seed": result.seed if seed is None else seed,
        "success": bool(result.success),
        "status": result.status,
        "cost_of_transport": float(result.cost_of_transport) if result.success else None,
        "iterations": int(result.iterations),
        "solve_time_s": float(result.solve_time),
    }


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
        return self.gaits_dir / f"{_key(config)}.npz"

    def record_path(self, config: ProblemConfig | str) -> Path:
        return self.records_dir / f"{_key(config)}.json"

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
        return sorted(_keys_in(self.records_dir, ".json") | _keys_in(self.gaits_dir, ".npz"))

    def records(self) -> list[dict]:
        """Every stored record, oldest first; ``config`` as a :class:`ProblemConfig`."""
        out = []
        for key in _keys_in(self.records_dir, ".json"):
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
        import pandas as pd

        try:
            text = self.index_path.read_text(encoding="utf-8")
        except FileNotFoundError:
            text = ""
        if not text.strip():
            return pd.DataFrame(columns=_standard_columns())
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
        record = _record(result.config, result.status, True, True, attempts, result.summary())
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
        if last_iterate is not None and not all(np.all(np.isfinite(getattr(last_iterate, k))) for k in ARRAYS):
            last_iterate = None
        if attempts is None:
            attempts = [{"seed": None, "success": False, "status": status, "cost_of_transport": None}]
        figures = {}
        if last_iterate is not None:
            summary = last_iterate.summary()
            figures = {k: summary[k] for k in DIAGNOSTICS}
        record = _record(config, status, False, last_iterate is not None, list(attempts), figures)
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
        key = _key(str(record.get("key")))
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
        return self.root / SEARCH_DIR / _key(config)

    def put_search(self, result: GaitResult, index: int, seed: dict) -> Path:
        """Store one seed's result of a multi-start search, converged or not; returns its record's path.

        ``index`` is the seed's place in the search (>= 0), ``seed`` its label and parameters (JSON-able:
        ``{"label": str, "params": {...}}``). A last iterate holding NaN or inf keeps only its record.
        Atomic like :meth:`put`; the key's main gait is not touched (see :meth:`offer`).
        """
        if not (isinstance(index, int) and index >= 0):
            raise StoreError(f"search index {index!r} is not allowed; allowed: an integer >= 0")
        folder = self.search_dir(result.config)
        finite = all(np.all(np.isfinite(getattr(result, k))) for k in ARRAYS)
        summary = result.summary()
        record = {
            "key": result.config.key(), "index": index, "seed": seed, "config": result.config.to_dict(),
            "status": str(result.status), "success": bool(result.success), "has_gait": bool(finite),
            "cost_of_transport": float(result.cost_of_transport) if result.success else None,
            "timestamp": datetime.now(timezone.utc).isoformat(),
            "figures": summary if result.success else {k: summary[k] for k in DIAGNOSTICS}, "gait_sha256": None,
        }
        with self._locked():
            gait = folder / f"{index}.npz"
            if finite:
                save_gait(result, gait)
                record["gait_sha256"] = file_sha256(gait)
            elif gait.is_file():
                gait.unlink()
            text = json.dumps(record, indent=1, default=_json_default)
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
        gait_keys, record_keys = _keys_in(self.gaits_dir, ".npz"), _keys_in(self.records_dir, ".json")
        return len(keys) == len(set(keys)) and set(keys) == gait_keys | record_keys and gait_keys <= record_keys

    def repair(self) -> bool:
        """Rebuild the index if, under the lock, it is still inconsistent; returns whether it was."""
        with self._locked():
            if self.is_consistent():
                return False
            self.reindex()
            return True

    def check(self) -> CheckReport:
        """Verify every gait file against its record's SHA-256 and list what is damaged or missing.

        A record without a hash (a store written before hashes) cannot be verified that way: its
        gait file is loaded instead, and listed as ``unverified`` if it loads. Reads only; takes no lock.
        See :class:`CheckReport`; :meth:`repair_damage` acts on it.
        """
        report = CheckReport()
        gait_keys = _keys_in(self.gaits_dir, ".npz")
        record_keys = _keys_in(self.records_dir, ".json")
        for key in sorted(gait_keys | record_keys):
            report.n_points += 1
            path = self.gait_path(key)
            try:
                record = self.record(key)
            except StoreError as exc:
                report.damaged.append((key, f"records/{key}.json: {exc}"))
                continue
            if record is None:
                problem = self._gait_problem(key)
                if problem is None:
                    report.rebuilt.append(key)
                else:
                    report.damaged.append((key, f"gaits/{key}.npz (no record): {problem}"))
                continue
            if not record.get("has_gait"):
                continue
            if key not in gait_keys:
                report.missing.append((key, f"records/{key}.json names gaits/{key}.npz, which is missing"))
            elif record.get("gait_sha256") is None:
                problem = self._gait_problem(key)
                if problem is None:
                    report.unverified.append(key)
                else:
                    report.damaged.append((key, f"gaits/{key}.npz (no hash in its record): {problem}"))
            elif file_sha256(path) != record["gait_sha256"]:
                reason = f"gaits/{key}.npz: SHA-256 {file_sha256(path)[:12]}... differs from its record's {record['gait_sha256'][:12]}..."
                report.damaged.append((key, reason))
        try:
            index_keys = [row.get("key") for row in self.index_rows()]
        except (OSError, csv.Error, UnicodeDecodeError):
            index_keys = []
        for key in sorted(set(index_keys) - gait_keys - record_keys):
            report.missing.append((key, f"index.csv has a row for {key}, which has neither record nor gait file"))
        report.search_damaged = self._check_searches()
        return report

    def _check_searches(self) -> list[tuple[str, str]]:
        """``("<key>/<index>", what is wrong)`` of every damaged seed of the stored searches."""
        problems = []
        for folder in sorted((self.root / SEARCH_DIR).glob("*")):
            if not (folder.is_dir() and _KEY.match(folder.name)):
                continue
            for path in sorted(folder.glob("*.json")):
                if not path.stem.isdigit():
                    continue
                name, gait = f"{folder.name}/{path.stem}", path.with_suffix(".npz")
                try:
                    record = json.loads(path.read_text(encoding="utf-8"))
                except (OSError, json.JSONDecodeError, UnicodeDecodeError) as exc:
                    problems.append((name, f"search/{name}.json: not a readable search record ({exc})"))
                    continue
                if not record.get("has_gait"):
                    continue
                if not gait.is_file():
                    problems.append((name, f"search/{name}.json names search/{name}.npz, which is missing"))
                elif file_sha256(gait) != record.get("gait_sha256"):
                    problems.append((name, f"search/{name}.npz: SHA-256 differs from its record's"))
        return problems

    def repair_damage(self, report: CheckReport | None = None) -> list[Path]:
        """Move every damaged file (and the record of every missing or damaged gait) aside into
        ``damaged/<UTC time>/``, so that a re-run of the study re-solves exactly those points; never deletes.

        Also records the hash of every ``unverified`` gait file (it loaded), and rebuilds the index
        (a lone intact gait file gets its record back). Returns the paths moved aside, at their new place.
        """
        with self._locked():
            report = self.check() if report is None else report
            stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S.%fZ")
            moved = []
            for key, _ in report.damaged + report.missing:
                for path in (self.gait_path(key), self.record_path(key)):
                    if path.is_file():
                        target = self.root / DAMAGED_DIR / stamp / path.parent.name / path.name
                        target.parent.mkdir(parents=True, exist_ok=True)
                        os.replace(path, target)
                        moved.append(target)
            for name, _ in report.search_damaged:  # "<key>/<index>": a re-run of the search solves the seed again
                key, index = name.split("/")
                for path in (self.search_dir(key) / f"{index}.npz", self.search_dir(key) / f"{index}.json"):
                    if path.is_file():
                        target = self.root / DAMAGED_DIR / stamp / SEARCH_DIR / key / path.name
                        target.parent.mkdir(parents=True, exist_ok=True)
                        os.replace(path, target)
                        moved.append(target)
            for key in report.unverified:
                record = self.record(key)
                if record is not None and record.get("gait_sha256") is None and self._gait_problem(key) is None:
                    record["gait_sha256"] = file_sha256(self.gait_path(key))
                    self._write_record(record)
            self.reindex()
            return moved

    def _gait_problem(self, key: str) -> str | None:
        """Why a gait file is not usable (does not load, or holds another configuration), or None."""
        path = self.gait_path(key)
        try:  # the zip's own CRCs first: numpy leaves a broken zip's file open when it fails to load it
            with zipfile.ZipFile(path) as archive:
                bad = archive.testzip()
        except (OSError, zipfile.BadZipFile) as exc:
            return f"not a readable gait file ({type(exc).__name__}: {exc})"
        if bad is not None:
            return f"not a readable gait file (member {bad} fails its CRC)"
        try:
            result = load_gait(path)
        except GaitFileError as exc:
            return exc.reason
        if result.config.key() != key:
            return f"holds configuration {result.config.key()}, not {key}"
        return None

    def reindex(self) -> int:
        """Rebuild ``index.csv`` from the record and gait files; returns the number of rows.

        A gait file without a record (a writer killed between the two writes) gets its record back,
        built from the gait file. Stale temporary files of killed writers are removed.
        """
        with self._locked():
            self._remove_stale_temporaries()
            gait_keys = _keys_in(self.gaits_dir, ".npz")
            record_keys = _keys_in(self.records_dir, ".json")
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
            self._write_index([_index_row(r) for r in records])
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
        record = _record(result.config, result.status, bool(result.success), True, [attempt], figures, timestamp)
        record["gait_sha256"] = file_sha256(path)
        return record

    def _write_record(self, record: dict) -> None:
        text = json.dumps(record, indent=1, default=_json_default)
        atomic_write(self.record_path(record["key"]), lambda fh: fh.write(text))

    def _write_index_row(self, record: dict) -> None:
        """Replace the point's row (or append it) and rewrite the index atomically; hold the lock."""
        rows = [row for row in self.index_rows() if row["key"] != record["key"]]
        rows.append(_index_row(record))
        self._write_index(rows)

    def _write_index(self, rows: list[dict]) -> None:
        text = _rows_to_csv(rows)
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


def _key(config: ProblemConfig | str) -> str:
    key = config.key() if isinstance(config, ProblemConfig) else str(config)
    if not _KEY.match(key):
        raise StoreError(f"{key!r} is not a store key; allowed: a ProblemConfig or the 20 hex digits of its key()")
    return key


def _keys_in(folder: Path, suffix: str) -> set[str]:
    """Keys of the final (not temporary) files of one kind in a folder."""
    try:
        names = os.listdir(folder)
    except FileNotFoundError:
        return set()
    return {name[: -len(suffix)] for name in names if name.endswith(suffix) and _KEY.match(name[: -len(suffix)])}


def _record(config: ProblemConfig, status: str, success: bool, has_gait: bool, attempts: list[dict], figures: dict,
            timestamp: str | None = None) -> dict:
    return {
        "key": config.key(),
        "config": config.to_dict(),
        "status": str(status),
        "success": bool(success),
        "has_gait": bool(has_gait),
        "timestamp": timestamp or datetime.now(timezone.utc).isoformat(),
        "attempts": attempts,
        "figures": figures,
        "gait_sha256": None,  # set once the gait file is written
    }


def _index_row(record: dict) -> dict:
    """A record flattened to one row of strings."""
    row = {
        "key": record["key"], "status": record["status"], "success": record["success"],
        "has_gait": record["has_gait"], "timestamp": record["timestamp"],
        "n_attempts": len(record["attempts"]), "attempts": json.dumps(record["attempts"], default=_json_default),
    }
    for name, value in record["config"].items():
        row[f"config.{name}"] = json.dumps(value) if isinstance(value, (list, tuple, dict)) else value
    for name, value in record["figures"].items():
        if name in ("success", "status"):
            continue
        if isinstance(value, dict):
            row.update({f"{name}.{k}": v for k, v in value.items()})
        else:
            row[name] = value
    return {k: _cell(v) for k, v in row.items()}


def _cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, np.generic):
        value = value.item()  # repr(np.float64(x)) is "np.float64(x)"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ("nan" if math.isnan(value) else repr(value))
    return str(value)


def _standard_columns() -> list[str]:
    return [*BASE_COLUMNS, *(f"config.{f.name}" for f in dataclasses.fields(ProblemConfig)), *FIGURE_COLUMNS]


def _rows_to_csv(rows: Iterable[dict]) -> str:
    rows = list(rows)
    columns = _standard_columns()
    seen = set(columns)
    for row in rows:
        for name in row:
            if name not in seen:
                seen.add(name)
                columns.append(name)
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=columns, restval="", lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buffer.getvalue()

