"""The contact-implicit transcription (Posa and Tedrake) of one half step.

Decision variables, per waypoint i = 1..N, one block: q_i, v_i (nv each), u_i (nu), lam_i (6, see
:data:`CONTACT_NAMES`) and, with the exact energy split, one slack s_i per motor whose eta_pos >
eta_neg; then one time step h. They are the variables IPOPT iterates on, scaled (:class:`Layout`:
torques in 0.3 N m, forces in 100 N, h in 10 ms). The NLP's parameters are the complementarity
relaxation eps, the fixed normalized speed or step length, and the eta-blend width, so one built
NLP serves a whole homotopy and a whole sweep along speed or step length.

The NLP is a CasADi MX graph over small SX functions (of a waypoint, of an interval, of a waypoint's
slip), mapped over the grid; its Jacobian and Hessian are assembled from theirs
(:mod:`~ernie_rws.transcription.assembly`), so its derivatives and its generated C code stay the size of
one waypoint (:mod:`ernie_rws.codegen`). Each constraint group has its own builder below, in the
order of the constraint vector.

Leg 1 (the stance leg of the half step) is the left leg. Waypoint 1 is just after the transfer of
support; waypoint N equals waypoint 1 with the legs swapped (periodicity).

Waypoint 1's own rows are not stated (issue 41): under the periodicity (q_N = P q_1, v_N = P v_1 but x_h
and the wheel angle, u_1 = P u_N, lam_1 = P lam_N) its friction cone, normal force, foot heights, swing
clearance (c(0) = c(1) = 0), complementarity products (eq. (10)'s slip, whose predecessor is waypoint N-1
through the leg swap, included) and limb angles repeat waypoint N's with the legs swapped. Stated twice
they make the active constraints' Jacobian rank deficient (LICQ fails; IPOPT regularizes): measured by the
developers at N = 60, 140 instead of 182 iterations for the wheel. ``build_transcription(...,
duplicates=True)`` builds the full form with them (the tests show that the optimum without them
satisfies every row of it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import casadi as ca
import numpy as np

from ..config import RATE_RULES, ProblemConfig, TranscriptionKind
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
    MOMENTUM_SCALE,
    NLP,
    OBJECTIVE_SCALE,
    PARAMETERS,
    S_SCALE,
    SLACK_SCALE,
    U_SCALE,
    StageKind,
    cost_of_transport_of,
    mode_of,
    progress,
    stack_groups,
)
from .energy import WHEEL_JOINT_NAME, eta_blend, gait_energy, motor_constants, motor_rates, motor_reductions
from .seeds import FEASIBLE, Seed, Start, pendulum_seed, seed_from_result


@dataclass(frozen=True)
class Layout:
    """Where each quantity sits in a waypoint's block, and its scale (physical = scale * variable)."""

    nv: int
    nu: int
    nl: int
    ns: int  # energy-split slacks per waypoint
    slack_motors: tuple[int, ...]  # the motor of each slack

    @property
    def block(self) -> int:
        return 2 * self.nv + self.nu + self.nl + self.ns

    @property
    def q(self) -> slice:
        return slice(0, self.nv)

    @property
    def v(self) -> slice:
        return slice(self.nv, 2 * self.nv)

    @property
    def u(self) -> slice:
        return slice(2 * self.nv, 2 * self.nv + self.nu)

    @property
    def lam(self) -> slice:
        return slice(2 * self.nv + self.nu, 2 * self.nv + self.nu + self.nl)

    @property
    def s(self) -> slice:
        return slice(2 * self.nv + self.nu + self.nl, self.block)

    def scales(self) -> np.ndarray:
        """Physical = scales * variable, for one block."""
        d = np.ones(self.block)
        d[self.u], d[self.lam], d[self.s] = U_SCALE, LAM_SCALE, S_SCALE
        return d


@dataclass
class ContactImplicitTranscription(NLP):
    """The contact-implicit NLP of one problem structure, with bounds, parameters and (un)packing.

    Its solve is a homotopy on the complementarity relaxation eps (measured; ``benchmarks/solve.py``):

    - from a constructed seed (:data:`~ernie_rws.transcription.seeds.Start.COLD`, the built-in pendulum seed
      or a wheel-kick seed): eps = 0.1, then 1e-4, then the final stage at 0.9 tol, each stage after the first
      warm started with the previous primal and dual solution;
    - from a neighbouring optimum with its IPOPT multipliers (same layout): eps = 1e-4, then the final stage,
      as a primal-dual warm start with a small barrier parameter; if that fails, the primal plan;
    - from a neighbouring optimum without multipliers: eps = 1e-3, then the final stage.
    """

    LAYOUT: ClassVar[type] = Layout
    NUMERIC_FUNCTIONS: ClassVar[tuple[str, ...]] = ("cost_of_transport", "complementarity")
    KIND: ClassVar[TranscriptionKind] = TranscriptionKind.CONTACT_IMPLICIT
    HOMOTOPY: ClassVar[dict] = {  # eps of the homotopy stages before the final one, by start
        Start.COLD: (1e-1, 1e-4),  # measured (N = 60, three variants): 157-203 iterations against 177-219 with (1e-1, 1e-3)
        Start.NEIGHBOUR: (1e-3,),
        # a neighbouring optimum with its multipliers. Measured (issue 21; benchmarks/solve.py, from the optimum at
        # v* 0.20 to 0.18; base, point mass, wheel): 58, 80, 60 iterations at eps 1e-4 against 60, 116, 87 at 1e-5;
        # straight to the final stage: 100 (wheel); a 20-point speed chain (base): 1087 iterations against 1405,
        # every point converged under both
        Start.DUAL: (1e-4,),
        # a feasible point with its multipliers: kept at 1e-5 (a wider relaxation can leave the point's basin, see below)
        Start.DUAL_FEASIBLE: (1e-5,),
        # straight to the final stage. Measured (10 kg wheel, eta_neg 1, v* 0.18, w_i = v_i, from the eta_neg
        # 0.5 optimum at 0.08699): 37 iterations to 0.08637; the neighbour plan's eps 1e-3 stage reopened the
        # problem and ended at 0.08853, above the point it started from
        Start.FEASIBLE: (),
    }
    FIRST_STAGE: ClassVar[dict] = {Start.COLD: StageKind.COLD, Start.NEIGHBOUR: StageKind.NEIGHBOUR,
                                   Start.FEASIBLE: StageKind.FEASIBLE, Start.DUAL: StageKind.FINAL,
                                   Start.DUAL_FEASIBLE: StageKind.FINAL}
    MAX_RETRIES: ClassVar[int] = 2  # resume a stalled stage, or repeat a failed one from the last converged point
    PRIMAL_FALLBACK: ClassVar[tuple] = (Start.DUAL, Start.DUAL_FEASIBLE, Start.FEASIBLE)
    BUILT_IN_SEED: ClassVar[bool] = True
    EAGER_STAGES: ClassVar[tuple] = (StageKind.COLD, StageKind.WARM, StageKind.FINAL)  # IPOPT instances built with the solver

    @classmethod
    def build(cls, config: ProblemConfig, robot: ErnieModel, dyn: Dynamics) -> ContactImplicitTranscription:
        return build_transcription(config, robot, dyn)

    @classmethod
    def check(cls, config: ProblemConfig) -> None:
        if config.double_support:
            raise ConfigError("double_support", config.double_support, "0 for the contact-implicit transcription (it finds its "
                              "contact sequence itself); a double-support phase is the hybrid transcription's")

    @classmethod
    def point_count(cls, config: ProblemConfig) -> int:
        return config.N

    @classmethod
    def intervals(cls, config: ProblemConfig) -> int:
        return config.N - 1

    @classmethod
    def describe(cls, config: ProblemConfig) -> str:
        return f"{config.rate_rule} rates, {config.energy} energy"

    def seed(self, source, config: ProblemConfig) -> Seed:
        """The built-in pendulum seed (None), a warm start from a gait (its duals where the layout fits), or ``source``."""
        if source is None:
            return pendulum_seed(config, self.robot)
        return source if isinstance(source, Seed) else seed_from_result(source, config, self.robot)

    def pack_seed(self, seed: Seed) -> np.ndarray:
        return self.pack(seed.q, seed.v, seed.u, seed.lam, seed.h)

    def as_seed(self, x: np.ndarray, label: str, start: Start = FEASIBLE) -> Seed:
        d = self.unpack(x)
        return Seed(d["q"], d["v"], d["u"], d["lam"], float(d["h"]), label, start)

    def gait_fields(self, x: np.ndarray, p: np.ndarray, config: ProblemConfig) -> dict:
        """The optimum's trajectories at the N waypoints, E and c_et under the configuration's rate rule (and
        both rules, and the eta blend's), the complementarity residual."""
        x = self.project(x)
        z, robot = self.unpack(x), self.robot
        m = motor_constants(config, robot)
        by_rule = {rule: gait_energy(z["u"], z["v"], z["h"], robot.B, m.resistive, m.eta_pos, m.eta_neg, None, rule)
                   for rule in RATE_RULES}
        energy, per_motor = by_rule[config.rate_rule]
        energy_smooth, _ = gait_energy(z["u"], z["v"], z["h"], robot.B, m.resistive, m.eta_pos, m.eta_neg, config.eta_band,
                                       config.rate_rule)
        d_s = z["q"][-1, robot.index("x_h")] - z["q"][0, robot.index("x_h")]
        return dict(t=np.arange(config.N) * z["h"], q=z["q"], v=z["v"], u=z["u"], lam=z["lam"], contact_names=C.CONTACT_NAMES,
                    foot_frames=FOOT_FRAMES, complementarity_residual=float(self.functions["complementarity"](x, p)),
                    violations=self.violations(x, p), energy=energy, energy_per_motor=per_motor,
                    cost_of_transport=cost_of_transport(energy, robot.total_mass, d_s) if d_s > 0 else math.nan,
                    cost_of_transport_smooth=cost_of_transport(energy_smooth, robot.total_mass, d_s) if d_s > 0 else math.nan,
                    energy_by_rule={rule: e for rule, (e, _) in by_rule.items()})

    # layout ------------------------------------------------------------------------------
    @property
    def N(self) -> int:
        return self.config.N

    @property
    def block(self) -> int:
        return self.layout.block

    def pack(self, q, v, u, lam, h, s=None) -> np.ndarray:
        """Physical trajectories (time along axis 0) to the decision vector.

        The split's slacks default to max(u w, 0), their value at any optimum (0 at waypoint 1).
        """
        L = self.layout
        q, v, u, lam = (np.asarray(a, dtype=float) for a in (q, v, u, lam))
        if s is None:
            s = np.zeros((self.N, L.ns))
            if L.ns:
                mech = u[1:] * motor_rates(v, self.robot.B, self.config.rate_rule)
                s[1:] = np.maximum(mech[:, list(L.slack_motors)], 0.0)
        blocks = np.hstack([q, v, u, lam, np.asarray(s, dtype=float).reshape(self.N, L.ns)]) / L.scales()
        return np.concatenate([blocks.ravel(), [h / H_SCALE]])

    def unpack(self, x) -> dict[str, np.ndarray | float]:
        L = self.layout
        x = np.asarray(x, dtype=float).ravel()
        blocks = x[:-1].reshape(self.N, L.block) * L.scales()
        out = {name: blocks[:, getattr(L, name)].copy() for name in ("q", "v", "u", "lam", "s")}
        out["h"] = float(x[-1] * H_SCALE)
        return out

    def project(self, x: np.ndarray) -> np.ndarray:
        """x with its rates, torques, contact variables and slacks projected onto their bounds.

        IPOPT relaxes every bound by 1e-8 in scaled units (``bound_relax_factor``; keeping it at 0
        makes the last stage stall), so a knee-stop torque pinned at its bound can end at -1e-6 N m.
        These variables do not enter the foot positions, so projecting them only moves the
        complementarity products towards zero. A knee-stop torque acts on its knee like the knee
        motor: its deficit is moved into the motor torque, which leaves eq. (4) unchanged. The
        positions and h are left alone (1e-8 rad moves a slip product by ~1e-4).
        """
        L, robot = self.layout, self.robot
        lb, ub = self.lbx[:-1].reshape(self.N, L.block), self.ubx[:-1].reshape(self.N, L.block)
        blocks = x[:-1].reshape(self.N, L.block).copy()
        for stop, knee in (("left_knee_stop", "left_knee"), ("right_knee_stop", "right_knee")):
            if knee in robot.actuator_names:
                col = L.lam.start + C.CONTACT_NAMES.index(stop)
                act = L.u.start + robot.actuator_names.index(knee)
                deficit = np.minimum(blocks[:, col] - lb[:, col], 0.0) * LAM_SCALE  # [N m] <= 0
                blocks[:, act] += deficit / U_SCALE
        for sl in (L.v, L.u, L.lam, L.s):
            blocks[:, sl] = np.clip(blocks[:, sl], lb[:, sl], ub[:, sl])
        return np.concatenate([blocks.ravel(), x[-1:]])


def layout_of(config: ProblemConfig, robot: ErnieModel) -> Layout:
    """The block layout: a split slack for every motor whose eta_pos > eta_neg (none with the blend)."""
    motors = motor_constants(config, robot)
    slack = tuple(k for k in range(robot.nu) if config.energy == "split" and motors.eta_pos - motors.eta_neg[k] > 0.0)
    return Layout(robot.nv, robot.nu, len(C.CONTACT_NAMES), len(slack), slack)


# -- the two functions the grid maps -------------------------------------------------------
def _split(L: Layout, w):
    return w[L.q], w[L.v], U_SCALE * w[L.u], LAM_SCALE * w[L.lam], S_SCALE * w[L.s]


def waypoint_function(config: ProblemConfig, robot: ErnieModel, dyn: Dynamics, L: Layout) -> ca.Function:
    """Everything of one waypoint: feet, friction cone (6), normal force (7), the height (9) and knee
    complementarity products, the absolute thigh and shank angles (Table I)."""
    w, mu = ca.SX.sym("w", L.block), ca.SX.sym("mu")
    q, _, _, lam, _ = _split(L, w)
    ip = robot.index("pitch")
    hips = (robot.index("left_hip"), robot.index("right_hip"))
    knees = (robot.index("left_knee"), robot.index("right_knee"))
    feet = dyn.foot_position(q)  # [xL, zL, xR, zR]
    cone = ca.vertcat(C.friction_cone(lam[0], lam[1], mu), C.friction_cone(lam[2], lam[3], mu))
    thigh = ca.vertcat(*[q[ip] + q[j] for j in hips])
    shank = ca.vertcat(*[q[ip] + q[j] + q[k] for j, k in zip(hips, knees)])
    out = {"feet": feet, "cone": cone, "normal": lam[1] + lam[3],
           "comp_height": ca.vertcat(feet[1] * lam[1], feet[3] * lam[3]),
           "comp_knee": ca.vertcat(q[knees[0]] * lam[4], q[knees[1]] * lam[5]),
           "thigh": thigh, "shank": shank}
    return ca.Function("waypoint", [w, mu], list(out.values()), ["w", "mu"], list(out.keys()), DERIVATIVE_OPTIONS)


def interval_function(config: ProblemConfig, robot: ErnieModel, dyn: Dynamics, L: Layout) -> ca.Function:
    """Everything of interval i = 2..N (waypoints i-1, i): backward-Euler dynamics (3)-(4), the
    motor power of eqs. (12)-(14) [W] and the split's slack constraints.

    ``c``: the constants of :data:`PARAMETERS` from ``added_mass`` on. The added mass enters through
    the mass-parametric dynamics (:func:`~ernie_rws.dynamics.functions.build_mass_dynamics`).
    """
    w_prev, w = ca.SX.sym("w_prev", L.block), ca.SX.sym("w", L.block)
    h, delta, c = ca.SX.sym("h"), ca.SX.sym("delta"), ca.SX.sym("c", len(PARAMETERS) - 3)
    added_mass, _, ra_over_kt2, eta_pos, eta_neg_limbs, eta_neg_wheel = (c[k] for k in range(c.shape[0]))
    q0, v0, _, _, _ = _split(L, w_prev)
    q, v, u, lam, s = _split(L, w)
    knees = (robot.index("left_knee"), robot.index("right_knee"))
    RT = C.contact_jacobian_T(dyn.foot_jacobian(q), knees, L.nv)
    pos = C.backward_euler_position(q, q0, v, h)
    if config.robot == "base":
        M, b = dyn.mass_matrix(q), dyn.bias(q, v)
    else:
        md = build_mass_dynamics(config, dyn.backend)
        M, b = md.mass_matrix(q, added_mass), md.bias(q, v, added_mass)
    mom = MOMENTUM_SCALE * C.backward_euler_momentum(M, b, v, v0, h, robot.B, u, RT, lam)
    B = ca.DM(robot.B)
    rate = B.T @ ((v0 + v) / 2.0 if config.rate_rule == "trapezoid" else v)  # eq. (14), or w_i = v_i
    resistive = ra_over_kt2 / ca.DM(motor_reductions(config, robot)) ** 2
    eta_neg = ca.vertcat(*[eta_neg_wheel if name == WHEEL_JOINT_NAME else eta_neg_limbs for name in robot.actuator_names])
    mech = u * rate
    if config.energy == "split":  # eq. (13) exactly: eta_neg u w + (eta_pos - eta_neg) max(u w, 0)
        power = ca.sum1(resistive * u * u + eta_neg * mech)
        slack = ca.vertcat(*[(s[j] - mech[k]) * SLACK_SCALE for j, k in enumerate(L.slack_motors)])
        for j, k in enumerate(L.slack_motors):
            power += (eta_pos - eta_neg[k]) * s[j]
    else:  # the paper's C1 blend of eta over |u w| < delta
        power = ca.sum1(resistive * u * u + eta_blend(mech, eta_pos, eta_neg, delta) * mech)
        slack = ca.SX(0, 1)
    out = {"pos": pos, "mom": mom, "power": power, "slack": slack}
    return ca.Function("interval", [w_prev, w, h, delta, c], list(out.values()), ["w_prev", "w", "h", "delta", "c"],
                       list(out.keys()), DERIVATIVE_OPTIONS)


def slip_of_blocks(dyn: Dynamics, L: Layout) -> ca.Function:
    """:func:`slip_function` of a waypoint's block w and its predecessor's configuration q_prev, the
    feet computed here (what the NLP maps: its inputs are then affine in the decision vector)."""
    q_prev, w, h = ca.SX.sym("q_prev", L.nv), ca.SX.sym("w", L.block), ca.SX.sym("h")
    out = slip_function(L)(dyn.foot_position(q_prev), dyn.foot_position(w[L.q]), w, h)
    return ca.Function("slip", [q_prev, w, h], [out], ["q_prev", "w", "h"], ["slip"], DERIVATIVE_OPTIONS)


def slip_function(L: Layout) -> ca.Function:
    """eq. (10)'s products at one waypoint: each foot's displacement rate times its normal force."""
    feet_prev, feet, w, h = ca.SX.sym("feet_prev", 4), ca.SX.sym("feet", 4), ca.SX.sym("w", L.block), ca.SX.sym("h")
    lam = LAM_SCALE * w[L.lam]
    rate = C.foot_displacement_rate(feet, feet_prev, h)
    out = ca.vertcat(*[rate[2 * f + c] * lam[2 * f + 1] for f in range(2) for c in range(2)])
    return ca.Function("slip", [feet_prev, feet, w, h], [out], ["feet_prev", "feet", "w", "h"], ["slip"], DERIVATIVE_OPTIONS)


# -- the constraint groups, in the order of g ---------------------------------------------
@dataclass
class _Grid:
    """The symbols every group builder reads: the blocks as columns, the mapped functions' outputs."""

    config: ProblemConfig
    robot: ErnieModel
    L: Layout
    W: ca.MX  # (block, N)
    h: ca.MX
    eps: ca.MX
    target: ca.MX
    P: dict  # waypoint outputs of waypoints first + 1..N, (n, N - first) each
    Iv: dict  # interval outputs, (n, N - 1) each
    slip: ca.MX  # (4, N - first)
    d_s: ca.MX
    first: int  # 0-based index of the first waypoint whose per-waypoint rows are stated (1: waypoint 1's dropped)


def _dynamics(g: _Grid):
    """eqs. (3)-(4), backward Euler, i = 2..N."""
    return [("dynamics_position", g.Iv["pos"], 0.0, 0.0), ("dynamics_momentum", g.Iv["mom"], 0.0, 0.0)]


def _contact(g: _Grid):
    """(6) friction cone, (7) minimum normal force, (8) foot heights, (11) swing clearance."""
    cfg, N = g.config, g.config.N
    s = np.linspace(0.0, 1.0, N)[g.first :]
    c = C.clearance(s, cfg.clearance_max, cfg.clearance_scale) if cfg.clearance else np.zeros(s.size)
    return [("friction_cone", g.P["cone"], 0.0, np.inf), ("min_normal_force", g.P["normal"], cfg.lambda_min, np.inf),
            ("foot_height", g.P["feet"][1, :], 0.0, np.inf), ("swing_clearance", g.P["feet"][3, :], c, np.inf)]


def _complementarity(g: _Grid):
    """(9)-(10) relaxed: each product <= eps (the homotopy drives eps down); slip on both sides."""
    slip = ca.vec(g.slip)
    return [("complementarity_height", g.P["comp_height"] - g.eps, -np.inf, 0.0),
            ("complementarity_knee", g.P["comp_knee"] - g.eps, -np.inf, 0.0),
            ("complementarity_slip", ca.vertcat(slip - g.eps, -slip - g.eps), -np.inf, 0.0)]


def _limb_angles(g: _Grid):
    """Table I: absolute thigh and shank angles."""
    a = g.config.limb_angle_max
    return [("thigh_angle", g.P["thigh"], -a, a), ("shank_angle", g.P["shank"], -a, a)]


def _periodicity(g: _Grid):
    """Waypoint N = waypoint 1 with the legs swapped, but x_h (advances) and the wheel angle (cyclic)."""
    robot, L, W = g.robot, g.L, g.W
    P = robot.swap_legs()
    P_u = robot.B.T @ P @ robot.B  # actuators follow their joints
    P_lam = np.eye(L.nl)[list(C.SWAP_CONTACTS)]
    first, last = W[:, 0], W[:, -1]
    skip = {robot.index("x_h")} | ({robot.index("wheel")} if robot.has_wheel else set())
    keep = [j for j in range(L.nv) if j not in skip]
    dq = last[L.q] - ca.DM(P) @ first[L.q]
    return [("periodicity", ca.vertcat(dq[keep], last[L.v] - ca.DM(P) @ first[L.v],
                                       U_SCALE * (first[L.u] - ca.DM(P_u) @ last[L.u]),
                                       LAM_SCALE * (first[L.lam] - ca.DM(P_lam) @ last[L.lam])), 0.0, 0.0)]


def _progress(g: _Grid):
    """Forward motion within Table I's step bounds, and the study's fixed speed or step length."""
    return progress(g.config, g.d_s, (g.config.N - 1) * g.h, g.target)


def _energy_split(g: _Grid):
    """The exact split of eq. (13): s >= u w for every slack motor, i = 2..N (s >= 0 is a bound)."""
    return [("energy_split", g.Iv["slack"], 0.0, np.inf)] if g.L.ns else []


GROUPS = (_dynamics, _contact, _complementarity, _limb_angles, _periodicity, _progress, _energy_split)


def _bounds(config: ProblemConfig, robot: ErnieModel, L: Layout) -> tuple[np.ndarray, np.ndarray]:
    """Variable bounds of Table I, in the decision variables' units."""
    N = config.N
    lb, ub = np.full((N, L.block), -np.inf), np.full((N, L.block), np.inf)
    ix, iz, ip = robot.index("x_h"), robot.index("z_h"), robot.index("pitch")
    hips = (robot.index("left_hip"), robot.index("right_hip"))
    knees = (robot.index("left_knee"), robot.index("right_knee"))
    lb[:, iz], ub[:, iz] = config.hip_height_min, config.hip_height_max
    lb[:, ip], ub[:, ip] = -config.pitch_max, config.pitch_max
    for k in knees:
        lb[:, k], ub[:, k] = math.radians(config.knee_flex), math.pi
    for j in hips + knees:
        lb[:, L.nv + j], ub[:, L.nv + j] = -config.joint_rate_max, config.joint_rate_max
    umax = motor_constants(config, robot).torque_max
    lb[:, L.u], ub[:, L.u] = -umax / U_SCALE, umax / U_SCALE
    lb[:, L.lam] = np.array([-np.inf, 0.0, -np.inf, 0.0, 0.0, 0.0])
    lb[:, L.s] = 0.0
    ub[0, L.s] = 0.0  # waypoint 1's power does not enter E (the sum runs i = 2..N)
    lb[0, ix] = ub[0, ix] = 0.0  # x is translation invariant: pin the start
    if robot.has_wheel:
        iw = robot.index("wheel")
        lb[:, L.nv + iw], ub[:, L.nv + iw] = -config.wheel_rate_max, config.wheel_rate_max
        lb[0, iw] = ub[0, iw] = 0.0  # the wheel angle is cyclic: pin it too
    return (np.concatenate([lb.ravel(), [config.h_min / H_SCALE]]),
            np.concatenate([ub.ravel(), [config.h_max / H_SCALE]]))


def build_transcription(config: ProblemConfig, robot: ErnieModel, dyn: Dynamics,
                        duplicates: bool = False) -> ContactImplicitTranscription:
    """Build the NLP of ``config`` (eqs. 3-14 of the paper as pinned down in PROBLEM.md); ``duplicates``:
    with waypoint 1's per-waypoint rows, which repeat waypoint N's (the module's docstring; not the default)."""
    N = config.N
    first = 0 if duplicates else 1
    L = layout_of(config, robot)
    X = ca.MX.sym("x", N * L.block + 1)
    p = ca.MX.sym("p", len(PARAMETERS))
    W = ca.reshape(X[:-1], L.block, N)
    h = H_SCALE * X[-1]
    asm = Assembly(X, p, DERIVATIVE_OPTIONS)  # the maps, and the chain rule through them for the NLP's derivatives
    P = asm.map(waypoint_function(config, robot, dyn, L), N - first, w=W[:, first:], mu=p[PARAMETERS.index("mu")])
    Iv = asm.map(interval_function(config, robot, dyn, L), N - 1, w_prev=W[:, :-1], w=W[:, 1:], h=h, delta=p[2], c=p[3:])
    ix = robot.index("x_h")
    d_s = W[ix, -1] - W[ix, 0]
    # predecessor of waypoint 1: waypoint N-1 through the leg swap, shifted back by d_s (its feet swap)
    q_before = ca.DM(robot.swap_legs()) @ W[L.q, N - 2] - d_s * ca.DM(np.eye(L.nv)[:, ix])
    q_prev = ca.horzcat(q_before, W[L.q, :-1])[:, first:]
    slip = asm.map(slip_of_blocks(dyn, L), N - first, q_prev=q_prev, w=W[:, first:], h=h)["slip"]
    grid = _Grid(config, robot, L, W, h, p[0], p[1], P, Iv, slip, d_s, first)

    parts = [part for builder in GROUPS for part in builder(grid)]
    g, groups, lbg, ubg = stack_groups(parts)

    E = h * ca.sum2(Iv["power"])  # eqs. (12)-(14) [J]
    cet = cost_of_transport_of(config, robot, E, d_s, p)
    residual = ca.vertcat(ca.vec(P["comp_height"]), ca.vec(P["comp_knee"]), ca.fabs(ca.vec(slip)))
    f = OBJECTIVE_SCALE * cet
    nlp = asm.nlp(f, g)
    cet_real, residual_real = asm.real(cet, ca.mmax(residual))
    functions = {
        "g": ca.Function("g", [X, p], [nlp["g"]]),
        "cost_of_transport": ca.Function("cost_of_transport", [X, p], [cet_real]),
        "complementarity": ca.Function("complementarity", [X, p], [residual_real]),
    }
    lbx, ubx = _bounds(config, robot, L)
    return ContactImplicitTranscription(config, robot, dyn, mode_of(config), L, nlp, lbx, ubx, lbg, ubg, groups, functions)
