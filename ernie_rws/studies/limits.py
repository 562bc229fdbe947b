"""The feasibility limit: the longest normalized step a configuration can walk (issue 10, item 6).

:func:`feasibility_limit` bisects on the normalized step length d_s / l (speed free) of one
configuration template. Every trial step is tried from several seeds - the nearest feasible optimum
found so far (a warm start), the built-in seed, for a wheel the point-mass optimum at that step with
an idling wheel and the wheel-kick seeds - and is declared infeasible only when every seed fails.
Every attempt goes into the results store (a re-run reads the stored verdicts and solves nothing).

With an elastic verdict (:mod:`~ernie_rws.solve.elastic`, the default of :func:`run_limits`) a seed
is first judged by the l1 elastic problem: a trial is *infeasible* when the elastic optimum from every
seed converges with a violation above its tolerance (then no energy problem is solved at all, instead
of 3000-5000 iterations of IPOPT wandering per seed), provided a feasible optimum of a nearby step is
among the seeds (without one, the first trial, the energy problem from every seed decides a refusal,
since the built-in seed alone can end in an elastic local optimum above tolerance at a step that has a
gait); it is *feasible* when the energy problem
converges from some seed whose elastic optimum met the constraints (from that seed, else from the
elastic optimum itself as a feasible start). A trial that is neither - an elastic solve that did not
converge, or a feasible elastic point from which the energy problem did not converge - is *undecided*:
the bisection treats it as not feasible (its limit is then a lower bound) and the report says so.

eta_neg and the rate rule enter only the energy, never the constraints, so the cases of one robot share one
feasible set: their bisections are searches of the same set (``siblings``). A trial also gets, as its last
seed, the shortest feasible optimum that a sibling holds at this step or a longer one: a gait that shows the
step is (or a longer one is) walkable. A stored refusal that such a gait contradicts, and that was decided
without it, is re-examined from it (its attempts kept, the new ones added), and :func:`run_limits` repeats
its cases until a pass changes nothing (:func:`pooled`), so that a robot's bisections agree wherever a gait
settles it.

On the hybrid transcription (:func:`run_hybrid_limits`) the same bisection runs on each case's hybrid
counterpart, with the elastic verdict on the hybrid NLP and the seeds of :class:`HybridSeeds` (it has no
built-in seed).

:func:`~ernie_rws.studies.binding.binding_constraints` names the constraint groups that hold the last
feasible gait back; the section and the figure are in :mod:`~ernie_rws.studies.reporting.report` and
:mod:`~ernie_rws.studies.reporting.figures`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

from ..config import RATE_RULES, ProblemConfig
from ..errors import ConfigError
from ..model import LEG_LENGTH
from ..result import GaitResult
from ..solve import hybrid_config, solve_gait, solve_hybrid
from ..solve.elastic import CONVERGED, ElasticVerdict, elastic_verdict
from ..transcription.hybrid import double_support
from .execution.continuation import Solve, solve_best
from .paper import QUICK_N, REGENS, case_label, fig7, point_mass, wheel
from .refinement import as_robot
from .seed_labels import SeedKind, idle_wheel_seed, seed_label, wheel_seeds
from .storage.store import ResultStore

# [-] d_s / l of the default bracket: from Fig. 7's long steps to Table I's 2.0 m step bound (HI is capped
# at step_max / l = 2.0 m / 0.72 m = 2.78, so the default is that bound)
LO, HI = 1.0, math.inf
QUICK_HI = 1.5  # [-] quick mode (CI): one trial above the quick Fig. 7's 1.25
TOL, QUICK_TOL = 0.05, 0.25  # [-] width of the final bracket in d_s / l
FIG7_END = 1.3  # [-] the last step of Fig. 7
# how a trial was decided: a converged energy problem; every seed's elastic optimum above tolerance (or,
# without an elastic verdict, every seed's energy problem failed); neither
SOLVED, INFEASIBLE, UNDECIDED = "solved", "infeasible", "undecided"
ELASTIC_INFEASIBLE = "Elastic_Infeasible"  # the record status of a trial the elastic verdict refused
UNDECIDED_STATUS = "Undecided"  # the record status of an undecided trial
Elastic = Callable[..., ElasticVerdict]  # elastic(config, seed, label) -> ElasticVerdict


@dataclass(frozen=True)
class Trial:
    """One trial step of the bisection.

    step: d_s / l [-]; feasible: some seed converged; seeds and statuses: every attempt's seed label
    and IPOPT status, in the order tried (an elastic verdict's label starts ``elastic|``);
    cost_of_transport: c_et of the best converged attempt [-]; verdict: :data:`SOLVED`,
    :data:`INFEASIBLE` or :data:`UNDECIDED`; elastic: ``(seed, violation, converged, CPU s)`` of each
    elastic verdict.
    """

    step: float
    feasible: bool
    seeds: tuple[str, ...]
    statuses: tuple[str, ...]
    cost_of_transport: float | None = None
    verdict: str = ""
    elastic: tuple[tuple[str, float, bool, float], ...] = ()

    @property
    def decided(self) -> bool:
        return self.verdict != UNDECIDED


@dataclass(frozen=True)
class FeasibilityLimit:
    """The bisection's verdict for one configuration template.

    last_feasible: the longest trial step that converged [-] (None: not even ``lo``);
    first_infeasible: the shortest trial step above it at which every seed failed [-] (None: the
    bracket's top - ``hi`` capped at Table I's step_max / l - is feasible); trials in the order run.
    complete: False when run from the store only and a trial was not stored; reexamined: the steps [-]
    whose stored refusal this run re-examined from a sibling's gait.
    """

    label: str
    config: ProblemConfig
    last_feasible: float | None
    first_infeasible: float | None
    trials: tuple[Trial, ...]
    bound: float
    tol: float
    complete: bool = True
    result: GaitResult | None = field(default=None, repr=False, compare=False)  # the last feasible optimum
    reexamined: tuple[float, ...] = ()

    def trial_config(self, step: float) -> ProblemConfig:
        return step_config(self.config, step)

    @property
    def bound_reached(self) -> bool:
        return self.last_feasible is not None and self.first_infeasible is None

    @property
    def settled(self) -> bool:
        """Whether the bracket's ends are decided: the last feasible step solved, and the first infeasible step
        refused (not undecided) or the bound reached; undecided trials elsewhere (above a refused step, say)
        leave it settled under the bisection's premise that a step beyond a refused one is refused too."""
        if not self.complete or self.last_feasible is None:
            return False
        first = self.trial_at(self.first_infeasible) if self.first_infeasible is not None else None
        return self.bound_reached or (first is not None and first.decided)

    @property
    def undecided(self) -> tuple[float, ...]:
        """The steps [-] of the undecided trials."""
        return tuple(t.step for t in self.trials if not t.decided)

    def trial_at(self, step: float) -> Trial | None:
        return next((t for t in self.trials if t.step == step), None)


def step_config(config: ProblemConfig, step: float) -> ProblemConfig:
    """``config`` at normalized step length ``step`` (speed free); rounded so that keys repeat."""
    return config.replace(step_length=float(round(step, 6)), speed=None)


def _nearest(feasible: dict[float, GaitResult], step: float) -> tuple[float, GaitResult] | None:
    if not feasible:
        return None
    best = min(feasible, key=lambda s: abs(s - step))
    return best, feasible[best]


def trial_seeds(config: ProblemConfig, nearest: tuple[float, GaitResult] | None,
                baseline: GaitResult | None) -> list[tuple[str, object]]:
    """The labelled seeds of one trial, cheapest first: the nearest feasible optimum (its step and
    result), the built-in seed, the point-mass optimum at the same step with an idling wheel, the
    wheel-kick seeds."""
    seeds: list[tuple[str, object]] = []
    if nearest is not None:
        seeds.append((seed_label(SeedKind.NEAREST, f"{nearest[0]:.6g}"), nearest[1]))
    seeds.append((seed_label(SeedKind.BUILT_IN), None))
    if config.has_wheel:
        if baseline is not None and baseline.success:
            seeds.append((seed_label(SeedKind.IDLE_WHEEL, f"{baseline.config.step_length:.6g}"), idle_wheel_seed(baseline, config)))
        seeds += wheel_seeds(config)
    return seeds


def same_constraints(a: ProblemConfig, b: ProblemConfig) -> bool:
    """Whether templates ``a`` and ``b`` differ at most in what enters only the energy (eta_neg, the rate rule)."""
    return a != b and a.replace(eta_neg_wheel=b.eta_neg_wheel, rate_rule=b.rate_rule) == b


def sibling_optimum(store: ResultStore, siblings: tuple[ProblemConfig, ...], step: float
                    ) -> tuple[str, GaitResult] | None:
    """The stored feasible optimum of any of ``siblings`` (templates with the same constraints) at the shortest
    step >= ``step``, labelled by its step and key; None if no sibling holds one."""
    if not siblings:
        return None
    found = []
    for row in store.index_rows():
        if row.get("success") != "True" or not row.get("config.step_length"):
            continue
        s = float(row["config.step_length"])
        if s >= step - 1e-9 and any(step_config(c, s).key() == row["key"] for c in siblings):
            found.append((s, row["key"]))
    if not found:
        return None
    s, key = min(found)
    result = store.get(key)
    return (seed_label(SeedKind.SIBLING, f"{s:.6g}", key), result) if result is not None and result.success else None


def _baseline_optimum(store: ResultStore, baseline: ProblemConfig | None, step: float,
                      candidates: tuple[float, ...]) -> GaitResult | None:
    """The stored optimum of the ``baseline`` template at ``step``, else at the nearest of the
    ``candidates`` steps that has one (a seed rescales its step length to the trial's)."""
    if baseline is None:
        return None
    for s in sorted({float(step), *candidates}, key=lambda s: (abs(s - step), s)):
        result = store.get(step_config(baseline, s))
        if result is not None and result.success:
            return result
    return None


def _stored_trial(store: ResultStore, config: ProblemConfig, step: float) -> tuple[Trial, GaitResult | None] | None:
    record = store.record(config)
    if record is None:
        return None
    attempts = record.get("attempts", [])
    result = store.get(config) if record["success"] else None
    verdict = SOLVED if record["success"] else (UNDECIDED if record["status"] == UNDECIDED_STATUS else INFEASIBLE)
    return _trial(step, attempts, result, verdict), result


def _trial(step: float, attempts: list[dict], best: GaitResult | None, verdict: str) -> Trial:
    elastic = tuple((str(a["seed"]).split("|", 1)[-1], float(a.get("violation", math.nan)),
                     str(a.get("status")) in CONVERGED,
                     float(a.get("cpu_time_s", math.nan))) for a in attempts if a.get("elastic"))
    return Trial(step, best is not None, tuple(str(a.get("seed")) for a in attempts),
                 tuple(str(a.get("status")) for a in attempts),
                 None if best is None else float(best.cost_of_transport), verdict, elastic)


def feasibility_limit(config: ProblemConfig, lo: float = LO, hi: float = HI, *, tol: float = TOL,
                      store: ResultStore | str, solve: Solve | None = None, label: str = "",
                      baseline: ProblemConfig | None = None, neighbours: tuple[float, ...] = (),
                      seeds: Callable[..., list] | None = None, all_seeds: bool = False,
                      elastic: Elastic | None = None, siblings: tuple[ProblemConfig, ...] = ()) -> FeasibilityLimit:
    """Bisect on d_s / l in [lo, hi] for the longest feasible step of ``config`` (speed free).

    ``hi`` is capped at ``config.step_max / l`` (Table I's 2.0 m bound). ``lo`` is tried first, then
    the cap; while both ends are bracketed the midpoint is tried until the bracket is narrower than
    ``tol`` [-]. A trial runs the labelled seeds of ``seeds(config, nearest, baseline)`` (default
    :func:`trial_seeds`) until one converges (``all_seeds``: every seed, keeping the cheapest) and is
    infeasible only when all fail. ``baseline``: the point-mass
    template whose optimum at the same step (if stored) seeds a wheel trial with an idling wheel.
    ``neighbours``: further steps [-] whose stored optima of ``config`` (Fig. 7's points share its
    keys) join the trials' optima as candidates for the nearest-optimum seed.
    ``solve(config, seed=...)``: the optimiser (default :func:`~ernie_rws.solve.solve_gait`); None
    reads the stored trials only, and stops (``complete=False``) at the first that is missing.
    ``elastic(config, seed, label)``: an elastic verdict (e.g. :func:`~ernie_rws.solve.elastic.elastic_verdict`)
    that judges each seed before its energy problem is solved (see the module's docstring); None: the
    energy problem from every seed decides alone.
    ``siblings``: templates with the same constraints (other eta_neg, other rate rule; see the module's
    docstring) whose stored optima at this step or a longer one seed a trial last and re-examine a refusal.
    """
    if not (isinstance(tol, (int, float)) and tol > 0):
        raise ConfigError("tol", tol, "a bracket width in d_s / l > 0")
    cap = config.step_max / LEG_LENGTH
    hi = min(float(hi), cap)
    if not (0.0 < lo < hi):
        raise ConfigError("lo/hi", (lo, hi), f"0 < lo < hi (hi capped at step_max / l = {cap:.4g})")
    store = store if isinstance(store, ResultStore) else ResultStore(store)
    bisection = _Bisection(config, store, solve, baseline, neighbours, seeds or trial_seeds, all_seeds, elastic,
                           tuple(siblings))
    return bisection.run(lo, hi, float(tol), label or config.robot, cap)


class _Bisection:
    """The state of one :func:`feasibility_limit`: the trials so far and the feasible optima by step."""

    def __init__(self, config: ProblemConfig, store: ResultStore, solve: Solve | None, baseline: ProblemConfig | None,
                 neighbours: tuple[float, ...], seeds: Callable[..., list], all_seeds: bool,
                 elastic: Elastic | None = None, siblings: tuple[ProblemConfig, ...] = ()):
        self.config, self.store, self.solve, self.baseline = config, store, solve, baseline
        self.neighbours, self.seeds, self.all_seeds, self.elastic = neighbours, seeds, all_seeds, elastic
        self.siblings = siblings
        self.trials: list[Trial] = []
        self.reexamined: list[float] = []
        self.feasible: dict[float, GaitResult] = {}
        for step in neighbours:
            stored = store.get(step_config(config, step))
            if stored is not None and stored.success:
                self.feasible[float(step)] = stored

    def run(self, lo: float, hi: float, tol: float, label: str, cap: float) -> FeasibilityLimit:
        """``lo``, then ``hi``, then midpoints while the bracket is wider than ``tol``."""
        def done(last, first, complete=True):
            kept = {t.step for t in self.trials if t.feasible}
            return FeasibilityLimit(label, self.config, last, first, tuple(self.trials), cap, tol, complete,
                                    self.feasible.get(last) if last in kept else None, tuple(self.reexamined))

        ok = self.trial(lo)
        if ok is None:
            return done(None, None, False)
        if not ok:
            return done(None, lo)
        ok = self.trial(hi)
        if ok is None:
            return done(lo, None, False)
        if ok:
            return done(hi, None)
        a, b = lo, hi
        while b - a > tol:
            mid = float(round(0.5 * (a + b), 6))
            ok = self.trial(mid)
            if ok is None:
                return done(a, b, False)
            a, b = (mid, b) if ok else (a, mid)
        return done(a, b)

    def trial(self, step: float) -> bool | None:
        """Whether ``step`` is feasible (stored verdict, else solved); None if not stored and no solve."""
        cfg = step_config(self.config, step)
        stored = _stored_trial(self.store, cfg, step)
        if stored is not None:
            t, result = stored
            witness = sibling_optimum(self.store, self.siblings, step) if not t.feasible and self.solve else None
            if witness is not None and not any(witness[0] in s for s in t.seeds):  # a gait contradicts the refusal
                t, result = self._solve_trial(cfg, step, [witness], self.store.record(cfg).get("attempts", []), t.verdict)
                self.reexamined.append(step)
        elif self.solve is None:
            return None
        else:
            t, result = self._solve_trial(cfg, step)
        self.trials.append(t)
        if t.feasible and result is not None:
            self.feasible[step] = result
        return t.feasible

    def _solve_trial(self, cfg: ProblemConfig, step: float, seeds: list[tuple[str, object]] | None = None,
                     prior: list[dict] = (), prior_verdict: str = INFEASIBLE) -> tuple[Trial, GaitResult | None]:
        """Every seed until one converges (``all_seeds``: every seed, keeping the cheapest), stored. ``seeds``:
        these instead of the trial's own (a re-examination, after the ``prior`` attempts of a stored refusal
        whose verdict was ``prior_verdict``)."""
        nearest = _nearest(self.feasible, step)
        if seeds is None:
            base = _baseline_optimum(self.store, self.baseline, step, (*self.neighbours, *(t.step for t in self.trials)))
            seeds = self.seeds(cfg, nearest, base)
            witness = sibling_optimum(self.store, self.siblings, step)
            seeds = seeds + ([witness] if witness is not None else [])
        if self.elastic is not None:
            return self._elastic_trial(cfg, step, seeds, warm=nearest is not None or bool(prior), prior=prior,
                                       prior_verdict=prior_verdict)
        attempts: list[dict] = list(prior)
        found = solve_best(cfg, seeds, self.solve, attempts, first_success=not self.all_seeds)
        best, last = found.best, found.last
        if best is not None:
            self.store.put(best, attempts=attempts)
        else:
            self.store.put_infeasible(cfg, last.status if last is not None else "no attempt", last_iterate=last,
                                      attempts=attempts)
        return _trial(step, attempts, best, SOLVED if best is not None else INFEASIBLE), best

    def _elastic_trial(self, cfg: ProblemConfig, step: float, seeds: list[tuple[str, object]], warm: bool,
                       prior: list[dict] = (), prior_verdict: str = INFEASIBLE) -> tuple[Trial, GaitResult | None]:
        """Each seed's elastic verdict, in order; from a seed whose elastic optimum meets the constraints,
        the energy problem (from the seed, then from the elastic optimum as a feasible start) until one
        converges (``all_seeds``: every seed, keeping the cheapest); stored with every attempt.

        ``warm``: the seeds include a feasible optimum of a nearby step. Without one (the first trial) an
        elastic refusal from every seed is not trusted: the energy problem from every seed decides instead.
        Measured: at d_s/l 1.0, N = 20, the built-in seed's elastic optimum ends above tolerance (an elastic
        local optimum) where the energy problem converges from the same seed. ``prior``: the attempts of a stored
        refusal re-examined from ``seeds`` (infeasible only if its ``prior_verdict`` was and every new seed is refused)."""
        attempts: list[dict] = list(prior)
        best = last = None
        proved = 0  # seeds whose elastic optimum converged above tolerance
        for label, seed in seeds:
            verdict = self.elastic(cfg, seed, label)
            attempts.append(verdict.record())
            if verdict.infeasible:
                proved += 1
            if not verdict.feasible:
                continue
            starts = [(label, seed)] + ([(f"elastic|{label}", verdict.point)] if verdict.point is not None else [])
            found = solve_best(cfg, starts, self.solve, attempts, current=best, first_success=True)
            last = found.last if found.last is not None else last
            if found.best is not None and (best is None or found.best.cost_of_transport < best.cost_of_transport):
                best = found.best
            if best is not None and not self.all_seeds:
                break
        if best is None and proved == len(seeds) and not warm:
            found = solve_best(cfg, seeds, self.solve, attempts, first_success=not self.all_seeds)
            best, last = found.best, found.last
            if best is None:
                self.store.put_infeasible(cfg, last.status if last is not None else "no attempt", last_iterate=last,
                                          attempts=attempts)
                return _trial(step, attempts, None, INFEASIBLE), None
        if best is not None:
            self.store.put(best, attempts=attempts)
            return _trial(step, attempts, best, SOLVED), best
        verdict = INFEASIBLE if proved == len(seeds) and prior_verdict == INFEASIBLE else UNDECIDED
        self.store.put_infeasible(cfg, ELASTIC_INFEASIBLE if verdict == INFEASIBLE else UNDECIDED_STATUS,
                                  last_iterate=last, attempts=attempts)
        return _trial(step, attempts, None, verdict), None


# the label of a rate rule beside a case's (the trapezoid rule is the paper's and goes unnamed)
RULE_SUFFIX = {"trapezoid": "", "backward-euler": ", w_i = v_i"}


@dataclass(frozen=True)
class LimitCase:
    """One configuration template of the limit study; ``baseline``: its point mass (wheels only)."""

    config: ProblemConfig
    baseline: ProblemConfig | None = None

    @property
    def label(self) -> str:
        return case_label(self.config) + RULE_SUFFIX[self.config.rate_rule]


@dataclass(frozen=True)
class LimitPlan:
    """The cases and the bisection's bracket [lo, hi] and tolerance (d_s / l) [-]."""

    cases: tuple[LimitCase, ...]
    lo: float = LO
    hi: float = HI
    tol: float = TOL
    neighbours: tuple[float, ...] = ()  # steps of Fig. 7 whose stored optima may seed a trial


def limits_plan(quick: bool = False, *, N: int | None = None, rules: tuple[str, ...] | None = None,
                regens: tuple[float, ...] | None = None, hi: float | None = None, tol: float | None = None) -> LimitPlan:
    """The 10 kg point mass and the 10 kg wheel at eta_neg 0, 0.5 and 1 (speed free), N = 60, under each
    rate rule of :data:`~ernie_rws.config.RATE_RULES`; quick (CI): N = 30, the trapezoid rule, the point
    mass and the eta_neg 1 wheel only, the bracket [1, 1.5] to 0.25. ``N``, ``rules``, ``regens``, ``hi``
    and ``tol`` override the mode's (e.g. the quick grid with every case: ``limits_plan(True,
    rules=RATE_RULES, regens=REGENS, hi=math.inf, tol=TOL)``)."""
    N = (QUICK_N if quick else None) if N is None else N
    kw = {"N": N} if N is not None else {}
    rules = (("trapezoid",) if quick else RATE_RULES) if rules is None else rules
    regens = ((1.0,) if quick else REGENS) if regens is None else regens
    cases: list[LimitCase] = []
    for rule in rules:
        pm = point_mass(10.0, speed=None, rate_rule=rule, **kw)
        cases += [LimitCase(pm)] + [LimitCase(wheel(10.0, r, speed=None, rate_rule=rule, **kw), pm) for r in regens]
    return LimitPlan(tuple(cases), LO, (QUICK_HI if quick else HI) if hi is None else hi,
                     (QUICK_TOL if quick else TOL) if tol is None else tol, fig7(quick).values)


def default_elastic(config: ProblemConfig, seed=None, label: str = "built-in") -> ElasticVerdict:
    """The limit study's elastic verdict: :func:`~ernie_rws.solve.elastic.elastic_verdict` at its tolerance."""
    return elastic_verdict(config, seed, label)


def siblings_of(config: ProblemConfig) -> tuple[ProblemConfig, ...]:
    """The templates with ``config``'s constraints that the studies hold: every eta_neg of the paper and every
    rate rule (a point mass's or a hybrid template's, where one of them means nothing, match no stored result)."""
    out = {config.replace(eta_neg_wheel=e, rate_rule=r) for e in (*REGENS, config.eta_neg_wheel) for r in RATE_RULES}
    return tuple(sorted((c for c in out if same_constraints(config, c)), key=lambda c: c.key()))


def pooled(run_case: Callable[..., FeasibilityLimit], cases) -> list[FeasibilityLimit]:
    """``run_case`` for every case in order, then again until a pass changes no case's trials: a later case's
    gait can contradict an earlier case's refusal, which the next pass re-examines (a pass that changes
    nothing replays the store)."""
    def trials(limits):
        return [[(t.step, t.verdict, t.seeds) for t in lim.trials] for lim in limits]

    limits = [run_case(c) for c in cases]
    seen = [set(lim.reexamined) for lim in limits]
    while True:
        again = [run_case(c) for c in cases]
        for steps, lim in zip(seen, again):
            steps.update(lim.reexamined)
        if trials(again) == trials(limits):  # reexamined: every pass's
            return [replace(lim, reexamined=tuple(sorted(steps))) for lim, steps in zip(again, seen)]
        limits = again


def run_limits(plan: LimitPlan, store: ResultStore | str, solve: Solve | None = None,
               elastic: Elastic | None = default_elastic, pool: bool = True) -> list[FeasibilityLimit]:
    """Every case's bisection, the point mass first (its optima seed the wheels' trials).

    ``solve``: default :func:`~ernie_rws.solve.solve_gait`; pass None to read the store only.
    ``elastic``: the elastic verdict that decides the trials the energy problem cannot (None: none).
    ``pool``: each trial also seeded from, and each refusal re-examined by, the gaits of the templates with the
    same constraints (:func:`siblings_of`, :func:`pooled`; the module's docstring)."""
    solve = solve_gait if solve is None else solve
    store = store if isinstance(store, ResultStore) else ResultStore(store)
    return pooled(lambda c: feasibility_limit(
        c.config, plan.lo, plan.hi, tol=plan.tol, store=store, solve=solve, label=c.label, baseline=c.baseline,
        neighbours=plan.neighbours, elastic=elastic, siblings=siblings_of(c.config) if pool else ()), plan.cases)


class HybridSeeds:
    """The seeds of a trial on the hybrid transcription (the ``seeds`` of :func:`feasibility_limit`), which has
    no built-in seed: the nearest feasible hybrid optimum; the contact-implicit optimum of ``source`` (the
    template the hybrid case refines) at the trial's step, from the store if it holds one (a contact-implicit
    bisection in the same store), else solved here (``solve``, default :func:`~ernie_rws.solve.solve_gait`;
    from the built-in seed at ``anchor``, the bracket's feasible end, which a resumed bisection solves first;
    elsewhere from the contact-implicit elastic optimum (``elastic``, default the limit study's) from the
    nearest contact-implicit optimum known, where that meets the constraints) and kept in memory, not stored;
    for a wheel, the point mass's hybrid optimum at the step with the wheel idling. A contact-implicit optimum
    with a double-support phase is left out (the hybrid transcription models one single-support phase)."""

    def __init__(self, source: ProblemConfig, store: ResultStore, solve: Solve | None = None, elastic: Elastic | None = None,
                 anchor: float = LO):
        self.source, self.store, self.solve, self.elastic, self.anchor = source, store, solve, elastic, float(anchor)
        self._known: dict[float, GaitResult] = {}  # converged contact-implicit optima by step
        self._anchored = False  # the anchor was tried (once, converged or not)

    def contact_implicit(self, step: float) -> GaitResult | None:
        """The converged contact-implicit optimum of ``source`` at ``step`` (stored, or solved here), or None.
        Away from the first trial the contact-implicit elastic verdict from the nearest optimum known comes
        first, and only a step it finds feasible is solved (from the elastic optimum): beyond the contact-implicit
        limit a gait solve wanders for thousands of iterations."""
        src = step_config(self.source, step)
        found = self.store.get(src)
        solve = self.solve or solve_gait
        if found is None and not self._anchored and step != self.anchor:  # a resumed bisection: the anchor's optimum first
            self.contact_implicit(self.anchor)
        self._anchored = True
        if found is None and step not in self._known:
            near = _nearest(self._known, step)
            if near is None:
                found = solve(src)
            else:
                verdict = (self.elastic or default_elastic)(src, near[1], seed_label(SeedKind.NEAREST, f"{near[0]:.6g}"))
                found = solve(src, seed=verdict.point) if verdict.feasible and verdict.point is not None else None
        if found is not None and found.success:
            self._known[step] = found
        return self._known.get(step)

    def __call__(self, config: ProblemConfig, nearest: tuple[float, GaitResult] | None,
                 baseline: GaitResult | None) -> list[tuple[str, object]]:
        seeds: list[tuple[str, object]] = []
        if nearest is not None:
            seeds.append((seed_label(SeedKind.NEAREST, f"{nearest[0]:.6g}"), nearest[1]))
        found = self.contact_implicit(float(config.step_length))
        if found is not None and not double_support(found):
            seeds.append((seed_label(SeedKind.REFINED, found.config.rate_rule, found.config.key()), found))
        if config.has_wheel and baseline is not None and baseline.success:
            seeds.append((seed_label(SeedKind.IDLE_WHEEL, f"{baseline.config.step_length:.6g}"), as_robot(baseline, config)))
        return seeds


def hybrid_limit_solve(config: ProblemConfig, seed: GaitResult | None = None) -> GaitResult:
    """The energy problem of a hybrid trial: :func:`~ernie_rws.solve.solve_hybrid` from ``seed`` (a gait),
    waiting for the compiled library."""
    if seed is None:
        raise ConfigError("seed", None, "a gait: the hybrid transcription has no built-in seed")
    return solve_hybrid(config, seed, wait=True)


def hybrid_cases(plan: LimitPlan, intervals: int) -> list[tuple[LimitCase, LimitCase]]:
    """``(hybrid case, its contact-implicit source)`` for each case of ``plan`` on N_h = ``intervals`` (the
    hybrid transcription has no rate rule: a case under a second rule is the same hybrid case, refined from
    the first rule's template only)."""
    out, seen = [], set()
    for c in plan.cases:
        h = hybrid_config(c.config, intervals)
        if h.key() in seen:
            continue
        seen.add(h.key())
        out.append((LimitCase(h, None if c.baseline is None else hybrid_config(c.baseline, intervals)), c))
    return out


def run_hybrid_limits(plan: LimitPlan, store: ResultStore | str, intervals: int, solve: Solve | None = hybrid_limit_solve,
                      elastic: Elastic | None = default_elastic, source_solve: Solve | None = None,
                      pool: bool = True) -> list[FeasibilityLimit]:
    """The bisections of ``plan``'s cases on the hybrid transcription (N_h ``intervals``), the point mass first,
    with :class:`HybridSeeds` (``source_solve``: its contact-implicit solve) and the elastic verdict on the
    hybrid NLP (:func:`~ernie_rws.solve.elastic.hybrid_elastic_verdict`); ``solve`` None reads the store only;
    ``pool`` as in :func:`run_limits`."""
    store = store if isinstance(store, ResultStore) else ResultStore(store)
    cases = [(h, f"{c.label} (hybrid, N_h {intervals})", HybridSeeds(c.config, store, source_solve, anchor=plan.lo))
             for h, c in hybrid_cases(plan, intervals)]
    return pooled(lambda case: feasibility_limit(
        case[0].config, plan.lo, plan.hi, tol=plan.tol, store=store, solve=solve, label=case[1], baseline=case[0].baseline,
        seeds=case[2], elastic=elastic, siblings=siblings_of(case[0].config) if pool else ()), cases)


def stored_limits(plan: LimitPlan, store: ResultStore | str) -> list[FeasibilityLimit]:
    """The bisections replayed from the store (no solve); a trial not stored ends its case incomplete."""
    return [feasibility_limit(c.config, plan.lo, plan.hi, tol=plan.tol, store=store, solve=None, label=c.label,
                              baseline=c.baseline, neighbours=plan.neighbours) for c in plan.cases]
