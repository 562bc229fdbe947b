"""Seeds beyond the built-in one, and a seeded multi-start ("global") search of one configuration.

Wheel seeds: the paper attributes the wheel's gains to a strong wheel torque shortly before
touchdown, the momentum being recharged earlier in the step. :func:`wheel_seeds` imposes such a
torque profile on the built-in seed (or on a neighbour's result) with a wheel rate consistent with
it; a gait in which the wheel idles is another local optimum (:func:`idle_wheel_seed`).

Search: :func:`search_seeds` draws K labelled seeds reproducibly (the built-in seed, other variants'
optima, perturbed pendulum seeds, random wheel kicks), :func:`run_search` solves them all into a
store (every result kept, resumable, on a process pool or Dask), :func:`search_summary` tells the
distinct local optima apart by c_et and by the joint trajectories.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import math
import multiprocessing
import os
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..config import ProblemConfig
from ..errors import ClusterError, ConfigError, StoreError
from ..model import model_of
from ..processes import die_with_parent
from ..result import GaitResult
from ..robot import wheel_axle_inertia
from ..seed import DEFAULT_SPEED, DEFAULT_STEP, Seed, pendulum_seed, seed_from_result
from .store import ResultStore, attempt_record

Solve = Callable[..., GaitResult]
CONNECT_TIMEOUT = 30.0  # [s] for the client to reach a Dask scheduler


def default_solve() -> Solve:
    """The optimiser, imported on first use (in the workers): the studies' (it waits for a new
    structure's compiled library, :func:`ernie_rws.studies.execution.default_solve`)."""
    from .execution import default_solve as study_solve

    return study_solve()

KICK_CENTRE, RECHARGE_CENTRE, WIDTH = 0.85, 0.4, 0.15  # [-] fractions of the step
AMPLITUDE = 0.6  # of the torque and rate limits


def _bump(s: np.ndarray, centre: float, width: float) -> np.ndarray:
    x = np.clip((s - centre) / width, -1.0, 1.0)
    return np.cos(0.5 * np.pi * x) ** 2


def wheel_torque_profile(config: ProblemConfig, N: int, h: float, sign: float = 1.0, *, kick_centre: float = KICK_CENTRE,
                         recharge_centre: float = RECHARGE_CENTRE, width: float = WIDTH,
                         amplitude: float = AMPLITUDE) -> tuple[np.ndarray, np.ndarray]:
    """Wheel torque [N m] and relative rate [rad/s] of a kick before touchdown with an earlier recharge.

    The two bumps (centres and half-width ``width`` as fractions of the step [-]) have equal impulse,
    so the wheel rate is periodic over the step; ``amplitude`` [-] is the fraction of the torque or
    rate limit (whichever binds first) that the profile reaches.
    """
    s = np.linspace(0.0, 1.0, N)
    shape = _bump(s, kick_centre, width) - _bump(s, recharge_centre, width)
    shape -= shape.mean()
    inertia = wheel_axle_inertia(config.added_mass, config.wheel_radius)
    rate_shape = np.concatenate([[0.0], np.cumsum(shape[1:]) * h]) / inertia
    rate_shape -= 0.5 * (rate_shape.max() + rate_shape.min())
    scale = amplitude * min(config.wheel_torque_max / np.abs(shape).max(), config.wheel_rate_max / np.abs(rate_shape).max())
    return sign * scale * shape, sign * scale * rate_shape


def _with_wheel_profile(base: Seed, robot, u_w: np.ndarray, w: np.ndarray, label: str) -> Seed:
    """``base`` with the wheel's torque and relative rate replaced (its angle integrated, eq. (3))."""
    iw = robot.index("wheel")
    ku = robot.actuator_names.index("wheel")
    q, v, u = base.q.copy(), base.v.copy(), base.u.copy()
    v[:, iw] = w
    q[:, iw] = np.concatenate([[0.0], np.cumsum(w[1:]) * base.h])  # eq. (3)
    u[:, ku] = u_w
    return Seed(q, v, u, base.lam.copy(), base.h, label)


def wheel_seeds(config: ProblemConfig, from_result: GaitResult | None = None) -> list[tuple[str, Seed]]:
    """Labelled seeds with the wheel kicking before touchdown, and kicking the other way."""
    if not config.has_wheel:
        return []
    robot = model_of(config)
    base = pendulum_seed(config, robot) if from_result is None else seed_from_result(from_result, config, robot)
    seeds = []
    for sign, label in ((1.0, "wheel-kick"), (-1.0, "wheel-kick-reversed")):
        u_w, w = wheel_torque_profile(config, config.N, base.h, sign)
        full = f"{label}:{'result' if from_result is not None else 'pendulum'}"
        seeds.append((full, _with_wheel_profile(base, robot, u_w, w, full)))
    return seeds


def idle_wheel_seed(baseline: GaitResult, config: ProblemConfig) -> Seed:
    """The point-mass gait ``baseline`` as a wheel gait whose wheel idles (u_w = 0, no absolute spin).

    With no torque the wheel keeps its absolute angular velocity (zero here), so it exerts nothing on
    the torso and costs nothing: the point-mass optimum is a feasible wheel gait of equal cost (the
    wheel's relative rate is minus the torso's pitch rate). A wheel optimum above its point-mass
    baseline is therefore a local optimum, and this seed leads out of it.
    """
    robot = model_of(config)
    seed = seed_from_result(baseline, config, robot)
    iw, ip, ku = robot.index("wheel"), robot.index("pitch"), robot.actuator_names.index("wheel")
    seed.q[:, iw] = -(seed.q[:, ip] - seed.q[0, ip])
    seed.v[:, iw] = -seed.v[:, ip]
    seed.u[:, ku] = 0.0
    seed.label = f"idle-wheel:{baseline.config.key()}"
    return seed


# ----------------------------------------------------------------------------- multi-start search
#
# A seeded "global" search of one configuration: K seeds, each solved to convergence, every result
# kept in the store (``search/<key>/<index>``), the best converged one offered as the key's main gait.

SEARCH_SEEDS = 64  # seeds of a full search (issue 10, item 4)
# ranges of the random perturbations, uniform unless said otherwise
DURATION_RANGE = (0.8, 1.25)  # [-] factor on the seed's free step length or speed (log-uniform): step timing
TIMING_RANGE = (-0.3, 0.3)  # [-] phase warp of pendulum_seed: mid-stance earlier (+) or later (-)
HIP_DROP_RANGE = (0.0, 0.05)  # [m] hip lowered at mid-step
PITCH_RANGE = (-0.15, 0.15)  # [rad] torso pitch (about +-8.6 deg)
KICK_AMPLITUDE_RANGE = (0.2, 0.9)  # [-] of the wheel's torque or rate limit
KICK_CENTRE_RANGE = (0.55, 0.95)  # [-] fraction of the step at the kick's peak
RECHARGE_CENTRE_RANGE = (0.15, 0.5)  # [-] fraction of the step at the recharge's peak
KICK_WIDTH_RANGE = (0.08, 0.25)  # [-] half-width of each bump, fraction of the step


@dataclass(frozen=True)
class SearchSeed:
    """One seed of a search: its place, a label, its parameters (JSON-able floats and strings) and the guess."""

    index: int
    label: str
    params: dict
    seed: Seed = field(repr=False, compare=False)

    def record(self) -> dict:
        """What the store keeps of the seed: ``{"label", "params"}``."""
        return {"label": self.label, "params": dict(self.params)}


def _pendulum_params(rng: np.random.Generator) -> dict:
    lo, hi = np.log(DURATION_RANGE)
    return {"duration": float(np.exp(rng.uniform(lo, hi))), "timing": float(rng.uniform(*TIMING_RANGE)),
            "hip_drop": float(rng.uniform(*HIP_DROP_RANGE)), "pitch": float(rng.uniform(*PITCH_RANGE))}


def _kick_params(rng: np.random.Generator) -> dict:
    return {"amplitude": float(rng.uniform(*KICK_AMPLITUDE_RANGE)), "sign": float(rng.choice((-1.0, 1.0))),
            "kick_centre": float(rng.uniform(*KICK_CENTRE_RANGE)),
            "recharge_centre": float(rng.uniform(*RECHARGE_CENTRE_RANGE)), "width": float(rng.uniform(*KICK_WIDTH_RANGE))}


def perturbed_pendulum_seed(config: ProblemConfig, robot, duration: float = 1.0, timing: float = 0.0,
                            hip_drop: float = 0.0, pitch: float = 0.0) -> Seed:
    """The built-in seed with its free step length (speed fixed) or speed (step fixed, or both free)
    scaled by ``duration`` [-] - the step's timing - and :func:`pendulum_seed`'s perturbations."""
    step = speed = None
    if duration != 1.0:
        if config.speed is not None and config.step_length is None:
            step = DEFAULT_STEP * duration  # [m] a longer step at the fixed speed: a longer step time
        else:
            speed = DEFAULT_SPEED / duration  # [-] a slower walk over the (fixed or default) step
    return pendulum_seed(config, robot, step=step, speed=speed, hip_drop=hip_drop, pitch=pitch, timing=timing)


def _other_seed(config: ProblemConfig, robot, other: GaitResult) -> tuple[Seed, str]:
    """A seed from another variant's optimum: its wheel idling for a wheel from a point mass, else by name."""
    if config.has_wheel and not other.config.has_wheel:
        return idle_wheel_seed(other, config), "idle-wheel"
    return seed_from_result(other, config, robot), "result"


def search_seeds(config: ProblemConfig, K: int = SEARCH_SEEDS, seed: int = 0,
                 others: Sequence[GaitResult] = ()) -> list[SearchSeed]:
    """The K labelled seeds of a multi-start search of ``config``, reproducibly.

    Index 0 is the built-in seed (:func:`pendulum_seed`, unperturbed); then the optima of other
    variants ``others`` (point mass <-> wheel, another regeneration, a neighbouring speed), as many
    as fit; then random seeds drawn from ``numpy.random.default_rng(seed)``: perturbed pendulum seeds
    (step timing, phase warp, hip height, torso pitch) and, for a wheel, every second one a wheel kick
    (random amplitude, sign, kick and recharge centres, width) on a perturbed pendulum seed. The
    random draws do not depend on ``others``: the j-th random seed is the same whatever comes before.
    """
    if not (isinstance(K, (int, np.integer)) and not isinstance(K, bool) and K >= 1):
        raise ConfigError("K", K, "a number of seeds >= 1")
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
        raise ConfigError("seed", seed, "an integer >= 0 for numpy.random.default_rng")
    robot = model_of(config)
    out = [SearchSeed(0, "built-in", {"kind": "built-in"}, pendulum_seed(config, robot))]
    for other in list(others)[: K - 1]:
        guess, kind = _other_seed(config, robot, other)
        params = {"kind": kind, "source": other.config.key(), "robot": other.config.robot,
                  "eta_neg_wheel": float(other.config.eta_neg_wheel),
                  "speed": float(other.speed), "step_length": float(other.step_length_normalized),
                  "cost_of_transport": float(other.cost_of_transport)}
        index = len(out)
        label = f"{kind}:{other.config.key()}"
        guess.label = f"search:{index}:{label}"
        out.append(SearchSeed(index, label, params, guess))
    rng = np.random.default_rng(int(seed))
    j = 0
    while len(out) < K:
        params = _pendulum_params(rng)
        kick = config.has_wheel and j % 2 == 1
        kick_params = _kick_params(rng) if kick else {}
        guess = perturbed_pendulum_seed(config, robot, **params)
        kind = "wheel-kick" if kick else "pendulum"
        index = len(out)
        label = f"{kind}:{seed}:{j}"
        if kick:
            u_w, w = wheel_torque_profile(config, config.N, guess.h, kick_params["sign"], kick_centre=kick_params["kick_centre"],
                                          recharge_centre=kick_params["recharge_centre"], width=kick_params["width"],
                                          amplitude=kick_params["amplitude"])
            guess = _with_wheel_profile(guess, robot, u_w, w, label)
        guess.label = f"search:{index}:{label}"
        out.append(SearchSeed(index, label, {"kind": kind, "rng_seed": int(seed), "draw": j, **params, **kick_params}, guess))
        j += 1
    return out


@dataclass(frozen=True)
class SearchRun:
    """What :func:`run_search` did: seeds in the search, solved now, stored before, converged now; [s]."""

    key: str
    n_seeds: int
    n_solved: int
    n_done_before: int
    n_converged: int
    elapsed: float
    errors: tuple[tuple[int, str], ...] = ()  # (seed index, traceback) of the seeds that raised; a re-run retries them


def _solve_seed(solve: Solve | None, config_dict: dict, index: int, seed: Seed, version: str) -> tuple[int, GaitResult]:
    """The task a worker runs: one seed solved (the configuration travels as its dict)."""
    from .. import __version__

    if version != __version__:
        raise ClusterError(f"worker runs ernie-rws {__version__}, the client {version}; install the client's version")
    solve = solve if solve is not None else default_solve()
    return index, solve(ProblemConfig.from_dict(config_dict), seed=seed)


def _store_seed(store: ResultStore, seed: SearchSeed, result: GaitResult) -> None:
    store.put_search(result, seed.index, seed.record())
    if result.success:
        store.offer(result, attempt_record(result, seed=f"search:{seed.index}:{seed.label}"))


def run_search(config: ProblemConfig, K: int, store: ResultStore | str | Path, seed: int = 0,
               others: Sequence[GaitResult] = (), workers: int | None = None, scheduler: str | None = None, *,
               executor: cf.Executor | None = None, solve: Solve | None = None, progress: bool = True) -> SearchRun:
    """Solve every seed of :func:`search_seeds` and keep every result in ``store``; re-running resumes.

    A seed whose index is already stored is skipped (its stored label must be this seed's: a search
    re-run with other ``others`` or ``seed`` is refused rather than mixed). Each result goes into
    ``search/<key>/<index>`` as it arrives, and a converged one becomes the key's main gait when it is
    the cheapest the store holds (:meth:`ResultStore.offer`). Seeds run in parallel on a local process
    pool (``workers``, default the CPUs), a given ``executor``, or a Dask cluster (``scheduler``);
    the client writes the store, so workers need not see its disk. ``solve(config, seed=Seed)`` is
    the optimiser (default :func:`ernie_rws.solve.solve_gait`), picklable for a pool.
    """
    given = [n for n, v in (("workers", workers), ("scheduler", scheduler), ("executor", executor)) if v is not None]
    if len(given) > 1:
        raise ConfigError("/".join(given), tuple(given), "give at most one of workers, scheduler and executor")
    if workers is not None and not (isinstance(workers, int) and not isinstance(workers, bool) and workers >= 1):
        raise ConfigError("workers", workers, "a number of worker processes >= 1")
    from .. import __version__

    store = store if isinstance(store, ResultStore) else ResultStore(store)
    seeds = search_seeds(config, K, seed, others)
    t0 = time.perf_counter()
    stored = {r["index"]: r for r in store.search_records(config)}
    for s in seeds:
        if s.index in stored and stored[s.index]["seed"]["label"] != s.label:
            raise StoreError(f"{store.search_dir(config)}: seed {s.index} is stored as {stored[s.index]['seed']['label']!r}, "
                             f"this search's is {s.label!r}; allowed: the same seed= and others as the stored search, "
                             "or another store")
    todo = [s for s in seeds if s.index not in stored]
    from tqdm import tqdm

    bar = tqdm(total=len(seeds), initial=len(seeds) - len(todo), desc="seeds", unit="seed", disable=not progress,
               dynamic_ncols=True)
    n_converged, errors = 0, []
    by_index = {s.index: s for s in seeds}
    config_dict = config.to_dict()
    try:
        with _pool(workers, scheduler, executor, len(todo)) as (submit, as_completed):
            futures = {submit(_solve_seed, solve, config_dict, s.index, s.seed, __version__): s.index for s in todo}
            for future in as_completed(list(futures)):
                try:
                    index, result = future.result()
                except Exception as exc:  # noqa: BLE001 - one failing seed (or a dead worker) must not stop the others
                    errors.append((futures[future], "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))))
                    continue
                _store_seed(store, by_index[index], result)
                n_converged += bool(result.success)
                bar.set_postfix(converged=n_converged, refresh=False)
                bar.update(1)
    finally:
        bar.close()
    return SearchRun(config.key(), len(seeds), len(todo) - len(errors), len(seeds) - len(todo), n_converged,
                     time.perf_counter() - t0, tuple(errors))


@contextlib.contextmanager
def _pool(workers, scheduler, executor, n_tasks):
    """``(submit, as_completed)`` of a local spawn pool, a given executor, or a Dask client."""
    if not n_tasks:
        yield (lambda *a: None), (lambda fs: [])
    elif scheduler is not None:
        from distributed import Client, as_completed

        with Client(scheduler, timeout=CONNECT_TIMEOUT) as client:
            yield (lambda f, *a: client.submit(f, *a, pure=False)), as_completed
    elif executor is not None:
        yield executor.submit, cf.as_completed
    else:
        n = min(workers or os.cpu_count() or 1, n_tasks)
        pool = cf.ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn"),
                                      initializer=die_with_parent, initargs=(os.getpid(),))
        clean = False
        try:
            yield pool.submit, cf.as_completed
            clean = True
        finally:
            pool.shutdown(wait=clean, cancel_futures=not clean)


# ----------------------------------------------------------------------------- local optima

COST_TOLERANCE = 1e-3  # [-] relative c_et difference below which two results may be one optimum
# [rad] RMS distance of the joint angles (torso pitch, hips, knees) over a common phase grid below
# which two results are one optimum. Measured (wheel, v* 0.18): seeds that reach the same optimum
# agree to 1e-11 rad (N = 20, three seeds; N = 30, two seeds), while the closest two distinct optima
# of the K = 4 smoke search at N = 30 are 0.0155 rad apart (and 0.11 % in c_et), the others 0.057 rad.
# 5e-3 rad (0.3 deg) sits between: eight orders above the solver's agreement, a third of the
# smallest distance between distinct optima seen.
TRAJECTORY_TOLERANCE = 5e-3
JOINTS = ("pitch", "left_hip", "left_knee", "right_hip", "right_knee")  # compared in trajectory_distance
PHASE_POINTS = 101  # points of the common normalised phase grid


def trajectory_distance(a: GaitResult, b: GaitResult) -> float:
    """RMS distance [rad] of the joint angles (:data:`JOINTS`) of two gaits, each resampled on a
    common normalised phase grid s = t / T in [0, 1] (so that gaits of other durations or N compare)."""
    s = np.linspace(0.0, 1.0, PHASE_POINTS)

    def path(r: GaitResult) -> np.ndarray:
        phase = (r.t - r.t[0]) / (r.t[-1] - r.t[0])
        return np.column_stack([np.interp(s, phase, r.q[:, r.coordinate_names.index(j)]) for j in JOINTS])

    return float(np.sqrt(np.mean((path(a) - path(b)) ** 2)))


def same_optimum(a: GaitResult, b: GaitResult, cost_tolerance: float = COST_TOLERANCE,
                 trajectory_tolerance: float = TRAJECTORY_TOLERANCE) -> bool:
    """Whether two converged gaits are one local optimum: c_et within ``cost_tolerance`` (relative)
    and joint paths within ``trajectory_tolerance`` [rad] RMS (:func:`trajectory_distance`)."""
    ca, cb = a.cost_of_transport, b.cost_of_transport
    if abs(ca - cb) > cost_tolerance * max(abs(ca), abs(cb)):
        return False
    return trajectory_distance(a, b) < trajectory_tolerance


@dataclass(frozen=True)
class LocalOptimum:
    """One distinct local optimum: its c_et [-] (its cheapest member's), how many seeds reached it, which."""

    cost: float
    count: int
    indices: tuple[int, ...]  # seed indices, the cheapest (the representative) first


def cluster_optima(results: Sequence[tuple[int, GaitResult]], cost_tolerance: float = COST_TOLERANCE,
                   trajectory_tolerance: float = TRAJECTORY_TOLERANCE) -> list[LocalOptimum]:
    """Group converged ``(index, result)`` pairs into distinct local optima, cheapest first.

    Deterministic: results are taken by (c_et, index); each joins the first optimum whose
    representative (its cheapest member) it matches (:func:`same_optimum`), else starts one.
    """
    ordered = sorted(((i, r) for i, r in results if r.success), key=lambda p: (p[1].cost_of_transport, p[0]))
    groups: list[list[tuple[int, GaitResult]]] = []
    for i, r in ordered:
        for group in groups:
            if same_optimum(group[0][1], r, cost_tolerance, trajectory_tolerance):
                group.append((i, r))
                break
        else:
            groups.append([(i, r)])
    return [LocalOptimum(float(g[0][1].cost_of_transport), len(g), tuple(i for i, _ in g)) for g in groups]


@dataclass(frozen=True)
class SearchSummary:
    """A configuration's search as stored: the best, the distinct optima, the spread of converged c_et [-]."""

    key: str
    n_seeds: int  # seeds stored (converged or not)
    n_converged: int
    best_cost: float  # NaN when nothing converged
    best_index: int | None
    best_label: str | None
    optima: tuple[LocalOptimum, ...]
    spread: tuple[float, float, float]  # (min, median, max) of the converged c_et; NaN when none

    @property
    def n_optima(self) -> int:
        return len(self.optima)

    @property
    def median_optimum_cost(self) -> float:
        """Median c_et over the distinct local optima (each counted once) [-]; NaN when none."""
        return float(np.median([o.cost for o in self.optima])) if self.optima else math.nan

    def table(self) -> str:
        """The summary as markdown: one row per local optimum, then the totals."""
        from .report import markdown_table

        rows = [[str(n + 1), f"{o.cost:.5f}", str(o.count), ", ".join(map(str, o.indices))] for n, o in enumerate(self.optima)]
        lo, med, hi = self.spread
        text = markdown_table(["optimum", "c_et", "seeds", "seed indices"], rows)
        return (f"{text}\nconfiguration {self.key}: {self.n_converged} of {self.n_seeds} seeds converged, "
                f"{self.n_optima} distinct optima; best c_et {self.best_cost:.5f} (seed {self.best_index}, "
                f"{self.best_label}); converged c_et min {lo:.5f}, median {med:.5f}, max {hi:.5f}")


def search_results(store: ResultStore, config: ProblemConfig | str) -> list[tuple[dict, GaitResult | None]]:
    """Every stored seed of a configuration's search: ``(record, gait or None)``, by index."""
    return [(r, store.search_result(config, r["index"]) if r["has_gait"] else None) for r in store.search_records(config)]


def search_summary(store: ResultStore | str | Path, config: ProblemConfig | str) -> SearchSummary:
    """The summary of a configuration's stored search (:class:`SearchSummary`)."""
    store = store if isinstance(store, ResultStore) else ResultStore(store)
    items = search_results(store, config)
    converged = [(r["index"], g) for r, g in items if r["success"] and g is not None]
    key = config.key() if isinstance(config, ProblemConfig) else str(config)
    optima = tuple(cluster_optima(converged))
    if not converged:
        return SearchSummary(key, len(items), 0, math.nan, None, None, (), (math.nan,) * 3)
    costs = np.array([g.cost_of_transport for _, g in converged])
    best_index = optima[0].indices[0]
    best_label = next(r["seed"]["label"] for r, _ in items if r["index"] == best_index)
    return SearchSummary(key, len(items), len(converged), float(optima[0].cost), best_index, best_label, optima,
                         (float(costs.min()), float(np.median(costs)), float(costs.max())))
