"""Solve one gait problem: IPOPT (MUMPS, exact Hessian) through CasADi, with a relaxation homotopy
on the complementarity constraints, warm-started stage to stage with primal and dual solutions.

``solve_gait(config)`` is the entry point; ``build_solver(config)`` returns the reusable
:class:`GaitSolver` for inspection or for many solves of one problem structure (a sweep).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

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
from .transcription.problem import mode_of

COLD_STAGES = (1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6)  # eps of the homotopy from the built-in seed
WARM_STAGES = (1e-3, 1e-4, 1e-5, 1e-6)  # from a neighbouring result
SUCCESS = ("Solve_Succeeded",)
DELTA_PER_EPS = 50.0  # [W / (N m)] eta-blend width follows eps early in the homotopy (a C1 kink of
#                       width 0.05 W makes the Hessian stiff; it is narrowed to config.eta_band)
FINAL_EPS_MARGIN = 0.9  # last stage at 0.9 tol so that IPOPT's own tolerance keeps the residual <= tol


@dataclass
class Stage:
    eps: float
    status: str
    iterations: int
    seconds: float
    cost_of_transport: float


@dataclass
class GaitSolver:
    """A built NLP and its IPOPT solvers, reusable across homotopy stages and sweep points."""

    config: ProblemConfig
    robot: ErnieModel
    dyn: Dynamics
    transcription: Transcription
    cold: ca.Function
    warm: ca.Function
    neighbour: ca.Function
    build_seconds: float = 0.0
    _cache_key: tuple = field(default=(), repr=False)

    def solve(self, config: ProblemConfig | None = None, seed: GaitResult | Seed | None = None,
              stages: tuple[float, ...] | None = None, raise_on_failure: bool = False,
              progress=None) -> GaitResult:
        """Solve ``config`` (default: the solver's own; it must share its structure).

        ``seed``: None for the built-in seed, a :class:`GaitResult` (warm start from an earlier
        result) or a :class:`Seed`. ``progress``: an optional callable receiving each stage.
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
        stages = tuple(e for e in stages if e > cfg.complementarity_tol) + (FINAL_EPS_MARGIN * cfg.complementarity_tol,)
        x = np.clip(tr.pack(guess.q, guess.v, guess.u, guess.lam, guess.h), tr.lbx, tr.ubx)
        lam_x = lam_g = None
        records: list[Stage] = []
        t0 = time.perf_counter()
        status, iterations = "not started", 0
        for k, eps in enumerate(stages):
            p = tr.parameters(eps, cfg, max(cfg.eta_band, DELTA_PER_EPS * eps))
            args = dict(x0=x, lbx=tr.lbx, ubx=tr.ubx, lbg=tr.lbg, ubg=tr.ubg, p=p)
            if lam_x is None:
                solver = self.neighbour if from_result else self.cold
            else:
                solver = self.warm
                args.update(lam_x0=lam_x, lam_g0=lam_g)
            ts = time.perf_counter()
            sol = solver(**args)
            stats = solver.stats()
            status = stats.get("return_status", "unknown")
            n_it = int(stats.get("iter_count", 0))
            iterations += n_it
            x_new = np.asarray(sol["x"]).ravel()
            rec = Stage(eps, status, n_it, time.perf_counter() - ts, float(tr.functions["cost_of_transport"](x_new, p)))
            records.append(rec)
            if progress is not None:
                progress(rec)
            if not np.all(np.isfinite(x_new)):
                status = f"{status} (non-finite iterate)"
                break
            x = x_new
            if status not in SUCCESS:
                break
            lam_x, lam_g = np.asarray(sol["lam_x"]).ravel(), np.asarray(sol["lam_g"]).ravel()
        seconds = time.perf_counter() - t0
        success = status in SUCCESS and len(records) == len(stages)
        result = self._result(cfg, x, tr.parameters(stages[-1], cfg), success, status, iterations, seconds, records, guess.label)
        if raise_on_failure and not result.is_optimal():
            raise SolveError(f"IPOPT did not converge: {status} (after {len(records)} of {len(stages)} homotopy stages)", result)
        return result

    def _result(self, cfg, x, p, success, status, iterations, seconds, stages, seed_label) -> GaitResult:
        tr, robot = self.transcription, self.robot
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
    opts = {f"ipopt.{k}": v for k, v in config.ipopt_options().items()}
    opts.update({f"ipopt.{k}": v for k, v in extra.items()})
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
    cold = ca.nlpsol("ernie_cold", "ipopt", tr.nlp, _ipopt_options(config))
    # later homotopy stages: primal and dual warm start, small barrier parameter (PROBLEM.md)
    warm_opts = dict(warm_start_init_point="yes", mu_init=1e-5, warm_start_bound_push=1e-9,
                     warm_start_bound_frac=1e-9, warm_start_slack_bound_push=1e-9,
                     warm_start_slack_bound_frac=1e-9, warm_start_mult_bound_push=1e-9)
    warm = ca.nlpsol("ernie_warm", "ipopt", tr.nlp, _ipopt_options(config, **warm_opts))
    # first stage from a neighbouring result: primal only, moderate barrier parameter
    neighbour = ca.nlpsol("ernie_neighbour", "ipopt", tr.nlp, _ipopt_options(config, mu_init=1e-3, bound_push=1e-6, bound_frac=1e-6))
    solver = GaitSolver(config, robot, dyn, tr, cold, warm, neighbour, time.perf_counter() - t0, key)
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
