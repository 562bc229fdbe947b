"""Assembly of the contact-implicit transcription (Posa and Tedrake) of one half step.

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
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from typing import ClassVar

import casadi as ca
import numpy as np

from ..config import ProblemConfig
from ..dynamics import Dynamics
from ..dynamics.functions import build_mass_dynamics
from ..model import GRAVITY, LEG_LENGTH, ErnieModel
from . import constraints as C
from .assembly import Assembly
from .energy import WHEEL_JOINT_NAME, eta_blend, motor_constants, motor_rates, motor_reductions

# variable scales: physical = scale * decision variable
U_SCALE = 0.3  # [N m] measured: ~20 % fewer IPOPT iterations than 10 N m (the blend's curvature in u shrinks)
LAM_SCALE = 100.0  # [N]
H_SCALE = 0.01  # [s]
S_SCALE = 1.0  # [W] energy-split slack
MOMENTUM_SCALE = 1.0 / 0.015  # eq. (4) is in N m s; divide by a typical h to get N m
SLACK_SCALE = 0.1  # the split's constraint s - u w >= 0 in units of 10 W
OBJECTIVE_SCALE = 10.0  # c_et is of order 0.1
# the per-waypoint functions' derivatives where CasADi differentiates the MX graph itself (nlpsol's
# nlp_grad, for the parameters' multipliers; benchmarks/compile.py's AD path): reverse mode only, and
# forward-over-reverse off for the Hessian; measured when the package took all its derivatives so: the
# generated C of the wheel's N = 60 NLP shrank from 14.6 MB to 10.8 MB and compiled 2.3x faster
DERIVATIVE_OPTIONS = {"enable_forward": False, "reverse_options": {"enable_forward": False}}
# the NLP's parameter vector: the homotopy's and the sweep's values, then configuration constants kept
# out of the compiled code so that one library serves every mass, friction and motor of a structure
PARAMETERS = ("eps", "target", "eta_band", "added_mass", "mu", "ra_over_kt2", "eta_pos", "eta_neg_limbs", "eta_neg_wheel")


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
class Group:
    """A named block of constraints g with bounds lb <= g <= ub."""

    name: str
    start: int
    stop: int


@dataclass
class NLP:
    """What every transcription's NLP has: its CasADi graph (``nlp``: x, p, f, g), bounds, named
    constraint groups and numeric functions. A transcription restored without its graph
    (:meth:`from_numeric_state`) has ``dyn`` and ``nlp`` None."""

    config: ProblemConfig
    robot: ErnieModel
    dyn: Dynamics | None
    mode: str  # "speed", "step_length" or "free"
    layout: object
    nlp: dict | None
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    groups: list[Group]
    functions: dict[str, ca.Function] = field(default_factory=dict)

    def violations(self, x, p) -> dict[str, float]:
        """Largest violation of each named constraint group and of the variable bounds (0 when satisfied)."""
        g = np.asarray(self.functions["g"](x, p)).ravel()
        viol = np.maximum(np.maximum(self.lbg - g, 0.0), np.maximum(g - self.ubg, 0.0))
        out = {grp.name: float(viol[grp.start : grp.stop].max(initial=0.0)) for grp in self.groups}
        xv = np.asarray(x, dtype=float).ravel()
        out["variable_bounds"] = float(np.maximum(np.maximum(self.lbx - xv, xv - self.ubx), 0.0).max())
        return out

    # without the graph ------------------------------------------------------------------
    LAYOUT: ClassVar[type] = object  # the layout's dataclass (a subclass's)
    NUMERIC_FUNCTIONS: ClassVar[tuple[str, ...]] = ()  # the functions of x and p besides g that a solve evaluates

    def numeric_state(self) -> dict[str, np.ndarray]:
        """What a solve needs of this NLP but its graph, as arrays (one of them JSON, as bytes): the
        bounds, the constraint groups, the layout, the mode and the serialized :data:`NUMERIC_FUNCTIONS`.
        With its compiled library (which holds ``g``) it is the transcription that
        :meth:`from_numeric_state` restores without building the graph (``ernie_rws.solve``)."""
        meta = {"mode": self.mode, "layout": dataclasses.asdict(self.layout),
                "groups": [[grp.name, grp.start, grp.stop] for grp in self.groups],
                "functions": {name: self.functions[name].serialize() for name in self.NUMERIC_FUNCTIONS}}
        text = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
        return {"lbx": self.lbx, "ubx": self.ubx, "lbg": self.lbg, "ubg": self.ubg, "meta": text}

    @classmethod
    def from_numeric_state(cls, config: ProblemConfig, robot: ErnieModel, state, g: ca.Function):
        """The NLP of :meth:`numeric_state`, with ``g`` (x, p) -> g (the compiled library's): no graph
        (``nlp`` and ``dyn`` are None), so it serves a solve on that library, nothing else."""
        meta = json.loads(np.asarray(state["meta"], dtype=np.uint8).tobytes().decode())
        layout = cls.LAYOUT(**{k: tuple(v) if isinstance(v, list) else v for k, v in meta["layout"].items()})
        functions = {"g": g, **{name: ca.Function.deserialize(text) for name, text in meta["functions"].items()}}
        return cls(config, robot, None, meta["mode"], layout, None,
                   *(np.asarray(state[k], dtype=float) for k in ("lbx", "ubx", "lbg", "ubg")),
                   [Group(*grp) for grp in meta["groups"]], functions)


@dataclass
class Transcription(NLP):
    """The contact-implicit NLP of one problem structure, with bounds, parameters and (un)packing."""

    LAYOUT: ClassVar[type] = Layout
    NUMERIC_FUNCTIONS: ClassVar[tuple[str, ...]] = ("cost_of_transport", "complementarity")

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

    def parameters(self, eps: float, config: ProblemConfig | None = None, delta: float | None = None) -> np.ndarray:
        """NLP parameters (:data:`PARAMETERS`): relaxation eps, the fixed speed or step length, the
        eta-blend width, and the constants that the compiled code leaves open (mass, friction, motor)."""
        cfg = self.config if config is None else config
        target = cfg.speed if self.mode == "speed" else cfg.step_length if self.mode == "step_length" else 0.0
        constants = [getattr(cfg, name) for name in PARAMETERS[3:]]
        return np.array([eps, target, cfg.eta_band if delta is None else delta, *constants], dtype=float)

def stack_groups(parts) -> tuple[ca.MX, list[Group], np.ndarray, np.ndarray]:
    """(name, expression, lower, upper) parts to the constraint vector g, its named groups and bounds."""
    groups, exprs, lbg, ubg, start = [], [], [], [], 0
    for name, expr, lb, ub in parts:
        expr = ca.vec(expr)
        n = expr.shape[0]
        groups.append(Group(name, start, start + n))
        exprs.append(expr)
        lbg.append(np.broadcast_to(lb, n).astype(float))
        ubg.append(np.broadcast_to(ub, n).astype(float))
        start += n
    return ca.vertcat(*exprs), groups, np.concatenate(lbg), np.concatenate(ubg)


def mode_of(config: ProblemConfig) -> str:
    return "speed" if config.speed is not None else "step_length" if config.step_length is not None else "free"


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
    P: dict  # waypoint outputs, (n, N) each
    Iv: dict  # interval outputs, (n, N - 1) each
    slip: ca.MX  # (4, N)
    d_s: ca.MX


def _dynamics(g: _Grid):
    """eqs. (3)-(4), backward Euler, i = 2..N."""
    return [("dynamics_position", g.Iv["pos"], 0.0, 0.0), ("dynamics_momentum", g.Iv["mom"], 0.0, 0.0)]


def _contact(g: _Grid):
    """(6) friction cone, (7) minimum normal force, (8) foot heights, (11) swing clearance."""
    cfg, N = g.config, g.config.N
    s = np.linspace(0.0, 1.0, N)
    c = C.clearance(s, cfg.clearance_max, cfg.clearance_scale) if cfg.clearance else np.zeros(N)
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
    cfg = g.config
    out = [("step_length", g.d_s, cfg.step_min, cfg.step_max)]
    mode = mode_of(cfg)
    if mode == "speed":
        T = (cfg.N - 1) * g.h
        out.append(("speed", g.d_s - g.target * T * math.sqrt(GRAVITY * LEG_LENGTH), 0.0, 0.0))
    elif mode == "step_length":
        out.append(("fixed_step_length", g.d_s - g.target * LEG_LENGTH, 0.0, 0.0))
    return out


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


def build_transcription(config: ProblemConfig, robot: ErnieModel, dyn: Dynamics) -> Transcription:
    """Build the NLP of ``config`` (eqs. 3-14 of the paper as pinned down in PROBLEM.md)."""
    N = config.N
    L = layout_of(config, robot)
    X = ca.MX.sym("x", N * L.block + 1)
    p = ca.MX.sym("p", len(PARAMETERS))
    W = ca.reshape(X[:-1], L.block, N)
    h = H_SCALE * X[-1]
    asm = Assembly(X, p, DERIVATIVE_OPTIONS)  # the maps, and the chain rule through them for the NLP's derivatives
    P = asm.map(waypoint_function(config, robot, dyn, L), N, w=W, mu=p[PARAMETERS.index("mu")])
    Iv = asm.map(interval_function(config, robot, dyn, L), N - 1, w_prev=W[:, :-1], w=W[:, 1:], h=h, delta=p[2], c=p[3:])
    ix = robot.index("x_h")
    d_s = W[ix, -1] - W[ix, 0]
    # predecessor of waypoint 1: waypoint N-1 through the leg swap, shifted back by d_s (its feet swap)
    q_before = ca.DM(robot.swap_legs()) @ W[L.q, N - 2] - d_s * ca.DM(np.eye(L.nv)[:, ix])
    slip = asm.map(slip_of_blocks(dyn, L), N, q_prev=ca.horzcat(q_before, W[L.q, :-1]), w=W, h=h)["slip"]
    grid = _Grid(config, robot, L, W, h, p[0], p[1], P, Iv, slip, d_s)

    parts = [part for builder in GROUPS for part in builder(grid)]
    g, groups, lbg, ubg = stack_groups(parts)

    E = h * ca.sum2(Iv["power"])  # eqs. (12)-(14) [J]
    mass = robot.total_mass if config.robot == "base" else robot.total_mass - config.added_mass + p[PARAMETERS.index("added_mass")]
    cet = E / (mass * GRAVITY * d_s)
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
    return Transcription(config, robot, dyn, mode_of(config), L, nlp, lbx, ubx, lbg, ubg, groups, functions)
