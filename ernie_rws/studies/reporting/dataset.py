"""The results dataset: one table of every stored point, built from results stores, read back as a store.

A dataset is a folder (``docs/reproduction/data/`` in the repository)::

    points.csv      one row per (source store, point): see :data:`COLUMNS`
    manifest.json   what built it: the command, the commit and the date, the sources, the table's SHA-256
    sources/<name>/index.csv
                    an index-only store the table was built from (optional: a store with records is read
                    from its records)
    gaits/<key>.npz the gait files of the few points a claim or a figure reads from a gait (Fig. 6, the
                    1 kg wheel's peak rate), copied from the source whose row is read (:func:`copy_gaits`)

A row's configuration is the ``config`` column: the fields that differ from :class:`ProblemConfig`'s
defaults, as JSON, so that ``ProblemConfig(**config).key()`` is the row's ``key`` (checked on load).
``c_et`` is the cost the point was optimised for; ``c_et_trapezoid`` and ``c_et_backward_euler`` the
same gait's energy booked under each rate rule of eq. (14). ``attempts`` lists every try (seed label,
success, cost, iterations), so a multi-start search's best and a continuation chain's result can be
told apart (:mod:`~ernie_rws.studies.reporting.grades`); ``search_best``, ``search_converged`` and
``search_seeds`` summarise the point's own search records (``search/<key>/`` of a store: the hybrid
census's seeds are stored there only), empty where the store holds none. ``code``: the stamp of the code that wrote the
point when its store recorded one, else the stamp given for the whole source.

:class:`DatasetStore` reads a dataset as a read-only results store (``record``, ``has``, ``get``), so the
claims of :mod:`~ernie_rws.studies.reporting.claims` are computed from it as from a store. Where two
sources hold one point, the cheapest converged row is read, as a store keeps the cheapest optimum it knows.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import io
import json
import math
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

from ...config import ProblemConfig
from ...errors import StoreError
from ...files import atomic_write
from ...result import GaitResult, load_gait
from ...transcription import transcription_class
from ..storage.readback import kept_seed
from ..storage.store import ResultStore

POINTS_NAME = "points.csv"
MANIFEST_NAME = "manifest.json"
SOURCES_DIR = "sources"
GAITS_DIR = "gaits"  # the gait files of the points a claim or a figure reads from a gait (copy_gaits)
COLUMNS = ("source", "key", "transcription", "rate_rule", "robot", "added_mass", "eta_neg_wheel", "N", "speed",
           "step_length", "status", "success", "seed", "c_et", "c_et_trapezoid", "c_et_backward_euler", "v_star",
           "d_s_over_l", "h", "iterations", "n_attempts", "attempts", "search_best", "search_converged", "search_seeds",
           "code", "timestamp", "config")
ATTEMPT_FIELDS = ("seed", "success", "status", "cost_of_transport", "iterations")
DEFAULTS = ProblemConfig().to_dict()
FIELD_TYPES = {f.name: f.default for f in dataclasses.fields(ProblemConfig)}


def config_from_index(row: dict[str, str]) -> ProblemConfig:
    """The configuration of an ``index.csv`` row (its ``config.<field>`` cells, as written: text)."""
    data = {}
    for column, text in row.items():
        if not column.startswith("config.") or text is None:
            continue
        name = column[len("config."):]
        data[name] = _field_value(name, text)
    return ProblemConfig.from_dict(data)


def _field_value(name: str, text: str):
    default = FIELD_TYPES.get(name)
    if text == "":
        return None
    if name == "ipopt":
        return json.loads(text)
    if isinstance(default, bool):
        return text == "True"
    if isinstance(default, str):
        return text
    if isinstance(default, int):
        return int(float(text))
    return float(text)


def record_from_index(row: dict[str, str]) -> dict:
    """A point's record (as :meth:`ResultStore.record` returns it, ``config`` a dict) from its index row."""
    config = config_from_index(row)
    if config.key() != row["key"]:
        raise StoreError(f"index row {row['key']}: its configuration has key {config.key()} under this code")
    figures = {}
    for name in ("cost_of_transport", "cost_of_transport_trapezoid", "cost_of_transport_backward_euler", "speed",
                 "step_length", "h", "iterations", "seed"):
        text = row.get(name, "")
        if text not in ("", None):
            figures[name] = text if name == "seed" else float(text)
    return {"key": row["key"], "config": config.to_dict(), "status": row["status"], "success": row["success"] == "True",
            "has_gait": row["has_gait"] == "True", "timestamp": row["timestamp"],
            "attempts": json.loads(row["attempts"] or "[]"), "figures": figures}


def _num(value) -> str:
    """A float cell: ``repr`` (round-trips), empty for None or a non-finite value."""
    if value is None or value == "":
        return ""
    value = float(value)
    return repr(value) if math.isfinite(value) else ""


def search_figures(search: list[dict]) -> dict[str, str]:
    """The search columns of a point from its search's seed records (none: empty cells): the cheapest converged
    c_et, how many seeds converged, how many there are."""
    costs = [r["cost_of_transport"] for r in search if r.get("success") and r.get("cost_of_transport") is not None]
    if not search:
        return {"search_best": "", "search_converged": "", "search_seeds": ""}
    return {"search_best": _num(min(costs)) if costs else "", "search_converged": str(len(costs)),
            "search_seeds": str(len(search))}


def point_row(record: dict, source: str, code: str, search: list[dict] | None = None) -> dict[str, str]:
    """One row of the table from a point's record (``config`` a dict) and its multi-start search's seed records."""
    config = ProblemConfig.from_dict(record["config"])
    fig = record.get("figures", {}) if record["success"] else {}
    attempts = [{k: a.get(k) for k in ATTEMPT_FIELDS} for a in record.get("attempts", [])]
    diff = {k: v for k, v in config.to_dict().items() if v != DEFAULTS[k]}
    row = {"source": source, "key": config.key(), "transcription": config.transcription,
           "rate_rule": transcription_class(config).rate_label(config), "robot": config.robot,
           "added_mass": _num(config.added_mass), "eta_neg_wheel": _num(config.eta_neg_wheel), "N": str(config.N),
           "speed": _num(config.speed), "step_length": _num(config.step_length), "status": record["status"],
           "success": str(bool(record["success"])), "seed": (kept_seed(record) or "") if record["success"] else "",
           "c_et": _num(fig.get("cost_of_transport")), "c_et_trapezoid": _num(fig.get("cost_of_transport_trapezoid")),
           "c_et_backward_euler": _num(fig.get("cost_of_transport_backward_euler")), "v_star": _num(fig.get("speed")),
           "d_s_over_l": _num(fig.get("step_length")), "h": _num(fig.get("h")),
           "iterations": str(int(fig["iterations"])) if "iterations" in fig else "", "n_attempts": str(len(attempts)),
           "attempts": json.dumps(attempts, separators=(",", ":")), "code": record.get("code") or code,
           "timestamp": record["timestamp"], "config": json.dumps(diff, sort_keys=True, separators=(",", ":")),
           **search_figures(search or [])}
    return row


def rows_from_index(path: str | Path, source: str, code: str) -> list[dict[str, str]]:
    """The table's rows of an index-only store (its ``index.csv`` at ``path``)."""
    with open(path, encoding="utf-8", newline="") as fh:
        return [point_row(record_from_index(row), source, code) for row in csv.DictReader(fh)]


def rows_from_store(store: ResultStore, source: str, code: str) -> list[dict[str, str]]:
    """The table's rows of a results store, from its records (every attempt, the summary figures)."""
    return [point_row({**r, "config": r["config"].to_dict()}, source, code, store.search_records(r["key"]))
            for r in store.records()]


def points_text(rows: list[dict[str, str]]) -> str:
    """``points.csv``'s text: :data:`COLUMNS`, rows by source then key (the same rows give the same bytes)."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(COLUMNS), lineterminator="\n")
    writer.writeheader()
    writer.writerows(sorted(rows, key=lambda r: (r["source"], r["key"])))
    return buffer.getvalue()


def write_dataset(out_dir: str | Path, rows: list[dict[str, str]], *, command: str, commit: str, date: str,
                  sources: dict[str, str], run: dict | None = None) -> Path:
    """Write ``points.csv`` and ``manifest.json`` into ``out_dir``; returns the table's path. ``sources``:
    source name -> where it was read from; ``commit`` and ``date``: what the documents' header names; ``run``:
    how the run that made the sources went (wall and CPU time, cores, each pass's wall time), when known."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    text = points_text(rows)
    path = atomic_write(out_dir / POINTS_NAME, lambda fh: fh.write(text))
    manifest = {"command": command, "commit": commit, "date": date, "sources": sources, "points": len(rows),
                "points_sha256": hashlib.sha256(text.encode()).hexdigest(), **({"run": run} if run else {})}
    atomic_write(out_dir / MANIFEST_NAME, lambda fh: fh.write(json.dumps(manifest, indent=1, sort_keys=True) + "\n"))
    return path


@dataclass(frozen=True)
class Point:
    """One row of the table, typed: ``config`` the configuration, ``c_et`` None unless converged."""

    source: str
    key: str
    config: ProblemConfig
    success: bool
    status: str
    seed: str
    c_et: float | None
    by_rule: dict[str, float]
    v_star: float | None
    d_s_over_l: float | None
    h: float | None
    attempts: list[dict]
    timestamp: str
    code: str
    search_best: float | None = None  # the cheapest converged seed of the point's multi-start search (its own records)
    search_converged: int = 0
    search_seeds: int = 0

    def record(self) -> dict:
        """The point as a store's record (``config`` a dict), for the store readers."""
        figures = {} if not self.success else {
            "cost_of_transport": self.c_et, "speed": self.v_star, "step_length": self.d_s_over_l, "h": self.h,
            "seed": self.seed}
        return {"key": self.key, "config": self.config.to_dict(), "status": self.status, "success": self.success,
                "has_gait": False, "timestamp": self.timestamp, "attempts": self.attempts, "figures": figures}


def _float(text: str) -> float | None:
    return float(text) if text not in ("", None) else None


def parse_row(row: dict[str, str]) -> Point:
    """A row of ``points.csv`` as a :class:`Point` (its configuration checked against its key)."""
    config = ProblemConfig.from_dict(json.loads(row["config"]))
    if config.key() != row["key"]:
        raise StoreError(f"{POINTS_NAME}: row {row['key']} of {row['source']} has a configuration of key {config.key()}")
    by_rule = {rule: float(row[col]) for rule, col in (("trapezoid", "c_et_trapezoid"),
                                                       ("backward-euler", "c_et_backward_euler")) if row[col]}
    return Point(row["source"], row["key"], config, row["success"] == "True", row["status"], row["seed"],
                 _float(row["c_et"]), by_rule, _float(row["v_star"]), _float(row["d_s_over_l"]), _float(row["h"]),
                 json.loads(row["attempts"]), row["timestamp"], row["code"], _float(row["search_best"]),
                 int(row["search_converged"] or 0), int(row["search_seeds"] or 0))


@dataclass(frozen=True)
class Dataset:
    """A dataset read back: its points (every row) and its manifest."""

    root: Path
    points: list[Point]
    manifest: dict

    def by_key(self) -> dict[str, list[Point]]:
        out: dict[str, list[Point]] = {}
        for p in self.points:
            out.setdefault(p.key, []).append(p)
        return out


def load_dataset(root: str | Path) -> Dataset:
    """Read a dataset folder (:func:`write_dataset`'s); raises :class:`StoreError` if it is not one."""
    root = Path(root)
    try:
        text = (root / POINTS_NAME).read_text(encoding="utf-8")
        manifest = json.loads((root / MANIFEST_NAME).read_text(encoding="utf-8"))
    except (FileNotFoundError, json.JSONDecodeError) as exc:
        raise StoreError(f"{root}: not a results dataset ({exc}); allowed: a folder with {POINTS_NAME} and "
                         f"{MANIFEST_NAME}") from None
    return Dataset(root, [parse_row(r) for r in csv.DictReader(io.StringIO(text))], manifest)


def chosen(points: list[Point]) -> Point:
    """The row a store would keep of one point's rows: the cheapest converged, else the first."""
    solved = [p for p in points if p.success and p.c_et is not None]
    return min(solved, key=lambda p: (p.c_et, p.source)) if solved else points[0]


class DatasetStore:
    """A dataset read as a read-only results store: a point's record is :func:`chosen` of its rows; ``get`` returns
    a gait only where the dataset holds its file (:data:`GAITS_DIR`), so what is read from a gait is not computed
    elsewhere."""

    def __init__(self, dataset: Dataset):
        self.dataset = dataset
        self.root = dataset.root
        self._points = {k: chosen(ps) for k, ps in dataset.by_key().items()}
        self._rows = dataset.by_key()
        self._keys: dict[ProblemConfig, str] = {}  # a key is a hash of the whole configuration: computed once
        self._records: dict[str, dict] = {}
        self._gaits: dict[str, GaitResult] = {}

    def _key(self, config: ProblemConfig | str) -> str:
        if not isinstance(config, ProblemConfig):
            return str(config)
        if config not in self._keys:
            self._keys[config] = config.key()
        return self._keys[config]

    def point(self, config: ProblemConfig | str) -> Point | None:
        return self._points.get(self._key(config))

    def rows(self, config: ProblemConfig | str) -> list[Point]:
        """Every row of one point (one per source that holds it)."""
        return self._rows.get(self._key(config), [])

    def has(self, config: ProblemConfig | str) -> bool:
        return self._key(config) in self._points

    def record(self, config: ProblemConfig | str) -> dict | None:
        point = self.point(config)
        if point is None:
            return None
        if point.key not in self._records:
            self._records[point.key] = point.record()
        return self._records[point.key]  # shared between callers: read, never change

    def get(self, config: ProblemConfig | str, *, infeasible: bool = False) -> GaitResult | None:
        """The gait of a converged point when the dataset holds its file (:data:`GAITS_DIR`), else None."""
        point = self.point(config)
        path = self.root / GAITS_DIR / f"{self._key(config)}.npz"
        if point is None or not (point.success or infeasible) or not path.is_file():
            return None
        if point.key not in self._gaits:
            self._gaits[point.key] = load_gait(path)
        return self._gaits[point.key]


def copy_gaits(root: str | Path, stores: dict[str, ResultStore], keys) -> list[Path]:
    """Copy into the dataset at ``root`` the gait file of each converged point of ``keys``, from the store (source
    name -> store) whose row the dataset reads; gait files of other points are removed. Returns the files kept."""
    root = Path(root)
    data = DatasetStore(load_dataset(root))
    folder = root / GAITS_DIR
    kept = []
    for key in sorted(set(keys)):
        point = data.point(key)
        store = stores.get(point.source) if point is not None and point.success else None
        if store is None or not store.gait_path(key).is_file():
            continue
        folder.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(store.gait_path(key), folder / f"{key}.npz")
        kept.append(folder / f"{key}.npz")
    for path in folder.glob("*.npz") if folder.is_dir() else ():
        if path not in kept:
            path.unlink()
    return kept


INDEX_ONLY_CODE = "unknown (an index-only store: its records, which would name the code, are not kept)"


def source_rows(name: str, path: str | Path, code: str) -> list[dict[str, str]]:
    """The rows of one source: a store folder (read from its records) or an ``index.csv`` (an index-only
    store; its points' code is :data:`INDEX_ONLY_CODE`); ``code``: the stamp of a store's points that
    record none."""
    path = Path(path)
    if path.is_dir():
        if not (path / "records").is_dir():
            raise StoreError(f"{path}: not a results store (no records/); allowed: a store folder or an index.csv")
        return rows_from_store(ResultStore(path, repair=False), name, code)
    if not path.is_file():
        raise StoreError(f"{path}: no such store or index.csv")
    return rows_from_index(path, name, INDEX_ONLY_CODE)


def build_dataset(out_dir: str | Path, sources: dict[str, str | Path], *, command: str, commit: str, date: str,
                  code: str, run: dict | None = None) -> Path:
    """Build a dataset in ``out_dir`` from ``sources`` (name -> store folder or index.csv); returns its table's path.
    Source paths are recorded relative to ``out_dir``."""
    out_dir = Path(out_dir)
    rows = [row for name, path in sources.items() for row in source_rows(name, path, code)]
    where = {name: Path(os.path.relpath(Path(path).resolve(), out_dir.resolve())).as_posix() for name, path in sources.items()}
    return write_dataset(out_dir, rows, command=command, commit=commit, date=date, sources=where, run=run)
