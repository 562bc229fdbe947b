"""Running studies: resume after a re-run or a SIGKILL, continuation seeds, failing chains, Dask."""

from __future__ import annotations

import concurrent.futures as cf
import json
import os
import signal
import socket
import subprocess
import sys
import time
from functools import partial
from pathlib import Path

import pytest

from ernie_rws.cli import main as cli_main
from ernie_rws.errors import ConfigError
from ernie_rws.result import load_gait
from ernie_rws.studies import ChainError, ResultStore, run_chains

import _fake_solve as fake

TESTS_DIR = Path(__file__).resolve().parent


def _all_keys(chains) -> set[str]:
    return {config.key() for chain in chains for config in chain}


def _n_stored(root: Path) -> int:
    return len(ResultStore(root, repair=False).keys()) if root.is_dir() else 0


def _assert_intact(store: ResultStore) -> None:
    """Every gait file loads, every record parses, and the index has exactly one row per stored point."""
    for path in store.gaits_dir.glob("*.npz"):
        assert load_gait(path).config.key() == path.stem
    for path in store.records_dir.glob("*.json"):
        assert json.loads(path.read_text())["key"] == path.stem
    keys = [row["key"] for row in store.index_rows()]
    assert len(keys) == len(set(keys)) and set(keys) == set(store.keys())


def test_rerunning_a_study_skips_what_is_done(tmp_path):
    """A second run of a finished study on the process pool calls the optimiser zero times."""
    chains = fake.study_chains(3, 4)
    log = tmp_path / "calls.log"
    solve = partial(fake.fake_solve, log=str(log), fail_above=0.22)  # the last point of each chain fails
    first = run_chains(chains, tmp_path / "store", solve=solve, workers=2, progress=True)
    calls = fake.solve_calls(log)
    assert sorted(k for k, _ in calls) == sorted(_all_keys(chains))  # each point solved exactly once
    assert (first.n_points, first.n_done_before, first.n_solved, first.n_infeasible) == (12, 0, 9, 3)
    assert first.complete and first.errors == []
    second = run_chains(chains, tmp_path / "store", solve=solve, workers=2, progress=True)
    assert fake.solve_calls(log) == calls
    assert (second.n_done_before, second.n_solved, second.n_infeasible, second.n_failed) == (12, 0, 0, 3)
    assert second.chain_results == [None, None, None]  # nothing was even submitted


def test_chain_seeds_each_point_from_its_converged_predecessor(tmp_path):
    """Along a chain the first point gets the built-in seed, later ones the last converged point, past failures."""
    (chain,) = fake.study_chains(1, 4)
    log = tmp_path / "calls.log"
    solve = partial(fake.fake_solve, log=str(log), fail_above=0.17)  # speeds 0.10, 0.15 converge; 0.20, 0.25 fail
    with cf.ThreadPoolExecutor(1) as executor:
        run_chains([chain], tmp_path / "store", solve=solve, executor=executor, progress=False)
    keys = [c.key() for c in chain]
    assert fake.solve_calls(log) == [(keys[0], "-"), (keys[1], keys[0]), (keys[2], keys[1]), (keys[3], keys[1])]
    store = ResultStore(tmp_path / "store")
    assert [json.loads(a)[0]["seed"] for a in store.table().set_index("key").loc[keys, "attempts"]] == [
        "built-in", f"previous:{keys[0]}", f"previous:{keys[1]}", f"previous:{keys[1]}"]
    # resuming half-way seeds the first missing point from the stored predecessor
    for key in keys[2:]:
        store.record_path(key).unlink()
        store.gait_path(key).unlink()
    ResultStore(tmp_path / "store").reindex()
    log.unlink()
    with cf.ThreadPoolExecutor(1) as executor:
        run_chains([chain], tmp_path / "store", solve=solve, executor=executor, progress=False)
    assert fake.solve_calls(log) == [(keys[2], keys[1]), (keys[3], keys[1])]


def test_infeasible_points_of_a_study_are_stored_with_their_status_and_no_cost(tmp_path):
    """Points the optimiser cannot solve end up in the index as infeasible, with the status and a NaN cost."""
    chains = fake.study_chains(2, 3)
    solve = partial(fake.fake_solve, fail_above=0.12)
    with cf.ThreadPoolExecutor(2) as executor:
        report = run_chains(chains, tmp_path / "store", solve=solve, executor=executor, progress=False)
    assert (report.n_solved, report.n_infeasible, report.n_failed) == (2, 4, 4)
    table = ResultStore(tmp_path / "store").table()
    failed = table[~table["success"]]
    assert len(failed) == 4 and (failed["config.speed"] > 0.12).all()
    assert (failed["status"] == fake.INFEASIBLE_STATUS).all() and failed["cost_of_transport"].isna().all()
    assert table[table["success"]]["cost_of_transport"].notna().all()


def test_a_chain_that_raises_does_not_stop_the_others(tmp_path):
    """A bug in one chain is reported with its traceback after the others have finished and been stored."""
    chains = fake.study_chains(3, 2)  # added masses 2, 4, 6 kg
    solve = partial(fake.exploding_solve, explode_mass=4.0)
    with cf.ThreadPoolExecutor(2) as executor, pytest.raises(ChainError, match="1 of 3 chains failed") as info:
        run_chains(chains, tmp_path / "store", solve=solve, executor=executor, progress=False)
    report = info.value.report
    assert [i for i, _ in report.errors] == [1] and "fake optimiser bug" in report.errors[0][1]
    assert report.n_stored == 4 and not report.complete
    assert set(ResultStore(tmp_path / "store").keys()) == _all_keys([chains[0], chains[2]])


def test_a_worker_that_dies_loses_only_its_point_in_flight(tmp_path):
    """A pool worker killed mid-point is replaced; its chain resumes from the store and the study completes."""
    chains = fake.study_chains(2, 4)
    die_at = chains[0][2]
    log = tmp_path / "calls.log"
    solve = partial(fake.dying_solve, log=str(log), die_at=die_at.key(), flag=str(tmp_path / "died"))
    report = run_chains(chains, tmp_path / "store", solve=solve, workers=2, progress=False)
    assert (tmp_path / "died").exists() and report.pool_restarts == 1
    assert report.complete and report.errors == []
    calls = [key for key, _ in fake.solve_calls(log)]
    assert all(calls.count(c.key()) == 1 for c in chains[0])  # its predecessors were not solved again
    assert set(calls) == _all_keys(chains)
    assert dict(fake.solve_calls(log))[die_at.key()] == chains[0][1].key()  # and it was seeded from the store
    _assert_intact(ResultStore(tmp_path / "store"))


def test_run_chains_refuses_two_executors_at_once(tmp_path):
    """Asking for a process pool and a Dask scheduler together is refused, naming both options."""
    with pytest.raises(ConfigError, match="workers/scheduler"):
        run_chains(fake.study_chains(1, 1), tmp_path / "store", workers=2, scheduler="tcp://127.0.0.1:1")
    with pytest.raises(ConfigError, match="workers"):
        run_chains(fake.study_chains(1, 1), tmp_path / "store", workers=0)


def _start_script(tmp_path, code: str, **popen) -> subprocess.Popen:
    """Run ``code`` as a script in its own Python process, with the tests' helpers importable."""
    script = tmp_path / "study.py"
    script.write_text(code)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS_DIR), os.environ.get("PYTHONPATH", "")])}
    return subprocess.Popen([sys.executable, str(script)], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, **popen)


def test_a_study_killed_by_sigkill_resumes_with_nothing_lost_or_corrupted(tmp_path):
    """SIGKILL of a running study (parent and workers) loses only points in flight; the re-run solves just those."""
    root, log = tmp_path / "store", tmp_path / "killed.log"
    n_chains, n_points = 2, 10
    chains = fake.study_chains(n_chains, n_points)
    code = ("import sys, _fake_solve\n"
            "if __name__ == '__main__':\n"
            f"    _fake_solve.run_study({str(root)!r}, {str(log)!r}, {n_chains}, {n_points}, delay=0.15)\n")
    proc = _start_script(tmp_path, code, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while _n_stored(root) < 5:
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "the study stored nothing within 60 s"
            time.sleep(0.01)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the whole process group: parent and pool workers
        proc.wait(10)
        proc.stderr.close()
    time.sleep(0.2)  # let the kernel reap the workers too
    stored_at_kill = set(ResultStore(root, repair=False).keys())
    assert 5 <= len(stored_at_kill) < n_chains * n_points, "the kill did not happen mid-run"
    solved_before = {key for key, _ in fake.solve_calls(log)}
    assert stored_at_kill <= solved_before

    store = ResultStore(root)  # repairs the index if the kill fell between two writes
    _assert_intact(store)
    assert set(store.keys()) == stored_at_kill
    assert all(store.get(key) is not None for key in stored_at_kill)

    rerun_log = tmp_path / "rerun.log"
    with cf.ThreadPoolExecutor(2) as executor:
        report = run_chains(chains, root, solve=partial(fake.fake_solve, log=str(rerun_log)), executor=executor,
                            progress=False)
    resolved = [key for key, _ in fake.solve_calls(rerun_log)]
    assert sorted(resolved) == sorted(_all_keys(chains) - stored_at_kill)  # each missing point once, nothing else
    assert report.complete and report.n_done_before == len(stored_at_kill)
    _assert_intact(store)
    assert set(store.keys()) == _all_keys(chains)


def test_dask_cluster_stores_the_same_points_as_the_process_pool(tmp_path):
    """run_chains on a Dask LocalCluster (two worker processes) stores the same keys and statuses as the pool."""
    import distributed
    chains = fake.study_chains(3, 3)
    solve = partial(fake.fake_solve, fail_above=0.12)
    pool = run_chains(chains, tmp_path / "pool", solve=solve, workers=2, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        dask = run_chains(chains, tmp_path / "dask", solve=solve, scheduler=cluster.scheduler_address, progress=True)
    assert dask.complete and dask.errors == [] and dask.n_stored == pool.n_stored == 9
    pool_store, dask_store = ResultStore(tmp_path / "pool"), ResultStore(tmp_path / "dask")
    assert pool_store.statuses() == dask_store.statuses()
    assert set(dask_store.keys()) == _all_keys(chains)
    _assert_intact(dask_store)


def _gone(process) -> bool:
    """Whether a process has exited (a zombie waiting for init to reap it has)."""
    import psutil

    try:
        return process.status() == psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return True


def _kill_and_assert_nothing_remains(proc: subprocess.Popen, log: Path, n_points: int) -> None:
    """Once ``proc`` solves, SIGKILL it alone (not its process group) and assert that within 5 s every process
    it started has exited."""
    import psutil

    run = []
    try:
        deadline = time.monotonic() + 60
        while not fake.solve_calls(log):  # a worker is solving
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "the run solved nothing within 60 s"
            time.sleep(0.02)
        run = psutil.Process(proc.pid).children(recursive=True)
        assert run, "the run has no worker process"
        proc.kill()
        proc.wait(10)
        deadline = time.monotonic() + 5
        while not all(_gone(p) for p in run) and time.monotonic() < deadline:
            time.sleep(0.05)
        left = [(p.pid, p.cmdline()) for p in run if not _gone(p)]
        assert left == [], f"still running 5 s after the run was killed: {left}"
        assert len(fake.solve_calls(log)) < n_points, "the run had finished before the kill"
    finally:
        proc.stderr.close()
        for p in run:
            if not _gone(p):
                p.kill()


def test_a_killed_cli_leaves_no_process_of_its_run_behind(tmp_path):
    """SIGKILL of `ernie-rws sweep --workers 1` mid-run: within a few seconds every process it started -
    pool worker, multiprocessing helpers - has exited (they die with their parent)."""
    import psutil  # noqa: F401  (distributed's dependency)
    log = tmp_path / "calls.log"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS_DIR), os.environ.get("PYTHONPATH", "")]),
           "ERNIE_RWS_FAKE_LOG": str(log), "ERNIE_RWS_FAKE_DELAY": "0.3"}
    command = [str(Path(sys.executable).parent / "ernie-rws"), "sweep", "--axis", "speed", "--start", "0.1", "--stop", "0.3",
               "--num", "20", "--robot", "point-mass", "-N", "5", "--store", str(tmp_path / "store"), "--workers", "1",
               "--solver", "_fake_solve:env_solve", "--no-progress"]
    proc = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _kill_and_assert_nothing_remains(proc, log, 20)


def test_a_killed_client_of_a_local_dask_cluster_leaves_no_process_behind(tmp_path):
    """SIGKILL of a study running on a Dask LocalCluster it started: within a few seconds its scheduler
    and worker processes have exited too."""
    import distributed  # noqa: F401  (a core dependency: missing, the test fails)
    import psutil  # noqa: F401  (distributed's dependency)
    log = tmp_path / "calls.log"
    code = ("import _fake_solve\n"
            "if __name__ == '__main__':\n"
            f"    _fake_solve.run_study_on_local_cluster({str(tmp_path / 'store')!r}, {str(log)!r}, 2, 20, delay=0.3)\n")
    proc = _start_script(tmp_path, code)
    _kill_and_assert_nothing_remains(proc, log, 40)


def test_a_run_whose_points_do_not_all_reach_the_store_raises_saying_how_many(tmp_path):
    """A study whose chains return without storing every point fails, naming the number missing."""
    chains = fake.study_chains(2, 3)
    with cf.ThreadPoolExecutor(2) as executor, pytest.raises(ChainError, match="4 of 6 points did not reach the store"):
        run_chains(chains, tmp_path / "store", solve=fake.fake_solve, solve_chain=fake.forgetful_chain, executor=executor,
                   progress=False)
    with cf.ThreadPoolExecutor(2) as executor:
        report = run_chains(chains, tmp_path / "store", solve=fake.fake_solve, solve_chain=fake.forgetful_chain,
                            executor=executor, progress=False, raise_on_error=False)
    assert report.errors == [] and report.n_missing == 4 and not report.complete


def test_the_sweep_cli_exits_non_zero_when_points_are_missing(tmp_path, capsys):
    """`ernie-rws sweep` whose optimiser breaks half-way prints the table, then exits 2 saying how many are missing."""
    code = cli_main(["sweep", "--axis", "speed", "--start", "0.10", "--stop", "0.25", "--num", "4", "--robot", "point-mass",
                     "-N", "5", "--store", str(tmp_path / "store"), "--workers", "1", "--solver", "_fake_solve:broken_solve",
                     "--no-progress"])
    out, err = capsys.readouterr()
    assert code == 2
    assert "2 of 4 points did not reach the store" in err and "fake optimiser bug" in err
    assert "2 solved and 0 infeasible in this run" in out


def test_the_sweep_cli_refuses_a_solver_it_cannot_import(tmp_path, capsys):
    """`--solver` must name MODULE:FUNCTION of an importable function; anything else is refused, naming it."""
    base = ["sweep", "--axis", "speed", "--start", "0.1", "--stop", "0.2", "--num", "2", "--store", str(tmp_path / "s")]
    for value in ("nocolon", "_fake_solve:no_such_function", "no_such_module:solve"):
        assert cli_main([*base, "--solver", value]) == 2
        assert f"--solver={value!r} is not allowed" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


def test_a_chain_on_dask_reads_points_of_other_chains_from_the_client_store(tmp_path):
    """On Dask a chain reads a point it does not own (stored by the client) through the client, and its
    own points come back into the client's store with their hashes."""
    import distributed
    store = ResultStore(tmp_path / "store")
    other = fake.make_config(speed=0.3, added_mass=50.0)
    store.put(fake.make_result(other))
    chains = fake.study_chains(2, 2)
    solve_chain = partial(fake.reading_chain, other=other.key())
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=True, dashboard_address=":0") as cluster:
        report = run_chains(chains, store, solve=fake.fake_solve, solve_chain=solve_chain,
                            scheduler=cluster.scheduler_address, progress=False)
    assert report.complete and report.errors == [] and report.n_solved == 4
    for config in (c for chain in chains for c in chain):
        record = store.record(config)
        assert record["attempts"][0]["seed"] == f"read:{other.key()}:{fake.fake_cost(other)}"
    assert store.check().ok and store.check().n_points == 5
    _assert_intact(store)


def test_a_scheduler_that_does_not_answer_is_reported_by_address(tmp_path, monkeypatch):
    """run_chains given an address where no scheduler listens fails with a ClusterError naming it."""
    import distributed  # noqa: F401  (a core dependency: missing, the test fails)

    from ernie_rws.errors import ClusterError
    from ernie_rws.studies.execution import runner as execution

    monkeypatch.setattr(execution, "CONNECT_TIMEOUT", 2.0)
    with socket.socket() as s:  # a port that was free a moment ago: nothing listens there
        s.bind(("127.0.0.1", 0))
        address = f"tcp://127.0.0.1:{s.getsockname()[1]}"
    with pytest.raises(ClusterError, match=f"scheduler='{address}'"):
        run_chains(fake.study_chains(1, 1), tmp_path / "store", scheduler=address, progress=False)


def test_points_from_a_superseded_chain_attempt_are_not_written(tmp_path, monkeypatch):
    """Once a chain restarted on another worker, points still arriving from its first attempt are dropped
    (even after a late read by it); the new attempt's points are written, and reads are answered from the store."""
    import distributed

    from ernie_rws.studies import RunReport
    from ernie_rws.studies.execution import runner as execution

    answers = []

    class Replies:  # stands for the reply queue of one attempt
        def __init__(self, name, client=None):
            self.name = name

        def put(self, value):
            answers.append((self.name, value))

        def close(self):
            pass

    monkeypatch.setattr(distributed, "Queue", Replies)
    source = ResultStore(tmp_path / "worker")
    first, second = fake.make_config(speed=0.2), fake.make_config(speed=0.25)
    for config in (first, second):
        source.put(fake.make_result(config))

    def put(attempt, config):
        return {"op": "put", "chain": 0, "attempt": attempt, "record": source.record_path(config).read_bytes(),
                "gait": source.gait_path(config).read_bytes()}

    def get(attempt):
        return {"op": "get", "chain": 0, "attempt": attempt, "keys": [first.key(), second.key()]}

    store = ResultStore(tmp_path / "client")
    relay = execution._ClientRelay(store, None, "run", RunReport(1, 2, 0))
    relay.handle(get("a"))
    relay.handle(put("a", first))
    relay.handle(get("b"))  # the chain was rescheduled: attempt b starts
    relay.handle(get("a"))  # a late read of attempt a does not make it current again
    relay.handle(put("a", second))
    assert store.has(first) and not store.has(second)
    relay.handle(put("b", second))
    assert store.has(second) and store.check().ok
    assert [name for name, _ in answers] == ["ernie-rws-run-a", "ernie-rws-run-b", "ernie-rws-run-a"]
    assert [p["gait"] is not None for p in answers[0][1]["points"]] == [False, False]
    assert [p["gait"] is not None for p in answers[1][1]["points"]] == [True, False]  # b resumes after `first`


def test_a_report_of_several_passes_counts_the_chains_of_every_pass():
    """Two passes of 18 chains, each with failures: the error says how many of all 36 chain runs failed,
    never more failures than chains (a quick reproduction on a broken pool said "27 of 18")."""
    from ernie_rws.studies.execution.runner import RunReport

    first = RunReport(n_chains=18, n_points=72, n_done_before=0, errors=[(i, "boom") for i in range(18)])
    later = RunReport(n_chains=18, n_points=40, n_done_before=40, errors=[(i, "boom") for i in range(9)])
    first.absorb(later)
    message = str(ChainError(first))
    assert message.startswith("27 of 36 chains failed")
