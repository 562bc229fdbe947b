"""Fig. 7 on the hybrid transcription by continuation along d_s / l, both ways, and a multi-start (issue 37, item 4).

For each case (the 10 kg point mass; the 10 kg wheel with eta_neg 0, 0.5 and 1) the hybrid transcription
(single support, :data:`~ernie_rws.transcription.hybrid.DEFAULT_INTERVALS` intervals) is solved at fixed
normalized step lengths d_s / l, the speed free:

- **up-chain**: from ``plan.start`` (0.4) in steps of ``plan.step`` (0.05) until a point does not converge;
  the first point is the refinement of the contact-implicit optimum there, every other one is warm from its
  converged predecessor (its multipliers too: the hybrid transcription's dual start). The last converged
  step is the case's limit on this chain.
- **down-chain**: from the up-chain's last converged point back down to ``plan.start``, each point warm from
  its converged predecessor on the way down (a point that fails is recorded, the next one is seeded by the
  last converged point).
- **multi-start**: at each step of ``plan.multistart_steps`` and at the case's limit, ``plan.seeds``
  contact-implicit optima (the seeds of :func:`~ernie_rws.studies.seed_labels.search_seeds`), each refined
  to the hybrid transcription. A contact-implicit optimum with a double-support phase is no seed of the
  single-support transcription: its refinement is recorded as refused.

Every attempt goes into a folder of four :class:`~ernie_rws.studies.storage.store.ResultStore` (one per
chain, one for the contact-implicit sources, one for the multi-start's refinements; a chain point is keyed
by its configuration, so the two chains cannot share a store); a re-run solves only what is not stored.
:func:`attempt_rows` flattens them into one row per attempt (the CSV the document is written from, see
:mod:`~ernie_rws.studies.reporting.chains_report`), :func:`grade` says whether a point is settled.
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from ..config import ProblemConfig
from ..errors import ConfigError, SolveError
from ..files import atomic_write
from ..model import LEG_LENGTH
from ..result import GaitResult, json_default
from ..solve import hybrid_config, solve_gait, solve_hybrid
from ..transcription.hybrid import DEFAULT_INTERVALS
from .paper import REGENS, case_label, point_mass, wheel
from .seed_labels import search_seeds
from .storage.store import ResultStore

START, STEP = 0.4, 0.05  # [-] d_s / l of the chains' first point and their step
MULTISTART_STEPS = (1.0, 1.25)  # [-] d_s / l of the multi-start (and each case's limit on the up-chain)
SEEDS = 16  # contact-implicit optima refined at each multi-start step
SETTLED_RTOL = 0.005  # [-] a point is settled when its chains and its multi-start's best agree within 0.5 % in c_et
# [-] the chains end at Table I's longest step, 2.0 m / l, if nothing fails before
CEILING = ProblemConfig().step_max / LEG_LENGTH
# [s] IPOPT's CPU time cap of one hybrid solve of the study (solver.STAGE_CPU_TIME, 300 s, is the default): measured
# on main at N_h = 20, a converging hybrid solve takes 1-62 s; a failing one at the chain's end would burn the
# default cap twice (its dual start, then the primal fallback)
HYBRID_CPU_CAP = 120.0
QUICK_N, QUICK_INTERVALS, QUICK_SEEDS = 20, 10, 4  # quick mode (CI): a coarse grid, few seeds
UP, DOWN, MULTISTART, SOURCE = "up", "down", "multistart", "source"  # the stores of a chains folder (and the row's kind)
ROBOTS = ("point-mass", "wheel")


@dataclass(frozen=True)
class ChainCase:
    """One case of the study: a name (``point-mass``, ``wheel-0.5``), its robot and the wheel's eta_neg."""

    name: str
    robot: str
    eta_neg_wheel: float = 0.0

    @property
    def has_wheel(self) -> bool:
        return self.robot == "wheel"

    def label(self) -> str:
        return case_label(self.template(N=60))

    def template(self, **kw) -> ProblemConfig:
        """The case's contact-implicit configuration (``kw``: further fields)."""
        return wheel(10.0, self.eta_neg_wheel, **kw) if self.has_wheel else point_mass(10.0, **kw)


CASES = (ChainCase("point-mass", "point-mass"),) + tuple(ChainCase(f"wheel-{r:g}", "wheel", r) for r in REGENS)
BASELINE = CASES[0].name  # the case the wheels' reductions are measured against


@dataclass(frozen=True)
class ChainPlan:
    """What a run solves: the cases, the chains' start and step [-, d_s / l] (``coarse_step`` above
    ``coarse_from``, if set), the multi-start steps and seeds, the contact-implicit waypoints N and the hybrid
    intervals N_h, and the hybrid solves' CPU cap [s]."""

    cases: tuple[ChainCase, ...] = CASES
    start: float = START
    step: float = STEP
    coarse_from: float | None = None
    coarse_step: float | None = None
    multistart_steps: tuple[float, ...] = MULTISTART_STEPS
    seeds: int = SEEDS
    N: int = 60
    intervals: int = DEFAULT_INTERVALS
    cpu_cap: float = HYBRID_CPU_CAP
    ceiling: float = CEILING

    def next_step(self, step: float) -> float:
        """The chain's step after ``step`` going up [-]."""
        coarse = self.coarse_from is not None and step >= self.coarse_from - 1e-9
        return round(step + (self.coarse_step if coarse else self.step), 6)

    def steps_up(self) -> Iterable[float]:
        s = round(self.start, 6)
        while s <= self.ceiling + 1e-9:
            yield s
            s = self.next_step(s)

    def source(self, case: ChainCase, step: float) -> ProblemConfig:
        """The contact-implicit configuration of ``case`` at d_s / l ``step`` (speed free)."""
        return case.template(N=self.N, speed=None, step_length=float(step))

    def target(self, case: ChainCase, step: float) -> ProblemConfig:
        """The hybrid configuration of ``case`` at d_s / l ``step``, its IPOPT solves capped at ``cpu_cap``."""
        return hybrid_config(self.source(case, step), self.intervals, ipopt=(("max_cpu_time", float(self.cpu_cap)),))


def chains_plan(quick: bool = False, robots: Iterable[str] | None = None, coarse_from: float | None = None,
                coarse_step: float = 0.1) -> ChainPlan:
    """The study's plan: every case (or those of ``robots``), at full resolution or quick (N 20, N_h 10, 4 seeds,
    the multi-start at 1.0 only); ``coarse_from``: steps of ``coarse_step`` from there up."""
    robots = tuple(ROBOTS if robots is None else robots)
    for r in robots:
        if r not in ROBOTS:
            raise ConfigError("robots", r, f"one of {list(ROBOTS)}")
    if coarse_from is not None and not (START < coarse_from and STEP <= coarse_step):
        raise ConfigError("coarse_from/coarse_step", (coarse_from, coarse_step), f"a step above {START} and a coarse step >= {STEP}")
    cases = tuple(c for c in CASES if c.robot in robots)
    coarse = dict(coarse_from=coarse_from, coarse_step=coarse_step if coarse_from is not None else None)
    if quick:
        return ChainPlan(cases, multistart_steps=(1.0,), seeds=QUICK_SEEDS, N=QUICK_N, intervals=QUICK_INTERVALS, **coarse)
    return ChainPlan(cases, **coarse)


Solve = Callable[..., GaitResult]  # solve(config, seed=...) -> GaitResult


@dataclass(frozen=True)
class Solvers:
    """The optimisers of a run: ``source(config, seed=None)`` the contact-implicit one, ``target(config, seed=gait)``
    the hybrid one (by default both wait for the compiled library, as the studies do)."""

    source: Solve = functools.partial(solve_gait, wait=True)
    target: Solve = functools.partial(solve_hybrid, wait=True)


@dataclass
class ChainStores:
    """The four stores of a chains folder: ``up``, ``down`` (the chains' hybrid points), ``source`` (the
    contact-implicit optima: the first point's, and the multi-start's as searches) and ``multistart`` (their
    refinements, as searches of the hybrid configuration)."""

    root: Path
    up: ResultStore = field(init=False)
    down: ResultStore = field(init=False)
    source: ResultStore = field(init=False)
    multistart: ResultStore = field(init=False)

    def __post_init__(self):
        self.root = Path(self.root)
        for name in (UP, DOWN, SOURCE, MULTISTART):
            setattr(self, name, ResultStore(self.root / name))


# -- the chains -----------------------------------------------------------------------------------
def _stored_point(store: ResultStore, config: ProblemConfig) -> tuple[bool, GaitResult | None]:
    """(stored, its converged gait or None) of a chain point."""
    if not store.has(config):
        return False, None
    return True, store.get(config)


def _solve_point(store: ResultStore, config: ProblemConfig, seed: GaitResult, label: str, solvers: Solvers) -> GaitResult | None:
    """One chain point solved from ``seed`` and stored (converged, or infeasible with its status); its gait if converged."""
    try:
        result = solvers.target(config, seed=seed)
    except SolveError as exc:  # a seed the transcription refuses (a double-support phase)
        store.put_infeasible(config, f"seed refused: {exc}", attempts=[{"seed": label, "success": False,
                                                                         "status": f"seed refused: {exc}", "cost_of_transport": None}])
        return None
    store.put(result, attempts=[{**_attempt(result), "seed": label}])
    return result if result.success else None


def _attempt(result: GaitResult) -> dict:
    return {"seed": result.seed, "success": bool(result.success), "status": result.status,
            "cost_of_transport": float(result.cost_of_transport) if result.success else None,
            "iterations": int(result.iterations), "solve_time_s": float(result.solve_time)}


def first_point(plan: ChainPlan, case: ChainCase, stores: ChainStores, solvers: Solvers) -> GaitResult | None:
    """The up-chain's first point: the contact-implicit optimum at ``plan.start`` (stored in ``source``), refined."""
    target = plan.target(case, plan.start)
    stored, gait = _stored_point(stores.up, target)
    if stored:
        return gait
    source_config = plan.source(case, plan.start)
    source = stores.source.get(source_config)
    if source is None and not stores.source.has(source_config):
        source = solvers.source(source_config)
        stores.source.put(source)
        source = source if source.success else None
    if source is None:
        status = f"no source: the contact-implicit optimum did not converge ({stores.source.status(source_config)})"
        stores.up.put_infeasible(target, status)
        return None
    return _solve_point(stores.up, target, source, f"refined:{source_config.key()}", solvers)


def run_up(plan: ChainPlan, case: ChainCase, stores: ChainStores, solvers: Solvers, progress=None) -> GaitResult | None:
    """The up-chain of ``case`` to its first failure; returns its last converged point (None if the first failed)."""
    stored = stores.up.has(plan.target(case, plan.start))
    last = first_point(plan, case, stores, solvers)
    if not stored:
        _say(progress, case, UP, plan.start, last)
    if last is None:
        return None
    for step in list(plan.steps_up())[1:]:
        config = plan.target(case, step)
        stored, gait = _stored_point(stores.up, config)
        if not stored:
            gait = _solve_point(stores.up, config, last, f"up:{last.config.key()}", solvers)
            _say(progress, case, UP, step, gait)
        if gait is None:
            break
        last = gait
    return last


def run_down(plan: ChainPlan, case: ChainCase, stores: ChainStores, solvers: Solvers, top: GaitResult,
             progress=None) -> None:
    """The down-chain of ``case`` from the up-chain's last converged point ``top`` to ``plan.start``."""
    steps = [s for s in plan.steps_up() if s < top.config.step_length - 1e-9]
    last = top
    for step in reversed(steps):
        config = plan.target(case, step)
        stored, gait = _stored_point(stores.down, config)
        if not stored:
            gait = _solve_point(stores.down, config, last, f"down:{last.config.key()}", solvers)
            _say(progress, case, DOWN, step, gait)
        if gait is not None:
            last = gait


def _say(progress, case: ChainCase, chain: str, step: float, gait: GaitResult | None) -> None:
    if progress is not None:
        cost = "not converged" if gait is None else f"c_et {gait.cost_of_transport:.5f}"
        progress(f"{case.name} {chain} d_s/l {step:g}: {cost}")


# -- the multi-start --------------------------------------------------------------------------------
def run_multistart(plan: ChainPlan, case: ChainCase, step: float, stores: ChainStores, solvers: Solvers, progress=None) -> int:
    """``plan.seeds`` contact-implicit optima of ``case`` at ``step``, each refined; returns the solves made."""
    source_config, target = plan.source(case, step), plan.target(case, step)
    done = {r["index"] for r in stores.multistart.search_records(target)}
    sources = {r["index"]: r for r in stores.source.search_records(source_config)}
    made = 0
    for seed in search_seeds(source_config, plan.seeds):
        if seed.index in done or (seed.index in sources and not sources[seed.index]["success"]):
            continue  # refined before, or its contact-implicit solve did not converge (no source to refine)
        source = stores.source.search_result(source_config, seed.index) if seed.index in sources else None
        if source is None:
            source = solvers.source(source_config, seed=seed.seed)
            stores.source.put_search(source, seed.index, seed.record())
            made += 1
            if not source.success:
                continue
        _refine_seed(stores.multistart, target, seed.index, seed.label, source, solvers)
        made += 1
        if progress is not None:
            rec = next(r for r in stores.multistart.search_records(target) if r["index"] == seed.index)
            progress(f"{case.name} multistart d_s/l {step:g} #{seed.index}: {rec['status']}, c_et {rec['cost_of_transport']}")
    return made


def _refine_seed(store: ResultStore, target: ProblemConfig, index: int, label: str, source: GaitResult, solvers: Solvers) -> None:
    """The hybrid refinement of one contact-implicit optimum of the multi-start, stored as seed ``index`` of the
    hybrid configuration's search (a refused seed as a record without a gait)."""
    seed = {"label": f"refined:{label}", "params": {"source": source.config.key(), "source_cost": float(source.cost_of_transport)}}
    try:
        result = solvers.target(target, seed=source)
    except SolveError as exc:
        record = {"key": target.key(), "index": index, "seed": seed, "config": target.to_dict(), "status": f"seed refused: {exc}",
                  "success": False, "has_gait": False, "cost_of_transport": None,
                  "timestamp": datetime.now(timezone.utc).isoformat(), "figures": {}, "gait_sha256": None}
        text = json.dumps(record, indent=1, default=json_default)
        atomic_write(store.search_dir(target) / f"{index}.json", lambda fh: fh.write(text))
        return
    store.put_search(result, index, seed)


def multistart_steps(plan: ChainPlan, case: ChainCase, stores: ChainStores) -> list[float]:
    """The multi-start's steps of ``case``: the plan's, and the up-chain's last converged step (its limit) [-]."""
    steps = list(plan.multistart_steps)
    top = chain_limit(plan, case, stores)
    if top is not None and all(abs(top - s) > 1e-9 for s in steps):
        steps.append(top)
    return steps


def chain_limit(plan: ChainPlan, case: ChainCase, stores: ChainStores) -> float | None:
    """The up-chain's last converged step before its first failure [-], None if its first point failed or is not stored."""
    top = None
    for step in plan.steps_up():
        record = stores.up.record(plan.target(case, step))
        if record is None or not record["success"]:
            break
        top = step
    return top


def run_chains(plan: ChainPlan, root: str | Path, solvers: Solvers | None = None, progress=None, multistart: bool = True) -> ChainStores:
    """The whole study into the folder ``root``, in order: every case's up- and down-chain, then the multi-starts
    step by step (the plan's steps for every case, then each case's limit). Re-running resumes."""
    solvers = Solvers() if solvers is None else solvers
    stores = ChainStores(Path(root))
    for case in plan.cases:
        top = run_up(plan, case, stores, solvers, progress)
        if top is not None:
            run_down(plan, case, stores, solvers, top, progress)
    if multistart:
        by_case = {c.name: multistart_steps(plan, c, stores) for c in plan.cases}
        for k in range(max(len(s) for s in by_case.values())):
            for case in plan.cases:
                if k < len(by_case[case.name]):
                    run_multistart(plan, case, by_case[case.name][k], stores, solvers, progress)
    return stores


# -- the attempts as rows, and the grading -------------------------------------------------------------
ROW_FIELDS = ("case", "robot", "eta_neg_wheel", "step", "kind", "index", "seed", "success", "status", "cost_of_transport",
              "speed", "iterations", "solve_time_s", "key", "gait_sha256")


def _row(case: ChainCase, step: float, kind: str, index, seed, record: dict, figures: dict) -> dict:
    success = bool(record["success"])
    cost = figures.get("cost_of_transport") if success else None
    return {"case": case.name, "robot": case.robot, "eta_neg_wheel": case.eta_neg_wheel, "step": round(step, 6), "kind": kind,
            "index": index, "seed": seed, "success": success, "status": record["status"],
            "cost_of_transport": None if cost is None else float(cost),
            "speed": float(figures["speed"]) if success and figures.get("speed") is not None else None,
            "iterations": figures.get("iterations"), "solve_time_s": figures.get("solve_time_s"), "key": record["key"],
            "gait_sha256": record.get("gait_sha256")}


def attempt_rows(plan: ChainPlan, stores: ChainStores) -> list[dict]:
    """One row per stored attempt of every case and step (:data:`ROW_FIELDS`), in the order of the plan."""
    rows = []
    for case in plan.cases:
        for step in _all_steps(plan, case, stores):
            for kind in (UP, DOWN):
                record = getattr(stores, kind).record(plan.target(case, step))
                if record is not None:
                    rows.append(_row(case, step, kind, "", record["attempts"][0].get("seed"), record, record.get("figures", {})))
            source = stores.source.record(plan.source(case, step))
            if source is not None:
                rows.append(_row(case, step, SOURCE, "", "built-in", source, source.get("figures", {})))
            for kind, store, config in ((SOURCE, stores.source, plan.source(case, step)), (MULTISTART, stores.multistart, plan.target(case, step))):
                for r in store.search_records(config):
                    rows.append(_row(case, step, kind, r["index"], r["seed"]["label"], r, {**r.get("figures", {}),
                                                                                           "cost_of_transport": r["cost_of_transport"]}))
    return rows


def _all_steps(plan: ChainPlan, case: ChainCase, stores: ChainStores) -> list[float]:
    """Every step the study may hold for ``case``: the chains' (to the first not stored) and the multi-start's."""
    steps = []
    for step in plan.steps_up():
        if not (stores.up.has(plan.target(case, step)) or stores.down.has(plan.target(case, step))):
            break
        steps.append(step)
    extra = [s for s in multistart_steps(plan, case, stores) if all(abs(s - t) > 1e-9 for t in steps)]
    return sorted(steps + extra)


def write_rows(rows: list[dict], path: str | Path) -> Path:
    """The attempts as CSV (:data:`ROW_FIELDS`; an empty cell where a figure is missing)."""
    lines = [",".join(ROW_FIELDS)]
    for row in rows:
        lines.append(",".join(_csv_cell(row[k]) for k in ROW_FIELDS))
    text = "\n".join(lines) + "\n"
    return atomic_write(Path(path), lambda fh: fh.write(text))


def _csv_cell(x) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return ""
    if isinstance(x, float):
        return repr(x)
    text = str(x)
    return '"' + text.replace('"', '""') + '"' if any(c in text for c in ',"\n') else text
