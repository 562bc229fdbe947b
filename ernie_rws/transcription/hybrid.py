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
from ..errors import ConfigError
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
    """Where each quantity sits in a collocation point's block, and its scale (physical = scale * variable).

    ``contacts``: the pinned feet of the phase the block belongs to (1: single support, the stance foot; 2:
    double support, the stance foot then the touched-down one), each with its force (x, z). The decision
    vector (:meth:`sections`): the single-support phase's 2 N + 1 blocks, the double-support phase's
    2 N_d + 1 blocks (``double_intervals`` N_d, none when 0), then v+ (nv), the touchdown impulse (x, z) of
    the touched-down foot (and with double support of the stance foot too), the pin's slacks by interval of
    each phase, h and (with double support) h_d.
    """

    nv: int
    nu: int
    ns: int  # energy-split slacks per point
    slack_motors: tuple[int, ...]
    intervals: int = 0  # N: the pin's slacks are per interval (PIN_SLACKS each)
    contacts: int = 1
    double_intervals: int = 0

    @property
    def block(self) -> int:
        return 3 * self.nv + self.nu + 2 * self.contacts + self.ns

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
        return self._at(3 * self.nv + self.nu, 2 * self.contacts)

    @property
    def s(self) -> slice:
        return self._at(3 * self.nv + self.nu + 2 * self.contacts, self.ns)

    @property
    def pin_slacks(self) -> int:
        """The pin's slacks per interval: two q rows x (x, z) of each pinned foot."""
        return PIN_SLACKS * self.contacts

    def scales(self) -> np.ndarray:
        d = np.ones(self.block)
        d[self.a], d[self.u], d[self.lam] = A_SCALE, U_SCALE, LAM_SCALE
        return d

    def double(self) -> HybridLayout | None:
        """The double-support phase's block layout (both feet pinned), or None without one."""
        if not self.double_intervals:
            return None
        return HybridLayout(self.nv, self.nu, self.ns, self.slack_motors, self.double_intervals, contacts=2)

    def sections(self) -> dict[str, slice]:
        """Each part's slice of the decision vector (see the class)."""
        D = self.double()
        sizes = [("single", (2 * self.intervals + 1) * self.block), ("double", 0 if D is None else (2 * D.intervals + 1) * D.block),
                 ("v_plus", self.nv), ("impulse", 2 if D is None else 4), ("pin_slack", PIN_SLACKS * self.intervals),
                 ("pin_slack_double", 0 if D is None else D.pin_slacks * D.intervals), ("h", 1), ("h_double", 0 if D is None else 1)]
        out, start = {}, 0
        for name, n in sizes:
            out[name], start = slice(start, start + n), start + n
        return out

    def size(self) -> int:
        return self.sections()["h_double"].stop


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
        """2 N + 1 collocation points (knots and midpoints) of the single-support phase, and 2 N_d + 1 of the
        double-support one where there is one."""
        return self.point_count(self.config)

    @classmethod
    def build(cls, config: ProblemConfig, robot: ErnieModel, dyn: Dynamics) -> HybridTranscription:
        return build_hybrid_transcription(config, robot, dyn)

    @classmethod
    def check(cls, config: ProblemConfig) -> None:
        check_hybrid_config(config)

    @classmethod
    def point_count(cls, config: ProblemConfig) -> int:
        return 2 * config.N + 1 + (2 * config.double_support + 1 if config.double_support else 0)

    @classmethod
    def intervals(cls, config: ProblemConfig) -> int:
        return config.N + config.double_support

    @classmethod
    def describe(cls, config: ProblemConfig) -> str:
        phases = f"{config.N} Hermite-Simpson intervals" + (f" and {config.double_support} of double support" if config.double_support else "")
        return f"hybrid transcription, {phases}: Simpson's rule along the collocation polynomials"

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
        if not _same_grid(source, config) or source.duals is None:
            return seed
        return dataclasses.replace(retimed(seed, speed_ratio(source.config, config)), duals=source.duals)

    def pack(self, q, v, a, u, lam, h, v_plus, impulse, s=None, pin_slack=None, h_double=None, pin_slack_double=None) -> np.ndarray:
        """Physical trajectories at the points (time along axis 0; the single-support phase's, then the
        double-support one's; lam the stance foot's force, then the touched-down foot's) to the decision vector;
        the split's slacks default to max(u w, 0), their value at any optimum."""
        L, D, sec = self.layout, self.layout.double(), self.layout.sections()
        q, v, a, u, lam = (np.asarray(x, dtype=float) for x in (q, v, a, u, lam))
        if s is None:
            mech = u * (v @ self.robot.B)
            s = np.maximum(mech[:, list(L.slack_motors)], 0.0) if L.ns else np.zeros((self.points, 0))
        s, n = np.asarray(s, dtype=float).reshape(self.points, L.ns), 2 * self.config.N + 1
        x = np.zeros(L.size())
        x[sec["single"]] = (np.hstack([q[:n], v[:n], a[:n], u[:n], lam[:n, :2], s[:n]]) / L.scales()).ravel()
        x[sec["v_plus"]] = v_plus
        x[sec["impulse"]] = np.asarray(impulse, dtype=float) / IMPULSE_SCALE
        x[sec["pin_slack"]] = (_zeros_or(pin_slack, (self.config.N, PIN_SLACKS)) / PIN_SLACK_SCALE).ravel()
        x[sec["h"]] = h / H_SCALE
        if D is not None:
            x[sec["double"]] = (np.hstack([q[n:], v[n:], a[n:], u[n:], lam[n:, :4], s[n:]]) / D.scales()).ravel()
            x[sec["pin_slack_double"]] = (_zeros_or(pin_slack_double, (D.intervals, D.pin_slacks)) / PIN_SLACK_SCALE).ravel()
            x[sec["h_double"]] = h_double / H_SCALE
        return x

    def unpack(self, x) -> dict:
        """The decision vector's physical values: the points' q, v, a, u, lam (the stance foot's force, then with
        double support the touched-down foot's, zero in single support) and s, v+, the impulse, the pin's slacks
        [m/s] by interval, h (and h_d, the double-support phase's slacks)."""
        L, D, sec = self.layout, self.layout.double(), self.layout.sections()
        x = np.asarray(x, dtype=float).ravel()
        phases = [x[sec["single"]].reshape(-1, L.block) * L.scales()]
        if D is not None:
            phases.append(x[sec["double"]].reshape(-1, D.block) * D.scales())
        layouts = [L] if D is None else [L, D]
        out = {name: np.vstack([w[:, getattr(P, name)] for w, P in zip(phases, layouts)]) for name in ("q", "v", "a", "u", "s")}
        width = 2 if D is None else 4
        out["lam"] = np.vstack([np.pad(w[:, P.lam], ((0, 0), (0, width - 2 * P.contacts))) for w, P in zip(phases, layouts)])
        out["v_plus"] = x[sec["v_plus"]].copy()
        out["impulse"] = IMPULSE_SCALE * x[sec["impulse"]]
        out["pin_slack"] = PIN_SLACK_SCALE * x[sec["pin_slack"]].reshape(self.config.N, PIN_SLACKS)  # [m/s] by interval
        out["h"] = float(H_SCALE * x[sec["h"]][0])
        if D is not None:
            out["pin_slack_double"] = PIN_SLACK_SCALE * x[sec["pin_slack_double"]].reshape(D.intervals, D.pin_slacks)
            out["h_double"] = float(H_SCALE * x[sec["h_double"]][0])
        return out

    def pack_seed(self, seed: Seed) -> np.ndarray:
        return self.pack(seed.q, seed.v, seed.a, seed.u, seed.lam, seed.h, seed.v_plus, seed.impulse, pin_slack=seed.pin_slack,
                         h_double=seed.h_double, pin_slack_double=seed.pin_slack_double)

    def as_seed(self, x: np.ndarray, label: str, start: Start = NEIGHBOUR) -> Seed:
        z = self.unpack(x)
        return Seed(z["q"], z["v"], z["u"], z["lam"], z["h"], label, start, a=z["a"], v_plus=z["v_plus"], impulse=z["impulse"],
                    pin_slack=z["pin_slack"], h_double=z.get("h_double"), pin_slack_double=z.get("pin_slack_double"))

    def gait_fields(self, x: np.ndarray, p: np.ndarray, config: ProblemConfig) -> dict:
        """The optimum at its points (the single-support phase's 2 N + 1, then the double-support phase's
        2 N_d + 1, its first at the touchdown's instant with v+), E by Simpson's rule, the impact."""
        z, robot = self.unpack(x), self.robot
        lam = np.zeros((self.points, len(C.CONTACT_NAMES)))
        for k, name in enumerate(("left_foot_x", "left_foot_z", "right_foot_x", "right_foot_z")[: z["lam"].shape[1]]):
            lam[:, C.CONTACT_NAMES.index(name)] = z["lam"][:, k]
        energy, per_motor = hybrid_energy(config, robot, z["u"], z["v"], z["h"], z.get("h_double"))
        d_s = z["q"][-1, robot.index("x_h")] - z["q"][0, robot.index("x_h")]
        cet = cost_of_transport(energy, robot.total_mass, d_s) if d_s > 0 else math.nan
        impact = {"v_plus": z["v_plus"], "impulse": z["impulse"][:2], "a": z["a"], "pin_slack": z["pin_slack"]}
        if config.double_support:
            impact.update(stance_impulse=z["impulse"][2:], pin_slack_double=z["pin_slack_double"],
                          phases=np.array([2 * config.N + 1, 2 * config.double_support + 1], dtype=float))
        return dict(t=point_times(config, z["h"], z.get("h_double")), q=z["q"], v=z["v"], u=z["u"], lam=lam,
                    contact_names=C.CONTACT_NAMES, foot_frames=FOOT_FRAMES, complementarity_residual=0.0,
                    violations=self.violations(x, p), energy=energy, energy_per_motor=per_motor, cost_of_transport=cet,
                    cost_of_transport_smooth=cet, energy_by_rule={}, impact=impact)


def _zeros_or(x, shape: tuple[int, int]) -> np.ndarray:
    return np.zeros(shape) if x is None else np.asarray(x, dtype=float).reshape(shape)


def _same_grid(source: GaitResult, config: ProblemConfig) -> bool:
    """Whether ``source`` is a hybrid gait of ``config``'s grid and phases (its points map one to one)."""
    c = source.config
    return (source.impact is not None and c.N == config.N and c.mesh_grading == config.mesh_grading
            and c.double_support == config.double_support)


def point_times(config: ProblemConfig, h: float, h_double: float | None = None) -> np.ndarray:
    """The points' times [s]: the single-support phase's on its mesh, then (with double support) the
    double-support phase's, evenly spaced from the touchdown."""
    t = config.N * h * mesh(config.N, config.mesh_grading)[1]
    if not config.double_support:
        return t
    return np.concatenate([t, t[-1] + h_double * np.arange(2 * config.double_support + 1) / 2.0])


def hybrid_layout(config: ProblemConfig, robot: ErnieModel) -> HybridLayout:
    motors = motor_constants(config, robot)
    slack = tuple(k for k in range(robot.nu) if motors.eta_pos - motors.eta_neg[k] > 0.0)
    return HybridLayout(robot.nv, robot.nu, len(slack), slack, config.N, double_intervals=config.double_support)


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
    J1 = _pinned_jacobian(dyn, q, L.contacts)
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
        "cone": ca.vertcat(*[C.friction_cone(lam[2 * k], lam[2 * k + 1], mu) for k in range(L.contacts)]),
        "normal": ca.vertcat(*[lam[2 * k + 1] for k in range(L.contacts)]),
        "feet": feet,
        "thigh": ca.vertcat(*[q[ip] + q[j] for j in hips]),
        "shank": ca.vertcat(*[q[ip] + q[j] + q[k] for j, k in zip(hips, knees)]),
        "power": power,
        "slack": ca.vertcat(*[(s[j] - mech[k]) * SLACK_SCALE for j, k in enumerate(L.slack_motors)]),
    }
    return ca.Function("point", [w, c], list(out.values()), ["w", "c"], list(out.keys()), DERIVATIVE_OPTIONS)


def _pinned_jacobian(dyn: Dynamics, q, contacts: int):
    """The (x, z) rows of the pinned feet's Jacobian: the stance foot's, then (double support) the touched-down one's."""
    J = dyn.foot_jacobian(q)
    return J[2 * STANCE : 2 * STANCE + 2, :] if contacts == 1 else ca.vertcat(J[2 * STANCE : 2 * STANCE + 2, :], J[2 * SWING : 2 * SWING + 2, :])


def interval_function(dyn: Dynamics, L: HybridLayout) -> ca.Function:
    """Hermite-Simpson (separated) on one interval of duration h: the midpoint's interpolation and
    Simpson's quadrature of q' = v, v' = a; the q rows corrected along the pinned feet's normals by
    h J_c(q_m)^T gamma (:data:`PIN_SLACKS` per foot)."""
    w0, wm, w1, h = ca.SX.sym("w0", L.block), ca.SX.sym("wm", L.block), ca.SX.sym("w1", L.block), ca.SX.sym("h")
    n = 2 * L.contacts
    g = ca.SX.sym("gamma", L.pin_slacks)  # scaled: physical = PIN_SLACK_SCALE * g
    gamma = PIN_SLACK_SCALE * g
    q0, v0, a0 = w0[L.q], w0[L.v], A_SCALE * w0[L.a]
    qm, vm, am = wm[L.q], wm[L.v], A_SCALE * wm[L.a]
    q1, v1, a1 = w1[L.q], w1[L.v], A_SCALE * w1[L.a]
    J1T = _pinned_jacobian(dyn, qm, L.contacts).T
    out = ca.vertcat(qm - (q0 + q1) / 2 - h / 8 * (v0 - v1) - h * J1T @ gamma[0:n],
                     vm - (v0 + v1) / 2 - h / 8 * (a0 - a1),
                     q1 - q0 - h / 6 * (v0 + 4 * vm + v1) - h * J1T @ gamma[n : 2 * n],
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


def double_impact_function(config: ProblemConfig, robot: ErnieModel, dyn: Dynamics) -> ca.Function:
    """The touchdown of leg 2 at q into double support (the stance foot stays): M (v+ - v-) - J_2^T Lambda_2
    - J_1^T Lambda_1 [N s], and both feet at rest after it, [J_2; J_1] v+ [m/s]; Lambda = (Lambda_2, Lambda_1)."""
    nv = robot.nv
    q, vm, vp, Lam, m = ca.SX.sym("q", nv), ca.SX.sym("v_minus", nv), ca.SX.sym("v_plus", nv), ca.SX.sym("Lambda", 4), ca.SX.sym("m")
    mass_matrix, _ = _dynamics_m(config, dyn)
    J = dyn.foot_jacobian(q)
    J2, J1 = J[2 * SWING : 2 * SWING + 2, :], J[2 * STANCE : 2 * STANCE + 2, :]
    out = [mass_matrix(q, m) @ (vp - vm) - J2.T @ Lam[0:2] - J1.T @ Lam[2:4], ca.vertcat(J2 @ vp, J1 @ vp)]
    return ca.Function("double_impact", [q, vm, vp, Lam, m], out, ["q", "v_minus", "v_plus", "Lambda", "m"],
                       ["momentum", "feet_at_rest"])


def liftoff_function(dyn: Dynamics, L: HybridLayout) -> ca.Function:
    """The swing foot's vertical acceleration [m/s^2] at a single-support point: after double support the
    trailing foot (leg 2 once the legs are swapped) starts at rest on the ground, so it lifts off only if
    this is >= 0 with its force gone."""
    w = ca.SX.sym("w", L.block)
    q, v, a = w[L.q], w[L.v], A_SCALE * w[L.a]
    Jz = dyn.foot_jacobian(q)[2 * SWING + 1, :]
    return ca.Function("liftoff", [w], [Jz @ a + ca.jtimes(Jz @ v, q, v)], ["w"], ["swing_acceleration"])


# -- assembly ------------------------------------------------------------------------------
def _block_bounds(config: ProblemConfig, robot: ErnieModel, L: HybridLayout, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Table I's variable bounds at n collocation points of a phase of layout L, in the decision variables' units."""
    lb, ub = np.full((n, L.block), -np.inf), np.full((n, L.block), np.inf)
    iz, ip = robot.index("z_h"), robot.index("pitch")
    lb[:, iz], ub[:, iz] = config.hip_height_min, config.hip_height_max
    lb[:, ip], ub[:, ip] = -config.pitch_max, config.pitch_max
    for side in ("left", "right"):
        k, j = robot.index(f"{side}_knee"), robot.index(f"{side}_hip")
        lb[:, k], ub[:, k] = math.radians(config.knee_flex), math.pi
        for joint in (j, k):
            lb[:, L.nv + joint], ub[:, L.nv + joint] = -config.joint_rate_max, config.joint_rate_max
    umax = motor_constants(config, robot).torque_max
    lb[:, L.u], ub[:, L.u] = -umax / U_SCALE, umax / U_SCALE
    lb[:, L.lam.start + 1 : L.lam.stop : 2] = 0.0  # (5) lam_z >= 0 (the floor (7) is a constraint)
    lb[:, L.s] = 0.0
    if robot.has_wheel:
        iw = robot.index("wheel")
        lb[:, L.nv + iw], ub[:, L.nv + iw] = -config.wheel_rate_max, config.wheel_rate_max
    return lb, ub


def _bounds(config: ProblemConfig, robot: ErnieModel, L: HybridLayout) -> tuple[np.ndarray, np.ndarray]:
    """Table I's variable bounds at every collocation point, the impulse's and h's, in the decision variables' units."""
    D, sec = L.double(), L.sections()
    lb, ub = np.full(L.size(), -np.inf), np.full(L.size(), np.inf)
    ls, us = _block_bounds(config, robot, L, 2 * config.N + 1)
    ls[0, robot.index("x_h")] = us[0, robot.index("x_h")] = 0.0  # x is translation invariant: pin the start
    if robot.has_wheel:
        ls[0, robot.index("wheel")] = us[0, robot.index("wheel")] = 0.0  # the wheel angle is cyclic
    lb[sec["single"]], ub[sec["single"]] = ls.ravel(), us.ravel()
    if D is not None:
        ld, ud = _block_bounds(config, robot, D, 2 * D.intervals + 1)
        lb[sec["double"]], ub[sec["double"]] = ld.ravel(), ud.ravel()
    lb[sec["impulse"].start + 1 : sec["impulse"].stop : 2] = 0.0  # the impulses' normal parts Lambda_z >= 0
    for name in ("h", "h_double"):
        lb[sec[name]], ub[sec[name]] = config.h_min / H_SCALE, config.h_max / H_SCALE
    return lb, ub


def build_hybrid_transcription(config: ProblemConfig, robot: ErnieModel, dyn: Dynamics) -> HybridTranscription:
    """Build the hybrid NLP of ``config``: ``config.N`` Hermite-Simpson intervals of single support (and
    ``config.double_support`` of double support); ``config.h_min`` and ``config.h_max`` bound one interval's duration [s]."""
    check_hybrid_config(config)
    N, L = config.N, hybrid_layout(config, robot)
    sec = L.sections()
    X = ca.MX.sym("x", L.size())
    p = ca.MX.sym("p", len(PARAMETERS))
    W = ca.reshape(X[sec["single"]], L.block, 2 * N + 1)
    v_plus, impulse = X[sec["v_plus"]], IMPULSE_SCALE * X[sec["impulse"]]
    gamma = ca.reshape(X[sec["pin_slack"]], PIN_SLACKS, N)  # the pin's slacks, scaled, an interval a column
    h = H_SCALE * X[sec["h"]]
    asm = Assembly(X, p, DERIVATIVE_OPTIONS)  # the maps, and the chain rule through them for the NLP's derivatives
    Pt = asm.map(point_function(config, robot, dyn, L), 2 * N + 1, w=W, c=p[3:])
    E = h / 6.0 * ca.mtimes(Pt["power"], ca.DM(simpson_weights(N, config.mesh_grading)))  # Simpson's rule [J]
    parts, T = _phase(config, dyn, L, W, h, gamma, Pt, asm), N * h
    if L.double() is None:
        parts += _impact(config, robot, dyn, L, W, v_plus, impulse, p, asm)
        q_end, v_end = W[L.q, -1], v_plus
    else:
        ds = _double_support(config, robot, dyn, L, X, W, v_plus, impulse, p, asm)
        parts, E, T = parts + ds["parts"], E + ds["energy"], T + ds["duration"]
        q_end, v_end = ds["q_end"], ds["v_end"]
    ix = robot.index("x_h")
    d_s = q_end[ix] - W[ix, 0]
    g, groups, lbg, ubg = stack_groups(parts + _periodicity(robot, L, W, q_end, v_end) + progress(config, d_s, T, p[1]))
    cet = cost_of_transport_of(config, robot, E, d_s, p)
    f = OBJECTIVE_SCALE * cet
    nlp = asm.nlp(f, g)
    cet_real, E_real = asm.real(cet, E)
    functions = {"g": ca.Function("g", [X, p], [nlp["g"]]), "cost_of_transport": ca.Function("cost_of_transport", [X, p], [cet_real]),
                 "energy": ca.Function("energy", [X, p], [E_real])}
    lbx, ubx = _bounds(config, robot, L)
    return HybridTranscription(config, robot, dyn, mode_of(config), L, nlp, lbx, ubx, lbg, ubg, groups, functions)


def _pin_parts(prefix: str, foot, Pt, points: int) -> list:
    """The pin of a phase's feet: acceleration level at its first point, position (relative to the first
    point) and velocity level at every other (see :data:`PIN_SLACKS`)."""
    return [(f"{prefix}acceleration", Pt["stance_acceleration"][:, 0], 0.0, 0.0),
            (f"{prefix}position", foot[:, 1:] - ca.repmat(foot[:, 0], 1, points - 1), 0.0, 0.0),
            (f"{prefix}velocity", Pt["stance_velocity"][:, 1:], 0.0, 0.0)]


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
        *_pin_parts("stance_", foot, Pt, 2 * N + 1),
        ("friction_cone", Pt["cone"], 0.0, np.inf),
        ("min_normal_force", Pt["normal"], config.lambda_min, np.inf),
        ("swing_clearance", Pt["feet"][2 * SWING + 1, :], clearance, np.inf),
        ("touchdown", Pt["feet"][2 * SWING + 1, -1], 0.0, 0.0),
        ("thigh_angle", Pt["thigh"], -config.limb_angle_max, config.limb_angle_max),
        ("shank_angle", Pt["shank"], -config.limb_angle_max, config.limb_angle_max),
    ]
    return parts + ([("energy_split", Pt["slack"], 0.0, np.inf)] if L.ns else [])


def _double_support(config: ProblemConfig, robot: ErnieModel, dyn: Dynamics, L: HybridLayout, X, W, v_plus, impulse, p,
                    asm: Assembly) -> dict:
    """The touchdown into double support, the double-support phase and the trailing foot's lift-off: the
    constraint parts, the phase's energy [J] and duration [s], and its last state."""
    D, sec = L.double(), L.sections()
    n = 2 * D.intervals + 1
    Wd = ca.reshape(X[sec["double"]], D.block, n)
    gamma = ca.reshape(X[sec["pin_slack_double"]], D.pin_slacks, D.intervals)
    h = H_SCALE * X[sec["h_double"]]
    Pt = asm.map(point_function(config, robot, dyn, D), n, w=Wd, c=p[3:])
    imp = asm.map(double_impact_function(config, robot, dyn), 1, q=W[L.q, -1], v_minus=W[L.v, -1], v_plus=v_plus, Lambda=impulse,
                  m=p[PARAMETERS.index("added_mass")])
    defects = asm.map(interval_function(dyn, D), D.intervals, w0=Wd[:, 0:-1:2], wm=Wd[:, 1::2], w1=Wd[:, 2::2],
                      h=ca.repmat(h, 1, D.intervals), gamma=gamma)["defect"]
    feet = ca.vertcat(Pt["feet"][2 * STANCE : 2 * STANCE + 2, :], Pt["feet"][2 * SWING : 2 * SWING + 2, :])
    mu = p[PARAMETERS.index("mu")]
    lift = asm.map(liftoff_function(dyn, L), 1, w=W[:, 0])["swing_acceleration"]
    parts = [
        ("impact_momentum", imp["momentum"], 0.0, 0.0),
        ("impact_feet_at_rest", imp["feet_at_rest"], 0.0, 0.0),
        ("impact_friction_cone", ca.vertcat(C.friction_cone(impulse[0], impulse[1], mu), C.friction_cone(impulse[2], impulse[3], mu)), 0.0, np.inf),
        ("double_support_start", ca.vertcat(Wd[D.q, 0] - W[L.q, -1], Wd[D.v, 0] - v_plus), 0.0, 0.0),
        ("double_support_collocation", defects, 0.0, 0.0),
        ("double_support_dynamics", Pt["dynamics"], 0.0, 0.0),
        *_pin_parts("double_support_pin_", feet, Pt, n),
        ("double_support_friction_cone", Pt["cone"], 0.0, np.inf),
        ("double_support_min_normal_force", Pt["normal"], config.lambda_min, np.inf),
        ("double_support_thigh_angle", Pt["thigh"], -config.limb_angle_max, config.limb_angle_max),
        ("double_support_shank_angle", Pt["shank"], -config.limb_angle_max, config.limb_angle_max),
        ("liftoff", lift, 0.0, np.inf),
    ] + ([("double_support_energy_split", Pt["slack"], 0.0, np.inf)] if D.ns else [])
    energy = h / 6.0 * ca.mtimes(Pt["power"], ca.DM(simpson_weights(D.intervals)))
    return {"parts": parts, "energy": energy, "duration": D.intervals * h, "q_end": Wd[D.q, -1], "v_end": Wd[D.v, -1]}


def _impact(config: ProblemConfig, robot: ErnieModel, dyn: Dynamics, L: HybridLayout, W, v_plus, impulse, p, asm: Assembly) -> list:
    """The rigid, perfectly plastic touchdown into single support on the new stance foot."""
    imp = asm.map(impact_function(config, robot, dyn), 1, q=W[L.q, -1], v_minus=W[L.v, -1], v_plus=v_plus, Lambda=impulse,
                  m=p[PARAMETERS.index("added_mass")])
    return [
        ("impact_momentum", imp["momentum"], 0.0, 0.0),
        ("impact_new_stance_at_rest", imp["new_stance_velocity"], 0.0, 0.0),
        ("impact_old_stance_lifts", imp["old_stance_lift"], 0.0, np.inf),
        ("impact_friction_cone", C.friction_cone(impulse[0], impulse[1], p[PARAMETERS.index("mu")]), 0.0, np.inf),
    ]


def _periodicity(robot: ErnieModel, L: HybridLayout, W, q_end, v_end) -> list:
    """The leg swap into periodicity from the half step's last state (but x_h and the wheel angle)."""
    P = robot.swap_legs()
    skip = {robot.index("x_h")} | ({robot.index("wheel")} if robot.has_wheel else set())
    keep = [j for j in range(L.nv) if j not in skip]
    dq = W[L.q, 0] - ca.DM(P) @ q_end
    return [("periodicity", ca.vertcat(dq[keep], W[L.v, 0] - ca.DM(P) @ v_end), 0.0, 0.0)]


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


def touchdown_split(result: GaitResult, threshold: float = 1.0) -> tuple[float, int | None]:
    """Where ``result``'s double support begins: (the touchdown's time [s], the index of the first point of
    double support), or (its duration, None) without double support at the end of its half step. A hybrid
    gait's phases are in its ``impact``; a contact-implicit gait's double support is the run of waypoints
    before N that load the swing foot, its touchdown half an interval before the first of them."""
    if result.impact is not None:
        if "phases" not in result.impact:
            return result.duration, None
        n = int(result.impact["phases"][0])
        return float(result.t[n] - result.t[0]), n
    lz = result.lam[:, result.contact_names.index("right_foot_z")]
    loaded = lz[1:-1] > threshold
    if not loaded.any() or not loaded[-1]:  # none, or not a run up to the touchdown waypoint
        return result.duration, None
    k = len(loaded) - int(np.argmin(loaded[::-1])) + 1 if not loaded.all() else 1  # loaded[j] is waypoint j + 1
    return float(result.t[k] - result.h / 2 - result.t[0]), k


def _sample(result: GaitResult, t: np.ndarray, rows: slice, robot: ErnieModel) -> dict[str, np.ndarray]:
    """``result``'s q, v, a, u and both feet's forces (stance x, z, then swing x, z) at the times t [s] of one
    phase, from its points ``rows`` only (so that no interpolation crosses the impact's velocity jump).

    From a hybrid gait its points interpolated; from a contact-implicit one q interpolated, v and a its finite
    differences on t, the torques and forces taken at the middle of the backward-Euler interval they act over."""
    names = ("left_foot_x", "left_foot_z", "right_foot_x", "right_foot_z")
    lam_src = result.lam[:, [result.contact_names.index(n) for n in names]]
    hybrid = result.impact is not None
    t_src = result.t - result.t[0]
    t_force = t_src if hybrid else np.concatenate([[0.0], t_src[1:] - result.h / 2])
    u_src, lam_src = (result.u, lam_src) if hybrid else (np.vstack([result.u[1], result.u[1:]]), np.vstack([lam_src[1], lam_src[1:]]))

    def at(times, src):
        return np.column_stack([np.interp(t, times[rows], src[rows, j]) for j in range(src.shape[1])])

    out = {"q": at(t_src, result.q), "u": at(t_force, u_src), "lam": at(t_force, lam_src)}
    if hybrid:
        out["v"], out["a"] = at(t_src, result.v), at(t_src, result.impact["a"])
    else:
        out["v"] = np.gradient(out["q"], t, axis=0, edge_order=2)
        out["a"] = np.gradient(out["v"], t, axis=0, edge_order=2)
    return out


def _constructed_double_support(robot: ErnieModel, q_td: np.ndarray, v_plus: np.ndarray, t: np.ndarray) -> dict[str, np.ndarray]:
    """A double-support phase for a source without one: from the touchdown's configuration q_td, the velocity
    after the impact projected onto the motions that keep both feet at rest, held for the times t [s] (from 0);
    torques and forces by least squares from the dynamics at a = 0."""
    M, J1 = _pinned_matrices(robot, q_td, STANCE)
    J2 = _pinned_matrices(robot, q_td, SWING)[1]
    Jc = np.vstack([J1, J2])
    v0 = v_plus - np.linalg.pinv(Jc) @ (Jc @ v_plus)  # onto the null space of both feet's Jacobians
    q = q_td + np.outer(t, v0)
    b = pin.nonLinearEffects(robot.model, robot.model.createData(), robot.to_pinocchio_q(q_td), v0)
    ul = np.linalg.lstsq(np.hstack([robot.B, Jc.T]), b, rcond=None)[0]
    n = len(t)
    return {"q": q, "v": np.tile(v0, (n, 1)), "a": np.zeros((n, robot.nv)), "u": np.tile(ul[: robot.nu], (n, 1)),
            "lam": np.tile(ul[robot.nu :], (n, 1))}


def hybrid_seed(result: GaitResult, config: ProblemConfig, robot: ErnieModel) -> Seed:
    """``result``'s motion resampled onto the collocation points of ``config``'s grid and phases.

    From a hybrid gait of the same grid and phases its points, v+, impulse and slacks as they are; otherwise
    each phase from the source's matching span (:func:`_sample`): with double support wanted and the source
    without it, a short one constructed after its touchdown (:func:`_constructed_double_support`). When none is
    wanted, a contact-implicit source's double support is ignored (the single-support phase spans its half step) and
    a hybrid source's single-support phase is taken alone. The
    velocity after the impact from periodicity (single support) or the double-support phase's start, the
    impulse by least squares from the impact's momentum balance.
    """
    T, (t_td, k) = result.duration, touchdown_split(result)
    same = _same_grid(result, config)
    Nd = config.double_support
    own_phases = k is not None and result.impact is not None  # a hybrid source with double support: its phases' rows
    t_s = (t_td if (Nd and k is not None) or own_phases else T) * mesh(config.N, config.mesh_grading)[1]
    single = _sample(result, t_s, slice(0, k) if own_phases else slice(None), robot)
    phases, h_d = [single], None
    if Nd:
        h_d = (T - t_td) / Nd if k is not None else config.h_min
        t_d = h_d * np.arange(2 * Nd + 1) / 2.0
        rows = slice(k, None) if own_phases else slice(None)
        phases.append(_sample(result, t_td + t_d, rows, robot) if k is not None
                      else _constructed_double_support(robot, single["q"][-1], _impact_velocity(result, single, robot), t_d))
    z = {name: np.vstack([ph[name] for ph in phases]) for name in ("q", "v", "a", "u", "lam")}
    z["lam"][:, 1] = np.maximum(z["lam"][:, 1], config.lambda_min)
    if not Nd:
        z["lam"] = z["lam"][:, :2]
    else:
        n = 2 * config.N + 1
        z["lam"][:n, 2:] = 0.0
        z["lam"][n:, 3] = np.maximum(z["lam"][n:, 3], config.lambda_min)
    v_plus, impulse = _seed_impact(result, config, robot, z, same)
    pin_slack = result.impact["pin_slack"] if same and "pin_slack" in result.impact else None
    pin_slack_double = result.impact.get("pin_slack_double") if same else None
    return Seed(z["q"], z["v"], z["u"], z["lam"], t_s[-1] / config.N, f"refined:{result.config.transcription}:{result.config.key()}",
                NEIGHBOUR, a=z["a"], v_plus=v_plus, impulse=impulse, pin_slack=pin_slack, h_double=h_d,
                pin_slack_double=pin_slack_double)


def _impact_velocity(result: GaitResult, single: dict, robot: ErnieModel) -> np.ndarray:
    """The source's velocity just after its touchdown: a hybrid gait's v+, else from periodicity (v(0) = P v+)."""
    if result.impact is not None:
        return np.asarray(result.impact["v_plus"], dtype=float)
    return robot.swap_legs() @ single["v"][0]


def _seed_impact(result: GaitResult, config: ProblemConfig, robot: ErnieModel, z: dict, same: bool) -> tuple[np.ndarray, np.ndarray]:
    """The seed's velocity after the impact and its impulse (the touched-down foot's, then with double support
    the stance foot's): a same-grid hybrid source's as they are, else v+ from periodicity or the double-support
    phase's start and the impulse by least squares from the momentum balance."""
    n = 2 * config.N + 1
    if same:
        imp = [result.impact["impulse"]] + ([result.impact["stance_impulse"]] if config.double_support else [])
        return np.asarray(result.impact["v_plus"], dtype=float), np.concatenate(imp)
    v_plus = z["v"][n] if config.double_support else robot.swap_legs() @ z["v"][0]  # P an involution
    M, J2 = _pinned_matrices(robot, z["q"][n - 1], SWING)
    J = J2 if not config.double_support else np.vstack([J2, _pinned_matrices(robot, z["q"][n - 1], STANCE)[1]])
    impulse = np.linalg.lstsq(J.T, M @ (v_plus - z["v"][n - 1]), rcond=None)[0]
    impulse[1::2] = np.maximum(impulse[1::2], 0.0)
    return v_plus, impulse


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


def hybrid_energy(config: ProblemConfig, robot: ErnieModel, u: np.ndarray, v: np.ndarray, h: float,
                  h_double: float | None = None) -> tuple[float, np.ndarray]:
    """E [J] and per motor: eqs. (12)-(13) with the sharp switch at the points, Simpson's rule on each phase."""
    m = motor_constants(config, robot)
    power = motor_power(u, v @ robot.B, m.resistive, m.eta_pos, m.eta_neg, None)  # (points, nu) [W]
    per_motor = point_weights(config, h, h_double) @ power
    return float(per_motor.sum()), per_motor


def point_weights(config: ProblemConfig, h: float, h_double: float | None = None) -> np.ndarray:
    """Simpson's weights [s] of a hybrid gait's points, each phase on its own intervals: h the single-support phase's
    interval (T_s / N; the points' spacing is half of it), h_double the double-support phase's."""
    weights = h / 6.0 * simpson_weights(config.N, config.mesh_grading)
    if not config.double_support:
        return weights
    return np.concatenate([weights, h_double / 6.0 * simpson_weights(config.double_support)])
