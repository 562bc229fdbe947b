"""Physically consistent gaits: solve the hybrid transcription, seeded from a contact-implicit optimum.

``refine_gait(result)`` takes an optimum of the contact-implicit transcription (the paper's), keeps
its mode sequence (one single-support phase, the touchdown at its end) and resamples its motion onto
the 2 N + 1 collocation points of :mod:`ernie_rws.transcription.hybrid`, then solves that NLP with
IPOPT. ``solve_hybrid(config, seed)`` is the same from any gait (a hybrid one on another grid, say).
The half step's duration keeps the bounds of the source configuration: ``(N_src - 1) [h_min, h_max]``
for a contact-implicit source, spread over the new grid's N intervals.

The NLP goes through the same code generation and cache as the contact-implicit one
(:mod:`ernie_rws.codegen`); the solve is one IPOPT run (there is no complementarity to relax).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin

from . import codegen
from .config import ProblemConfig
from .dynamics import build_dynamics
from .errors import ConfigError, SolveError
from .model import GRAVITY, ErnieModel, model_of
from .result import GaitResult
from .robot import FOOT_FRAMES
from .solve import STAGE_OPTIONS, SUCCESS, _ipopt_options, structure_key, transcription_and_library
from .transcription import CONTACT_NAMES
from .transcription.energy import motor_constants, motor_power
from .transcription.hybrid import STANCE, SWING, HybridTranscription, build_hybrid_transcription, mesh, simpson_weights

DEFAULT_INTERVALS = 20  # Hermite-Simpson intervals of a refined gait (see docs/reproduction for the grid study)
REFINE_OPTIONS = {**STAGE_OPTIONS["cold"], "bound_push": 1e-6, "bound_frac": 1e-6}  # a primal start close to the optimum
# a start at a feasible point of known cost (a bound of an ordering): a small barrier, so that the solve
# does not leave it for the interior first (as the contact-implicit ordering pass's feasible starts)
FEASIBLE_OPTIONS = {**REFINE_OPTIONS, "mu_init": 1e-6, "bound_push": 1e-9, "bound_frac": 1e-9}


@dataclass
class HybridSolver:
    """A built hybrid NLP and its IPOPT instance (compiled library, or CasADi's virtual machine).

    Restored from the cache without its graph when the cache holds its library, as the contact-implicit
    :class:`~ernie_rws.solve.GaitSolver` is: ``numeric`` is what a solve evaluates, ``transcription``
    builds the graph on first use."""

    config: ProblemConfig
    robot: ErnieModel
    numeric: HybridTranscription
    library: str | None
    compiling: object = None
    _solvers: dict = dataclasses.field(default_factory=dict)  # feasible start (bool) -> IPOPT instance

    @property
    def transcription(self) -> HybridTranscription:
        """The transcription with its graph (built here if the solver was restored without it)."""
        if self.numeric.nlp is None:
            self.numeric = build_hybrid_transcription(self.config, self.robot, build_dynamics(self.robot))
        return self.numeric

    def nlpsol(self, feasible: bool = False) -> ca.Function:
        if self.library is None and self.compiling is not None and self.compiling.poll() is not None:
            self.compiling, self.library = None, codegen.cached_library(self.transcription.nlp)
            self._solvers.clear()
        if feasible not in self._solvers:
            opts = _ipopt_options(self.config, **(FEASIBLE_OPTIONS if feasible else REFINE_OPTIONS))
            source = self.library if self.library is not None else codegen.nlp_function(self.transcription.nlp)
            if self.library is None:
                opts.update(codegen.derivative_options(self.transcription.nlp))
            self._solvers[feasible] = ca.nlpsol("ernie_hybrid", "ipopt", source, opts)
        return self._solvers[feasible]


_SOLVERS: dict[tuple, HybridSolver] = {}


def build_hybrid_solver(config: ProblemConfig, wait: bool | None = None) -> HybridSolver:
    """The (cached) solver of ``config``'s hybrid problem structure; ``wait``: compile the library
    first when the cache lacks it (default: compile in the background, solve on the virtual machine)."""
    if config.transcription != "hybrid":
        raise ConfigError("transcription", config.transcription, "'hybrid' (use solve_gait for the contact-implicit one)")
    key = structure_key(config)
    if key in _SOLVERS:
        return _SOLVERS[key]
    robot = model_of(config)
    wait = codegen.wait_for_compiler() if wait is None else wait
    tr, library, compiling = transcription_and_library(
        config, robot, lambda: build_hybrid_transcription(config, robot, build_dynamics(robot)), HybridTranscription,
        codegen.enabled(), wait)
    _SOLVERS[key] = HybridSolver(config, robot, tr, library, compiling)
    return _SOLVERS[key]


# -- seeds -----------------------------------------------------------------------------------
def _pinned_matrices(robot: ErnieModel, q: np.ndarray, foot: int):
    """M(q) and the (x, z) Jacobian of one foot, numeric Pinocchio."""
    model, data = robot.model, robot.model.createData()
    qp = robot.to_pinocchio_q(q)
    M = pin.crba(model, data, qp)
    M = np.triu(M) + np.triu(M, 1).T
    pin.computeJointJacobians(model, data, qp)
    pin.framesForwardKinematics(model, data, qp)
    J = pin.getFrameJacobian(model, data, robot.foot_frame_id(robot.foot_frames[foot]), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    return M, J[[0, 2], :]


def double_support(result: GaitResult, threshold: float = 1.0) -> bool:
    """Whether the optimum loads the swing foot (leg 2) anywhere but at the touchdown waypoint N [N]."""
    lz = result.lam[1:-1, result.contact_names.index("right_foot_z")]
    return bool(lz.max(initial=0.0) > threshold)


def hybrid_seed(result: GaitResult, config: ProblemConfig, robot: ErnieModel) -> dict:
    """``result``'s motion resampled onto the 2 N + 1 collocation points of ``config``'s grid.

    From a contact-implicit optimum: q interpolated over [0, T]; v and a its finite differences; the
    torques and the stance force taken at the middle of the backward-Euler interval they act over; the
    velocity after the impact from periodicity, the impulse by least squares from the impact's momentum
    balance. From a hybrid gait: its points, v+ and impulse as they are.
    """
    if result.config.transcription == "contact-implicit" and double_support(result):
        raise SolveError("the optimum has a double-support phase (the swing foot carries load before touchdown); "
                         "the hybrid transcription models one single-support phase", result)
    T = result.duration
    t = T * mesh(config.N, config.mesh_grading)[1]
    hybrid_source = result.config.transcription == "hybrid"
    t_force = result.t if hybrid_source else np.concatenate([[0.0], result.t[1:] - result.h / 2])
    u_src = result.u if hybrid_source else np.vstack([result.u[1], result.u[1:]])
    lam_src = result.lam[:, [result.contact_names.index("left_foot_x"), result.contact_names.index("left_foot_z")]]
    lam_src = lam_src if hybrid_source else np.vstack([lam_src[1], lam_src[1:]])
    q = np.column_stack([np.interp(t, result.t, result.q[:, j]) for j in range(robot.nv)])
    u = np.column_stack([np.interp(t, t_force, u_src[:, j]) for j in range(robot.nu)])
    lam = np.column_stack([np.interp(t, t_force, lam_src[:, j]) for j in range(2)])
    lam[:, 1] = np.maximum(lam[:, 1], config.lambda_min)
    if hybrid_source:
        v = np.column_stack([np.interp(t, result.t, result.v[:, j]) for j in range(robot.nv)])
        a = np.column_stack([np.interp(t, result.t, result.impact["a"][:, j]) for j in range(robot.nv)])
        v_plus, impulse = result.impact["v_plus"], result.impact["impulse"]
    else:
        v = np.gradient(q, t, axis=0, edge_order=2)
        a = np.gradient(v, t, axis=0, edge_order=2)
        P = robot.swap_legs()
        v_plus = P @ v[0]  # periodicity: v(0) = P v+, P an involution
        M, J2 = _pinned_matrices(robot, q[-1], SWING)
        impulse = np.linalg.lstsq(J2.T, M @ (v_plus - v[-1]), rcond=None)[0]
        impulse[1] = max(impulse[1], 0.0)
    return {"q": q, "v": v, "a": a, "u": u, "lam": lam, "h": T / config.N, "v_plus": v_plus, "impulse": impulse}


def hybrid_config(source: ProblemConfig, N: int = DEFAULT_INTERVALS, **changes) -> ProblemConfig:
    """The hybrid counterpart of ``source`` on N intervals, its half step's duration bounded as the source's."""
    if not isinstance(N, int) or isinstance(N, bool) or N < 2:
        raise ConfigError("N", N, "an integer number of collocation intervals >= 2")
    intervals = source.N if source.transcription == "hybrid" else source.N - 1
    scale = intervals / N
    return source.replace(transcription="hybrid", N=N, h_min=source.h_min * scale, h_max=source.h_max * scale,
                          rate_rule="trapezoid", **changes)


# -- solving ---------------------------------------------------------------------------------
def solve_hybrid(config: ProblemConfig, seed: GaitResult, *, raise_on_failure: bool = False, wait: bool | None = None,
                 feasible: bool = False) -> GaitResult:
    """The energy-optimal half step of ``config`` (``transcription="hybrid"``) from the gait ``seed``;
    ``feasible``: the seed is a feasible point of this problem (an ordering's bound), started with a
    small barrier (:data:`FEASIBLE_OPTIONS`) so that the solve ends no dearer than it."""
    solver = build_hybrid_solver(config, wait=wait)
    tr, robot = solver.numeric, solver.robot
    z = hybrid_seed(seed, config, robot)
    x0 = np.clip(tr.pack(z["q"], z["v"], z["a"], z["u"], z["lam"], z["h"], z["v_plus"], z["impulse"]), tr.lbx, tr.ubx)
    p = tr.parameters(config)
    nlp = solver.nlpsol(feasible)
    t0 = time.perf_counter()
    sol = nlp(x0=x0, lbx=tr.lbx, ubx=tr.ubx, lbg=tr.lbg, ubg=tr.ubg, p=p)
    seconds = time.perf_counter() - t0
    stats = nlp.stats()
    status = stats.get("return_status", "unknown")
    x = np.asarray(sol["x"]).ravel()
    duals = (np.asarray(sol["lam_x"]).ravel(), np.asarray(sol["lam_g"]).ravel())
    label = f"refined:{seed.config.transcription}:{seed.config.key()}"
    result = hybrid_result(tr, x, p, status in SUCCESS, status, int(stats.get("iter_count", 0)), seconds, label, duals,
                           config=config)
    if raise_on_failure and not result.is_optimal():
        raise SolveError(f"IPOPT did not converge on the hybrid transcription: {status}", result)
    return result


def refine_gait(result: GaitResult, N: int = DEFAULT_INTERVALS, *, raise_on_failure: bool = False, wait: bool | None = None,
                **changes) -> GaitResult:
    """The physically consistent optimum nearest ``result``: its configuration on the hybrid
    transcription (N Hermite-Simpson intervals), seeded from its motion (:func:`hybrid_seed`)."""
    return solve_hybrid(hybrid_config(result.config, N, **changes), result, raise_on_failure=raise_on_failure, wait=wait)


def hybrid_energy(config: ProblemConfig, robot: ErnieModel, u: np.ndarray, v: np.ndarray, h: float) -> tuple[float, np.ndarray]:
    """E [J] and per motor: eqs. (12)-(13) with the sharp switch at the points, Simpson's rule."""
    m = motor_constants(config, robot)
    power = motor_power(u, v @ robot.B, m.resistive, m.eta_pos, m.eta_neg, None)  # (points, nu) [W]
    per_motor = h / 6.0 * simpson_weights(config.N, config.mesh_grading) @ power
    return float(per_motor.sum()), per_motor


def hybrid_result(tr: HybridTranscription, x, p, success, status, iterations, seconds, seed_label, duals,
                  config: ProblemConfig | None = None) -> GaitResult:
    """The result of a solve of ``config`` (default: the configuration ``tr`` was built for; a cached solver
    serves every configuration of its structure, e.g. a sweep along speed, so the solve's own must be given)."""
    cfg, robot = (tr.config if config is None else config), tr.robot
    z = tr.unpack(x)
    n = tr.points
    t = cfg.N * z["h"] * mesh(cfg.N, cfg.mesh_grading)[1]
    lam = np.zeros((n, len(CONTACT_NAMES)))
    lam[:, CONTACT_NAMES.index("left_foot_x")], lam[:, CONTACT_NAMES.index("left_foot_z")] = z["lam"][:, 0], z["lam"][:, 1]
    energy, per_motor = hybrid_energy(cfg, robot, z["u"], z["v"], z["h"])
    d_s = z["q"][-1, robot.index("x_h")] - z["q"][0, robot.index("x_h")]
    cet = energy / (robot.total_mass * GRAVITY * d_s) if d_s > 0 else math.nan
    return GaitResult(
        config=cfg, t=t, q=z["q"], v=z["v"], u=z["u"], lam=lam,
        coordinate_names=robot.coordinate_names, actuator_names=robot.actuator_names,
        contact_names=CONTACT_NAMES, foot_frames=FOOT_FRAMES, urdf=robot.description.text,
        total_mass=robot.total_mass, success=bool(success), status=status, iterations=iterations,
        solve_time=seconds, complementarity_residual=0.0, violations=tr.violations(x, p),
        energy=energy, energy_per_motor=per_motor, cost_of_transport=cet, cost_of_transport_smooth=cet,
        stages=[], seed=seed_label, energy_by_rule={}, duals=duals,
        impact={"v_plus": z["v_plus"], "impulse": z["impulse"], "a": z["a"]},
    )


__all__ = ["DEFAULT_INTERVALS", "STANCE", "SWING", "build_hybrid_solver", "hybrid_config", "hybrid_seed", "refine_gait", "solve_hybrid"]
