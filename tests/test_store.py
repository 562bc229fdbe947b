"""The results store: round trips, infeasible points, atomic writes, repair after a crash, two writers."""

from __future__ import annotations

import concurrent.futures as cf
import json
import math
import multiprocessing
import os
import pickle
from functools import partial

import numpy as np
import pytest

from ernie_rws.cli import main as cli_main
from ernie_rws.errors import StoreError
from ernie_rws.result import load_gait
from ernie_rws.studies import ResultStore, atomic_write, run_chains
from ernie_rws.studies.storage.store import INDEX_NAME, file_sha256

import _fake_solve as fake


def _temporaries(root) -> list[str]:
    return [str(p) for p in root.rglob(".*.tmp*")]


def _assert_intact(store: ResultStore) -> None:
    """Every gait file loads, every record parses, and the index has exactly one row per point."""
    for path in store.gaits_dir.glob("*.npz"):
        assert load_gait(path).config.key() == path.stem
    for path in store.records_dir.glob("*.json"):
        assert json.loads(path.read_text())["key"] == path.stem
    keys = [row["key"] for row in store.index_rows()]
    assert len(keys) == len(set(keys)), "duplicate index rows"
    assert set(keys) == set(store.keys())
    assert store.is_consistent()


def test_put_then_get_returns_the_stored_gait_and_its_figures(tmp_path):
    """A stored gait loads back with the same arrays, and its index row carries its summary figures."""
    store = ResultStore(tmp_path / "store")
    config = fake.make_config(speed=0.25)
    result = fake.make_result(config)
    assert not store.has(config) and store.get(config) is None
    path = store.put(result)
    assert path == store.gait_path(config) and path.name == f"{config.key()}.npz"
    assert store.has(config) and store.status(config) == "Solve_Succeeded"
    back = store.get(config)
    np.testing.assert_array_equal(back.q, result.q)
    assert back.config == config
    table = store.table()
    assert table["cost_of_transport"].dtype == np.float64 and table["iterations"].dtype == np.int64
    (row,) = table.to_dict("records")
    assert row["key"] == config.key() and row["success"] and row["config.speed"] == 0.25
    assert row["cost_of_transport"] == pytest.approx(result.cost_of_transport, rel=1e-15)
    assert row["speed"] == pytest.approx(0.25, rel=1e-12)
    assert row["energy_per_motor.wheel"] == pytest.approx(result.energy_per_motor[-1], rel=1e-15)
    assert json.loads(row["attempts"])[0]["cost_of_transport"] == pytest.approx(result.cost_of_transport)
    (record,) = store.records()
    assert record["config"] == config and record["success"]
    assert pickle.loads(pickle.dumps(store)).root == store.root


def test_infeasible_point_is_recorded_with_its_status_and_not_returned_as_a_cost(tmp_path):
    """A point that did not converge is stored with the solver's status; get() and the index give no cost."""
    store = ResultStore(tmp_path / "store")
    with_iterate, without = fake.make_config(speed=0.4), fake.make_config(speed=0.5)
    store.put(fake.make_result(with_iterate, success=False))  # put() of an unconverged result records it infeasible
    store.put_infeasible(without, "Maximum_Iterations_Exceeded")
    for config, status in ((with_iterate, fake.INFEASIBLE_STATUS), (without, "Maximum_Iterations_Exceeded")):
        assert store.has(config)
        assert store.status(config) == status
        assert store.get(config) is None
    last = store.get(with_iterate, infeasible=True)
    assert last is not None and not last.success
    assert store.get(without, infeasible=True) is None
    table = store.table().set_index("key")
    assert set(table.index) == {with_iterate.key(), without.key()}
    assert not table["success"].any()
    assert table["cost_of_transport"].isna().all() and table["energy"].isna().all()
    assert table.loc[with_iterate.key(), "iterations"] == 17  # solver diagnostics are kept
    assert table.loc[without.key(), "status"] == "Maximum_Iterations_Exceeded"
    assert all(json.loads(a)[0]["cost_of_transport"] is None for a in table["attempts"])
    _assert_intact(store)


def test_diverged_last_iterate_is_recorded_without_a_gait_file(tmp_path):
    """An unconverged result holding NaN is recorded as infeasible, but no unloadable gait file is written."""
    store = ResultStore(tmp_path / "store")
    config = fake.make_config(speed=0.4)
    diverged = fake.make_result(config, success=False)
    diverged.q[2, 0] = float("nan")
    store.put(diverged)
    assert store.has(config) and store.status(config) == fake.INFEASIBLE_STATUS
    assert not store.gait_path(config).exists() and store.get(config, infeasible=True) is None
    assert store.record(config)["attempts"][0]["iterations"] == 17
    _assert_intact(store)


def test_storing_a_point_again_replaces_its_row_and_attempts(tmp_path):
    """A re-solved point keeps one index row, with the attempts of its latest put."""
    store = ResultStore(tmp_path / "store")
    config = fake.make_config(speed=0.3)
    store.put_infeasible(config, fake.INFEASIBLE_STATUS, fake.make_result(config, success=False))
    attempts = [{"seed": "built-in", "success": False, "cost_of_transport": None},
                {"seed": "previous:abc", "success": True, "cost_of_transport": 0.1}]
    store.put(fake.make_result(config), attempts=attempts)
    (row,) = store.table().to_dict("records")
    assert row["success"] and row["n_attempts"] == 2 and json.loads(row["attempts"]) == attempts
    assert store.get(config).success
    store.put_infeasible(config, "Restoration_Failed")  # and back: the old converged gait no longer describes it
    assert store.get(config, infeasible=True) is None and not store.gait_path(config).exists()
    assert len(store.index_rows()) == 1
    _assert_intact(store)


def test_atomic_write_crashing_mid_write_keeps_the_previous_file(tmp_path):
    """A writer that fails half-way leaves the previous content under the final name and no temporary file."""
    path = tmp_path / "index.csv"
    atomic_write(path, lambda fh: fh.write("old,complete\n"))

    def half_then_crash(fh):
        fh.write("new,parti")
        fh.flush()
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        atomic_write(path, half_then_crash)
    assert path.read_text() == "old,complete\n"
    with pytest.raises(OSError):
        atomic_write(tmp_path / "absent.csv", half_then_crash)
    assert not (tmp_path / "absent.csv").exists()
    assert _temporaries(tmp_path) == []


def test_crash_inside_a_gait_write_leaves_no_partial_gait_file(tmp_path, monkeypatch):
    """A put that dies while writing the gait file stores nothing under the final name and keeps the store intact."""
    store = ResultStore(tmp_path / "store")
    kept, lost = fake.make_config(speed=0.2), fake.make_config(speed=0.3)
    store.put(fake.make_result(kept))
    index_before = store.index_path.read_text()

    def partial_savez(fh, **arrays):
        fh.write(b"PK\x03\x04 half a zip")
        raise OSError("killed mid-write")

    monkeypatch.setattr(np, "savez", partial_savez)
    with pytest.raises(OSError, match="killed mid-write"):
        store.put(fake.make_result(lost))
    monkeypatch.undo()
    assert not store.gait_path(lost).exists() and not store.record_path(lost).exists()
    assert not store.has(lost)
    assert _temporaries(store.root) == []
    assert store.index_path.read_text() == index_before
    reopened = ResultStore(store.root)
    assert reopened.keys() == [kept.key()] and reopened.get(kept) is not None
    _assert_intact(reopened)


def test_store_reindexes_a_gait_file_missing_from_the_index(tmp_path, monkeypatch):
    """A writer killed between the gait file and the index loses nothing: reopening the store restores the row."""
    store = ResultStore(tmp_path / "store")
    first, second = fake.make_config(speed=0.2), fake.make_config(speed=0.3)
    store.put(fake.make_result(first))

    def killed(self, record):
        raise KeyboardInterrupt  # stands for SIGKILL right after the gait file was renamed into place

    monkeypatch.setattr(ResultStore, "_write_record", killed)
    with pytest.raises(KeyboardInterrupt):
        store.put(fake.make_result(second))
    monkeypatch.undo()
    assert store.gait_path(second).exists() and second.key() not in store.statuses()
    assert store.has(second)  # the gait file is the truth, even before the repair
    reopened = ResultStore(store.root)
    assert set(reopened.statuses()) == {first.key(), second.key()}
    assert reopened.get(second).config == second
    assert "rebuilt" in reopened.record(second)["attempts"][0]["note"]
    (store.root / INDEX_NAME).unlink()  # a lost index is rebuilt whole
    assert set(ResultStore(store.root).statuses()) == {first.key(), second.key()}
    _assert_intact(reopened)


def test_store_refuses_a_record_whose_gait_file_is_missing(tmp_path):
    """A record that names a gait file which is gone is reported, not silently dropped."""
    store = ResultStore(tmp_path / "store")
    config = fake.make_config(speed=0.2)
    store.put(fake.make_result(config))
    store.gait_path(config).unlink()
    with pytest.raises(StoreError, match="missing"):
        store.get(config)
    with pytest.raises(StoreError, match="missing"):
        store.reindex()


def test_two_processes_writing_to_one_store_do_not_corrupt_it(tmp_path):
    """Two processes putting 40 points each (20 in common) leave 60 rows, no duplicate, every file loadable."""
    root = str(tmp_path / "store")
    ResultStore(root)
    speeds = [round(0.05 + 0.005 * i, 4) for i in range(60)]
    ctx = multiprocessing.get_context("spawn")
    start = ctx.Event()
    writers = [ctx.Process(target=fake.put_many, args=(root, part, start)) for part in (speeds[:40], speeds[20:])]
    for w in writers:
        w.start()
    start.set()
    for w in writers:
        w.join(60)
    assert [w.exitcode for w in writers] == [0, 0]
    store = ResultStore(root, repair=False)
    _assert_intact(store)
    assert set(store.statuses()) == {fake.make_config(speed=s).key() for s in speeds}
    assert len(store.table()) == 60
    assert _temporaries(store.root) == []


def test_reader_sees_a_complete_index_while_another_process_writes(tmp_path):
    """Reading the table while another process puts never sees a partial index, and rows only accumulate."""
    root = str(tmp_path / "store")
    store = ResultStore(root)
    speeds = [round(0.05 + 0.005 * i, 4) for i in range(40)]
    writer = multiprocessing.get_context("spawn").Process(target=fake.put_many, args=(root, speeds))
    writer.start()
    counts = []
    while writer.is_alive() or not counts:
        table = store.table()
        assert list(table.columns[:3]) == ["key", "status", "success"]
        assert not table["success"].isna().any() if len(table) else True
        counts.append(len(table))
    writer.join(60)
    assert writer.exitcode == 0
    assert counts == sorted(counts)
    assert len(store.table()) == 40
    assert all(math.isfinite(c) for c in store.table()["cost_of_transport"])


def test_store_key_must_be_a_config_or_its_hash(tmp_path):
    """A malformed key is refused with a message naming what is allowed (no path outside the store)."""
    store = ResultStore(tmp_path / "store")
    with pytest.raises(StoreError, match="20 hex digits"):
        store.has("../../etc/passwd")
    assert os.listdir(store.root / "gaits") == []


# ----------------------------------------------------------------------------- damage after the fact


def _solved_study(tmp_path, log):
    """Two chains of three points solved into a store; returns (chains, store)."""
    chains = fake.study_chains(2, 3)
    with cf.ThreadPoolExecutor(2) as executor:
        run_chains(chains, tmp_path / "store", solve=partial(fake.fake_solve, log=str(log)), executor=executor, progress=False)
    return chains, ResultStore(tmp_path / "store")


def _rerun(chains, store, log) -> list[str]:
    """Re-run the study; returns the keys it solved."""
    log.unlink(missing_ok=True)
    with cf.ThreadPoolExecutor(2) as executor:
        report = run_chains(chains, store.root, solve=partial(fake.fake_solve, log=str(log)), executor=executor,
                            progress=False)
    assert report.complete
    return [key for key, _ in fake.solve_calls(log)]


def _truncate(path):
    path.write_bytes(path.read_bytes()[:1000])


def _flip_one_byte(path):
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x01
    path.write_bytes(bytes(data))


DAMAGE = {"truncated": _truncate, "one byte flipped": _flip_one_byte, "deleted": lambda path: path.unlink()}


@pytest.mark.parametrize("damage", DAMAGE)
def test_store_check_finds_a_damaged_gait_file_and_a_rerun_resolves_exactly_it(tmp_path, damage, capsys):
    """A gait file truncated, with one byte flipped, or deleted is listed by `store check`; after `--repair`
    (which moves it aside, never deletes) a re-run of the study re-solves that point and nothing else."""
    log = tmp_path / "calls.log"
    chains, store = _solved_study(tmp_path, log)
    victim = chains[0][1]
    original = store.gait_path(victim).read_bytes()
    DAMAGE[damage](store.gait_path(victim))
    assert store.is_consistent()  # the quick check lists folders only: it sees none of these

    assert cli_main(["store", "check", str(store.root)]) == 1
    out = capsys.readouterr().out
    kind = "missing" if damage == "deleted" else "damaged"
    (line,) = [line for line in out.splitlines() if victim.key() in line]  # that point, and only it
    assert line.startswith(f"{kind}     {victim.key()}")
    assert "6 points checked" in out
    report = store.check()
    assert [key for key, _ in report.damaged + report.missing] == [victim.key()] and report.unverified == []

    assert cli_main(["store", "check", str(store.root), "--repair"]) == 0
    assert "1 points marked for re-solving" in capsys.readouterr().out
    aside = sorted((store.root / "damaged").rglob("*"))
    assert f"{victim.key()}.json" in {p.name for p in aside}  # the record is kept aside, not deleted
    if damage != "deleted":
        (kept,) = [p for p in aside if p.name == f"{victim.key()}.npz"]
        assert kept.read_bytes() != original and len(kept.read_bytes()) > 0
    assert not store.has(victim)

    assert _rerun(chains, store, log) == [victim.key()]
    assert store.gait_path(victim).read_bytes() == original  # the fake optimiser is deterministic
    assert store.check().ok and cli_main(["store", "check", str(store.root)]) == 0
    _assert_intact(store)


def test_a_deleted_record_is_found_and_rebuilt_from_its_gait_file_without_a_resolve(tmp_path, capsys):
    """A deleted record is listed by `store check`; the next run rebuilds it from its intact gait file,
    hash included, and solves nothing."""
    log = tmp_path / "calls.log"
    chains, store = _solved_study(tmp_path, log)
    victim = chains[1][2]
    store.record_path(victim).unlink()
    assert not store.is_consistent()
    assert cli_main(["store", "check", str(store.root)]) == 0  # nothing is lost but its attempts
    assert f"no record   {victim.key()}" in capsys.readouterr().out
    assert store.check().rebuilt == [victim.key()]
    assert _rerun(chains, store, log) == []
    record = store.record(victim)
    assert record["gait_sha256"] == file_sha256(store.gait_path(victim)) and "rebuilt" in record["attempts"][0]["note"]
    assert store.check().ok and store.check().rebuilt == []
    _assert_intact(store)


def test_an_old_store_without_hashes_loads_and_is_checked_by_loading_its_files(tmp_path, capsys):
    """Records written before hashes still load; `store check` calls their files unverified if they load and
    damaged if not; `--repair` records the hashes of the good ones and moves the bad one aside."""
    log = tmp_path / "calls.log"
    chains, store = _solved_study(tmp_path, log)
    for path in store.records_dir.glob("*.json"):
        record = json.loads(path.read_text())
        del record["gait_sha256"]
        path.write_text(json.dumps(record))
    old = ResultStore(store.root)
    assert old.get(chains[0][0]).config == chains[0][0]
    assert sorted(old.check().unverified) == sorted(c.key() for chain in chains for c in chain)
    victim = chains[1][0]
    _truncate(old.gait_path(victim))
    assert cli_main(["store", "check", str(old.root)]) == 1
    out = capsys.readouterr().out
    assert f"damaged     {victim.key()}  gaits/{victim.key()}.npz (no hash in its record)" in out
    assert out.count("unverified  ") == 5 and "5 unverified (no hash)" in out
    assert cli_main(["store", "check", str(old.root), "--repair"]) == 0
    assert "5 records got the SHA-256" in capsys.readouterr().out
    assert all(old.record(c)["gait_sha256"] for chain in chains for c in chain if c != victim)
    assert _rerun(chains, old, log) == [victim.key()]
    report = old.check()
    assert report.ok and report.unverified == []


def test_put_files_refuses_gait_bytes_that_do_not_match_the_record(tmp_path):
    """A point whose gait file was damaged on its way (bytes differ from the record's SHA-256) is not stored."""
    source = ResultStore(tmp_path / "source")
    config = fake.make_config(speed=0.2)
    source.put(fake.make_result(config))
    record, gait = source.record(config), source.gait_path(config).read_bytes()
    target = ResultStore(tmp_path / "target")
    with pytest.raises(StoreError, match="damaged on its way"):
        target.put_files(record, gait[:-1] + bytes([gait[-1] ^ 1]))
    with pytest.raises(StoreError, match="has_gait"):
        target.put_files(record, None)
    assert not target.has(config) and target.keys() == []
    target.put_files(record, gait)
    assert target.get(config).config == config and target.check().ok
    _assert_intact(target)
