"""The files of a results store: their names, the key of a point, and the formats of its record and index row.

A point's record (``records/<key>.json``) is a JSON object (:func:`point_record`), its attempts one
:func:`attempt_record` each; ``index.csv`` holds one :func:`index_row` per point (:func:`rows_to_csv`).
A search seed's record (``search/<key>/<index>.json``) is :func:`search_record`.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import os
import re
from collections.abc import Iterable
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from ...config import ProblemConfig
from ...errors import StoreError
from ...result import ARRAYS, GaitResult, json_default
from ...version import STAMP

INDEX_NAME = "index.csv"
LOCK_NAME = ".lock"
GAITS_DIR, RECORDS_DIR, DAMAGED_DIR, SEARCH_DIR = "gaits", "records", "damaged", "search"
LOCK_TIMEOUT = 300.0  # [s] a put holds the lock for milliseconds; this only guards against a hung writer
STALE_TEMP_AGE = 3600.0  # [s] temporary files older than this are leftovers of a killed writer
KEY = re.compile(r"^[0-9a-f]{20}$")
# leading index columns; then config.<field>, then the figures of GaitResult.summary()
BASE_COLUMNS = ("key", "status", "success", "has_gait", "timestamp", "n_attempts", "attempts")
# GaitResult.summary() figures, always present as columns (NaN for an infeasible point)
FIGURE_COLUMNS = ("robot", "added_mass", "cost_of_transport", "cost_of_transport_smooth", "energy", "speed",
                  "step_length", "step_length_m", "h", "total_mass", "iterations", "solve_time_s",
                  "complementarity_residual", "max_constraint_violation", "seed")
# figures an infeasible point keeps from its last iterate: solver diagnostics, never a cost
DIAGNOSTICS = ("iterations", "solve_time_s", "complementarity_residual", "max_constraint_violation", "seed")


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


def store_key(config: ProblemConfig | str) -> str:
    """The store key of a configuration, or a key given as text (checked: 20 hex digits)."""
    key = config.key() if isinstance(config, ProblemConfig) else str(config)
    if not KEY.match(key):
        raise StoreError(f"{key!r} is not a store key; allowed: a ProblemConfig or the 20 hex digits of its key()")
    return key


def keys_in(folder: Path, suffix: str) -> set[str]:
    """Keys of the final (not temporary) files of one kind in a folder."""
    try:
        names = os.listdir(folder)
    except FileNotFoundError:
        return set()
    return {name[: -len(suffix)] for name in names if name.endswith(suffix) and KEY.match(name[: -len(suffix)])}


def point_record(config: ProblemConfig, status: str, success: bool, has_gait: bool, attempts: list[dict], figures: dict,
            timestamp: str | None = None) -> dict:
    """The record of a point (its gait file's hash, ``gait_sha256``, is set once the file is written)."""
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
        "code": STAMP,  # the code that wrote the record (version and source hash; absent in older stores)
    }


def search_record(result: GaitResult, index: int, seed: dict) -> dict:
    """The record of seed ``index`` of a multi-start search (its gait file's hash is set once it is written)."""
    summary = result.summary()
    return {
        "key": result.config.key(), "index": index, "seed": seed, "config": result.config.to_dict(),
        "status": str(result.status), "success": bool(result.success), "has_gait": bool(is_finite(result)),
        "cost_of_transport": float(result.cost_of_transport) if result.success else None,
        "timestamp": datetime.now(timezone.utc).isoformat(),
        "figures": summary if result.success else {k: summary[k] for k in DIAGNOSTICS}, "gait_sha256": None,
    }


def is_finite(result: GaitResult) -> bool:
    """Whether every array of a result is finite (a gait file must load; a diverged iterate does not)."""
    return all(np.all(np.isfinite(getattr(result, k))) for k in ARRAYS)


def index_row(record: dict) -> dict:
    """A record flattened to one row of strings."""
    row = {
        "key": record["key"], "status": record["status"], "success": record["success"],
        "has_gait": record["has_gait"], "timestamp": record["timestamp"],
        "n_attempts": len(record["attempts"]), "attempts": json.dumps(record["attempts"], default=json_default),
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
    return {k: cell(v) for k, v in row.items()}


def cell(value) -> str:
    """One index cell: ``repr`` of a float (round-trips), ``""`` for None."""
    if value is None:
        return ""
    if isinstance(value, np.generic):
        value = value.item()  # repr(np.float64(x)) is "np.float64(x)"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ("nan" if math.isnan(value) else repr(value))
    return str(value)


def standard_columns() -> list[str]:
    """The index columns every store has, in order (further figures follow as they appear)."""
    return [*BASE_COLUMNS, *(f"config.{f.name}" for f in dataclasses.fields(ProblemConfig)), *FIGURE_COLUMNS]


def rows_to_csv(rows: Iterable[dict]) -> str:
    """``index.csv``'s text: the standard columns, then every other column in the order seen."""
    rows = list(rows)
    columns = standard_columns()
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
