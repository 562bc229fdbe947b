"""The feasibility limit: the longest normalized step a configuration can walk (issue 10, item 6).

:func:`feasibility_limit` bisects on the normalized step length d_s / l (speed free) of one
configuration template. Every trial step is tried from several seeds - the nearest feasible optimum
found so far (a warm start), the built-in seed, for a wheel the point-mass optimum at that step with
an idling wheel and the wheel-kick seeds - and is declared infeasible only when every seed fails.
Every attempt goes into the results store (a re-run reads the stored verdicts and solves nothing).

:func:`binding_constraints` names the constraint groups that hold the last feasible gait back, from
IPOPT's multipliers (:attr:`GaitResult.duals`) and the groups of the transcription.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..config import FINAL_EPS_MARGIN, ProblemConfig
from ..errors import ConfigError
from ..model import LEG_LENGTH
from ..plots import new_figure
from ..result import GaitResult
from ..transcription import CONTACT_NAMES
from .paper import QUICK_N, REGENS, fig7, point_mass, wheel
from .search import idle_wheel_seed, wheel_seeds
from .store import ResultStore, attempt_record

Solve = Callable[..., GaitResult]
# [-] d_s / l of the default bracket: from Fig. 7's long steps to Table I's 2.0 m step bound (HI is capped
# at step_max / l = 2.0 m / 0.72 m = 2.78, so the default is that bound)
LO, HI = 1.0, math.inf
QUICK_HI = 1.5  # [-] quick mode (CI): one trial above the quick Fig. 7's 1.25
TOL, QUICK_TOL = 0.05, 0.25  # [-] width of the final bracket in d_s / l
FIG7_END = 1.3  # [-] the last step of Fig. 7


@dataclass(frozen=True)
class Trial:
    """One trial step of the bisection.

    step: d_s / l [-]; feasible: some seed converged; seeds and statuses: every attempt's seed label
    and IPOPT status, in the order tried; cost_of_transport: c_et of the best converged attempt [-].
    """

    step: float
    feasible: bool
    seeds: tuple[str, ...]
    statuses: tuple[str, ...]
    cost_of_transport: float | None = None


@dataclass(frozen=True)
class FeasibilityLimit:
    """The bisection's verdict for one configuration template.

    last_feasible: the longest trial step that converged [-] (None: not even ``lo``);
    first_infeasible: the shortest trial step above it at which every seed failed [-] (None: the
    bracket's top - ``hi`` capped at Table I's step_max / l - is feasible); trials in the order run.
    complete: False when run from the store only and a trial was not stored.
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

    def trial_config(self, step: float) -> ProblemConfig:
        return step_config(self.config, step)

    @property
    def bound_reached(self) -> bool:
        return self.last_feasible is not None and self.first_infeasible is None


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
        seeds.append((f"nearest:{nearest[0]:.6g}", nearest[1]))
    seeds.append(("built-in", None))
    if config.has_wheel:
        if baseline is not None and baseline.success:
            seeds.append((f"idle-wheel:{baseline.config.step_length:.6g}", idle_wheel_seed(baseline, config)))
        seeds += wheel_seeds(config)
    return seeds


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
    return Trial(step, bool(record["success"]), tuple(str(a.get("seed")) for a in attempts),
                 tuple(str(a.get("status")) for a in attempts),
                 None if result is None else float(result.cost_of_transport)), result


def feasibility_limit(config: ProblemConfig, lo: float = LO, hi: float = HI, *, tol: float = TOL,
                      store: ResultStore | str, solve: Solve | None = None, label: str = "",
                      baseline: ProblemConfig | None = None, neighbours: tuple[float, ...] = (),
                      seeds: Callable[..., list] | None = None, all_seeds: bool = False) -> FeasibilityLimit:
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
    """
    if not (isinstance(tol, (int, float)) and tol > 0):
        raise ConfigError("tol", tol, "a bracket width in d_s / l > 0")
    cap = config.step_max / LEG_LENGTH
    hi = min(float(hi), cap)
    if not (0.0 < lo < hi):
        raise ConfigError("lo/hi", (lo, hi), f"0 < lo < hi (hi capped at step_max / l = {cap:.4g})")
    store = store if isinstance(store, ResultStore) else ResultStore(store)
    feasible: dict[float, GaitResult] = {}
    for step in neighbours:
        stored = store.get(step_config(config, step))
        if stored is not None and stored.success:
            feasible[float(step)] = stored
    trials: list[Trial] = []

    def trial(step: float) -> bool | None:
        cfg = step_config(config, step)
        stored = _stored_trial(store, cfg, step)
        if stored is not None:
            t, result = stored
        elif solve is None:
            return None
        else:
            base = _baseline_optimum(store, baseline, step, (*neighbours, *(t.step for t in trials)))
            attempts, best, last = [], None, None
            for seed_label, seed in (seeds or trial_seeds)(cfg, _nearest(feasible, step), base):
                result = solve(cfg, seed=seed)
                attempts.append(attempt_record(result, seed=seed_label))
                last = result
                if result.success and (best is None or result.cost_of_transport < best.cost_of_transport):
                    best = result
                if best is not None and not all_seeds:
                    break
            if best is not None:
                store.put(best, attempts=attempts)
            else:
                store.put_infeasible(cfg, last.status if last is not None else "no attempt", last_iterate=last,
                                     attempts=attempts)
            result = best
            t = Trial(step, best is not None, tuple(a["seed"] for a in attempts), tuple(a["status"] for a in attempts),
                      None if best is None else float(best.cost_of_transport))
        trials.append(t)
        if t.feasible and result is not None:
            feasible[step] = result
        return t.feasible

    def done(last, first, complete=True):
        kept = {t.step for t in trials if t.feasible}
        return FeasibilityLimit(label or config.robot, config, last, first, tuple(trials), cap, float(tol), complete,
                                feasible.get(last) if last in kept else None)

    ok = trial(lo)
    if ok is None:
        return done(None, None, False)
    if not ok:
        return done(None, lo)
    ok = trial(hi)
    if ok is None:
        return done(lo, None, False)
    if ok:
        return done(hi, None)
    a, b = lo, hi
    while b - a > tol:
        mid = float(round(0.5 * (a + b), 6))
        ok = trial(mid)
        if ok is None:
            return done(a, b, False)
        a, b = (mid, b) if ok else (a, mid)
    return done(a, b)


# ----------------------------------------------------------------------------- binding constraints

# readable names of the constraint groups of g (Transcription.groups), equalities marked
GROUP_NAMES = {
    "dynamics_position": ("dynamics (3)", True), "dynamics_momentum": ("dynamics (4)", True),
    "friction_cone": ("friction cone (6)", False), "min_normal_force": ("minimum normal force (7)", False),
    "foot_height": ("stance foot height (8)", False), "swing_clearance": ("swing clearance (11)", False),
    "complementarity_height": ("complementarity: foot height (9)", False),
    "complementarity_knee": ("complementarity: knee stop (9)", False),
    "complementarity_slip": ("complementarity: sticking (10)", False),
    "thigh_angle": ("limb angles: thigh", False), "shank_angle": ("limb angles: shank", False),
    "periodicity": ("periodicity", True), "step_length": ("step bound", False),
    "speed": ("fixed speed", True), "fixed_step_length": ("fixed step length", True),
    "energy_split": ("energy split s >= u w", False),
}


# the contact model's own inequalities (complementarity and its sign conditions): active on every gait
# by construction; the others are the limits of Table I and of the problem (what a longer step hits)
CONTACT_STRUCTURE = frozenset({
    "complementarity: foot height (9)", "complementarity: knee stop (9)", "complementarity: sticking (10)",
    "stance foot height (8)", "normal force >= 0 (5)", "knee stop torque >= 0", "energy split s >= u w",
    "energy split s >= 0"})


@dataclass(frozen=True)
class Binding:
    """How hard one constraint group (or one kind of variable bound) pushes on the optimum.

    weight: max over the group's rows of |multiplier| times the norm of the row's gradient, over the
    norm of the objective's gradient (all in the NLP's scaled variables) [-]: invariant to how a
    constraint is scaled, 1 when one row alone balances the whole objective gradient.
    share: the norm of the group's total force J_k^T lam_k over the objective gradient's norm [-].
    max_multiplier: max |multiplier| in the NLP's own units (objective 10 c_et per constraint unit).
    active: rows within 1e-6 of a bound with a nonzero weight (> 1e-6); equality: always on.
    limit: a limit of Table I or of the problem rather than the contact model's own structure
    (:data:`CONTACT_STRUCTURE`) or an equality.
    """

    name: str
    kind: str  # "constraint", "bound" or "equality"
    rows: int
    active: int
    weight: float
    share: float
    max_multiplier: float

    @property
    def limit(self) -> bool:
        return self.kind != "equality" and self.name not in CONTACT_STRUCTURE


def _bound_names(tr) -> np.ndarray:
    """A readable name for every decision variable's bounds (empty where a variable is free)."""
    L, robot, N = tr.layout, tr.robot, tr.N
    names = np.full((N, L.block), "", dtype=object)
    coords = robot.coordinate_names
    for j, c in enumerate(coords):
        names[:, j] = {"z_h": "hip height", "pitch": "torso pitch"}.get(c, "knee flexion" if "knee" in c else "")
        names[:, L.nv + j] = "wheel rate" if c == "wheel" else ("joint rate" if ("hip" in c or "knee" in c) else "")
    names[0, robot.index("x_h")] = "pinned start"
    if robot.has_wheel:
        names[0, robot.index("wheel")] = "pinned start"
    for k, a in enumerate(robot.actuator_names):
        names[:, L.u.start + k] = "wheel torque" if a == "wheel" else "joint torque"
    for k, c in enumerate(CONTACT_NAMES):
        names[:, L.lam.start + k] = "knee stop torque >= 0" if "stop" in c else ("normal force >= 0 (5)" if c.endswith("_z") else "")
    names[:, L.s] = "energy split s >= 0"
    return np.concatenate([names.ravel(), ["time step"]])


def binding_constraints(result: GaitResult, solver=None) -> list[Binding]:
    """The constraint groups and bound kinds of ``result``'s NLP, strongest first (inequalities
    before equalities), from the multipliers IPOPT left (:attr:`GaitResult.duals`).

    ``solver``: the :class:`~ernie_rws.solve.GaitSolver` of the result's structure (built if None).
    """
    if result.duals is None:
        raise ConfigError("result.duals", None, "a result that carries IPOPT's multipliers (a solve of this session)")
    from ..solve import build_solver
    solver = build_solver(result.config) if solver is None else solver
    tr, cfg = solver.transcription, result.config
    lam_x, lam_g = (np.asarray(d, dtype=float).ravel() for d in result.duals)
    x = tr.pack(result.q, result.v, result.u, result.lam, result.h)
    p = tr.parameters(FINAL_EPS_MARGIN * cfg.complementarity_tol, cfg)
    ipopt = solver.nlpsol("final")
    grad_f = np.asarray(ipopt.get_function("nlp_grad_f")(x, p)[-1]).ravel()
    jac = ipopt.get_function("nlp_jac_g")(x, p)[-1]
    J = np.asarray(jac.full())  # dense: a few thousand squared at N = 60, tens of MB
    g = np.asarray(tr.functions["g"](x, p)).ravel()
    fnorm = max(float(np.linalg.norm(grad_f)), 1e-12)
    row_norm = np.linalg.norm(J, axis=1)
    out = []
    for grp in tr.groups:
        sl = slice(grp.start, grp.stop)
        name, equality = GROUP_NAMES.get(grp.name, (grp.name, False))
        lam, w = lam_g[sl], np.abs(lam_g[sl]) * row_norm[sl] / fnorm
        force = float(np.linalg.norm(J[sl].T @ lam)) / fnorm
        near = (np.abs(g[sl] - tr.lbg[sl]) <= 1e-6 * (1 + np.abs(tr.lbg[sl]))) | \
               (np.abs(g[sl] - tr.ubg[sl]) <= 1e-6 * (1 + np.abs(tr.ubg[sl])))
        active = int(np.sum(near & (w > 1e-6))) if not equality else grp.stop - grp.start
        out.append(Binding(name, "equality" if equality else "constraint", grp.stop - grp.start, active,
                           float(w.max(initial=0.0)), force, float(np.abs(lam).max(initial=0.0))))
    names = _bound_names(tr)
    bounded = np.isfinite(tr.lbx) | np.isfinite(tr.ubx)
    near = (np.abs(x - tr.lbx) <= 1e-6 * (1 + np.abs(tr.lbx))) | (np.abs(x - tr.ubx) <= 1e-6 * (1 + np.abs(tr.ubx)))
    merged: dict[str, list[int]] = {}
    for i in np.flatnonzero(bounded):
        if names[i]:
            merged.setdefault(str(names[i]), []).append(int(i))
    for name, idx in merged.items():
        w = np.abs(lam_x[idx]) / fnorm
        equality = name == "pinned start"
        out.append(Binding(name, "equality" if equality else "bound", len(idx),
                           len(idx) if equality else int(np.sum(near[idx] & (w > 1e-6))), float(w.max(initial=0.0)),
                           float(np.linalg.norm(lam_x[idx])) / fnorm, float(np.abs(lam_x[idx]).max(initial=0.0))))
    return sorted(out, key=lambda b: (b.kind == "equality", -b.weight))


def limit_bindings(limits: list[FeasibilityLimit], solve: Solve | None = None, resolve: bool = True
                   ) -> dict[str, list[Binding]]:
    """:func:`binding_constraints` of each case's last feasible gait, by case label; a gait without its
    multipliers (a gait file of an old version) is re-solved from itself first (``solve``: default
    :func:`~ernie_rws.solve.solve_gait`), or left out with ``resolve=False`` (a report that must not solve)."""
    out = {}
    for lim in limits:
        result = lim.result
        if lim.last_feasible is None or result is None:
            continue
        if result.duals is None:
            if not resolve:
                continue
            if solve is None:
                from ..solve import solve_gait
                solve = solve_gait
            result = solve(lim.trial_config(lim.last_feasible), seed=result)
            if not result.success:
                continue
        out[lim.label] = binding_constraints(result)
    return out


def binding_summary(bindings: list[Binding], top: int = 3) -> str:
    """The ``top`` strongest active limits (:attr:`Binding.limit`) as ``name (weight)``."""
    act = [b for b in bindings if b.limit and b.active > 0][:top]
    return ", ".join(f"{b.name} ({b.weight:.2g})" for b in act) or "none active"


# ----------------------------------------------------------------------------- the plan and the report


@dataclass(frozen=True)
class LimitCase:
    """One configuration template of the limit study; ``baseline``: its point mass (wheels only)."""

    label: str
    config: ProblemConfig
    baseline: ProblemConfig | None = None


@dataclass(frozen=True)
class LimitPlan:
    """The cases and the bisection's bracket [lo, hi] and tolerance (d_s / l) [-]."""

    cases: tuple[LimitCase, ...]
    lo: float = LO
    hi: float = HI
    tol: float = TOL
    neighbours: tuple[float, ...] = ()  # steps of Fig. 7 whose stored optima may seed a trial


def limits_plan(quick: bool = False) -> LimitPlan:
    """The 10 kg point mass and the 10 kg wheel at eta_neg 0, 0.5 and 1 (speed free), N = 60;
    quick (CI): N = 30, the point mass and the eta_neg 1 wheel only, the bracket [1, 1.5] to 0.25."""
    kw = {"N": QUICK_N} if quick else {}
    pm = point_mass(10.0, speed=None, **kw)
    base = "10 kg point mass"
    regens = (1.0,) if quick else REGENS
    cases = (LimitCase(base, pm),) + tuple(
        LimitCase(f"10 kg RWS, {int(100 * r)} % regeneration", wheel(10.0, r, speed=None, **kw), pm) for r in regens)
    return LimitPlan(cases, LO, QUICK_HI if quick else HI, QUICK_TOL if quick else TOL, fig7(quick).values)


def run_limits(plan: LimitPlan, store: ResultStore | str, solve: Solve | None = None) -> list[FeasibilityLimit]:
    """Every case's bisection, the point mass first (its optima seed the wheels' trials).

    ``solve``: default :func:`~ernie_rws.solve.solve_gait`; pass None to read the store only."""
    if solve is None:
        from ..solve import solve_gait
        solve = solve_gait
    return [feasibility_limit(c.config, plan.lo, plan.hi, tol=plan.tol, store=store, solve=solve, label=c.label,
                              baseline=c.baseline, neighbours=plan.neighbours) for c in plan.cases]


def stored_limits(plan: LimitPlan, store: ResultStore | str) -> list[FeasibilityLimit]:
    """The bisections replayed from the store (no solve); a trial not stored ends its case incomplete."""
    return [feasibility_limit(c.config, plan.lo, plan.hi, tol=plan.tol, store=store, solve=None, label=c.label,
                              baseline=c.baseline, neighbours=plan.neighbours) for c in plan.cases]


def _fmt(x: float | None) -> str:
    return "-" if x is None else f"{x:.3g}"


def limits_section(store: ResultStore | str, limits: list[FeasibilityLimit], bindings: dict[str, list[Binding]] | None = None,
                   figure: str | None = None) -> str:
    """Markdown: per case the last feasible and first infeasible d_s / l, the seeds per trial and the
    binding constraint groups of the last feasible gait (``bindings`` by case label; see
    :func:`binding_constraints`, whose multipliers only a solve of this session carries)."""
    bindings = bindings or {}
    lines = ["## The feasibility limit", "",
             "Bisection on d_s / l (speed free), the bracket's top capped at Table I's 2.0 m step bound "
             f"(d_s / l {limits[0].bound:.3g}), to a bracket of {limits[0].tol:g}; a trial step is infeasible only "
             "when every seed fails (the nearest feasible optimum, the built-in seed, and for a wheel the "
             "point-mass optimum with an idling wheel and the wheel-kick seeds). Binding: the active limits "
             "(not the contact model's complementarity) whose multipliers weigh most, as |multiplier| x "
             "|constraint gradient| / |objective gradient| (1: that one row alone balances the objective's "
             "gradient).", "",
             "| case | last feasible d_s/l | first infeasible d_s/l | trials | seeds per trial | binding constraints |",
             "|---|---|---|---|---|---|"]
    for lim in limits:
        seeds = "/".join(str(len(t.seeds)) for t in lim.trials)
        first = _fmt(lim.first_infeasible) if lim.first_infeasible is not None else (
            "none (bound reached)" if lim.bound_reached and lim.complete else "-")
        bind = binding_summary(bindings[lim.label]) if lim.label in bindings else "-"
        note = "" if lim.complete else " (incomplete)"
        lines.append(f"| {lim.label}{note} | {_fmt(lim.last_feasible)} | {first} | {len(lim.trials)} | {seeds} | {bind} |")
    if figure:
        lines += ["", f"![c_et of the trial optima over d_s/l]({figure})"]
    return "\n".join(lines) + "\n"


def plot_limits(limits: list[FeasibilityLimit]):
    """Fig. 7 extended: c_et of every feasible trial optimum over d_s / l per case, the first
    infeasible step marked x on the axis; Fig. 7's range ends at the dotted line."""
    fig = new_figure((6.0, 3.6))
    ax = fig.add_subplot(1, 1, 1)
    for lim in limits:
        ok = sorted((t.step, t.cost_of_transport) for t in lim.trials if t.feasible and t.cost_of_transport is not None)
        line, = ax.plot([s for s, _ in ok], [c for _, c in ok], "o-", label=lim.label)
        if lim.first_infeasible is not None:
            ax.plot([lim.first_infeasible], [0.0], "x", color=line.get_color(), clip_on=False)
    ax.axvline(FIG7_END, color="0.5", ls=":", lw=1)
    ax.set_xlabel("normalized step length d_s / l [-]")
    ax.set_ylabel("c_et [-]")
    ax.set_ylim(bottom=0.0)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    return fig
