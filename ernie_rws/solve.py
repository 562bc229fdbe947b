"""Solve one gait problem: IPOPT (MUMPS, exact Hessian) through CasADi, with a relaxation homotopy
on the complementarity constraints, warm-started stage to stage with primal and dual solutions.

``solve_gait(config)`` is the entry point; ``build_solver(config)`` returns the reusable
:class:`GaitSolver` for inspection or for many solves of one problem structure (a sweep).

What costs the iterations (measured; ``benchmarks/solve.py``) is not the complementarity relaxation
eps but the eta blend of eq. (13). The energy-optimal gait holds many motors at zero power (torque
or rate zero), where p eta(p) with a narrow band delta is a smoothed kink: its curvature swings
between about +-1.5 / delta and forces IPOPT into large inertia corrections and short steps.
With delta fixed, the whole eps homotopy costs ~50-100 iterations; narrowing delta from a few W to
0.05 W costs 150-300 whatever the schedule. So:

- a cold start solves its first stage (eps = 0.1) with a wide band (``FIRST_BAND``), then narrows it
  to ``config.eta_band`` in one jump together with eps -> 1e-3, then the final stage at 0.9 tol
  (three stages; more, smaller steps cost more in total);
- a warm start from a neighbouring result starts at eps = 1e-3 with the narrow band;
- every stage after the first is warm-started with the previous primal and dual solution;
- IPOPT runs with the adaptive barrier strategy, and sees torques in units of 0.3 N m
  (``IPOPT_UNITS``): both cut the iterations by about a fifth, the latter by shrinking the
  blend's curvature in the torque directions;
- the NLP's derivatives are built once and shared by the IPOPT instances (cold, warm, final,
  neighbour options);
- a stage that fails is retried (``MAX_RETRIES``): a stalled one resumed, a failed warm one
  repeated from the last converged point in two half steps of log eps, a first stage that failed
  or whose optimum has a negative smoothed cost (the band is wider than the gait's powers, as
  with straight knees) repeated with a 10x narrower band.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .config import ProblemConfig
from .dynamics import Dynamics, build_dynamics
from .errors import SolveError
from .model import GRAVITY, ErnieModel, build_model
from .result import GaitResult
from .robot import FOOT_FRAMES, robot_description
from .seed import Seed, pendulum_seed, seed_from_result
from .transcription import CONTACT_NAMES, Transcription, build_transcription, gait_energy
from .transcription import problem as _problem
from .transcription.problem import mode_of

FIRST_BAND = 15.0  # [W] eta-blend half-width delta of the first stage of a cold start (then config.eta_band)
COLD_STAGES = (1e-1, 1e-3)  # eps of the homotopy from the built-in seed, before the final stage
WARM_STAGES = (1e-3,)  # from a neighbouring result (primal only; narrow band), before the final stage
FINAL_EPS_MARGIN = 0.9  # last stage at 0.9 tol so that IPOPT's own tolerance keeps the residual <= tol
SUCCESS = ("Solve_Succeeded",)
RESUMABLE = ("Solved_To_Acceptable_Level", "Search_Direction_Becomes_Too_Small")  # stalled close to a solution
PROJECT = True
IPOPT_UNITS: dict = {"u": 0.3, "v": None}  # IPOPT's unit of torque [N m] and of velocity [rad/s, m/s] (None: the transcription's)
MAX_RETRIES = 2  # per solve: resume a stalled stage, or repeat a failed one from the last converged point
# [s] IPOPT's max_wall_time for each stage unless config.ipopt sets its own. A normal stage takes
# 1-60 s here (N = 60); measured: a neighbour start of the Fig. 4 point-mass chain (K_flex 0, no
# clearance, 0 -> 5 kg) ran one first stage for over 35 min (barrier parameter driven up to 1e4.5,
# regularization 1e7.6, ~2 s per iteration). A capped stage ends as Maximum_WallTime_Exceeded: the
# solve is reported as not converged and a sweep goes on to its next seed.
STAGE_WALL_TIME = 300.0

# IPOPT options of the three kinds of stage (on top of config.ipopt_options())
ADAPTIVE = {"mu_strategy": "adaptive"}  # measured: ~20 % fewer iterations than the monotone default, in every stage
COLD_OPTIONS: dict = {**ADAPTIVE}
WARM_OPTIONS = {  # later homotopy stages: primal and dual warm start, small barrier parameter
    **ADAPTIVE,
    "warm_start_init_point": "yes", "mu_init": 1e-5, "warm_start_bound_push": 1e-9, "warm_start_bound_frac": 1e-9,
    "warm_start_slack_bound_push": 1e-9, "warm_start_slack_bound_frac": 1e-9, "warm_start_mult_bound_push": 1e-9,
    "perturb_dec_fact": 0.1,  # inertia correction: try a 10x smaller regularization first (fewer iterations)
}
FINAL_OPTIONS = {  # the last stage (warm) in addition
    "constr_viol_tol": 1e-10,  # [m, N, ...] a foot 1e-8 m below ground under 300 N would read as a product of 3e-6
}
NEIGHBOUR_OPTIONS = {**ADAPTIVE, "mu_init": 1e-3, "bound_push": 1e-6, "bound_frac": 1e-6}  # first stage from a neighbouring result


@dataclass
class Stage:
    eps: float
    status: str
    iterations: int
    seconds: float
    cost_of_transport: float
    delta: float = math.nan  # [W] eta-blend half-width of the stage


@dataclass
class GaitSolver:
    """A built NLP and its IPOPT solvers, reusable across homotopy stages and sweep points.

    The NLP and its derivatives are built once; the IPOPT instances (cold, warm and neighbour
    options) are created on first use and share those derivative functions.
    """

    config: ProblemConfig
    robot: ErnieModel
    dyn: Dynamics
    transcription: Transcription
    build_seconds: float = 0.0
    _cache_key: tuple = field(default=(), repr=False)
    _solvers: dict = field(default_factory=dict, repr=False)
    _derivatives: dict = field(default_factory=dict, repr=False)
    _derivatives_nlp: dict = field(default_factory=dict, repr=False)
    scaling: np.ndarray = field(default=None, repr=False)  # d: transcription variables x = d * (IPOPT's y)

    # -- IPOPT instances -------------------------------------------------------------------
    def nlpsol(self, kind: str) -> ca.Function:
        """The IPOPT instance of ``kind`` ("cold", "warm", "final" or "neighbour"), created on first use."""
        if kind not in self._solvers:
            extra = {"cold": COLD_OPTIONS, "warm": WARM_OPTIONS, "final": {**WARM_OPTIONS, **FINAL_OPTIONS},
                     "neighbour": NEIGHBOUR_OPTIONS}[kind]
            opts = _ipopt_options(self.config, **extra)
            opts.update(self._derivatives)
            solver = ca.nlpsol(f"ernie_{kind}", "ipopt", self._ipopt_nlp(), opts)
            if not self._derivatives:  # share the first instance's derivative functions with the others
                self._derivatives.update({opt: solver.get_function(name) for opt, name in (
                    ("grad_f", "nlp_grad_f"), ("jac_g", "nlp_jac_g"), ("hess_lag", "nlp_hess_l"))})
            self._solvers[kind] = solver
        return self._solvers[kind]

    def _ipopt_nlp(self) -> dict:
        """The transcription's NLP in IPOPT's variables y = x / d (see :func:`solver_scaling`)."""
        if "nlp" not in self._derivatives_nlp:
            nlp = self.transcription.nlp
            d = self.scaling
            if np.all(d == 1.0):
                self._derivatives_nlp["nlp"] = nlp
            else:
                F = ca.Function("nlp_x", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]])
                y = ca.SX.sym("y", nlp["x"].shape[0])
                f, g = F(y * ca.DM(d), nlp["p"])
                self._derivatives_nlp["nlp"] = {"x": y, "p": nlp["p"], "f": f, "g": g}
        return self._derivatives_nlp["nlp"]

    @property
    def cold(self) -> ca.Function:
        return self.nlpsol("cold")

    @property
    def warm(self) -> ca.Function:
        return self.nlpsol("warm")

    @property
    def neighbour(self) -> ca.Function:
        return self.nlpsol("neighbour")

    # -- solving ---------------------------------------------------------------------------
    def solve(self, config: ProblemConfig | None = None, seed: GaitResult | Seed | None = None,
              stages: tuple | None = None, raise_on_failure: bool = False,
              progress=None) -> GaitResult:
        """Solve ``config`` (default: the solver's own; it must share its structure).

        ``seed``: None for the built-in seed, a :class:`GaitResult` (warm start from an earlier
        result) or a :class:`Seed`. ``stages``: the homotopy's eps values before the final one
        (which is always 0.9 ``config.complementarity_tol``), each optionally as a pair
        ``(eps, delta)`` with the eta-blend half-width delta [W]; by default delta is
        ``FIRST_BAND`` in the first stage of a cold start and ``config.eta_band`` after it.
        ``progress``: an optional callable receiving each :class:`Stage`.
        """
        cfg = self.config if config is None else config
        if structure_key(cfg) != self._cache_key:
            raise ValueError("config does not share this solver's problem structure; use solve_gait")
        tr = self.transcription
        if seed is None:
            guess = pendulum_seed(cfg, self.robot)
        elif isinstance(seed, GaitResult):
            guess = seed_from_result(seed, cfg, self.robot)
        else:
            guess = seed
        from_result = not guess.label.startswith("pendulum") and not guess.label.startswith("wheel-")
        if stages is None:
            stages = WARM_STAGES if from_result else COLD_STAGES
        plan = self._plan(cfg, stages, from_result)
        x = np.clip(tr.pack(guess.q, guess.v, guess.u, guess.lam, guess.h), tr.lbx, tr.ubx)
        lam_x = lam_g = None
        first = "neighbour" if from_result else "cold"
        records: list[Stage] = []
        t0 = time.perf_counter()
        status, iterations = "not started", 0
        retries = 0 if _user_capped(cfg) else MAX_RETRIES
        queue = list(plan)
        done = 0  # stages of the plan completed
        narrowed = False  # whether the first stage was repeated with a narrower band
        while queue:
            eps, delta = queue.pop(0)
            kind = first if lam_x is None else "final" if not queue else "warm"
            rec, x_new, lam_x_new, lam_g_new = self._stage(kind, cfg, x, lam_x, lam_g, eps, delta)
            records.append(rec)
            iterations += rec.iterations
            status = rec.status
            if progress is not None:
                progress(rec)
            finite = bool(np.all(np.isfinite(x_new)))
            first_stage = done == 0 and lam_x is None and not from_result and delta == plan[0][1] > cfg.eta_band
            if first_stage and not narrowed and retries > 0 and not (status in SUCCESS and rec.cost_of_transport > 0.0):
                # the first stage failed, or its optimum lives off the wide eta blend (a negative smoothed
                # cost: the gait's powers are far below the band, as with straight knees): repeat it from
                # the seed with a 10x narrower band
                retries -= 1
                narrowed = True
                plan[0] = (eps, max(delta / 10.0, cfg.eta_band))
                queue.insert(0, plan[0])
                continue
            if status in SUCCESS and finite:
                x, lam_x, lam_g = x_new, lam_x_new, lam_g_new
                if (eps, delta) == plan[done]:
                    done += 1
                continue
            if retries > 0 and finite and status in RESUMABLE:
                # IPOPT stalled near a solution: resume the same stage from its last iterate and duals
                retries -= 1
                x, lam_x, lam_g = x_new, lam_x_new, lam_g_new
                queue.insert(0, (eps, delta))
                continue
            if retries > 0 and lam_x is not None and done > 0:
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
        seconds = time.perf_counter() - t0
        success = status in SUCCESS and done == len(plan)
        result = self._result(cfg, x, tr.parameters(plan[-1][0], cfg, plan[-1][1]), success, status, iterations, seconds, records, guess.label)
        if raise_on_failure and not result.is_optimal():
            raise SolveError(f"IPOPT did not converge: {status} (after {len(records)} of {len(plan)} homotopy stages)", result)
        return result

    def _stage(self, kind: str, cfg: ProblemConfig, x, lam_x, lam_g, eps: float, delta: float):
        """One IPOPT solve at (eps, delta) from x (and, for the warm kind, IPOPT's duals lam_x, lam_g).

        Returns the stage record, the new x (transcription variables), IPOPT's new duals.
        """
        tr, d = self.transcription, self.scaling
        p = tr.parameters(eps, cfg, delta)
        args = {"x0": x / d, "lbx": tr.lbx / d, "ubx": tr.ubx / d, "lbg": tr.lbg, "ubg": tr.ubg, "p": p}
        if kind in ("warm", "final"):
            args.update(lam_x0=lam_x, lam_g0=lam_g)
        solver = self.nlpsol(kind)
        ts = time.perf_counter()
        sol = solver(**args)
        stats = solver.stats()
        x_new = np.asarray(sol["x"]).ravel() * d
        cet = float(tr.functions["cost_of_transport"](x_new, p)) if np.all(np.isfinite(x_new)) else math.nan
        rec = Stage(eps, stats.get("return_status", "unknown"), int(stats.get("iter_count", 0)), time.perf_counter() - ts, cet, delta)
        return rec, x_new, np.asarray(sol["lam_x"]).ravel(), np.asarray(sol["lam_g"]).ravel()

    def _plan(self, cfg: ProblemConfig, stages, from_result: bool) -> list[tuple[float, float]]:
        """(eps, delta) of every stage, the final one included."""
        plan = []
        for k, st in enumerate(stages):
            eps, delta = (st if isinstance(st, (tuple, list)) else (st, None))
            if eps <= cfg.complementarity_tol:
                continue
            if delta is None:
                delta = FIRST_BAND if (k == 0 and not from_result) else cfg.eta_band
            plan.append((float(eps), float(max(delta, cfg.eta_band))))
        plan.append((FINAL_EPS_MARGIN * cfg.complementarity_tol, cfg.eta_band))
        return plan

    def _project(self, x: np.ndarray) -> np.ndarray:
        """x with its rates, torques and contact variables projected onto their bounds.

        IPOPT relaxes every bound by 1e-8 in scaled units (``bound_relax_factor``; keeping it at 0
        makes the last stage stall), so a knee-stop torque pinned at its bound can end at -1e-6 N m.
        These variables do not enter the foot positions, so projecting them only moves the
        complementarity products towards zero. A knee-stop torque acts on its knee like the knee
        motor: its deficit is moved into the motor torque, which leaves eq. (4) unchanged. The
        positions and h are left alone (1e-8 rad moves a slip product by ~1e-4).
        """
        tr, robot = self.transcription, self.robot
        nv, nu = robot.nv, robot.nu
        lb, ub = tr.lbx[:-1].reshape(tr.N, tr.block), tr.ubx[:-1].reshape(tr.N, tr.block)
        blocks = x[:-1].reshape(tr.N, tr.block).copy()
        iu, il = slice(2 * nv, 2 * nv + nu), slice(2 * nv + nu, tr.block)
        for j, (stop, knee) in enumerate((("left_knee_stop", "left_knee"), ("right_knee_stop", "right_knee"))):
            if knee in robot.actuator_names:
                col, act = 2 * nv + nu + CONTACT_NAMES.index(stop), 2 * nv + robot.actuator_names.index(knee)
                deficit = np.minimum(blocks[:, col] - lb[:, col], 0.0) * _problem.LAM_SCALE  # [N m] <= 0
                blocks[:, act] += deficit / _problem.U_SCALE
        for sl in (slice(nv, 2 * nv), iu, il):
            blocks[:, sl] = np.clip(blocks[:, sl], lb[:, sl], ub[:, sl])
        return np.concatenate([blocks.ravel(), x[-1:]])

    def _result(self, cfg, x, p, success, status, iterations, seconds, stages, seed_label) -> GaitResult:
        tr, robot = self.transcription, self.robot
        if PROJECT:
            x = self._project(x)
        z = tr.unpack(x)
        N = cfg.N
        t = np.arange(N) * z["h"]
        resistive = cfg.ra_over_kt2 / robot.reductions**2
        eta_neg = np.array([cfg.eta_neg_wheel if n == "wheel" else cfg.eta_neg_limbs for n in robot.actuator_names])
        energy, per_motor = gait_energy(z["u"], z["v"], z["h"], robot.B, resistive, cfg.eta_pos, eta_neg, None)
        energy_smooth, _ = gait_energy(z["u"], z["v"], z["h"], robot.B, resistive, cfg.eta_pos, eta_neg, cfg.eta_band)
        d_s = z["q"][-1, robot.index("x_h")] - z["q"][0, robot.index("x_h")]
        weight = robot.total_mass * GRAVITY
        cet = energy / (weight * d_s) if d_s > 0 else math.nan
        cet_smooth = energy_smooth / (weight * d_s) if d_s > 0 else math.nan
        violations = tr.violations(x, p)
        residual = float(tr.functions["complementarity"](x))
        return GaitResult(
            config=cfg, t=t, q=z["q"], v=z["v"], u=z["u"], lam=z["lam"],
            coordinate_names=robot.coordinate_names, actuator_names=robot.actuator_names,
            contact_names=CONTACT_NAMES, foot_frames=FOOT_FRAMES, urdf=robot.description.text,
            total_mass=robot.total_mass, success=bool(success), status=status, iterations=iterations,
            solve_time=seconds, complementarity_residual=residual, violations=violations,
            energy=energy, energy_per_motor=per_motor, cost_of_transport=cet, cost_of_transport_smooth=cet_smooth,
            stages=[vars(s) for s in stages], seed=seed_label,
        )


def solver_scaling(tr: Transcription) -> np.ndarray:
    """d with x = d * y: IPOPT's variables y in the units of ``IPOPT_UNITS`` (transcription x otherwise)."""
    nv, nu = tr.robot.nv, tr.robot.nu
    block = np.ones(tr.block)
    if IPOPT_UNITS.get("v") is not None:
        block[nv : 2 * nv] = IPOPT_UNITS["v"]
    if IPOPT_UNITS.get("u") is not None:
        block[2 * nv : 2 * nv + nu] = IPOPT_UNITS["u"] / _problem.U_SCALE
    return np.concatenate([np.tile(block, tr.N), [1.0]])


def _user_capped(config: ProblemConfig) -> bool:
    """Whether the configuration caps IPOPT's iterations itself (then a failure is reported, not retried)."""
    return "max_iter" in dict(config.ipopt) or "max_wall_time" in dict(config.ipopt) or "max_cpu_time" in dict(config.ipopt)


def structure_key(config: ProblemConfig) -> tuple:
    """What fixes the NLP's structure: everything but eps and the fixed speed / step length value."""
    d = config.to_dict()
    for k in ("speed", "step_length", "complementarity_tol"):
        d.pop(k)
    d["mode"] = mode_of(config)
    return tuple(sorted((k, repr(v)) for k, v in d.items()))


_SOLVERS: dict[tuple, GaitSolver] = {}
_MAX_CACHED = 6


def _ipopt_options(config: ProblemConfig, **extra) -> dict:
    """IPOPT options: the stage wall-time cap, the defaults, then the stage's ``extra``, then the
    configuration's own (which win)."""
    merged = {"max_wall_time": STAGE_WALL_TIME, **config.ipopt_options(), **extra, **dict(config.ipopt)}
    opts = {f"ipopt.{k}": v for k, v in merged.items()}
    opts["print_time"] = False
    return opts


def build_solver(config: ProblemConfig, backend: str | None = None) -> GaitSolver:
    """Build (or fetch from this process's cache) the solver of ``config``'s problem structure."""
    key = structure_key(config)
    if key in _SOLVERS:
        return _SOLVERS[key]
    t0 = time.perf_counter()
    robot = build_model(robot_description(config.robot, config.added_mass, config.wheel_radius))
    dyn = build_dynamics(robot, backend)
    tr = build_transcription(config, robot, dyn)
    solver = GaitSolver(config, robot, dyn, tr, 0.0, key, scaling=solver_scaling(tr))
    for kind in ("cold", "warm", "final"):  # the first builds the derivatives (the expensive part), the others reuse them
        solver.nlpsol(kind)
    solver.build_seconds = time.perf_counter() - t0
    if len(_SOLVERS) >= _MAX_CACHED:
        _SOLVERS.pop(next(iter(_SOLVERS)))
    _SOLVERS[key] = solver
    return solver


def solve_gait(config: ProblemConfig, seed: GaitResult | Seed | None = None, *, raise_on_failure: bool = False,
               progress=None) -> GaitResult:
    """The energy-optimal half step of ``config``.

    Returns a :class:`GaitResult`; ``result.success`` is False (and ``status`` says why) when
    IPOPT did not converge - the last iterate is kept, never reported as an optimum. With
    ``raise_on_failure`` a :class:`SolveError` carrying that result is raised instead.
    """
    solver = build_solver(config)
    return solver.solve(config, seed, raise_on_failure=raise_on_failure, progress=progress)
