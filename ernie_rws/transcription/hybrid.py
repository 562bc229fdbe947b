"""The hybrid transcription of one half step: a collocated single-support phase and a rigid impact.

Beside the contact-implicit transcription (:mod:`~ernie_rws.transcription.contact_implicit`), which is the
paper's, this one is physically consistent (PROBLEM.md, "The physically consistent formulation"):

- **Single support.** The stance foot (leg 1, the left) is pinned: its contact force lam = (lam_x,
  lam_z) [N] is an algebraic variable of the constrained dynamics M a + b = B u + J_1^T lam,
  in the friction cone (6) with lam_z >= lambda_min (7). The foot is pinned at position and velocity level
  at every collocation point but the first, where the touchdown (the swing foot at z = 0, at rest after
  the impact) and the leg swap put it on the ground at rest (imposing it twice would break the
  constraints' linear independence), and at acceleration level (J_1 a + Jdot_1 v = 0) at the first; q' = v
  is relaxed along the pin's normals as Posa, Kuindersma and Tedrake do (:data:`PIN_SLACKS`, reported in
  the result's ``impact["pin_slack"]``).
- **Collocation.** Hermite-Simpson, separated form, on ``config.N`` intervals, the half step's duration
  T = N h free: 2 N + 1 points (knots and midpoints), evenly spaced or, with ``config.mesh_grading``,
  closer at the ends of the phase (:func:`mesh`), each with q, v, a, u, lam and the energy
  split's slacks. u is piecewise linear (the midpoint's torque is the knots' mean: measured, a free
  midpoint torque lets the optimum chatter between knot and midpoint right after the impact, where the
  forward integration then departs from the plan); lam, an algebraic variable, is free at each point.
- **Impact.** At t = T the swing foot touches down: rigid and perfectly plastic,
  M (v+ - v-) = J_2^T Lambda, J_2 v+ = 0, Lambda in the friction cone with Lambda_z >= 0, the old
  stance foot leaving the ground (its vertical velocity after the impact >= 0). The motors do no work
  during the impact. Then the leg swap into periodicity: (q(0), v(0)) = P (q(T), v+), but x_h
  (advances by the step length) and the wheel angle (cyclic).
- **Energy.** Eqs. (12)-(13) integrated along the collocation polynomials by Simpson's rule, torque
  and rate B^T v at the collocation points, the exact split slack at each. There is no rate rule.

Every bound and path constraint of Table I holds at every collocation point; the swing clearance (11)
is evaluated at s = t / T. The constraint functions are those of
:mod:`~ernie_rws.transcription.constraints` and the energy those of
:mod:`~ernie_rws.transcription.energy`; nothing is copied from the contact-implicit assembly but its
scales and parameter vector, which are imported.

The NLP has the contact-implicit one's interface (:class:`~ernie_rws.transcription.base.NLP`), so it
compiles through :mod:`ernie_rws.codegen` and its cache and is solved by the one solver of
:mod:`ernie_rws.solve`: a single IPOPT run (there is no complementarity to relax). Its seed is a gait
resampled onto the collocation points (:meth:`HybridTranscription.seed`): it has no built-in one.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import casadi as ca
import numpy as np
import pinocchio as pin

from ..config import ProblemConfig, TranscriptionKind
from ..dynamics import Dynamics
from ..dynamics.functions import build_mass_dynamics
from ..errors import ConfigError, SolveError
from ..model import ErnieModel, cost_of_transport
from ..robot import FOOT_FRAMES
from . import constraints as C
from .assembly import Assembly
from .base import (
    DERIVATIVE_OPTIONS,
    H_SCALE,
    LAM_SCALE,
    NLP,
    OBJECTIVE_SCALE,
    PARAMETERS,
    SLACK_SCALE,
    U_SCALE,
    StageKind,
    cost_of_transport_of,
    mode_of,
    progress,
    stack_groups,
)
from .energy import WHEEL_JOINT_NAME, motor_constants, motor_power, motor_reductions, split_power
from .seeds import NEIGHBOUR, Seed, Start

if TYPE_CHECKING:
    from ..result import GaitResult

A_SCALE = 10.0  # [rad/s^2, m/s^2] accelerations
# The stance foot's pin. Its position and velocity level hold at every point but the first, where the
# touchdown and the leg swap put the foot on the ground at rest; its acceleration level holds at the first
# point, and the stance force lam at every other point is the one that keeps the foot there (FROST's index
# reduction the other way round; the acceleration level at the other points then holds to the order of the
# collocation, which :func:`pin_residuals` reports). The Hermite-Simpson polynomials of q meet the pin only to
# O(h^4): as Posa, Kuindersma and Tedrake (ICRA 2016) relax q' = v by J^T gamma, the two q rows of each
# interval (interpolation, quadrature) get a correction h J_1(q_m)^T gamma along the pin's normals.
# Measured (point mass, v* 0.18, N_h 20, from the N = 20 contact-implicit optimum, virtual machine): with the
# acceleration level at every point and slacks on the v rows as well, 580 IPOPT iterations, c_et 0.08927, local
# integration errors up to 0.17 rad/s and v-row slacks up to 0.5 m/s^2 in the end intervals (there the slacks
# moved the robot); so, 251 iterations, c_et 0.09101, up to 0.068 rad/s, q-row slacks up to 3.4e-3 m/s.
PIN_SLACKS = 4  # per interval: two q rows x (x, z)
PIN_SLACK_SCALE = 1e-3  # [m/s] measured: the slacks end at up to 3e-3 m/s at the ends of the phase, 1e-5 inside
IMPULSE_SCALE = 10.0  # [N s] the touchdown impulse
STANCE, SWING = 0, 1  # feet in the robot's foot_frames order: leg 1 (left) stands, leg 2 (right) swings


@dataclass(frozen=True)
class HybridLayout:
    """Where each quantity sits in a collocation point's block, and its scale (physical = scale * variable)."""

    nv: int
    nu: int
    ns: int  # energy-split slacks per point
    slack_motors: tuple[int, ...]
    intervals: int = 0  # N: the pin's slacks are per interval (PIN_SLACKS each)

    @property
    def block(self) -> int:
        return 3 * self.nv + self.nu + 2 + self.ns

    def _at(self, start: int, n: int) -> slice:
        return slice(start, start + n)

    @property
    def q(self) -> slice:
        return self._at(0, self.nv)

    @property
    def v(self) -> slice:
        return self._at(self.nv, self.nv)

    @property
    def a(self) -> slice:
        return self._at(2 * self.nv, self.nv)

    @property
    def u(self) -> slice:
        return self._at(3 * self.nv, self.nu)

    @property
    def lam(self) -> slice:
        return self._at(3 * self.nv + self.nu, 2)

    @property
    def s(self) -> slice:
        return self._at(3 * self.nv + self.nu + 2, self.ns)

    def scales(self) -> np.ndarray:
        d = np.ones(self.block)
        d[self.a], d[self.u], d[self.lam] = A_SCALE, U_SCALE, LAM_SCALE
        return d

    def tail(self) -> int:
        """Variables after the points: v+ (nv), the impulse Lambda (2), the pin's slacks (PIN_SLACKS per interval), h."""
        return self.nv + 3 + PIN_SLACKS * self.intervals


DEFAULT_INTERVALS = 20  # Hermite-Simpson intervals of a refined gait (see docs/reproduction for the grid study)


@dataclass
class HybridTranscription(NLP):
    """The hybrid NLP of one problem structure, with bounds and (un)packing (``layout``: a :class:`HybridLayout`)."""

    LAYOUT: ClassVar[type] = HybridLayout
    NUMERIC_FUNCTIONS: ClassVar[tuple[str, ...]] = ("cost_of_transport", "energy")
    KIND: ClassVar[TranscriptionKind] = TranscriptionKind.HYBRID
    # one stage: nothing to relax. From a hybrid neighbour with its multipliers (a chain's step) a primal-dual
    # warm start (issue 41); a feasible point is started primal whatever it carries
    HOMOTOPY: ClassVar[dict] = {Start.NEIGHBOUR: (), Start.FEASIBLE: (), Start.DUAL: ()}
    # from a nearby gait a primal start close to it; from a feasible point of known cost (a bound of an
    # ordering) a small barrier, so that the solve does not leave it for the interior first
    FIRST_STAGE: ClassVar[dict] = {Start.NEIGHBOUR: StageKind.REFINE, Start.FEASIBLE: StageKind.REFINE_FEASIBLE,
                                   Start.DUAL: StageKind.REFINE_WARM}
    PRIMAL_FALLBACK: ClassVar[tuple] = (Start.DUAL,)  # a warm start that fails is re-run cold from the same point

    @property
    def points(self) -> int:
        """2 N + 1 collocation points (knots and midpoints)."""
        return 2 * self.config.N + 1

    @classmethod
    def build(cls, config: ProblemConfig, robot: ErnieModel, dyn: Dynamics) -> HybridTranscription:
        return build_hybrid_transcription(config, robot, dyn)

    @classmethod
    def check(cls, config: ProblemConfig) -> None:
        check_hybrid_config(config)

    @classmethod
    def point_count(cls, config: ProblemConfig) -> int:
        return 2 * config.N + 1

    @classmethod
    def intervals(cls, config: ProblemConfig) -> int:
        return config.N

    @classmethod
    def describe(cls, config: ProblemConfig) -> str:
        return f"hybrid transcription, {config.N} Hermite-Simpson intervals: Simpson's rule along the collocation polynomials"

    @classmethod
    def rate_label(cls, config: ProblemConfig) -> str:
        return cls.KIND.value  # no rate rule: the rates are the collocation polynomials'

    def seed(self, source, config: ProblemConfig) -> Seed:
        """``source`` resampled onto the collocation points (:func:`hybrid_seed`), or ``source`` if a :class:`Seed`."""
        if isinstance(source, Seed):
            return source
        if source is None:
            raise ConfigError("seed", None, "a gait to start from (a GaitResult or a Seed): the hybrid transcription has "
                              "no built-in seed; refine a contact-implicit optimum (ernie_rws.solve.refine_gait)")
        seed = hybrid_seed(source, config, self.robot)
        # a hybrid neighbour's multipliers where it is this problem's structure (the solver checks the sizes), its
        # motion retimed to this speed (issue 41; measured, N_h = 10, point mass and wheel, v* 0.18 to 0.20, 0.16
        # and 0.19: 11-24 iterations against 18-36 unretimed, the same optima; retimed without the multipliers
        # 26-92 against 49-52, so a primal start keeps the neighbour's timing)
        same_grid = source.impact is not None and source.config.N == config.N and source.config.mesh_grading == config.mesh_grading
        if not same_grid or source.duals is None:
            return seed
        return dataclasses.replace(retimed(seed, speed_ratio(source.config, config)), duals=source.duals)

    def pack(self, q, v, a, u, lam, h, v_plus, impulse, s=None, pin_slack=None) -> np.ndarray:
        """Physical trajectories at the points (time along axis 0) to the decision vector; the split's
        slacks default to max(u w, 0), their value at any optimum."""
        L = self.layout
        q, v, a, u, lam = (np.asarray(x, dtype=float) for x in (q, v, a, u, lam))
        if s is None:
            mech = u * (v @ self.robot.B)
            s = np.maximum(mech[:, list(L.slack_motors)], 0.0) if L.ns else np.zeros((self.points, 0))
        blocks = np.hstack([q, v, a, u, lam, np.asarray(s, dtype=float).reshape(self.points, L.ns)]) / L.scales()
        gamma = np.zeros((self.config.N, PIN_SLACKS)) if pin_slack is None else np.asarray(pin_slack, dtype=float)
        tail = np.concatenate([np.asarray(v_plus, dtype=float), np.asarray(impulse, dtype=float) / IMPULSE_SCALE,
                               (gamma / PIN_SLACK_SCALE).ravel(), [h / H_SCALE]])
        return np.concatenate([blocks.ravel(), tail])

    def unpack(self, x) -> dict:
        L = self.layout
        x = np.asarray(x, dtype=float).ravel()
        n = self.points * L.block
        blocks = x[:n].reshape(self.points, L.block) * L.scales()
        out = {name: blocks[:, getattr(L, name)].copy() for name in ("q", "v", "a", "u", "lam", "s")}
        out["v_plus"] = x[n : n + L.nv].copy()
        out["impulse"] = IMPULSE_SCALE * x[n + L.nv : n + L.nv + 2]
        out["pin_slack"] = PIN_SLACK_SCALE * x[n + L.nv + 2 : -1].reshape(self.config.N, PIN_SLACKS)  # [m/s] by interval
        out["h"] = float(H_SCALE * x[-1])
        return out

    def pack_seed(self, seed: Seed) -> np.ndarray:
        return self.pack(seed.q, seed.v, seed.a, seed.u, seed.lam, seed.h, seed.v_plus, seed.impulse, pin_slack=seed.pin_slack)

    def as_seed(self, x: np.ndarray, label: str, start: Start = NEIGHBOUR) -> Seed:
        z = self.unpack(x)
        return Seed(z["q"], z["v"], z["u"], z["lam"], z["h"], label, start, a=z["a"], v_plus=z["v_plus"], impulse=z["impulse"],
                    pin_slack=z["pin_slack"])

    def gait_fields(self, x: np.ndarray, p: np.ndarray, config: ProblemConfig) -> dict:
        """The optimum at the 2 N + 1 points (the stance force as the left foot's), E by Simpson's rule, the impact."""
        z, robot = self.unpack(x), self.robot
        lam = np.zeros((self.points, len(C.CONTACT_NAMES)))
        lam[:, C.CONTACT_NAMES.index("left_foot_x")], lam[:, C.CONTACT_NAMES.index("left_foot_z")] = z["lam"][:, 0], z["lam"][:, 1]
        energy, per_motor = hybrid_energy(config, robot, z["u"], z["v"], z["h"])
        d_s = z["q"][-1, robot.index("x_h")] - z["q"][0, robot.index("x_h")]
        cet = cost_of_transport(energy, robot.total_mass, d_s) if d_s > 0 else math.nan
        return dict(t=config.N * z["h"] * mesh(config.N, config.mesh_grading)[1], q=z["q"], v=z["v"], u=z["u"], lam=lam,
                    contact_names=C.CONTACT_NAMES, foot_frames=FOOT_FRAMES, complementarity_residual=0.0,
                    violations=self.violations(x, p), energy=energy, energy_per_motor=per_motor, cost_of_transport=cet,
                    cost_of_transport_smooth=cet, energy_by_rule={},
                    impact={"v_plus": z["v_plus"], "impulse": z["impulse"], "a": z["a"], "pin_slack": z["pin_slack"]})


def hybrid_layout(config: ProblemConfig, robot: ErnieModel) -> HybridLayout:
    motors = motor_constants(config, robot)
    slack = tuple(k for k in range(robot.nu) if motors.eta_pos - motors.eta_neg[k] > 0.0)
    return HybridLayout(robot.nv, robot.nu, len(slack), slack, config.N)


def check_hybrid_config(config: ProblemConfig) -> None:
    """Refuse what the hybrid transcription does not model, naming the field."""
    if config.energy != "split":
        raise ConfigError("energy", config.energy, "'split' for the hybrid transcription (eq. (13) exactly)")
    if config.knee_flex <= 0.0:
        raise ConfigError("knee_flex", config.knee_flex, "> 0 deg for the hybrid transcription: its single-support phase "
                          "has no knee hardstop mode (the contact-implicit transcription models a locked knee)")
    if config.N < 2:
        raise ConfigError("N", config.N, ">= 2 collocation intervals")


# -- the functions the grid maps ---------------------------------------------------------
def _dynamics_m(config: ProblemConfig, dyn: Dynamics):
    """(q, v, m) -> M, b: the mass-parametric dynamics (the base biped's do not depend on m)."""
    if config.robot == "base":
        return (lambda q, m: dyn.mass_matrix(q)), (lambda q, v, m: dyn.bias(q, v))
    md = build_mass_dynamics(config, dyn.backend)
    return md.mass_matrix, md.bias


def point_function(config: ProblemConfig, robot: ErnieModel, dyn: Dynamics, L: HybridLayout) -> ca.Function:
    """Everything of one collocation point: the pinned-stance dynamics, the contact force's cone and
    floor (6)-(7), the feet, the absolute limb angles (Table I), the motor power (12)-(13) [W] and the
    split's slack constraints."""
    w, c = ca.SX.sym("w", L.block), ca.SX.sym("c", len(PARAMETERS) - 3)
    added_mass, mu, ra_over_kt2, eta_pos, eta_neg_limbs, eta_neg_wheel = (c[k] for k in range(c.shape[0]))
    q, v, a = w[L.q], w[L.v], A_SCALE * w[L.a]
    u, lam, s = U_SCALE * w[L.u], LAM_SCALE * w[L.lam], w[L.s]
    mass_matrix, bias = _dynamics_m(config, dyn)
    feet = dyn.foot_position(q)
    J = dyn.foot_jacobian(q)
    J1 = J[2 * STANCE : 2 * STANCE + 2, :]
    J1dot_v = ca.jtimes(J1 @ v, q, v)  # d/dt (J_1 v) at a = 0
    B = ca.DM(robot.B)
    dynamics = mass_matrix(q, added_mass) @ a + bias(q, v, added_mass) - B @ u - J1.T @ lam
    ip = robot.index("pitch")
    hips = (robot.index("left_hip"), robot.index("right_hip"))
    knees = (robot.index("left_knee"), robot.index("right_knee"))
    rate = B.T @ v
    resistive = ra_over_kt2 / ca.DM(motor_reductions(config, robot)) ** 2
    eta_neg = ca.vertcat(*[eta_neg_wheel if n == WHEEL_JOINT_NAME else eta_neg_limbs for n in robot.actuator_names])
    s_full = ca.SX.zeros(L.nu)
    for j, k in enumerate(L.slack_motors):
        s_full[k] = s[j]
    power = ca.sum1(split_power(u, rate, s_full, resistive, eta_pos, eta_neg))
    mech = u * rate
    out = {
        "dynamics": dynamics,
        "stance_acceleration": J1 @ a + J1dot_v,
        "stance_velocity": J1 @ v,
        "cone": C.friction_cone(lam[0], lam[1], mu),
        "normal": lam[1],
        "feet": feet,
        "thigh": ca.vertcat(*[q[ip] + q[j] for j in hips]),
        "shank": ca.vertcat(*[q[ip] + q[j] + q[k] for j, k in zip(hips, knees)]),
        "power": power,
        "slack": ca.vertcat(*[(s[j] - mech[k]) * SLACK_SCALE for j, k in enumerate(L.slack_motors)]),
    }
    return ca.Function("point", [w, c], list(out.values()), ["w", "c"], list(out.keys()), DERIVATIVE_OPTIONS)


def interval_function(dyn: Dynamics, L: HybridLayout) -> ca.Function:
    """Hermite-Simpson (separated) on one interval of duration h: the midpoint's interpolation and
    Simpson's quadrature of q' = v, v' = a; the q rows corrected along the pin's normals by h J_1(q_m)^T gamma
    (:data:`PIN_SLACKS`)."""
    w0, wm, w1, h = ca.SX.sym("w0", L.block), ca.SX.sym("wm", L.block), ca.SX.sym("w1", L.block), ca.SX.sym("h")
    g = ca.SX.sym("gamma", PIN_SLACKS)  # scaled: physical = PIN_SLACK_SCALE * g
    gamma = PIN_SLACK_SCALE * g
    q0, v0, a0 = w0[L.q], w0[L.v], A_SCALE * w0[L.a]
    qm, vm, am = wm[L.q], wm[L.v], A_SCALE * wm[L.a]
    q1, v1, a1 = w1[L.q], w1[L.v], A_SCALE * w1[L.a]
    J1T = dyn.foot_jacobian(qm)[2 * STANCE : 2 * STANCE + 2, :].T
    out = ca.vertcat(qm - (q0 + q1) / 2 - h / 8 * (v0 - v1) - h * J1T @ gamma[0:2],
                     vm - (v0 + v1) / 2 - h / 8 * (a0 - a1),
                     q1 - q0 - h / 6 * (v0 + 4 * vm + v1) - h * J1T @ gamma[2:4],
                     v1 - v0 - h / 6 * (a0 + 4 * am + a1),
                     wm[L.u] - (w0[L.u] + w1[L.u]) / 2)  # u piecewise linear (a free midpoint torque chatters)
    return ca.Function("hermite_simpson", [w0, wm, w1, h, g], [out], ["w0", "wm", "w1", "h", "gamma"], ["defect"],
                       DERIVATIVE_OPTIONS)


def impact_function(config: ProblemConfig, robot: ErnieModel, dyn: Dynamics) -> ca.Function:
    """The touchdown of leg 2 at q: M (v+ - v-) - J_2^T Lambda [N s], J_2 v+ [m/s], and the old stance
    foot's vertical velocity after the impact [m/s]."""
    nv = robot.nv
    q, vm, vp, Lam, m = ca.SX.sym("q", nv), ca.SX.sym("v_minus", nv), ca.SX.sym("v_plus", nv), ca.SX.sym("Lambda", 2), ca.SX.sym("m")
    mass_matrix, _ = _dynamics_m(config, dyn)
    J = dyn.foot_jacobian(q)
    J2 = J[2 * SWING : 2 * SWING + 2, :]
    J1z = J[2 * STANCE + 1, :]
    out = [mass_matrix(q, m) @ (vp - vm) - J2.T @ Lam, J2 @ vp, J1z @ vp]
    return ca.Function("impact", [q, vm, vp, Lam, m], out, ["q", "v_minus", "v_plus", "Lambda", "m"],
                       ["momentum", "new_stance_velocity", "old_stance_lift"])


# -- assembly ------------------------------------------------------------------------------
def _bounds(config: ProblemConfig, robot: ErnieModel, L: HybridLayout) -> tuple[np.ndarray, np.ndarray]:
    """Table I's variable bounds at every collocation point, in the decision variables' units."""
    n = 2 * config.N + 1
    lb, ub = np.full((n, L.block), -np.inf), np.full((n, L.block), np.inf)
    ix, iz, ip = robot.index("x_h"), robot.index("z_h"), robot.index("pitch")
    lb[:, iz], ub[:, iz] = config.hip_height_min, config.hip_height_max
    lb[:, ip], ub[:, ip] = -config.pitch_max, config.pitch_max
    for side in ("left", "right"):
        k, j = robot.index(f"{side}_knee"), robot.index(f"{side}_hip")
        lb[:, k], ub[:, k] = math.radians(config.knee_flex), math.pi
        for joint in (j, k):
            lb[:, L.nv + joint], ub[:, L.nv + joint] = -config.joint_rate_max, config.joint_rate_max
    umax = motor_constants(config, robot).torque_max
    lb[:, L.u], ub[:, L.u] = -umax / U_SCALE, umax / U_SCALE
    lb[:, L.lam.start + 1] = 0.0  # (5) lam_z >= 0 (the floor (7) is a constraint)
    lb[:, L.s] = 0.0
    lb[0, ix] = ub[0, ix] = 0.0  # x is translation invariant: pin the start
    tail_lb, tail_ub = np.full(L.tail(), -np.inf), np.full(L.tail(), np.inf)
    if robot.has_wheel:
        iw = robot.index("wheel")
        lb[:, L.nv + iw], ub[:, L.nv + iw] = -config.wheel_rate_max, config.wheel_rate_max
        lb[0, iw] = ub[0, iw] = 0.0  # the wheel angle is cyclic
    tail_lb[L.nv + 1] = 0.0  # the impulse's normal part Lambda_z >= 0
    tail_lb[-1], tail_ub[-1] = config.h_min / H_SCALE, config.h_max / H_SCALE
    return np.concatenate([lb.ravel(), tail_lb]), np.concatenate([ub.ravel(), tail_ub])


def build_hybrid_transcription(config: ProblemConfig, robot: ErnieModel, dyn: Dynamics) -> HybridTranscription:
    """Build the hybrid NLP of ``config``: ``config.N`` Hermite-Simpson intervals, ``config.h_min`` and
    ``config.h_max`` bound one interval's duration [s]."""
    check_hybrid_config(config)
    N, L = config.N, hybrid_layout(config, robot)
    n = 2 * N + 1
    X = ca.MX.sym("x", n * L.block + L.tail())
    p = ca.MX.sym("p", len(PARAMETERS))
    W = ca.reshape(X[: n * L.block], L.block, n)
    v_plus = X[n * L.block : n * L.block + L.nv]
    impulse = IMPULSE_SCALE * X[n * L.block + L.nv : n * L.block + L.nv + 2]
    gamma = ca.reshape(X[n * L.block + L.nv + 2 : -1], PIN_SLACKS, N)  # the pin's slacks, scaled, an interval a column
    h = H_SCALE * X[-1]
    asm = Assembly(X, p, DERIVATIVE_OPTIONS)  # the maps, and the chain rule through them for the NLP's derivatives
    Pt = asm.map(point_function(config, robot, dyn, L), n, w=W, c=p[3:])
    ix = robot.index("x_h")
    d_s = W[ix, -1] - W[ix, 0]
    g, groups, lbg, ubg = stack_groups(_phase(config, dyn, L, W, h, gamma, Pt, asm) + _impact(config, robot, dyn, L, W, v_plus, impulse, p, asm)
                                       + progress(config, d_s, N * h, p[1]))
    E = h / 6.0 * ca.mtimes(Pt["power"], ca.DM(simpson_weights(N, config.mesh_grading)))  # Simpson's rule [J]
    cet = cost_of_transport_of(config, robot, E, d_s, p)
    f = OBJECTIVE_SCALE * cet
    nlp = asm.nlp(f, g)
    cet_real, E_real = asm.real(cet, E)
    functions = {"g": ca.Function("g", [X, p], [nlp["g"]]), "cost_of_transport": ca.Function("cost_of_transport", [X, p], [cet_real]),
                 "energy": ca.Function("energy", [X, p], [E_real])}
    lbx, ubx = _bounds(config, robot, L)
    return HybridTranscription(config, robot, dyn, mode_of(config), L, nlp, lbx, ubx, lbg, ubg, groups, functions)


def _phase(config: ProblemConfig, dyn: Dynamics, L: HybridLayout, W, h, gamma, Pt, asm: Assembly) -> list:
    """The single-support phase: collocation, pinned-stance dynamics, the pin at position and velocity
    level (at every point but the first, where the touchdown and the leg swap put the foot on the ground at
    rest), contact force (6)-(7), swing clearance (11) and touchdown, Table I's limb angles, the energy split."""
    N = config.N
    fractions, times = mesh(N, config.mesh_grading)
    defects = asm.map(interval_function(dyn, L), N, w0=W[:, 0:-1:2], wm=W[:, 1::2], w1=W[:, 2::2],
                      h=h * ca.DM(fractions).T, gamma=gamma)["defect"]
    foot = Pt["feet"][2 * STANCE : 2 * STANCE + 2, :]
    clearance = C.clearance(times, config.clearance_max, config.clearance_scale) if config.clearance else np.zeros(2 * N + 1)
    parts = [
        ("collocation", defects, 0.0, 0.0),
        ("dynamics", Pt["dynamics"], 0.0, 0.0),
        ("stance_acceleration", Pt["stance_acceleration"][:, 0], 0.0, 0.0),
        ("stance_position", foot[:, 1:] - ca.repmat(foot[:, 0], 1, 2 * N), 0.0, 0.0),
        ("stance_velocity", Pt["stance_velocity"][:, 1:], 0.0, 0.0),
        ("friction_cone", Pt["cone"], 0.0, np.inf),
        ("min_normal_force", Pt["normal"], config.lambda_min, np.inf),
        ("swing_clearance", Pt["feet"][2 * SWING + 1, :], clearance, np.inf),
        ("touchdown", Pt["feet"][2 * SWING + 1, -1], 0.0, 0.0),
        ("thigh_angle", Pt["thigh"], -config.limb_angle_max, config.limb_angle_max),
        ("shank_angle", Pt["shank"], -config.limb_angle_max, config.limb_angle_max),
    ]
    return parts + ([("energy_split", Pt["slack"], 0.0, np.inf)] if L.ns else [])


def _impact(config: ProblemConfig, robot: ErnieModel, dyn: Dynamics, L: HybridLayout, W, v_plus, impulse, p, asm: Assembly) -> list:
    """The rigid, perfectly plastic touchdown, then the leg swap into periodicity (but x_h and the wheel angle)."""
    q_end, v_end = W[L.q, -1], W[L.v, -1]
    imp = asm.map(impact_function(config, robot, dyn), 1, q=q_end, v_minus=v_end, v_plus=v_plus, Lambda=impulse,
                  m=p[PARAMETERS.index("added_mass")])
    P = robot.swap_legs()
    skip = {robot.index("x_h")} | ({robot.index("wheel")} if robot.has_wheel else set())
    keep = [j for j in range(L.nv) if j not in skip]
    dq = W[L.q, 0] - ca.DM(P) @ q_end
    return [
        ("impact_momentum", imp["momentum"], 0.0, 0.0),
        ("impact_new_stance_at_rest", imp["new_stance_velocity"], 0.0, 0.0),
        ("impact_old_stance_lifts", imp["old_stance_lift"], 0.0, np.inf),
        ("impact_friction_cone", C.friction_cone(impulse[0], impulse[1], p[PARAMETERS.index("mu")]), 0.0, np.inf),
        ("periodicity", ca.vertcat(dq[keep], W[L.v, 0] - ca.DM(P) @ v_plus), 0.0, 0.0),
    ]


def mesh(N: int, grading: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The collocation mesh: each interval's duration in units of h = T / N (they sum to N), and the
    2 N + 1 points' times in units of T (knots t_k / T = phi(k / N), midpoints halfway)."""
    x = np.linspace(0.0, 1.0, N + 1)
    knots = x - grading * np.sin(2 * np.pi * x) / (2 * np.pi)
    knots[0], knots[-1] = 0.0, 1.0
    points = np.empty(2 * N + 1)
    points[0::2], points[1::2] = knots, (knots[:-1] + knots[1:]) / 2
    return N * np.diff(knots), points


def simpson_weights(N: int, grading: float = 0.0) -> np.ndarray:
    """Weights of Simpson's rule over the 2 N + 1 points of the mesh, in units of h / 6."""
    fractions, _ = mesh(N, grading)
    w = np.zeros(2 * N + 1)
    for k, c in enumerate(fractions):
        w[2 * k : 2 * k + 3] += c * np.array([1.0, 4.0, 1.0])
    return w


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


def hybrid_seed(result: GaitResult, config: ProblemConfig, robot: ErnieModel) -> Seed:
    """``result``'s motion resampled onto the 2 N + 1 collocation points of ``config``'s grid.

    From a contact-implicit optimum: q interpolated over [0, T]; v and a its finite differences; the
    torques and the stance force taken at the middle of the backward-Euler interval they act over; the
    velocity after the impact from periodicity, the impulse by least squares from the impact's momentum
    balance. From a hybrid gait: its points, v+ and impulse as they are.
    """
    if result.impact is None and double_support(result):
        raise SolveError("the optimum has a double-support phase (the swing foot carries load before touchdown); "
                         "the hybrid transcription models one single-support phase", result)
    T = result.duration
    t = T * mesh(config.N, config.mesh_grading)[1]
    hybrid_source = result.impact is not None  # a hybrid gait: its points and impact as they are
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
    pin_slack = None
    if hybrid_source and result.config.N == config.N and "pin_slack" in result.impact:  # the same grid: its slacks as they are
        pin_slack = result.impact["pin_slack"]
    return Seed(q, v, u, lam, T / config.N, f"refined:{result.config.transcription}:{result.config.key()}", NEIGHBOUR,
                a=a, v_plus=v_plus, impulse=impulse, pin_slack=pin_slack)


def speed_ratio(source: ProblemConfig, target: ProblemConfig) -> float:
    """v*_target / v*_source of two fixed-speed problems, else 1."""
    if source.speed is None or target.speed is None or source.speed <= 0.0:
        return 1.0
    return float(target.speed) / float(source.speed)


def retimed(seed: Seed, c: float) -> Seed:
    """``seed``'s path at c times its speed: the same q, v and v+ times c, a times c^2, h over c, the impulse and the
    pin's slacks (velocities) times c (the collocation rows, the pin and the speed constraint hold as they held; the
    dynamics' torques are the seed's)."""
    if c == 1.0:
        return seed
    pin_slack = None if seed.pin_slack is None else seed.pin_slack * c
    return dataclasses.replace(seed, v=seed.v * c, a=seed.a * c * c, h=seed.h / c, v_plus=seed.v_plus * c, impulse=seed.impulse * c,
                               pin_slack=pin_slack)


def hybrid_energy(config: ProblemConfig, robot: ErnieModel, u: np.ndarray, v: np.ndarray, h: float) -> tuple[float, np.ndarray]:
    """E [J] and per motor: eqs. (12)-(13) with the sharp switch at the points, Simpson's rule."""
    m = motor_constants(config, robot)
    power = motor_power(u, v @ robot.B, m.resistive, m.eta_pos, m.eta_neg, None)  # (points, nu) [W]
    per_motor = h / 6.0 * simpson_weights(config.N, config.mesh_grading) @ power
    return float(per_motor.sum()), per_motor
