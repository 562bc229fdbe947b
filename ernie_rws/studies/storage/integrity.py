"""A store's integrity: every gait file checked against the hash in its record, and damaged files moved aside.

:func:`check_store` reads only and takes no lock (``ernie-rws store check DIR``); :func:`repair_damage`
moves what it found into ``damaged/<UTC time>/`` so that a re-run re-solves exactly those points.
The store is passed in (any :class:`~ernie_rws.studies.storage.store.ResultStore`); this module knows only its files.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import zipfile
from datetime import datetime, timezone
from pathlib import Path
from typing import TYPE_CHECKING

from ...errors import GaitFileError, StoreError
from ...files import file_sha256
from ...result import load_gait
from .records import DAMAGED_DIR, KEY, SEARCH_DIR, keys_in

if TYPE_CHECKING:  # a type only: the store imports this module
    from .store import ResultStore


@dataclasses.dataclass
class CheckReport:
    """What :func:`check_store` found. Each problem is ``(key, what is wrong)``.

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



def check_store(store: ResultStore) -> CheckReport:
    """Verify every gait file against its record's SHA-256 and list what is damaged or missing.

    A record without a hash (a store written before hashes) cannot be verified that way: its
    gait file is loaded instead, and listed as ``unverified`` if it loads. Reads only; takes no lock.
    See :class:`CheckReport`; :func:`repair_damage` acts on it.
    """
    report = CheckReport()
    gait_keys = keys_in(store.gaits_dir, ".npz")
    record_keys = keys_in(store.records_dir, ".json")
    for key in sorted(gait_keys | record_keys):
        report.n_points += 1
        path = store.gait_path(key)
        try:
            record = store.record(key)
        except StoreError as exc:
            report.damaged.append((key, f"records/{key}.json: {exc}"))
            continue
        if record is None:
            problem = gait_problem(store, key)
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
            problem = gait_problem(store, key)
            if problem is None:
                report.unverified.append(key)
            else:
                report.damaged.append((key, f"gaits/{key}.npz (no hash in its record): {problem}"))
        elif file_sha256(path) != record["gait_sha256"]:
            reason = f"gaits/{key}.npz: SHA-256 {file_sha256(path)[:12]}... differs from its record's {record['gait_sha256'][:12]}..."
            report.damaged.append((key, reason))
    try:
        index_keys = [row.get("key") for row in store.index_rows()]
    except (OSError, csv.Error, UnicodeDecodeError):
        index_keys = []
    for key in sorted(set(index_keys) - gait_keys - record_keys):
        report.missing.append((key, f"index.csv has a row for {key}, which has neither record nor gait file"))
    report.search_damaged = check_searches(store)
    return report



def check_searches(store: ResultStore) -> list[tuple[str, str]]:
    """``("<key>/<index>", what is wrong)`` of every damaged seed of the stored searches."""
    problems = []
    for folder in sorted((store.root / SEARCH_DIR).glob("*")):
        if not (folder.is_dir() and KEY.match(folder.name)):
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



def repair_damage(store: ResultStore, report: CheckReport | None = None) -> list[Path]:
    """Move every damaged file (and the record of every missing or damaged gait) aside into
    ``damaged/<UTC time>/``, so that a re-run of the study re-solves exactly those points; never deletes.

    Also records the hash of every ``unverified`` gait file (it loaded), and rebuilds the index
    (a lone intact gait file gets its record back). Returns the paths moved aside, at their new place.
    """
    with store._locked():
        report = check_store(store) if report is None else report
        aside = store.root / DAMAGED_DIR / datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S.%fZ")
        moved = []
        for key, _ in report.damaged + report.missing:
            moved += _move_aside((store.gait_path(key), store.record_path(key)), lambda path: aside / path.parent.name)
        for name, _ in report.search_damaged:  # "<key>/<index>": a re-run of the search solves the seed again
            key, index = name.split("/")
            folder = store.search_dir(key)
            moved += _move_aside((folder / f"{index}.npz", folder / f"{index}.json"), lambda path, key=key: aside / SEARCH_DIR / key)
        for key in report.unverified:
            record = store.record(key)
            if record is not None and record.get("gait_sha256") is None and gait_problem(store, key) is None:
                record["gait_sha256"] = file_sha256(store.gait_path(key))
                store._write_record(record)
        store.reindex()
        return moved



def _move_aside(paths, folder_of) -> list[Path]:
    """Move each existing file of ``paths`` into ``folder_of(path)``; returns the new paths."""
    moved = []
    for path in paths:
        if path.is_file():
            target = folder_of(path) / path.name
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(path, target)
            moved.append(target)
    return moved



def gait_problem(store: ResultStore, key: str) -> str | None:
    """Why a gait file is not usable (does not load, or holds another configuration), or None."""
    path = store.gait_path(key)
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
