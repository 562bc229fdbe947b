"""Assembly of the contact-implicit transcription (Posa and Tedrake) of one half step.

Decision variables, per waypoint i = 1..N: q_i, v_i (nv each), u_i (nu), lam_i (6, see
:data:`CONTACT_NAMES`), and one time step h. They are scaled for IPOPT (torques in tens of N m,
forces in hundreds of N, h in tens of ms). The NLP's parameters are the complementarity
relaxation eps and the fixed normalized speed or step length, so one built NLP serves a whole
homotopy and a whole sweep along speed or step length.

Leg 1 (the stance leg of the half step) is the left leg. Waypoint 1 is just after the transfer of
support; waypoint N equals waypoint 1 with the legs swapped (periodicity).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..config import ProblemConfig
from ..dynamics import Dynamics
from ..model import GRAVITY, LEG_LENGTH, ErnieModel
from . import constraints as C
from .energy import eta_blend, motor_power

# variable scales: physical = scale * decision variable
U_SCALE = 10.0  # [N m]
LAM_SCALE = 100.0  # [N]
H_SCALE = 0.01  # [s]
MOMENTUM_SCALE = 1.0 / 0.015  # eq. (4) is in N m s; divide by a typical h to get N m
OBJECTIVE_SCALE = 10.0  # c_et is of order 0.1


@dataclass
class Group:
    """A named block of constraints g with bounds lb <= g <= ub."""

    name: str
    start: int
    stop: int


@dataclass
class Transcription:
    """The NLP of one problem structure, with bounds, parameters and (un)packing."""

    config: ProblemConfig
    robot: ErnieModel
    dyn: Dynamics
    mode: str  # "speed", "step_length" or "free"
    nlp: dict
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    groups: list[Group]
    functions: dict[str, ca.Function] = field(default_factory=dict)

    # layout ------------------------------------------------------------------------------
    @property
    def N(self) -> int:
        return self.config.N

    @property
    def block(self) -> int:
        return 2 * self.robot.nv + self.robot.nu + len(C.CONTACT_NAMES)

    def pack(self, q, v, u, lam, h) -> np.ndarray:
        """Physical trajectories (time along axis 0) to the scaled decision vector."""
        blocks = np.hstack([q, v, np.asarray(u) / U_SCALE, np.asarray(lam) / LAM_SCALE])
        return np.concatenate([blocks.ravel(), [h / H_SCALE]])

    def unpack(self, x) -> dict[str, np.ndarray | float]:
        x = np.asarray(x, dtype=float).ravel()
        nv, nu = self.robot.nv, self.robot.nu
        blocks = x[:-1].reshape(self.N, self.block)
        return {
            "q": blocks[:, :nv].copy(),
            "v": blocks[:, nv : 2 * nv].copy(),
            "u": blocks[:, 2 * nv : 2 * nv + nu] * U_SCALE,
            "lam": blocks[:, 2 * nv + nu :] * LAM_SCALE,
            "h": float(x[-1] * H_SCALE),
        }

    def parameters(self, eps: float, config: ProblemConfig | None = None, delta: float | None = None) -> np.ndarray:
        """NLP parameters: relaxation eps, the fixed speed or step length, and the eta-blend width."""
        cfg = self.config if config is None else config
        target = cfg.speed if self.mode == "speed" else cfg.step_length if self.mode == "step_length" else 0.0
        return np.array([eps, target, cfg.eta_band if delta is None else delta])

    def violations(self, x, p) -> dict[str, float]:
        """Largest violation of each named constraint group (0 when satisfied)."""
        g = np.asarray(self.functions["g"](x, p)).ravel()
        lo = np.maximum(self.lbg - g, 0.0)
        hi = np.maximum(g - self.ubg, 0.0)
        viol = np.maximum(lo, hi)
        out = {grp.name: float(viol[grp.start : grp.stop].max(initial=0.0)) for grp in self.groups}
        xv = np.asarray(x, dtype=float).ravel()
        out["variable_bounds"] = float(np.maximum(np.maximum(self.lbx - xv, xv - self.ubx), 0.0).max())
        return out


def mode_of(config: ProblemConfig) -> str:
    return "speed" if config.speed is not None else "step_length" if config.step_length is not None else "free"


def build_transcription(config: ProblemConfig, robot: ErnieModel, dyn: Dynamics) -> Transcription:
    """Build the NLP of ``config`` (eqs. 3-14 of the paper as pinned down in PROBLEM.md)."""
    N, nv, nu = config.N, robot.nv, robot.nu
    nl = len(C.CONTACT_NAMES)
    block = 2 * nv + nu + nl
    X = ca.SX.sym("X", N * block + 1)
    eps = ca.SX.sym("eps")
    target = ca.SX.sym("target")
    delta = ca.SX.sym("delta")  # width of the eta blend [W]: wide early in the homotopy, config.eta_band at the end
    p = ca.vertcat(eps, target, delta)

    W = [X[i * block : (i + 1) * block] for i in range(N)]
    q = [w[:nv] for w in W]
    v = [w[nv : 2 * nv] for w in W]
    u = [U_SCALE * w[2 * nv : 2 * nv + nu] for w in W]
    lam = [LAM_SCALE * w[2 * nv + nu :] for w in W]
    h = H_SCALE * X[-1]

    ix, iz, ip = robot.index("x_h"), robot.index("z_h"), robot.index("pitch")
    hips = (robot.index("left_hip"), robot.index("right_hip"))
    knees = (robot.index("left_knee"), robot.index("right_knee"))
    iw = robot.index("wheel") if robot.has_wheel else None
    P = robot.swap_legs()
    P_lam = np.eye(nl)[[2, 3, 0, 1, 5, 4]]  # left <-> right foot and knee
    P_u = robot.B.T @ P @ robot.B  # actuators follow their joints

    feet_p = [dyn.foot_position(qi) for qi in q]  # [xL, zL, xR, zR]
    d_s = q[-1][ix] - q[0][ix]

    g_parts: list[tuple[str, ca.SX, np.ndarray, np.ndarray]] = []

    def add(name, expr, lb, ub):
        expr = ca.vec(expr)
        n = expr.shape[0]
        g_parts.append((name, expr, np.broadcast_to(lb, n).astype(float), np.broadcast_to(ub, n).astype(float)))

    # eqs. (3)-(4): backward Euler, i = 2..N
    pos_res, mom_res = [], []
    for i in range(1, N):
        pos_res.append(C.backward_euler_position(q[i], q[i - 1], v[i], h))
        M = dyn.mass_matrix(q[i])
        b = dyn.bias(q[i], v[i])
        RT = C.contact_jacobian_T(dyn.foot_jacobian(q[i]), knees, nv)
        mom_res.append(MOMENTUM_SCALE * C.backward_euler_momentum(M, b, v[i], v[i - 1], h, robot.B, u[i], RT, lam[i]))
    add("dynamics_position", ca.vertcat(*pos_res), 0.0, 0.0)
    add("dynamics_momentum", ca.vertcat(*mom_res), 0.0, 0.0)

    # contact, every waypoint: (6) friction cone, (7) minimum normal force, (8) heights, (11) clearance
    s = np.linspace(0.0, 1.0, N)
    c = C.clearance(s, config.clearance_max, config.clearance_scale) if config.clearance else np.zeros(N)
    cone, normal, height_stance, height_swing = [], [], [], []
    for i in range(N):
        lx_l, lz_l, lx_r, lz_r = lam[i][0], lam[i][1], lam[i][2], lam[i][3]
        cone += [C.friction_cone(lx_l, lz_l, config.mu), C.friction_cone(lx_r, lz_r, config.mu)]
        normal.append(lz_l + lz_r)
        height_stance.append(feet_p[i][1])
        height_swing.append(feet_p[i][3])
    add("friction_cone", ca.vertcat(*cone), 0.0, np.inf)
    add("min_normal_force", ca.vertcat(*normal), config.lambda_min, np.inf)
    add("foot_height", ca.vertcat(*height_stance), 0.0, np.inf)
    add("swing_clearance", ca.vertcat(*height_swing), c, np.inf)

    # (9)-(10) complementarity, relaxed: product <= eps (homotopy drives eps down)
    comp_h, comp_k, comp_slip = [], [], []
    for i in range(N):
        if i == 0:  # predecessor of waypoint 1: waypoint N-1 through the leg swap, shifted back by d_s
            pp = feet_p[N - 2]
            p_prev = ca.vertcat(pp[2] - d_s, pp[3], pp[0] - d_s, pp[1])
        else:
            p_prev = feet_p[i - 1]
        rate = C.foot_displacement_rate(feet_p[i], p_prev, h)
        for f in range(2):
            lz = lam[i][2 * f + 1]
            comp_h.append(feet_p[i][2 * f + 1] * lz)
            comp_slip += [rate[2 * f] * lz, rate[2 * f + 1] * lz]
        comp_k += [q[i][knees[0]] * lam[i][4], q[i][knees[1]] * lam[i][5]]
    comp_h, comp_k, comp_slip = ca.vertcat(*comp_h), ca.vertcat(*comp_k), ca.vertcat(*comp_slip)
    add("complementarity_height", comp_h - eps, -np.inf, 0.0)
    add("complementarity_knee", comp_k - eps, -np.inf, 0.0)
    add("complementarity_slip", ca.vertcat(comp_slip - eps, -comp_slip - eps), -np.inf, 0.0)

    # Table I: absolute thigh and shank angles (linear in relative angles)
    thigh, shank = [], []
    for i in range(N):
        for hip, knee in zip(hips, knees):
            thigh.append(q[i][ip] + q[i][hip])
            shank.append(q[i][ip] + q[i][hip] + q[i][knee])
    add("thigh_angle", ca.vertcat(*thigh), -config.limb_angle_max, config.limb_angle_max)
    add("shank_angle", ca.vertcat(*shank), -config.limb_angle_max, config.limb_angle_max)

    # periodicity: waypoint N = waypoint 1 with legs swapped, but x_h (advances) and the wheel angle
    keep = [j for j in range(nv) if j not in (ix, iw)]
    Pq1 = P @ q[0]
    add("periodicity", ca.vertcat(
        ca.vertcat(*[q[-1][j] - Pq1[j] for j in keep]),
        v[-1] - P @ v[0],
        u[0] - P_u @ u[-1],
        lam[0] - P_lam @ lam[-1],
    ), 0.0, 0.0)

    # forward motion and the study's fixed quantity
    add("step_length", d_s, config.step_min, config.step_max)
    mode = mode_of(config)
    T = (N - 1) * h
    if mode == "speed":
        add("speed", d_s - target * T * math.sqrt(GRAVITY * LEG_LENGTH), 0.0, 0.0)
    elif mode == "step_length":
        add("fixed_step_length", d_s - target * LEG_LENGTH, 0.0, 0.0)

    # objective: eqs. (12)-(14), E / (m g d_s) = c_et
    resistive = config.ra_over_kt2 / robot.reductions**2
    eta_neg = np.array([config.eta_neg_wheel if name == "wheel" else config.eta_neg_limbs for name in robot.actuator_names])
    E = 0
    for i in range(1, N):
        w = robot.B.T @ (v[i - 1] + v[i]) / 2.0
        for k in range(nu):
            E += motor_power(u[i][k], w[k], resistive[k], config.eta_pos, eta_neg[k], delta)
    E = h * E
    mass = robot.total_mass
    cet = E / (mass * GRAVITY * d_s)

    # variable bounds
    lbx = np.full((N, block), -np.inf)
    ubx = np.full((N, block), np.inf)
    lbx[:, iz], ubx[:, iz] = config.hip_height_min, config.hip_height_max
    lbx[:, ip], ubx[:, ip] = -config.pitch_max, config.pitch_max
    for k in knees:
        lbx[:, k], ubx[:, k] = math.radians(config.knee_flex), math.pi
    for j in hips + knees:
        lbx[:, nv + j], ubx[:, nv + j] = -config.joint_rate_max, config.joint_rate_max
    umax = np.array([config.wheel_torque_max if n == "wheel" else config.joint_torque_max for n in robot.actuator_names])
    lbx[:, 2 * nv : 2 * nv + nu], ubx[:, 2 * nv : 2 * nv + nu] = -umax / U_SCALE, umax / U_SCALE
    lam_lo = np.array([-np.inf, 0.0, -np.inf, 0.0, 0.0, 0.0])
    lbx[:, 2 * nv + nu :] = lam_lo
    lbx[0, ix] = ubx[0, ix] = 0.0  # x is translation invariant: pin the start
    if iw is not None:
        lbx[:, nv + iw], ubx[:, nv + iw] = -config.wheel_rate_max, config.wheel_rate_max
        lbx[0, iw] = ubx[0, iw] = 0.0  # the wheel angle is cyclic: pin it too
    lbx = np.concatenate([lbx.ravel(), [config.h_min / H_SCALE]])
    ubx = np.concatenate([ubx.ravel(), [config.h_max / H_SCALE]])

    g = ca.vertcat(*[part[1] for part in g_parts])
    groups, start = [], 0
    for name, expr, _, _ in g_parts:
        groups.append(Group(name, start, start + expr.shape[0]))
        start += expr.shape[0]
    lbg = np.concatenate([part[2] for part in g_parts])
    ubg = np.concatenate([part[3] for part in g_parts])
    residual = ca.vertcat(comp_h, comp_k, ca.fabs(comp_slip))
    functions = {
        "g": ca.Function("g", [X, p], [g]),
        "cost_of_transport": ca.Function("cost_of_transport", [X, p], [cet]),
        "complementarity": ca.Function("complementarity", [X], [ca.mmax(residual)]),
    }
    return Transcription(config, robot, dyn, mode, {"x": X, "p": p, "f": OBJECTIVE_SCALE * cet, "g": g},
                         lbx, ubx, lbg, ubg, groups, functions)
