"""Robustness sweeps (issue 18): every trial of a grid of disturbances, its outcome and failure mode, in a
resumable store.

A case is a gait walked by one controller (``CONTROLLERS``: the point-mass robot, the wheel following
its plan, the wheel balancing). Each trial starts either from the case's settled walk (the section
snapshot of half step ``SweepPlan.settle``, a left stance at mid-stance, on flat ground) or, for model
errors, from the plan's touchdown state on a plant with that error; it then has to walk
``SweepPlan.survive`` more half steps (``rough_half_steps`` on rough terrain) without a fall
(:data:`~.run.FALL_MODES`).

- step_down / step_up [m]: the ground beyond half a step ahead of the stance foot lowered / raised at
  the settled section; the walk continues at the new height;
- push_forward / push_backward [N s]: a horizontal impulse at the hip (a 10 ms force) in the next half
  step, when its phase progress crosses ``phase``;
- rough [m]: every foothold from the settled section on at a height drawn from N(0, sigma), ``seed``;
- torso_mass [-]: the plant's torso mass times (1 + magnitude); com_offset [m]: every link's centre of
  mass moved along the link; friction [-]: the plant's mu; rate_noise [rad/s]: noise on the joint rates
  the controller reads (``seed``); delay [s]: actuation delay. Each for the whole walk from the plan's
  touchdown state (settle + survive half steps).

Nothing assumes survival is monotone in the magnitude: every grid point is a trial, and the margins of
:func:`margins` say both the largest magnitude up to which every trial survived and the largest that
survived at all.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import ConfigError, SimulationError
from ..model import build_model
from ..result import GaitResult
from .plant import SimOptions, build_mujoco
from .run import Push, TerrainStep, Walker, rough_terrain

CONTROLLERS = {"point_mass": "none", "wheel_plan": "plan", "wheel_balance": "balance", "wheel_phase": "phase"}
KINDS = ("step_down", "step_up", "push_forward", "push_backward", "rough", "torso_mass", "com_offset", "friction",
         "rate_noise", "delay")
UNITS = {"step_down": "m", "step_up": "m", "push_forward": "N s", "push_backward": "N s", "rough": "m", "torso_mass": "-",
         "com_offset": "m", "friction": "-", "rate_noise": "rad/s", "delay": "s"}
MODEL_ERRORS = ("torso_mass", "com_offset", "friction", "rate_noise", "delay")


def _grid(stop: float, increment: float) -> tuple[float, ...]:
    n = int(round(stop / increment))
    return tuple(round(k * increment, 12) for k in range(n + 1))


@dataclass(frozen=True)
class SweepPlan:
    """The grids of a sweep (defaults: issue 18's full grids). Units: heights [m], impulses [N s], phases [-],
    sigmas [m], mass factors [-], offsets [m], friction [-], noise [rad/s], delays [s]; counts of half steps."""

    step_heights: tuple[float, ...] = _grid(0.040, 0.001)
    push_impulses: tuple[float, ...] = _grid(20.0, 0.5)
    push_phases: tuple[float, ...] = (0.1, 0.3, 0.5, 0.7, 0.9)
    rough_sigmas: tuple[float, ...] = (0.002, 0.005, 0.010)
    rough_seeds: int = 100
    rough_half_steps: int = 50
    torso_mass: tuple[float, ...] = (-0.2, -0.1, 0.1, 0.2)
    com_offsets: tuple[float, ...] = (-0.01, 0.01)
    friction: tuple[float, ...] = (0.3, 0.45, 0.6, 0.75)
    rate_noise: tuple[float, ...] = (0.02, 0.05, 0.1)
    delays: tuple[float, ...] = (0.001, 0.002, 0.003, 0.004, 0.005)
    settle: int = 10
    survive: int = 20
    kinds: tuple[str, ...] = KINDS

    def __post_init__(self):
        for name in ("rough_seeds", "rough_half_steps", "settle", "survive"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 1):
                raise ConfigError(f"SweepPlan.{name}", value, "an integer >= 1")
        if self.settle % 2:
            raise ConfigError("SweepPlan.settle", self.settle, "an even number of half steps (the section is a left stance)")
        for kind in self.kinds:
            if kind not in KINDS:
                raise ConfigError("SweepPlan.kinds", kind, f"any of {KINDS}")
        for p in self.push_phases:
            if not 0.0 <= p < 1.0:
                raise ConfigError("SweepPlan.push_phases", p, "phase progresses in [0, 1)")

    def trials(self) -> list[Trial]:
        """Every trial of the plan, in the order they run (the targets' trials first)."""
        out: list[Trial] = []
        if "rough" in self.kinds:
            sigmas = sorted(self.rough_sigmas, key=lambda s: abs(s - 0.005))  # the target's sigma first
            for seed in range(self.rough_seeds):
                out += [Trial("rough", s, seed=seed) for s in sigmas]
        for kind in ("step_down", "step_up"):
            if kind in self.kinds:
                out += [Trial(kind, h) for h in self.step_heights]
        for kind in ("push_forward", "push_backward"):
            if kind in self.kinds:
                out += [Trial(kind, p, phase=ph) for ph in self.push_phases for p in self.push_impulses]
        grids = {"torso_mass": self.torso_mass, "com_offset": self.com_offsets, "friction": self.friction,
                 "rate_noise": self.rate_noise, "delay": self.delays}
        for kind, values in grids.items():
            if kind in self.kinds:
                out += [Trial(kind, x) for x in values]
        return out

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Trial:
    """One disturbance: ``kind`` (one of KINDS), its ``magnitude`` (in UNITS[kind]), the push ``phase`` [-]
    and the ``seed`` of rough terrain and sensor noise."""

    kind: str
    magnitude: float
    phase: float = 0.0
    seed: int = 0

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ConfigError("Trial.kind", self.kind, f"one of {KINDS}")
        if not (isinstance(self.magnitude, (int, float)) and math.isfinite(self.magnitude)):
            raise ConfigError("Trial.magnitude", self.magnitude, "a finite number")

    def key(self) -> str:
        return f"{self.kind}:{self.magnitude:.6g}:{self.phase:.3g}:{self.seed}"


@dataclass
class Outcome:
    """What a trial did: survived; the fall's mode (``run.FALL_MODES``) and the half step it fell in, counted
    from the disturbance (0 without a fall); the half steps walked after the disturbance; the energy per half
    step [J] of all motors and of the wheel over them; the stop reason; wall time [s]."""

    survived: bool
    fall_mode: str
    fall_step: int
    half_steps: int
    energy_per_step: float
    wheel_energy_per_step: float
    stop_reason: str
    wall_time: float


@dataclass(eq=False)
class Case:
    """A gait walked by one controller, and its settled section (built on first use)."""

    label: str
    gait: GaitResult
    controller: str
    plan: SweepPlan
    walker: Walker | None = None
    section: object = None
    extra: dict = field(default_factory=dict)

    @property
    def wheel_mode(self) -> str:
        return CONTROLLERS[self.controller]

    def walker_options(self) -> dict:
        return {"wheel_mode": self.wheel_mode if self.gait.config.has_wheel else "phase", **self.extra}

    def settled(self) -> Walker:
        if self.walker is None:
            self.walker = Walker(self.gait, **self.walker_options())
            self.walker.reset_to_plan()
            log = self.walker.run(self.plan.settle + 1, record=False, stop_at_section=self.plan.settle)
            if log.stop_reason != "section":
                raise SimulationError(f"{self.label} ({self.controller}): the undisturbed walk did not reach half step "
                                      f"{self.plan.settle}: {log.stop_reason}")
            self.section = log.mid_stance[-1]
        return self.walker


def run_trial(case: Case, trial: Trial) -> Outcome:
    """Walk one trial of a case (see the module docstring)."""
    t0 = time.time()
    plan = case.plan
    if trial.kind in MODEL_ERRORS:
        options, extra = SimOptions(), {}
        if trial.kind == "torso_mass":
            torso = _torso_mass(case.gait)
            options = SimOptions(torso_mass_error=trial.magnitude * torso)
        elif trial.kind == "com_offset":
            options = SimOptions(com_offset=trial.magnitude)
        elif trial.kind == "friction":
            options = SimOptions(mu=trial.magnitude)
        elif trial.kind == "rate_noise":
            extra = {"rate_noise": trial.magnitude, "seed": trial.seed}
        elif trial.kind == "delay":
            extra = {"delay": trial.magnitude}
        walker = Walker(case.gait, options=options, **case.walker_options(), **extra)
        walker.reset_to_plan()
        log = walker.run(plan.settle + plan.survive, record=False)
        start = 0
    else:
        walker = case.settled()
        walker.restore(case.section)
        start = case.section.step
        pushes, terrain = (), ()
        end = start + 1 + plan.survive
        if trial.kind in ("step_down", "step_up"):
            height = trial.magnitude if trial.kind == "step_up" else -trial.magnitude
            walker.sim.set_ground_ahead(float(case.section.foot_x0) + 0.5 * walker.ref.step_length, height)
        elif trial.kind in ("push_forward", "push_backward"):
            impulse = trial.magnitude if trial.kind == "push_forward" else -trial.magnitude
            pushes = (Push(impulse, start + 1, trial.phase),)
        elif trial.kind == "rough":
            end = start + 1 + plan.rough_half_steps
            # the foothold ending the section's half step is laid now; the later ones at their sections
            first = rough_terrain(trial.magnitude, trial.seed, start, plan.rough_half_steps)
            walker.sim.set_ground_ahead(float(case.section.foot_x0) + 0.5 * walker.ref.step_length, first[0].height)
            terrain = tuple(TerrainStep(ts.height, ts.step) for ts in first[1:])
        log = walker.run(end, record=False, pushes=pushes, terrain=terrain)
        start += 1  # half steps counted after the one the disturbance starts in
    walked = max(0, len(log.half_steps) - (0 if trial.kind in MODEL_ERRORS else 1))
    n = max(len(log.half_steps), 1)
    return Outcome(survived=not log.fell, fall_mode=log.fall_mode, fall_step=(log.fall_step - start) if log.fell else 0,
                   half_steps=walked, energy_per_step=log.energy / n, wheel_energy_per_step=log.wheel_energy / n,
                   stop_reason=log.stop_reason, wall_time=time.time() - t0)


LANDING_WINDOW = 0.05  # [s] after the touchdown onto a disturbance in which landing_excursion looks at the foot


def landing_excursion(case: Case, trial: Trial, window: float = LANDING_WINDOW) -> tuple[Outcome, float, float]:
    """``run_trial`` of a step or rough trial, and the largest slip (travel along the ground from its touchdown
    point) and lift (height above the ground) [m] of the landing foot in the first ``window`` [s] after the
    touchdown that ends the disturbed half step, read at every control update (the impact's skid included)."""
    walker = case.settled()
    ctrl, seen = walker.controller, {"x0": None, "slip": 0.0, "lift": 0.0}
    compute = ctrl.compute

    def watched(q, v):
        if walker.step == case.section.step + 1 and ctrl.since_touchdown <= window:
            d, sim = walker.data, walker.sim
            foot = d.xpos[sim.foot_bodies[walker.stance]]
            if seen["x0"] is None:
                seen["x0"] = float(walker.foot_x0)
            seen["slip"] = max(seen["slip"], abs(float(foot[0]) - seen["x0"]))
            seen["lift"] = max(seen["lift"], float(foot[2]) - sim.ground_at(float(foot[0]), d))
        return compute(q, v)

    ctrl.compute = watched
    try:
        outcome = run_trial(case, trial)
    finally:
        ctrl.compute = compute
    return outcome, seen["slip"], seen["lift"]


def _torso_mass(gait: GaitResult) -> float:
    """The torso's mass [kg] in the gait's URDF."""
    return float(build_mujoco(build_model(gait.urdf)).model.body("torso").mass[0])


# -- the store ---------------------------------------------------------------------------------------
@dataclass
class TrialStore:
    """Trial outcomes as JSON lines in ``DIR/trials.jsonl``, one per (case, trial); appended and flushed after
    every trial, so a killed sweep keeps every finished trial and a re-run walks the rest."""

    root: Path
    records: dict = field(default_factory=dict)

    def __post_init__(self):
        self.root = Path(self.root)
        self.root.mkdir(parents=True, exist_ok=True)
        self.path = self.root / "trials.jsonl"
        if self.path.exists():
            for line in self.path.read_text().splitlines():
                if not line.strip():
                    continue
                try:
                    rec = json.loads(line)
                except json.JSONDecodeError:  # a line cut by a kill: walked again
                    continue
                self.records[(rec["case"], rec["trial_key"])] = rec

    @staticmethod
    def case_key(label: str, controller: str) -> str:
        return f"{label} | {controller}"

    def has(self, case: Case, trial: Trial) -> bool:
        return (self.case_key(case.label, case.controller), trial.key()) in self.records

    def add(self, case: Case, trial: Trial, outcome: Outcome) -> dict:
        rec = {"case": self.case_key(case.label, case.controller), "label": case.label, "controller": case.controller,
               "trial_key": trial.key(), **asdict(trial), **asdict(outcome),
               "gait": {"robot": case.gait.config.robot, "speed": float(case.gait.speed), "step_length": float(case.gait.step_length),
                        "cost_of_transport": float(case.gait.cost_of_transport)}}
        with open(self.path, "a") as fh:
            fh.write(json.dumps(rec) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
        self.records[(rec["case"], rec["trial_key"])] = rec
        return rec

    def of_case(self, label: str, controller: str) -> list[dict]:
        key = self.case_key(label, controller)
        return [r for (c, _), r in self.records.items() if c == key]

    def cases(self) -> list[tuple[str, str]]:
        seen = []
        for r in self.records.values():
            if (r["label"], r["controller"]) not in seen:
                seen.append((r["label"], r["controller"]))
        return seen


def controllers_for(gait: GaitResult) -> tuple[str, ...]:
    """The point mass for a robot without a wheel; the wheel following its plan and balancing for a wheel robot."""
    return ("wheel_plan", "wheel_balance") if gait.config.has_wheel else ("point_mass",)


def build_cases(gaits: dict[str, GaitResult], plan: SweepPlan, controllers: tuple[str, ...] | None = None,
                extra: dict | None = None) -> list[Case]:
    cases = []
    for label, gait in gaits.items():
        for c in controllers_for(gait) if controllers is None else controllers:
            if c not in CONTROLLERS:
                raise ConfigError("controller", c, f"one of {tuple(CONTROLLERS)}")
            if (c == "point_mass") == gait.config.has_wheel:
                continue
            cases.append(Case(label, gait, c, plan, extra=dict(extra or {})))
    return cases


def _run_one(args):
    """Worker side: one trial (the case's settled walk cached per process)."""
    label, gait, controller, plan, trial, extra = args
    key = (label, controller)
    case = _WORKER_CASES.get(key)
    if case is None:
        case = _WORKER_CASES[key] = Case(label, gait, controller, plan, extra=extra)
    return label, controller, trial, run_trial(case, trial)


_WORKER_CASES: dict = {}


def run_sweep(gaits: dict[str, GaitResult], plan: SweepPlan, store: TrialStore | str | Path, controllers=None,
              workers: int = 1, progress=print, time_limit: float | None = None, trials: list[Trial] | None = None,
              walker_options: dict | None = None) -> TrialStore:
    """Every trial of ``plan`` (or the list ``trials``) for every case of ``gaits`` not yet in ``store``; returns the store.

    ``workers`` > 1 runs trials in that many processes. ``time_limit`` [s]: stop submitting new trials after
    it (the store keeps what finished; a re-run continues). ``walker_options``: more keywords of every
    case's :class:`~.run.Walker` (e.g. ``foot_falls=False``; give such a run its own gait labels or store)."""
    store = store if isinstance(store, TrialStore) else TrialStore(store)
    cases = build_cases(gaits, plan, controllers, walker_options)
    trials = plan.trials() if trials is None else trials
    todo = [(c, t) for t in trials for c in cases if not store.has(c, t)]
    progress(f"{len(todo)} trials to walk ({len(trials) * len(cases) - len(todo)} already in {store.path})")
    t_start = time.time()
    if workers <= 1:
        for k, (case, trial) in enumerate(todo):
            if time_limit is not None and time.time() - t_start >= time_limit:  # 0: walk nothing, only report
                progress(f"time limit reached after {k} trials")
                break
            out = run_trial(case, trial)
            store.add(case, trial, out)
            progress(f"[{k + 1}/{len(todo)}] {case.label} | {case.controller} | {trial.key()}: "
                     f"{'survived' if out.survived else out.fall_mode + ' in half step ' + str(out.fall_step)} ({out.wall_time:.0f} s)")
        return store
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    by_key = {(c.label, c.controller): c for c in cases}
    with ProcessPoolExecutor(max_workers=workers) as pool:
        pending, queue, done_count = set(), list(todo), 0
        while queue or pending:
            while queue and len(pending) < 2 * workers and (time_limit is None or time.time() - t_start < time_limit):
                case, trial = queue.pop(0)
                pending.add(pool.submit(_run_one, (case.label, case.gait, case.controller, plan, trial, case.extra)))
            if not pending:
                progress("time limit reached")
                break
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in finished:
                label, controller, trial, out = f.result()
                store.add(by_key[(label, controller)], trial, out)
                done_count += 1
                progress(f"[{done_count}/{len(todo)}] {label} | {controller} | {trial.key()}: "
                         f"{'survived' if out.survived else out.fall_mode + ' in half step ' + str(out.fall_step)} ({out.wall_time:.0f} s)")
            if time_limit is not None and time.time() - t_start > time_limit:
                queue.clear()
    return store


# -- summaries -----------------------------------------------------------------------------------------
def clopper_pearson(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """The exact (Clopper-Pearson) binomial confidence interval of a fraction k / n at ``level``."""
    from scipy.stats import beta

    if n == 0:
        return float("nan"), float("nan")
    a = (1.0 - level) / 2.0
    lo = 0.0 if k == 0 else float(beta.ppf(a, k, n - k + 1))
    hi = 1.0 if k == n else float(beta.ppf(1.0 - a, k + 1, n - k))
    return lo, hi


@dataclass
class Margin:
    """A sweep's margin of one disturbance: the largest magnitude up to which every trial survived
    (``contiguous``), the largest that survived at all (``largest``), the first that fell and its failure
    mode, the grid's top and increment, and how many trials were walked."""

    kind: str
    phase: float
    contiguous: float
    largest: float
    first_fall: float | None
    first_fall_mode: str
    top: float
    increment: float
    trials: int

    def text(self, scale: float = 1.0) -> str:
        """The margin as a table cell, in the disturbance's units times ``scale`` (1e3: m to mm)."""
        if self.trials == 0:
            return "n/a"
        if self.first_fall is None:
            return f">= {self.top * scale:.3g}"
        s = f"{self.contiguous * scale:.3g}"
        if self.largest > self.contiguous:
            s += f" ({self.largest * scale:.3g} survived)"
        return s


def margins(records: list[dict], kind: str, phase: float | None = None) -> Margin:
    """The margin of ``kind`` (at push ``phase``) from a case's records."""
    rows = sorted((r for r in records if r["kind"] == kind and (phase is None or abs(r["phase"] - phase) < 1e-9)),
                  key=lambda r: r["magnitude"])
    mags = [r["magnitude"] for r in rows]
    contiguous, first_fall, mode = 0.0, None, ""
    for r in rows:
        if not r["survived"]:
            first_fall, mode = r["magnitude"], r["fall_mode"]
            break
        contiguous = r["magnitude"]
    largest = max((r["magnitude"] for r in rows if r["survived"]), default=0.0)
    inc = float(np.min(np.diff(mags))) if len(mags) > 1 else 0.0
    return Margin(kind, phase if phase is not None else float("nan"), contiguous, largest, first_fall, mode,
                  max(mags, default=0.0), inc, len(rows))


@dataclass
class Survival:
    """Rough-terrain survival at one sigma [m]: survivors k of n trials, the fraction and its 95 % Clopper-Pearson
    interval, the mean half steps walked (a survivor counts its whole walk) and the failure modes' counts."""

    sigma: float
    k: int
    n: int
    fraction: float
    ci: tuple[float, float]
    mean_half_steps: float
    modes: dict


def survival(records: list[dict], sigma: float) -> Survival:
    rows = [r for r in records if r["kind"] == "rough" and abs(r["magnitude"] - sigma) < 1e-12]
    n, k = len(rows), sum(1 for r in rows if r["survived"])
    modes: dict = {}
    for r in rows:
        if not r["survived"]:
            modes[r["fall_mode"]] = modes.get(r["fall_mode"], 0) + 1
    return Survival(sigma, k, n, k / n if n else float("nan"), clopper_pearson(k, n),
                    float(np.mean([r["half_steps"] for r in rows])) if rows else float("nan"), modes)


def reduced_plan(**changes) -> SweepPlan:
    """A :class:`SweepPlan` with some grids replaced (``dataclasses.replace`` of the full plan)."""
    return replace(SweepPlan(), **changes)


# The grid of the committed run (docs/reproduction/stability.md): what two shared cores finish in about an
# hour for three cases. The full grids are SweepPlan()'s defaults (the CLI's without --reduced).
REDUCED_PLAN = SweepPlan(
    step_heights=_grid(0.040, 0.002), push_impulses=(0.0, 2.5, 5.0, 7.5, 10.0, 15.0, 20.0),
    rough_sigmas=(0.002, 0.005, 0.010), rough_seeds=20, rough_half_steps=20,
    torso_mass=(-0.2, 0.2), com_offsets=(-0.01, 0.01), friction=(0.3, 0.6), rate_noise=(0.05,), delays=(0.002, 0.005),
    settle=10, survive=10)
REDUCED_SEEDS = {0.002: 10, 0.005: 20, 0.010: 10}
# The grid of the QP controller's committed run (docs/reproduction/robustness_qp/): what one process on two shared
# cores walks in about 45 minutes for three cases under the QP. Its points are points of the full grids, so the
# hzd controller's committed full run (robustness_full/) answers for the same trials.
QP_PLAN = SweepPlan(
    step_heights=(0.0, 0.005, 0.010, 0.015, 0.020), push_impulses=(2.5, 5.0, 7.5, 10.0), push_phases=(0.1, 0.3, 0.5, 0.7, 0.9),
    rough_sigmas=(0.005,), rough_seeds=20, rough_half_steps=50, settle=10, survive=20,
    kinds=("rough", "step_down", "step_up", "push_forward", "push_backward"))
GRIDS = {"full": SweepPlan(), "reduced": REDUCED_PLAN, "qp": QP_PLAN}


def qp_trials(plan: SweepPlan = QP_PLAN) -> list[Trial]:
    """The QP run's trials in the order that a time limit cuts least of: rough terrain seeds 0-9, the steps, the pushes
    at mid-stance, rough seeds 10 on, the pushes at the other phases."""
    def priority(t: Trial) -> int:
        if t.kind == "rough":
            return 0 if t.seed < 10 else 3
        if t.kind in ("step_down", "step_up"):
            return 1
        return 2 if abs(t.phase - 0.5) < 1e-12 else 4
    return sorted(plan.trials(), key=priority)  # rough-terrain seeds per sigma in the reduced run


def reduced_trials(plan: SweepPlan = REDUCED_PLAN) -> list[Trial]:
    """The reduced run's trials: ``plan.trials()`` with ``REDUCED_SEEDS`` seeds per sigma, the targets' first
    (rough terrain at 5 mm, steps), then pushes at mid-stance, model errors, the other sigmas, the other phases."""
    def priority(t: Trial) -> int:
        if t.kind == "rough":
            return 0 if abs(t.magnitude - 0.005) < 1e-12 else 4
        if t.kind in ("step_down", "step_up"):
            return 1
        if t.kind in ("push_forward", "push_backward"):
            return 2 if abs(t.phase - 0.5) < 1e-12 else 5
        return 3
    keep = [t for t in plan.trials() if t.kind != "rough" or t.seed < REDUCED_SEEDS.get(t.magnitude, plan.rough_seeds)]
    return sorted(keep, key=priority)  # stable: within a priority, the plan's order
