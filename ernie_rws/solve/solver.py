"""The one gait solver: IPOPT (MUMPS, exact Hessian) through CasADi on either transcription.

``solve_gait(config, seed)`` is the entry point; ``build_solver(config)`` returns the reusable
:class:`GaitSolver` for inspection or for many solves of one problem structure (a sweep). The solver
takes everything that differs between the transcriptions from the transcription itself
(:data:`ernie_rws.transcription.REGISTRY`): the NLP, the seed, the plan of IPOPT stages and the result's
fields. For the contact-implicit transcription the plan is a relaxation homotopy on the complementarity
constraints, warm-started stage to stage with primal and dual solutions
(:class:`~ernie_rws.transcription.contact_implicit.ContactImplicitTranscription`); for the hybrid one a
single stage. ``refine_gait(result)`` is a seed transformation over the same solver: the gait's
configuration on the hybrid transcription, seeded by its motion resampled onto the collocation points.

With ``energy="blend"`` (the paper's smoothed eta) a cold start solves its first stage with a wide
band (``FIRST_BAND``) and narrows it with eps; the exact split (the default) has no band.
IPOPT runs with the adaptive barrier strategy. A stage that fails is retried (the transcription's
``MAX_RETRIES``): a stalled one resumed, a failed warm one repeated from the last converged point in two
half steps of log eps.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .. import codegen
from ..config import FINAL_EPS_MARGIN, ProblemConfig, TranscriptionKind
from ..dynamics import Dynamics, build_dynamics
from ..errors import ConfigError, SolveError
from ..model import ErnieModel, model_of
from ..result import GaitResult
from ..transcription import NLP, build_transcription, transcription_class
from ..transcription.base import StageKind
from ..transcription.hybrid import DEFAULT_INTERVALS, touchdown_split
from ..transcription.seeds import Seed, Start
from .cache import structure_key, transcription_and_library

FIRST_BAND = 15.0  # [W] eta-blend half-width delta of the first stage of a cold start (energy="blend" only)
DUAL_STARTS = (Start.DUAL, Start.DUAL_FEASIBLE)  # the plans of a start from an optimum with its IPOPT multipliers
WITH_DUALS = {Start.NEIGHBOUR: Start.DUAL, Start.FEASIBLE: Start.DUAL_FEASIBLE}  # a seed's start, given its multipliers
SUCCESS = ("Solve_Succeeded",)
RESUMABLE = ("Solved_To_Acceptable_Level", "Search_Direction_Becomes_Too_Small")  # stalled close to a solution
# [s] IPOPT's max_cpu_time for each stage unless config.ipopt sets its own limit. A normal stage takes
# 1-60 s here (N = 60); measured: a neighbour start of the Fig. 4 point-mass chain (K_flex 0, no
# clearance, 0 -> 5 kg) ran one first stage for over 35 min (barrier parameter driven up to 1e4.5,
# regularization 1e7.6, ~2 s per iteration). A capped stage ends as Maximum_CpuTime_Exceeded: the
# solve is reported as not converged and a sweep goes on to its next seed. CPU time, not wall time:
# a single-threaded solve's CPU time hardly depends on the machine's load, so the same study run
# with 1 or 2 workers, or beside other work, caps the same stages and keeps the same results.
STAGE_CPU_TIME = 300.0
# [s] a hang guard only, far above any stage STAGE_CPU_TIME lets finish: wall time depends on the load
STAGE_WALL_TIME = 3600.0

# IPOPT options of the kinds of stage (on top of config.ipopt_options())
ADAPTIVE = {"mu_strategy": "adaptive"}  # measured: ~20 % fewer iterations than the monotone default, in every stage
WARM = {  # later homotopy stages: primal and dual warm start, small barrier parameter
    **ADAPTIVE,
    "warm_start_init_point": "yes", "mu_init": 1e-5, "warm_start_bound_push": 1e-9, "warm_start_bound_frac": 1e-9,
    "warm_start_slack_bound_push": 1e-9, "warm_start_slack_bound_frac": 1e-9, "warm_start_mult_bound_push": 1e-9,
    "perturb_dec_fact": 0.1,  # inertia correction: try a 10x smaller regularization first (fewer iterations)
}
REFINE = {**ADAPTIVE, "bound_push": 1e-6, "bound_frac": 1e-6}  # a primal start close to the optimum
# a primal-dual start from a hybrid neighbour (issue 41). Measured (N_h = 10, point mass and wheel, from the v* 0.18
# optimum to 0.20, 0.16 and 0.19; cold: the REFINE stage from the same point, 49-52 iterations): pushes of 1e-5
# took 36, 25, 36 (point mass) and 28, 18, 22 (wheel) iterations to the cold solves' optima (within 5e-12);
# WARM's 1e-9 took 96 and 63 (point mass: the steps cut by the fraction to the boundary); 1e-3 or a multiplier push
# of 1e-6 fewer, but the point mass at 0.16 then ended on another optimum (3.7e-5 dearer); the monotone barrier
# ended 3e-9 off the cold optima (and once, 1e-3 / 1e-4, on another)
REFINE_WARM = {**ADAPTIVE, "warm_start_init_point": "yes", "mu_init": 1e-4, "warm_start_bound_push": 1e-5,
               "warm_start_bound_frac": 1e-5, "warm_start_slack_bound_push": 1e-5, "warm_start_slack_bound_frac": 1e-5,
               "warm_start_mult_bound_push": 1e-5}
STAGE_OPTIONS = {
    StageKind.COLD: {**ADAPTIVE},
    StageKind.WARM: WARM,
    StageKind.FINAL: {**WARM, "constr_viol_tol": 1e-10},  # [m, N, ...] a foot 1e-8 m below ground under 300 N reads as 3e-6
    StageKind.NEIGHBOUR: {**ADAPTIVE, "mu_init": 1e-3, "bound_push": 1e-6, "bound_frac": 1e-6},  # primal start from a neighbour
    # a seed feasible as it is (no multipliers): a small barrier keeps IPOPT near it. Measured (quick mode,
    # Fig. 7 at d_s/l 0.4, the eta_neg 0 wheel from its point mass's optimum with the wheel idling, bound
    # 0.09673): the neighbour options ended at 0.10444, these at 0.09670 (148 iterations)
    StageKind.FEASIBLE: {**ADAPTIVE, "mu_init": 1e-6, "bound_push": 1e-9, "bound_frac": 1e-9},
    StageKind.REFINE: REFINE,
    # a start at a feasible point of known cost (a bound of an ordering): a small barrier, so that the solve
    # does not leave it for the interior first (as the contact-implicit ordering pass's feasible starts)
    StageKind.REFINE_FEASIBLE: {**REFINE, "mu_init": 1e-6, "bound_push": 1e-9, "bound_frac": 1e-9},
    # a problem without relaxation from a neighbouring optimum with its multipliers (the hybrid chain's step)
    StageKind.REFINE_WARM: REFINE_WARM,
}


@dataclass
class Stage:
    eps: float
    status: str
    iterations: int
    seconds: float
    cost_of_transport: float
    delta: float = math.nan  # [W] eta-blend half-width of the stage
    function_seconds: float = 0.0  # [s] of ``seconds`` spent evaluating the NLP's functions (the rest is IPOPT's)
    cpu_seconds: float = 0.0  # [s] CPU time of the stage (this process): hardly depends on the machine's load
    function_cpu_seconds: float = 0.0  # [s] of ``cpu_seconds`` in the NLP's functions (the rest: IPOPT, mostly MUMPS)
    inertia_corrections: int = 0  # iterations whose KKT matrix IPOPT had to regularize (each costs extra factorizations)


@dataclass
class GaitSolver:
    """A built NLP and its IPOPT solvers, reusable across homotopy stages and sweep points.

    The NLP is built once; its functions and derivatives come from a compiled library
    (:mod:`ernie_rws.codegen`, cached on disk) or from CasADi's virtual machine evaluating the same
    graph (the same iterates, its functions about 2x slower): without a C compiler, and while the library of a new
    structure compiles in the background (each stage starts on the library as soon as it is there).
    The IPOPT instances (one per kind of stage) are created on first use.

    A solver whose library the cache holds is restored without building the NLP's graph
    (:func:`build_solver`): ``numeric`` is then the transcription without it
    (:meth:`~ernie_rws.transcription.base.NLP.from_numeric_state`), and ``transcription``
    (or ``dyn``) builds the graph on first use, for what needs more than a solve.
    """

    config: ProblemConfig
    robot: ErnieModel
    numeric: NLP  # what a solve evaluates: the transcription, with or without its graph
    build_seconds: float = 0.0
    library: str | None = None  # the compiled NLP library, None on the virtual machine
    compiling: object = field(default=None, repr=False)  # the background compilation (subprocess.Popen), if any
    backend: str | None = None  # of the dynamics (None: the first available)
    _cache_key: tuple = field(default=(), repr=False)
    _solvers: dict = field(default_factory=dict, repr=False)
    _shared: dict = field(default_factory=dict, repr=False)  # derivative functions shared by the VM instances

    @property
    def transcription(self) -> NLP:
        """The transcription with its graph (built here if the solver was restored without it)."""
        if self.numeric.nlp is None:
            self.numeric = build_transcription(self.config, self.robot, build_dynamics(self.robot, self.backend))
        return self.numeric

    @property
    def dyn(self) -> Dynamics:
        return self.transcription.dyn

    # -- IPOPT instances -------------------------------------------------------------------
    def adopt_library(self) -> bool:
        """Switch to the compiled library once its background compilation has finished; True if in use."""
        if self.library is None and self.compiling is not None and self.compiling.poll() is not None:
            self.compiling = None
            self.library = codegen.cached_library(self.transcription.nlp)
            if self.library is not None:
                self._solvers.clear()
                self._shared.clear()
        return self.library is not None

    def nlpsol(self, kind: StageKind) -> ca.Function:
        """The IPOPT instance of ``kind`` (a key of :data:`STAGE_OPTIONS`), created on first use."""
        if kind not in self._solvers:
            opts = _ipopt_options(self.config, **STAGE_OPTIONS[kind])
            if self.library is not None:
                solver = ca.nlpsol(f"ernie_{kind.name.lower()}", "ipopt", self.library, opts)
            else:
                if not self._shared:  # the NLP's assembled derivative functions (the compiled library's)
                    self._shared.update(codegen.derivative_options(self.transcription.nlp))
                opts.update(self._shared)  # the MX graphs themselves (not expanded): the compiled library's iterates
                solver = ca.nlpsol(f"ernie_{kind.name.lower()}", "ipopt", codegen.nlp_function(self.transcription.nlp), opts)
                if not self._shared:  # an NLP without them: share the first instance's derivative functions with the others
                    self._shared.update({opt: solver.get_function(name) for opt, name in (
                        ("grad_f", "nlp_grad_f"), ("jac_g", "nlp_jac_g"), ("hess_lag", "nlp_hess_l"))})
            self._solvers[kind] = solver
        return self._solvers[kind]

    # -- solving ---------------------------------------------------------------------------
    def solve(self, config: ProblemConfig | None = None, seed: GaitResult | Seed | None = None,
              stages: tuple | None = None, raise_on_failure: bool = False,
              progress=None) -> GaitResult:
        """Solve ``config`` (default: the solver's own; it must share its structure).

        ``seed``: None for the built-in seed, a :class:`GaitResult` (warm start from an earlier
        result) or a :class:`Seed`. ``stages``: the homotopy's eps values before the final one
        (which is always 0.9 ``config.complementarity_tol``), each optionally as a pair
        ``(eps, delta)`` with the eta-blend half-width delta [W] (``energy="blend"`` only); by
        default the plan of the seed's ``start`` (:data:`PLANS`).
        ``progress``: an optional callable receiving each :class:`Stage`.
        """
        cfg = self.config if config is None else config
        if structure_key(cfg) != self._cache_key:
            raise ConfigError("config", f"{cfg.robot} (key {cfg.key()})",
                              "a configuration of this solver's problem structure (differing only in speed, "
                              "step length or complementarity_tol); use solve_gait for another")
        tr = self.numeric
        guess = tr.seed(seed, cfg)
        x0 = np.clip(tr.pack_seed(guess), tr.lbx, tr.ubx)
        # a neighbour's multipliers are taken where the transcription has a plan for that start
        dual_start = WITH_DUALS.get(Start(guess.start))
        duals = guess.duals if dual_start in tr.HOMOTOPY and self._fits(guess.duals) else None
        start = Start(guess.start) if duals is None else dual_start
        if start not in tr.HOMOTOPY:
            raise ConfigError("seed.start", start.value, f"one of {[s.value for s in tr.HOMOTOPY]} for the {tr.KIND.value} transcription")
        t0 = time.perf_counter()
        records: list[Stage] = []
        x, status, done, plan, duals = self._run(cfg, start, stages, x0, duals, records, progress)
        if start in tr.PRIMAL_FALLBACK and not (status in SUCCESS and done == len(plan)) and stages is None:
            # the neighbour's duals did not carry over (another active set), or the final stage failed
            # from the feasible point: the primal neighbour plan
            x, status, done, plan, duals = self._run(cfg, Start.NEIGHBOUR, None, x0, None, records, progress)
        seconds = time.perf_counter() - t0
        success = status in SUCCESS and done == len(plan)
        result = self._result(cfg, x, tr.parameters(plan[-1][0], cfg, plan[-1][1]), success, status,
                              sum(r.iterations for r in records), seconds, records, guess.label, duals)
        if raise_on_failure and not result.is_optimal():
            raise SolveError(f"IPOPT did not converge: {status} (after {len(records)} of {len(plan)} homotopy stages)", result)
        return result

    def _fits(self, duals) -> bool:
        tr = self.numeric
        return duals is not None and len(duals[0]) == len(tr.lbx) and len(duals[1]) == len(tr.lbg)

    def _run(self, cfg: ProblemConfig, start: Start, stages, x, duals, records: list, progress):
        """The stages of one plan from x (and, for the "dual" start, the neighbour's duals).

        Returns the last point, the last status, the number of the plan's stages completed, the plan, and
        IPOPT's multipliers ``(lam_x, lam_g)`` at the last converged point (``(None, None)`` if none).
        """
        tr = self.numeric
        plan = self._plan(cfg, tr.HOMOTOPY[start] if stages is None else stages, start)
        lam_x, lam_g = (None, None) if duals is None else duals
        first = tr.FIRST_STAGE[start]
        status = "not started"
        retries = 0 if _user_capped(cfg) else tr.MAX_RETRIES
        queue = list(plan)
        done = 0  # stages of the plan completed
        narrowed = False  # whether the first stage was repeated with a narrower band
        converged = duals is not None  # whether (x, lam_x, lam_g) is a converged point to continue from
        while queue:
            eps, delta = queue.pop(0)
            kind = first if self._declared(done, converged, queue, start) else StageKind.FINAL if not queue else StageKind.WARM
            rec, x_new, lam_x_new, lam_g_new = self._stage(kind, cfg, x, lam_x, lam_g, eps, delta)
            records.append(rec)
            status = rec.status
            if progress is not None:
                progress(rec)
            finite = bool(np.all(np.isfinite(x_new)))
            blend_first = cfg.energy == "blend" and done == 0 and start == Start.COLD and delta == plan[0][1] > cfg.eta_band
            if blend_first and not narrowed and retries > 0 and not (status in SUCCESS and rec.cost_of_transport > 0.0):
                # the first stage failed, or its optimum lives off the wide eta blend (a negative smoothed
                # cost: the gait's powers are far below the band, as with straight knees): repeat it from
                # the seed with a 10x narrower band
                retries -= 1
                narrowed = True
                plan[0] = (eps, max(delta / 10.0, cfg.eta_band))
                queue.insert(0, plan[0])
                continue
            if status in SUCCESS and finite:
                x, lam_x, lam_g, converged = x_new, lam_x_new, lam_g_new, True
                if (eps, delta) == plan[done]:
                    done += 1
                continue
            if start in DUAL_STARTS:
                break  # the caller falls back to the primal plan
            if retries > 0 and finite and status in RESUMABLE:
                # IPOPT stalled near a solution: resume the same stage from its last iterate and duals
                retries -= 1
                x, lam_x, lam_g, converged = x_new, lam_x_new, lam_g_new, True
                queue.insert(0, (eps, delta))
                continue
            if retries > 0 and converged and done > 0:
                # a warm stage failed: go back to the last converged point and take a half step in log eps
                retries -= 1
                eps_prev = plan[done - 1][0]
                queue[:0] = [(math.sqrt(eps_prev * eps), delta), (eps, delta)]
                continue
            if not finite:
                status = f"{status} (non-finite iterate)"
            else:
                x = x_new
            break
        return x, status, done, plan, (lam_x, lam_g)

    @staticmethod
    def _declared(done: int, converged: bool, queue: list, start: Start) -> bool:
        """Whether the next stage is the plan's declared first (``NLP.FIRST_STAGE``): of a primal start, and of a
        start with multipliers whose plan is that one stage."""
        return done == 0 and (not converged or (not queue and start in DUAL_STARTS))

    def _stage(self, kind: StageKind, cfg: ProblemConfig, x, lam_x, lam_g, eps: float, delta: float):
        """One IPOPT solve at (eps, delta) from x (and, for the warm kinds, IPOPT's duals lam_x, lam_g).

        Returns the stage record, the new x, IPOPT's new duals.
        """
        tr = self.numeric
        p = tr.parameters(eps, cfg, delta)
        args = {"x0": x, "lbx": tr.lbx, "ubx": tr.ubx, "lbg": tr.lbg, "ubg": tr.ubg, "p": p}
        if STAGE_OPTIONS[kind].get("warm_start_init_point") == "yes":  # the primal-dual kinds
            args.update(lam_x0=lam_x, lam_g0=lam_g)
        self.adopt_library()
        solver = self.nlpsol(kind)
        ts, cs = time.perf_counter(), time.process_time()
        sol = solver(**args)
        cpu = time.process_time() - cs
        stats = solver.stats()
        x_new = np.asarray(sol["x"]).ravel()
        cet = float(tr.functions["cost_of_transport"](x_new, p)) if np.all(np.isfinite(x_new)) else math.nan
        functions = sum(v for k, v in stats.items() if k.startswith("t_wall_nlp_"))
        functions_cpu = sum(v for k, v in stats.items() if k.startswith("t_proc_nlp_"))
        corrections = sum(1 for r in stats.get("iterations", {}).get("regularization_size", []) if r > 0.0)
        rec = Stage(eps, stats.get("return_status", "unknown"), int(stats.get("iter_count", 0)), time.perf_counter() - ts, cet,
                    delta if cfg.energy == "blend" else math.nan, functions, cpu, functions_cpu, corrections)
        return rec, x_new, np.asarray(sol["lam_x"]).ravel(), np.asarray(sol["lam_g"]).ravel()

    def _plan(self, cfg: ProblemConfig, stages, start: Start) -> list[tuple[float, float]]:
        """(eps, delta) of every stage, the final one included."""
        plan = []
        for k, st in enumerate(stages):
            eps, delta = (st if isinstance(st, (tuple, list)) else (st, None))
            if eps <= cfg.complementarity_tol:
                continue
            if delta is None:
                delta = FIRST_BAND if (k == 0 and start == Start.COLD and cfg.energy == "blend") else cfg.eta_band
            plan.append((float(eps), float(max(delta, cfg.eta_band))))
        plan.append((FINAL_EPS_MARGIN * cfg.complementarity_tol, cfg.eta_band))
        return plan

    def _result(self, cfg, x, p, success, status, iterations, seconds, stages, seed_label, duals) -> GaitResult:
        robot = self.robot
        return GaitResult(
            config=cfg, **self.numeric.gait_fields(x, p, cfg), coordinate_names=robot.coordinate_names,
            actuator_names=robot.actuator_names, urdf=robot.description.text, total_mass=robot.total_mass,
            success=bool(success), status=status, iterations=iterations, solve_time=seconds,
            stages=[vars(s) for s in stages], seed=seed_label,
            duals=None if duals[0] is None else (np.asarray(duals[0]), np.asarray(duals[1])),
        )


def _user_capped(config: ProblemConfig) -> bool:
    """Whether the configuration caps IPOPT's iterations itself (then a failure is reported, not retried)."""
    return any(name in dict(config.ipopt) for name in ("max_iter", "max_wall_time", "max_cpu_time"))


_SOLVERS: dict[tuple, GaitSolver] = {}
_MAX_CACHED = 6


def _ipopt_options(config: ProblemConfig, **extra) -> dict:
    """IPOPT options: the stage caps (CPU time, and wall time as a hang guard), the defaults, then the
    stage's ``extra``, then the configuration's own (which win)."""
    caps = {"max_cpu_time": STAGE_CPU_TIME, "max_wall_time": STAGE_WALL_TIME}
    merged = {**caps, **config.ipopt_options(), **extra, **dict(config.ipopt)}
    opts = {f"ipopt.{k}": v for k, v in merged.items()}
    opts["print_time"] = False
    return opts


def build_solver(config: ProblemConfig, backend: str | None = None, compiled: bool | None = None,
                 wait: bool | None = None) -> GaitSolver:
    """Build (or fetch from this process's cache) the solver of ``config``'s problem structure.

    ``compiled``: use the compiled NLP library (:mod:`ernie_rws.codegen`, cached on disk), or CasADi's
    virtual machine; None: compiled where a C compiler is found (``ERNIE_RWS_COMPILE=0`` turns it off).
    ``wait``: when the cache lacks the library, compile it before returning; otherwise (the default,
    unless ``ERNIE_RWS_COMPILE=wait``) compile it in a background process and solve on the virtual
    machine until it is there - the same iterates either way. A structure whose library the cache holds
    is restored without building its graph (:func:`restore_numeric`; the graph, if asked for, is built then).
    """
    if compiled is None:
        compiled = codegen.enabled()
    if wait is None:
        wait = codegen.wait_for_compiler()
    key = structure_key(config)
    if (key, compiled) in _SOLVERS:
        return _SOLVERS[key, compiled]
    t0 = time.perf_counter()
    robot = model_of(config)
    kind = transcription_class(config)
    kind.check(config)
    tr, library, compiling = transcription_and_library(
        config, robot, lambda: build_transcription(config, robot, build_dynamics(robot, backend)), kind, compiled, wait, backend)
    solver = GaitSolver(config, robot, tr, 0.0, library, compiling, backend, key)
    for stage in kind.EAGER_STAGES:  # on the VM the first builds the derivatives, the others reuse them
        solver.nlpsol(stage)
    solver.build_seconds = time.perf_counter() - t0
    if len(_SOLVERS) >= _MAX_CACHED:
        _SOLVERS.pop(next(iter(_SOLVERS)))
    _SOLVERS[key, compiled] = solver
    return solver


def solve_gait(config: ProblemConfig, seed: GaitResult | Seed | None = None, *, raise_on_failure: bool = False,
               progress=None, wait: bool | None = None) -> GaitResult:
    """The energy-optimal half step of ``config``.

    Returns a :class:`GaitResult`; ``result.success`` is False (and ``status`` says why) when
    IPOPT did not converge - the last iterate is kept, never reported as an optimum. With
    ``raise_on_failure`` a :class:`SolveError` carrying that result is raised instead.
    ``wait``: on a cold compile cache, compile the NLP's library before solving instead of solving on
    the virtual machine meanwhile (:func:`build_solver`); the studies wait, so that every solve of a
    study runs on the same compiled code (the virtual machine agrees to ~1e-9, not bit for bit).
    """
    solver = build_solver(config, wait=wait)
    return solver.solve(config, seed, raise_on_failure=raise_on_failure, progress=progress)


# -- the hybrid transcription from a gait: a seed transformation over the same solver ----------------
# intervals of a double-support phase taken from a contact-implicit source that has one (source_double_support)
DOUBLE_SUPPORT_INTERVALS = 4


def hybrid_config(source: ProblemConfig, N: int = DEFAULT_INTERVALS, **changes) -> ProblemConfig:
    """The hybrid counterpart of ``source`` on N intervals, its half step's duration bounded as the source's."""
    if not isinstance(N, int) or isinstance(N, bool) or N < 2:
        raise ConfigError("N", N, "an integer number of collocation intervals >= 2")
    scale = transcription_class(source).intervals(source) / N
    return source.replace(transcription=TranscriptionKind.HYBRID.value, N=N, h_min=source.h_min * scale, h_max=source.h_max * scale,
                          rate_rule="trapezoid", **changes)


def solve_hybrid(config: ProblemConfig, seed: GaitResult | Seed, *, raise_on_failure: bool = False, wait: bool | None = None,
                 feasible: bool = False) -> GaitResult:
    """The energy-optimal half step of the hybrid ``config`` from the gait ``seed`` (resampled onto its
    collocation points, :func:`~ernie_rws.transcription.hybrid.hybrid_seed`); ``feasible``: the seed is a
    feasible point of this problem (an ordering's bound), started with a small barrier so that the solve
    ends no dearer than it."""
    solver = build_solver(config, wait=wait)
    guess = solver.numeric.seed(seed, config)
    if feasible:
        guess = dataclasses.replace(guess, start=Start.FEASIBLE)
    return solver.solve(config, guess, raise_on_failure=raise_on_failure)


def source_double_support(source: GaitResult) -> int:
    """The double-support intervals of a hybrid problem seeded by ``source`` by default (its phase sequence): a hybrid
    gait's own, :data:`DOUBLE_SUPPORT_INTERVALS` where a contact-implicit optimum loads its swing foot before the
    touchdown (:func:`~ernie_rws.transcription.hybrid.touchdown_split`), else 0."""
    if source.impact is not None:
        return source.config.double_support
    return DOUBLE_SUPPORT_INTERVALS if touchdown_split(source)[1] is not None else 0


def refine_gait(result: GaitResult, N: int = DEFAULT_INTERVALS, *, raise_on_failure: bool = False, wait: bool | None = None,
                **changes) -> GaitResult:
    """The physically consistent optimum nearest ``result``: its configuration on the hybrid
    transcription (N Hermite-Simpson intervals, :func:`hybrid_config`; its phase sequence ``result``'s,
    :func:`source_double_support`, unless ``double_support`` is given), seeded from its motion."""
    changes.setdefault("double_support", source_double_support(result))
    return solve_hybrid(hybrid_config(result.config, N, **changes), result, raise_on_failure=raise_on_failure, wait=wait)
