"""Parametric sensitivities of an optimum's cost of transport: d c_et / d p for the wheel's design
parameters, from the NLP's multipliers (the envelope theorem), and their finite-difference check.

At a primal-dual optimum (x*, lam*) of  min f(x, p)  s.t.  lbg <= g(x, p) <= ubg, lbx <= x <= ubx,
with bounds that do not depend on p and a locally unique active set, the optimal value J*(p) has

    dJ*/dp = d/dp [f(x, p) + lam_g^T g(x, p)]  at (x*, lam*)

(CasADi's sign convention for lam_g). The NLP is the configuration's own, at its final
complementarity relaxation (the one IPOPT solved), so no re-solve is needed. The parameters
(:data:`PARAMETERS`):

- ``added_mass``: the wheel's mass (of the point mass, for a point-mass robot) [kg]. It enters the
  dynamics (mass matrix, bias; the wheel's inertia m r^2 with it) and the weight in c_et's
  denominator, both NLP parameters: the derivative takes the multipliers of the dynamics.
- ``ra_over_kt2``: R_a / k_t^2 of every motor [W/(N m)^2], an NLP parameter; it enters f alone.
- ``wheel_reduction``: the wheel motor's gear ratio N_r [-]. In this model it enters eq. (12)'s
  resistive term R_a / (k_t N_r)^2 u^2 of the wheel alone (the torque and rate limits are joint-side
  constants of Table I), so dJ*/dN_r is f's partial derivative, -2 E_res,wheel / (N_r m g d_s). It
  is compiled into the NLP (not a parameter), so its finite difference builds a problem per value. With a
  rotor inertia J (``ProblemConfig.rotor_inertia``) it also sets the wheel joint's reflected inertia J N_r^2,
  which enters the constraints affinely: :func:`wheel_rotor_derivative` adds that share exactly.
- ``wheel_motor_ratio`` (:data:`WHEEL_MOTOR_RATIO`, not among the defaults): the same gear ratio with
  the wheel's joint-side limits following its motor, the torque limit proportional to N_r and the rate
  limit to 1 / N_r; the bounds' multipliers add their share (:func:`wheel_limit_derivatives`).
- ``wheel_radius`` (:data:`WHEEL_RADIUS`, not among the defaults): the radius r at which the wheel's mass
  sits [m]. It enters the dynamics alone, through the wheel's axle inertia I = m r^2, and is compiled into
  the NLP; the dynamics are linear in a body's inertia, so the constraints are affine in r^2 and
  dJ*/dr = 2 r lam_g^T (g(x*, r_1) - g(x*, r)) / (r_1^2 - r^2) is exact for any second radius r_1
  (:func:`wheel_radius_derivative`).

:func:`parametric_sensitivities` gives the derivatives, :func:`finite_difference` the central
difference of re-solved optima, each warm-started from the optimum's primal-dual point straight at
the final relaxation (so that it stays on the optimum's branch).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ... import codegen
from ...config import FINAL_EPS_MARGIN, ProblemConfig
from ...errors import ConfigError
from ...model import GRAVITY
from ...result import GaitResult
from ...solve import GaitSolver, build_solver
from ...transcription import ContactImplicitTranscription, transcription_class
from ...transcription.base import OBJECTIVE_SCALE, U_SCALE
from ...transcription.base import PARAMETERS as NLP_PARAMETERS
from ...transcription.energy import WHEEL_JOINT_NAME, motor_reductions

PARAMETERS = ("added_mass", "wheel_reduction", "ra_over_kt2")  # the design parameters, in this order
# the wheel's gear ratio with the wheel's joint-side limits following its motor (whose own torque and speed stay):
# torque limit proportional to N_r, rate limit to 1 / N_r (issue 20, item 6's co-design premise)
WHEEL_MOTOR_RATIO = "wheel_motor_ratio"
WHEEL_RADIUS = "wheel_radius"  # the radius of the wheel's mass (its axle inertia m r^2)
UNITS = {"added_mass": "kg", "wheel_reduction": "-", "ra_over_kt2": "W/(N m)^2", WHEEL_MOTOR_RATIO: "-", WHEEL_RADIUS: "m"}
ALL_PARAMETERS = (*PARAMETERS, WHEEL_MOTOR_RATIO, WHEEL_RADIUS)
WHEEL_ONLY = ("wheel_reduction", WHEEL_MOTOR_RATIO, WHEEL_RADIUS)  # parameters only a wheel robot has
RADIUS_PROBE = 1.5  # r_1 / r of wheel_radius_derivative's second NLP (any ratio: the constraints are affine in r^2)
# relative step of the central difference. Measured (N = 20, 10 kg wheel at v* 0.18, eta_neg 1): the
# re-solved c_et agree with the optimum's to ~1e-10 relative (IPOPT's tol 1e-8, scaled), so a step of
# 1e-3 keeps the noise at ~1e-7 of the derivative while the truncation error, O(step^2), stays below 1e-5
FD_STEP = 1e-3


@dataclass(frozen=True)
class Sensitivity:
    """d c_et / d p at one optimum.

    parameter: a name of :data:`PARAMETERS`; value: p at the optimum [its unit]; derivative:
    d c_et / d p [1 / its unit]; cost_of_transport: c_et at the optimum [-].
    """

    parameter: str
    value: float
    derivative: float
    cost_of_transport: float

    @property
    def elasticity(self) -> float:
        """d ln c_et / d ln p [-]: the relative change of c_et per relative change of p."""
        return self.value * self.derivative / self.cost_of_transport


def parameter_value(config: ProblemConfig, parameter: str, solver: GaitSolver | None = None) -> float:
    """The value of ``parameter`` (:data:`PARAMETERS`) in ``config``."""
    _check_parameter(config, parameter)
    if parameter in ("wheel_reduction", WHEEL_MOTOR_RATIO):
        robot = (solver or build_solver(config)).robot
        return float(motor_reductions(config, robot)[list(robot.actuator_names).index(WHEEL_JOINT_NAME)])
    return float(getattr(config, parameter))


def _check_parameter(config: ProblemConfig, parameter: str) -> None:
    if parameter not in ALL_PARAMETERS:
        raise ConfigError("parameter", parameter, f"one of {list(ALL_PARAMETERS)}")
    if parameter in WHEEL_ONLY and not config.has_wheel:
        raise ConfigError("parameter", parameter, f"a parameter of a {config.robot} robot: "
                          f"{[p for p in PARAMETERS if p != 'wheel_reduction']} (only a wheel has a wheel motor and a radius)")
    if parameter == "added_mass" and config.robot == "base":
        raise ConfigError("parameter", parameter, "a parameter of a point-mass or wheel robot (the base biped adds no mass)")
    if transcription_class(config) is not ContactImplicitTranscription:
        raise ConfigError("config.transcription", config.transcription, "'contact-implicit' (the hybrid NLP is not covered)")


def default_parameters(config: ProblemConfig) -> tuple[str, ...]:
    """The parameters of :data:`PARAMETERS` that ``config``'s robot has."""
    return tuple(p for p in PARAMETERS if not (p == "wheel_reduction" and not config.has_wheel)
                 and not (p == "added_mass" and config.robot == "base"))


def lagrangian_gradient(solver: GaitSolver) -> ca.Function:
    """(x, p, lam_g) -> d(f + lam_g^T g)/dp of ``solver``'s NLP (built on first use)."""
    tr = solver.transcription  # kept with it: a cache by id() served a later transcription of another size
    if "lagrangian_p" not in tr.functions:
        x, p, f, g = (tr.nlp[k] for k in ("x", "p", "f", "g"))
        lam_g = ca.MX.sym("lam_g", g.shape[0])
        tr.functions["lagrangian_p"] = ca.Function("lagrangian_p", [x, p, lam_g], [ca.gradient(f + ca.dot(lam_g, g), p)])
    return tr.functions["lagrangian_p"]


def constraint_product(solver: GaitSolver) -> ca.Function:
    """(x, p, lam_g) -> lam_g^T g of ``solver``'s NLP (built on first use)."""
    tr = solver.transcription
    if "constraint_product" not in tr.functions:
        x, p, g = (tr.nlp[k] for k in ("x", "p", "g"))
        lam_g = ca.MX.sym("lam_g", g.shape[0])
        tr.functions["constraint_product"] = ca.Function("constraint_product", [x, p, lam_g], [ca.dot(lam_g, g)])
    return tr.functions["constraint_product"]


def wheel_radius_derivative(result: GaitResult, solver: GaitSolver, x, p) -> float:
    """d c_et / d r [1/m] of the optimum ``result`` (its NLP ``solver``, at the packed point ``x`` and parameters ``p``).

    The radius enters the constraints alone (the axle inertia m r^2 of the dynamics), affinely in r^2, so the
    difference of lam_g^T g between this NLP and the NLP at r_1 = :data:`RADIUS_PROBE` r (the same variables and
    constraints, built on the virtual machine), divided by r_1^2 - r^2, is d(lam_g^T g)/d(r^2) exactly.
    """
    r0 = float(result.config.wheel_radius)
    r1 = RADIUS_PROBE * r0
    return 2.0 * r0 * _probe_difference(result, solver, x, p, wheel_radius=r1) / (r1**2 - r0**2) / OBJECTIVE_SCALE


def _probe_difference(result: GaitResult, solver: GaitSolver, x, p, **change) -> float:
    """lam_g^T g at ``x`` in the NLP of ``result``'s configuration with ``change`` (built on the virtual machine: the
    same variables and constraints) less the same in ``solver``'s NLP, with the optimum's multipliers lam_g."""
    other = build_solver(result.config.replace(**change), compiled=False)
    if len(other.transcription.lbg) != len(solver.transcription.lbg):
        raise AssertionError(f"the NLP at {change} has other constraints")  # a bug, not bad input
    lam = result.duals[1]
    here, there = (float(constraint_product(s)(x, p, lam)) for s in (solver, other))
    return there - here


def wheel_rotor_derivative(result: GaitResult, solver: GaitSolver, x, p) -> float:
    """The share of the wheel's rotor in d c_et / d N_r [-] of the optimum ``result``: with a rotor inertia J the
    wheel joint carries the reflected inertia J N_r^2, which enters the constraints alone and affinely, so the
    difference of lam_g^T g between this NLP and the NLP at N_1 = :data:`RADIUS_PROBE` N_r (its limits and all
    else unchanged, built on the virtual machine), over J (N_1^2 - N_r^2), times 2 J N_r, is that share exactly.
    0 without a rotor inertia."""
    if not result.config.rotor_inertia:
        return 0.0
    n0 = parameter_value(result.config, "wheel_reduction", solver)
    n1 = RADIUS_PROBE * n0
    return 2.0 * n0 * _probe_difference(result, solver, x, p, wheel_reduction=n1) / (n1**2 - n0**2) / OBJECTIVE_SCALE


def parametric_sensitivities(result: GaitResult, parameters: tuple[str, ...] | None = None,
                             solver: GaitSolver | None = None) -> dict[str, Sensitivity]:
    """d c_et / d p of the optimum ``result`` for each of ``parameters`` (default: those its robot has).

    ``result`` must be an optimum of this session's solver (it carries IPOPT's multipliers).
    """
    cfg = result.config
    parameters = default_parameters(cfg) if parameters is None else tuple(parameters)
    for name in parameters:
        _check_parameter(cfg, name)
    if not result.is_optimal():
        raise ConfigError("result", f"{result.status} (residual {result.complementarity_residual:.1e})",
                          "an optimum (success and the final complementarity residual): the envelope theorem holds there only")
    solver = build_solver(cfg) if solver is None else solver
    tr = solver.transcription
    if result.duals is None or len(result.duals[1]) != len(tr.lbg):
        raise ConfigError("result.duals", None if result.duals is None else f"{len(result.duals[1])} multipliers",
                          f"IPOPT's {len(tr.lbg)} constraint multipliers of this problem (a result solved in this session, "
                          "or a gait file saved with them)")
    x = tr.pack(result.q, result.v, result.u, result.lam, result.h)
    p = tr.parameters(FINAL_EPS_MARGIN * cfg.complementarity_tol, cfg)
    grad = np.asarray(lagrangian_gradient(solver)(x, p, result.duals[1])).ravel() / OBJECTIVE_SCALE
    cet = float(result.cost_of_transport)
    out = {}
    for name in parameters:
        value = parameter_value(cfg, name, solver)
        if name == WHEEL_RADIUS:
            derivative = wheel_radius_derivative(result, solver, x, p)
        elif name in ("wheel_reduction", WHEEL_MOTOR_RATIO):
            derivative = -2.0 * wheel_resistive_energy(result, solver) / (value * result.total_mass * GRAVITY * result.step_length)
            derivative += wheel_rotor_derivative(result, solver, x, p)  # the rotor's reflected inertia, if any
            if name == WHEEL_MOTOR_RATIO:  # + the limits' share: dJ/dB = -sum |lam_x| of the bounds +-B, chained through B(N_r)
                torque, rate = wheel_limit_derivatives(result, solver)
                derivative += (torque * cfg.wheel_torque_max - rate * cfg.wheel_rate_max) / value
        else:
            derivative = float(grad[NLP_PARAMETERS.index(name)])
        out[name] = Sensitivity(name, value, derivative, cet)
    return out


def wheel_limit_derivatives(result: GaitResult, solver: GaitSolver) -> tuple[float, float]:
    """d c_et / d (wheel torque limit [N m], wheel rate limit [rad/s]) from the bound multipliers: each limit B
    bounds its variables within +-B, so dJ*/dB = -sum |lam_x| over them (CasADi's sign: lam_x > 0 on an upper
    bound, < 0 on a lower one), in the variables' scaled units and the objective's scale."""
    tr, robot = solver.transcription, solver.robot
    L = tr.layout
    lam_x = np.asarray(result.duals[0], dtype=float)[:-1].reshape(tr.N, L.block)
    k = list(robot.actuator_names).index(WHEEL_JOINT_NAME)
    torque = -np.abs(lam_x[:, L.u.start + k]).sum() / U_SCALE / OBJECTIVE_SCALE
    rate = -np.abs(lam_x[:, L.nv + robot.index(WHEEL_JOINT_NAME)]).sum() / OBJECTIVE_SCALE
    return float(torque), float(rate)


def wheel_resistive_energy(result: GaitResult, solver: GaitSolver | None = None) -> float:
    """E of the wheel motor's resistive term, h sum_{i=2..N} R_a / (k_t N_r)^2 u_i^2 [J]."""
    cfg = result.config
    robot = (solver or build_solver(cfg)).robot
    k = list(robot.actuator_names).index(WHEEL_JOINT_NAME)
    ratio = motor_reductions(cfg, robot)[k]
    return float(result.h * cfg.ra_over_kt2 / ratio**2 * np.sum(result.u[1:, k] ** 2))


@dataclass(frozen=True)
class FiniteDifference:
    """The central difference (c(p + d) - c(p - d)) / (2 d) of re-solved optima, and its two solves."""

    parameter: str
    value: float
    step: float  # d [the parameter's unit]
    derivative: float  # [1 / the parameter's unit]; nan if a solve failed
    costs: tuple[float, float]  # c_et at p - d and p + d
    statuses: tuple[str, str]
    iterations: tuple[int, int]
    cpu_seconds: float  # [s] of both solves


def perturbed(config: ProblemConfig, parameter: str, value: float, solver: GaitSolver | None = None) -> ProblemConfig:
    """``config`` with ``parameter`` set to ``value`` (for :data:`WHEEL_MOTOR_RATIO`, the wheel's limits scaled with it)."""
    if parameter == WHEEL_MOTOR_RATIO:
        ratio = float(value) / parameter_value(config, parameter, solver)
        return config.replace(wheel_reduction=float(value), wheel_torque_max=config.wheel_torque_max * ratio,
                              wheel_rate_max=config.wheel_rate_max / ratio)
    return config.replace(**{parameter: float(value)})


def finite_difference(result: GaitResult, parameter: str, step: float | None = None,
                      compiled: bool | None = None) -> FiniteDifference:
    """d c_et / d ``parameter`` by a central difference of optima re-solved at p -+ ``step``.

    Each solve starts from ``result``'s primal-dual point straight at the final relaxation.
    ``step``: default :data:`FD_STEP` times the value. ``compiled``: solve on the compiled library or on
    CasADi's virtual machine (the same iterates); None: the library for the NLP parameters (the optimum's
    own, already compiled), the virtual machine for ``wheel_reduction`` (a new NLP per value, whose
    compilation would cost far more than the few warm iterations).
    """
    cfg = result.config
    value = parameter_value(cfg, parameter)
    step = FD_STEP * abs(value) if step is None else float(step)
    if not (math.isfinite(step) and step > 0):
        raise ConfigError("step", step, "a finite step > 0")
    costs, statuses, iterations, cpu = [], [], [], 0.0
    for sign in (-1.0, 1.0):
        target = perturbed(cfg, parameter, value + sign * step)
        use_library = (parameter in NLP_PARAMETERS and codegen.enabled()) if compiled is None else compiled
        solver = build_solver(target, compiled=use_library, wait=True)
        solved = solver.solve(target, result, stages=())
        costs.append(float(solved.cost_of_transport) if solved.is_optimal() else math.nan)
        statuses.append(solved.status)
        iterations.append(int(solved.iterations))
        cpu += sum(s.get("cpu_seconds", 0.0) for s in solved.stages)
    return FiniteDifference(parameter, value, step, (costs[1] - costs[0]) / (2.0 * step), tuple(costs), tuple(statuses),
                            tuple(iterations), cpu)
