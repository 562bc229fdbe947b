"""Studies on a real Dask cluster: a scheduler and two workers started with Dask's own command line, as
separate processes, each worker in its own working directory and temporary directory and - where the
machine allows a mount namespace - with the client's folder hidden under an empty tmpfs."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import distributed  # a core dependency: missing, the suite fails
import pytest

from ernie_rws.cli import build_parser
from ernie_rws.cli.sweep import sweep_study
from ernie_rws.result import load_gait
from ernie_rws.studies import ResultStore

import _fake_solve as fake

TESTS_DIR = Path(__file__).resolve().parent
BIN = Path(sys.executable).parent
START_TIMEOUT = 60.0  # [s] for the scheduler and the workers to come up


def _tool(name: str) -> str:
    path = BIN / name
    return str(path) if path.exists() else (shutil.which(name) or pytest.skip(f"no {name!r} command next to {sys.executable}"))


def _can_hide() -> bool:
    """Whether a process can get its own mount namespace with a tmpfs over a folder (root, unshare -m)."""
    if shutil.which("unshare") is None:
        return False
    probe = subprocess.run(["unshare", "-m", "sh", "-c", "mount -t tmpfs ernie-rws-probe /mnt"], check=False, capture_output=True)
    return probe.returncode == 0


HIDE = _can_hide()


def _wait_for(condition, timeout: float, what: str, interval: float = 0.05):
    deadline = time.monotonic() + timeout
    while not (value := condition()):
        assert time.monotonic() < deadline, f"{what} within {timeout:g} s"
        time.sleep(interval)
    return value


class Cluster:
    """``dask scheduler`` and two ``dask worker`` processes; the client works in ``client_dir``."""

    def __init__(self, root: Path, delay: float):
        self.root = root
        self.client_dir = root / "client"
        self.client_dir.mkdir()
        self.scheduler_file = root / "cluster" / "scheduler.json"
        self.scheduler_file.parent.mkdir()
        self.worker_dirs = [root / f"worker{i}" for i in range(2)]
        self.hidden = HIDE
        self._logs = []
        self.scheduler = subprocess.Popen(
            [_tool("dask"), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
             "--scheduler-file", str(self.scheduler_file)],
            cwd=self.scheduler_file.parent, stdout=subprocess.DEVNULL, stderr=self._log(root / "cluster" / "scheduler.log"))
        self.workers = [self._start_worker(i, delay) for i in range(2)]
        _wait_for(lambda: self.scheduler_file.is_file() and self.scheduler_file.stat().st_size > 0, START_TIMEOUT,
                  "the scheduler wrote no scheduler file")
        self.address = json.loads(self.scheduler_file.read_text())["address"]
        with distributed.Client(self.address, timeout=START_TIMEOUT) as client:
            client.wait_for_workers(2, timeout=START_TIMEOUT)

    def _start_worker(self, i: int, delay: float) -> subprocess.Popen:
        folder = self.worker_dirs[i]
        (folder / "tmp").mkdir(parents=True)
        env = {**os.environ, "TMPDIR": str(folder / "tmp"), "ERNIE_RWS_FAKE_LOG": str(folder / "calls.log"),
               "ERNIE_RWS_FAKE_DELAY": str(delay),
               "PYTHONPATH": os.pathsep.join([str(TESTS_DIR), os.environ.get("PYTHONPATH", "")])}
        command = [_tool("dask"), "worker", "--scheduler-file", str(self.scheduler_file), "--nthreads", "1",
                   "--no-nanny", "--no-dashboard", "--name", f"worker{i}", "--local-directory", str(folder / "tmp")]
        if self.hidden:  # its own mount namespace, an empty tmpfs where the client's folder is
            command = ["unshare", "-m", "sh", "-c", 'mount -t tmpfs ernie-rws-hidden "$1" && shift && exec "$@"', "sh",
                       str(self.client_dir), *command]
        return subprocess.Popen(command, cwd=folder, env=env, stdout=subprocess.DEVNULL, stderr=self._log(folder / "worker.log"))

    def _log(self, path: Path):
        self._logs.append(open(path, "w"))  # noqa: SIM115 - closed in close(), after the process
        return self._logs[-1]

    def calls(self, i: int) -> list[str]:
        """Keys the fake optimiser solved on worker i, in order."""
        return [key for key, _ in fake.solve_calls(self.worker_dirs[i] / "calls.log")]

    def close(self) -> None:
        for proc in (*self.workers, self.scheduler):
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        for proc in (*self.workers, self.scheduler):
            try:
                proc.wait(5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5)
        for log in self._logs:
            log.close()


@pytest.fixture
def cluster(tmp_path, request):
    c = Cluster(tmp_path, delay=getattr(request, "param", 0.0))
    yield c
    c.close()


def _sweep_args(cluster: Cluster, num: int) -> list[str]:
    return ["sweep", "--axis", "speed", "--start", "0.10", "--stop", f"{0.10 + 0.02 * (num - 1):.2f}", "--num", str(num),
            "--robot", "point-mass", "-N", "5", "--store", "store", "--scheduler", cluster.address,
            "--solver", "_fake_solve:env_solve", "--no-progress"]


def _sweep(cluster: Cluster, num: int, **kwargs):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS_DIR), os.environ.get("PYTHONPATH", "")]),
           "ERNIE_RWS_FAKE_LOG": str(cluster.client_dir / "client-calls.log")}  # the client must not solve
    return [_tool("ernie-rws"), *_sweep_args(cluster, num)], dict(cwd=cluster.client_dir, env=env, **kwargs)


def _expected_keys(cluster: Cluster, num: int) -> list[str]:
    (chain,) = sweep_study(build_parser().parse_args(_sweep_args(cluster, num))).chains()
    return [c.key() for c in chain]


def _assert_complete_and_intact(store: ResultStore, keys: list[str]) -> None:
    assert store.keys() == sorted(keys)
    for key in keys:
        record = store.record(key)
        assert record["success"] and record["gait_sha256"], record
        assert load_gait(store.gait_path(key)).config.key() == key
    index = [row["key"] for row in store.index_rows()]
    assert sorted(index) == sorted(keys), "duplicate or missing index rows"
    check = store.check()
    assert check.ok and check.unverified == [] and check.n_points == len(keys), check


def test_a_sweep_on_a_cluster_without_shared_disk_reaches_the_client_store(cluster):
    """`ernie-rws sweep --scheduler` on two `dask worker`s that cannot see the client's folder: every point
    is solved once on a worker and arrives, intact and hashed, in the client's store."""
    num = 6
    command, kwargs = _sweep(cluster, num)
    run = subprocess.run(command, check=False, capture_output=True, text=True, timeout=120, **kwargs)
    assert run.returncode == 0, run.stderr
    assert f"{num} solved and 0 infeasible in this run" in run.stdout
    keys = _expected_keys(cluster, num)
    _assert_complete_and_intact(ResultStore(cluster.client_dir / "store", repair=False), keys)
    solved = cluster.calls(0) + cluster.calls(1)
    assert sorted(solved) == sorted(keys), "each point solved exactly once, on a worker"
    assert not (cluster.client_dir / "client-calls.log").exists(), "the client solved something itself"
    for folder in cluster.worker_dirs:  # each chain's private store is removed when it ends
        assert list((folder / "tmp").glob("ernie-rws-chain-*")) == []
    # a re-run finds every point stored and solves nothing
    again = subprocess.run(command, check=False, capture_output=True, text=True, timeout=120, **kwargs)
    assert again.returncode == 0 and f"0 solved and 0 infeasible in this run, {num} done before" in again.stdout
    assert sorted(cluster.calls(0) + cluster.calls(1)) == sorted(keys)
    if cluster.hidden:  # in the workers' mount namespaces the client's folder was an empty tmpfs all along
        with distributed.Client(cluster.address) as client:
            seen = client.run(os.listdir, str(cluster.client_dir))
        assert len(seen) == 2 and all(listing == [] for listing in seen.values()), seen
        assert (cluster.client_dir / "store" / "index.csv").is_file()


def test_a_hidden_folder_is_empty_in_the_namespace_and_intact_outside(tmp_path):
    """Where the cluster tests hide the client's folder (root, ``unshare -m``), a file in it is not seen from
    inside the new mount namespace and is still there outside: the hiding the cluster tests rely on holds."""
    if os.geteuid() != 0 or shutil.which("unshare") is None:
        pytest.skip("hiding a folder needs root and unshare -m; the cluster tests then run with workers that see it")
    assert HIDE, "root with unshare -m, yet a tmpfs could not be mounted in a new mount namespace"
    (tmp_path / "client.txt").write_text("the client's")
    inside = subprocess.run(["unshare", "-m", "sh", "-c", f"mount -t tmpfs hidden {tmp_path} && ls -A {tmp_path}"],
                            check=True, capture_output=True, text=True)
    assert inside.stdout.strip() == ""
    assert (tmp_path / "client.txt").read_text() == "the client's"


@pytest.mark.slow
@pytest.mark.parametrize("cluster", [0.3], indirect=True)  # [s] per fake solve: the kill lands mid-chain
def test_a_worker_killed_mid_run_is_replaced_and_nothing_is_lost_or_duplicated(cluster):
    """SIGKILL of the worker running the chain: Dask reschedules it on the other worker, which resumes from
    the client's store; the run completes, each point stored once, at most the point in flight solved twice."""
    num = 10
    command, kwargs = _sweep(cluster, num)
    cli = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs)
    try:
        victim = _wait_for(lambda: next((i + 1 for i in range(2) if len(cluster.calls(i)) >= 3), None), 60,
                           "no worker solved 3 points") - 1
        cluster.workers[victim].kill()
        cluster.workers[victim].wait(10)
        _, err = cli.communicate(timeout=120)
    finally:
        if cli.poll() is None:
            cli.kill()
    assert cli.returncode == 0, err
    keys = _expected_keys(cluster, num)
    _assert_complete_and_intact(ResultStore(cluster.client_dir / "store", repair=False), keys)
    before, after = cluster.calls(victim), cluster.calls(1 - victim)
    assert 3 <= len(before) < num and after, "the chain did not move to the other worker"
    assert set(before) | set(after) == set(keys)
    assert len(set(before) & set(after)) <= 1, "points stored before the kill were solved again"
    assert len(after) == len(set(after))


@pytest.mark.slow
@pytest.mark.parametrize("cluster", [0.3], indirect=True)
def test_a_killed_client_leaves_its_chain_stopped_on_the_cluster(cluster):
    """SIGKILL of the client mid-sweep: within seconds no worker runs its chain any more, and a re-run of
    the sweep solves only what is missing."""
    num = 12
    command, kwargs = _sweep(cluster, num)
    cli = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, **kwargs)
    try:
        _wait_for(lambda: len(cluster.calls(0)) + len(cluster.calls(1)) >= 2, 60, "no worker solved 2 points")
    finally:
        cli.kill()
        cli.wait(10)
    with distributed.Client(cluster.address) as client:
        def busy():
            return sum(client.run(lambda dask_worker: len(dask_worker.state.executing)).values())

        _wait_for(lambda: busy() == 0, 10, "a worker still runs the killed client's chain", interval=0.2)
    n_calls = [len(cluster.calls(i)) for i in range(2)]
    assert sum(n_calls) < num, "the chain ran to its end"
    stored = set(ResultStore(cluster.client_dir / "store", repair=False).keys())
    rerun = subprocess.run(command, check=False, capture_output=True, text=True, timeout=120, **kwargs)
    assert rerun.returncode == 0, rerun.stderr
    assert f"{len(stored)} done before" in rerun.stdout
    keys = _expected_keys(cluster, num)
    _assert_complete_and_intact(ResultStore(cluster.client_dir / "store", repair=False), keys)
    resolved = [key for i in range(2) for key in cluster.calls(i)[n_calls[i]:]]
    assert sorted(resolved) == sorted(set(keys) - stored), "the re-run solved a stored point again, or missed one"
