"""Cheap stand-ins for the optimiser, and the test studies built on them.

Everything here is a top-level function so that it pickles by reference into worker processes
(process pools, Dask workers). The fake solves log every call to a file (one line per call:
``<key> <seed key or ->``), the only counter that works across processes.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

import numpy as np

from ernie_rws.config import ProblemConfig
from ernie_rws.model import GRAVITY, LEG_LENGTH
from ernie_rws.result import GaitResult
from ernie_rws.studies import ResultStore, attempt_record

N = 5  # waypoints of every test problem
DURATION = 0.4  # [s] of every fake half step
INFEASIBLE_STATUS = "Infeasible_Problem_Detected"
COORDINATES = ("x_h", "z_h", "pitch", "left_hip", "left_knee", "right_hip", "right_knee", "wheel")
ACTUATORS = ("left_hip", "left_knee", "right_hip", "right_knee", "wheel")
CONTACTS = ("left_foot_x", "left_foot_z", "right_foot_x", "right_foot_z", "left_knee_stop", "right_knee_stop")


def make_config(speed: float = 0.2, added_mass: float = 10.0, **changes) -> ProblemConfig:
    """A wheel-biped problem with N=5 waypoints."""
    return ProblemConfig(N=N, robot="wheel", speed=speed, added_mass=added_mass, **changes)


def fake_cost(config: ProblemConfig) -> float:
    """The c_et the fake optimiser reports [-]: a bowl in speed, rising with the added mass."""
    speed = 0.2 if config.speed is None else config.speed
    return 0.1 + (speed - 0.3) ** 2 + 1e-3 * config.added_mass


def make_result(config: ProblemConfig, *, success: bool = True, seed: str = "") -> GaitResult:
    """A synthetic gait of ``config.N`` waypoints whose figures are consistent with its arrays."""
    n = config.N
    speed = 0.2 if config.speed is None else config.speed
    step = speed * DURATION * math.sqrt(GRAVITY * LEG_LENGTH)  # [m] d_s = v* T sqrt(g l)
    t = np.linspace(0.0, DURATION, n)
    q = np.zeros((n, len(COORDINATES)))
    q[:, 0] = np.linspace(0.0, step, n)
    q[:, 1] = 0.6
    v = np.gradient(q, t, axis=0)
    u = np.full((n, len(ACTUATORS)), 0.5)
    lam = np.zeros((n, len(CONTACTS)))
    lam[:, 1] = 200.0
    cost = np.float64(fake_cost(config))  # numpy scalars, as the optimiser's figures are
    mass = 20.0 + config.added_mass
    energy = cost * mass * GRAVITY * step  # [J] c_et = E / (m g d_s)
    return GaitResult(
        config=config, t=t, q=q, v=v, u=u, lam=lam, coordinate_names=COORDINATES, actuator_names=ACTUATORS,
        contact_names=CONTACTS, foot_frames=("left_foot", "right_foot"), urdf="<robot name='fake'/>",
        total_mass=mass, success=success, status="Solve_Succeeded" if success else INFEASIBLE_STATUS,
        iterations=17, solve_time=0.01, complementarity_residual=1e-7, violations={"dynamics": 1e-9},
        energy=energy, energy_per_motor=np.full(len(ACTUATORS), energy / len(ACTUATORS)),
        cost_of_transport=cost, cost_of_transport_smooth=cost * 1.01, seed=seed,
    )


def fake_solve(config: ProblemConfig, seed: GaitResult | None = None, *, log: str | None = None,
               delay: float = 0.0, fail_above: float | None = None) -> GaitResult:
    """Log the call, wait ``delay`` [s], return a synthetic gait; it does not converge when
    ``config.speed > fail_above``."""
    if log is not None:
        line = f"{config.key()} {seed.config.key() if seed is not None else '-'}\n"
        fd = os.open(log, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, line.encode())  # one short O_APPEND write: lines from many processes never interleave
        finally:
            os.close(fd)
    if delay:
        time.sleep(delay)
    failed = fail_above is not None and config.speed is not None and config.speed > fail_above
    return make_result(config, success=not failed, seed="built-in" if seed is None else "previous")


def solve_calls(log: str | Path) -> list[tuple[str, str]]:
    """The (key, seed key or '-') of every logged call."""
    path = Path(log)
    if not path.exists():
        return []
    return [tuple(line.split()) for line in path.read_text().splitlines() if line.strip()]


def study_chains(n_chains: int = 3, n_points: int = 4) -> list[list[ProblemConfig]]:
    """Chains along speed (0.10, 0.15, ...), one chain per added mass (2, 4, ... kg)."""
    return [[make_config(speed=round(0.10 + 0.05 * j, 4), added_mass=2.0 * (i + 1)) for j in range(n_points)]
            for i in range(n_chains)]


def put_many(root: str, speeds: list[float], start_event=None) -> int:
    """Store a synthetic gait at each speed (from another process); returns the number of puts."""
    if start_event is not None:
        start_event.wait(30)
    store = ResultStore(root)
    for speed in speeds:
        config = make_config(speed=speed)
        store.put(make_result(config), attempts=[{"seed": f"pid {os.getpid()}", "success": True}])
    return len(speeds)


def exploding_solve(config: ProblemConfig, seed: GaitResult | None = None, *, explode_mass: float) -> GaitResult:
    """A solve with a bug: it raises for every problem with ``added_mass == explode_mass``."""
    if config.added_mass == explode_mass:
        raise RuntimeError(f"fake optimiser bug at added_mass={explode_mass}")
    return make_result(config)


def run_study(root: str, log: str, n_chains: int, n_points: int, delay: float) -> None:
    """A study on a process pool of two workers (the body of the SIGKILL test's subprocess)."""
    from functools import partial

    from ernie_rws.studies import run_chains

    run_chains(study_chains(n_chains, n_points), root, solve=partial(fake_solve, log=log, delay=delay),
               workers=2, progress=False)


def dying_solve(config: ProblemConfig, seed: GaitResult | None = None, *, log: str, die_at: str,
                flag: str) -> GaitResult:
    """Like :func:`fake_solve`, but the worker process SIGKILLs itself at the point ``die_at`` (a key),
    the first time only (``flag`` is the file that remembers it)."""
    if config.key() == die_at:
        try:
            os.close(os.open(flag, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        except FileExistsError:
            pass
        else:
            os.kill(os.getpid(), 9)
    return fake_solve(config, seed, log=log, delay=0.05)


def env_solve(config: ProblemConfig, seed: GaitResult | None = None) -> GaitResult:
    """:func:`fake_solve` configured by the environment of the process that runs it (a CLI's pool
    worker, a Dask worker): ``ERNIE_RWS_FAKE_LOG`` the log file, ``ERNIE_RWS_FAKE_DELAY`` [s].

    For ``ernie-rws sweep --solver _fake_solve:env_solve`` (with this folder on PYTHONPATH)."""
    return fake_solve(config, seed, log=os.environ.get("ERNIE_RWS_FAKE_LOG") or None,
                      delay=float(os.environ.get("ERNIE_RWS_FAKE_DELAY", "0")))


def broken_solve(config: ProblemConfig, seed: GaitResult | None = None) -> GaitResult:
    """A solve with a bug above speed 0.15 (for ``ernie-rws sweep --solver _fake_solve:broken_solve``)."""
    if config.speed is not None and config.speed > 0.15:
        raise RuntimeError(f"fake optimiser bug at speed={config.speed}")
    return make_result(config)


def forgetful_chain(chain, store: ResultStore, solve) -> list[dict]:
    """A ``solve_chain`` that solves every point but stores only the first (a chain that loses results)."""
    for n, config in enumerate(chain):
        result = solve(config)
        if n == 0:
            store.put(result)
    return []


def reading_chain(chain, store: ResultStore, solve, *, other: str) -> list[dict]:
    """A ``solve_chain`` that reads the stored point ``other`` (a key of another chain) and notes its c_et
    in the attempts of every point it stores."""
    base = store.get(other)
    for config in chain:
        result = solve(config)
        store.put(result, attempts=[{**attempt_record(result), "seed": f"read:{base.config.key()}:{base.cost_of_transport}"}])
    return [{"key": c.key(), "outcome": "solved"} for c in chain]


def run_study_on_local_cluster(root: str, log: str, n_chains: int, n_points: int, delay: float) -> None:
    """A study on a Dask LocalCluster of two worker processes started here (the body of a SIGKILL test)."""
    from functools import partial

    from distributed import LocalCluster

    from ernie_rws.studies import run_chains

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        run_chains(study_chains(n_chains, n_points), root, solve=partial(fake_solve, log=log, delay=delay),
                   scheduler=cluster.scheduler_address, progress=False)
