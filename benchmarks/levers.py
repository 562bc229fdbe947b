"""Issue 21's levers, measured: the transcription in other forms and with another solver.

Each lever is measured on the cold homotopy of the three benchmark cases (v* 0.18, N = 60) against
the full form under IPOPT (what ``ernie_rws.solve`` runs):

- ``stagewise`` + Fatrop: the stage-wise form (:func:`build_stagewise`) under Fatrop's Riccati
  recursion (``nlpsol(..., "fatrop")``, shipped with CasADi), with the structure given manually;
- ``stagewise`` + IPOPT: the same form under IPOPT, to tell the form from the solver;
- ``eliminated`` + IPOPT: v_i = (q_i - q_{i-1}) / h substituted (:func:`build_eliminated`);
- ``deduplicated`` + IPOPT: the full form without waypoint 1's rows that repeat waypoint N's under the
  periodicity (:func:`build_deduplicated`; the stage-wise form drops them too), the inertia-correction lever.

None of them is kept in the package (see README, "The solver, in short"); they live here so that the
measurement can be repeated. Each form's functions are compiled like the package's (same compiler and
flags) into ``levers/`` under the package's library cache (``--cache`` elsewhere). Run
``python benchmarks/levers.py`` (``--help``).
"""

from __future__ import annotations

import argparse
import hashlib
import math
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from ernie_rws import codegen
from ernie_rws import solve as solve_module
from ernie_rws.config import ProblemConfig
from ernie_rws.dynamics import build_dynamics
from ernie_rws.model import GRAVITY, LEG_LENGTH, model_of
from ernie_rws.seed import pendulum_seed
from ernie_rws.transcription import build_transcription
from ernie_rws.transcription import constraints as C
from ernie_rws.transcription.problem import (
    H_SCALE,
    OBJECTIVE_SCALE,
    PARAMETERS,
    Transcription,
    interval_function,
    mode_of,
    slip_function,
    waypoint_function,
)

# -- the stage-wise form -------------------------------------------------------------------
# The contact-implicit transcription of :mod:`.problem` rewritten stage by stage, for Fatrop.
#
# Fatrop (a Riccati-based interior-point solver shipped with CasADi) needs an optimal control
# problem: variables ordered x_0, u_0, x_1, u_1, ..., x_{K-1}; constraints ordered stage by stage, each
# stage's gap-closing ``x_{k+1} - F(x_k, u_k) = 0`` first, then its path constraints, which depend on
# (x_k, u_k) only. The full form couples every waypoint to the time step h, the energy sum to the
# step length and the first waypoint to the last (periodicity), so this form
#
# - carries h as a state (constant from stage to stage), the energy E as a state (summed stage by
#   stage; the objective E / (m g d_s) is a terminal cost, with d_s = x_h(N) since x_h(1) = 0), and a
#   copy of waypoint 1's positions and velocities, so that periodicity is a terminal constraint;
# - makes eq. (3) the dynamics: stage k (waypoint k + 1) holds (q, v) as its state, its control is the
#   next waypoint's (v, u, lam, s), and q_{k+1} = q_k + h v_{k+1}; eq. (4) and every constraint of the
#   next waypoint are path constraints of stage k, evaluated on q_k + h v_{k+1};
# - drops waypoint 1's torques, contact variables and constraints: under the periodicity of the full
#   form (u_1 = P u_N, lam_1 = P lam_N, q_N = P q_1, v_N = P v_1) they repeat waypoint N's with the
#   legs swapped (the cone, the normal force, the heights, the complementarity products, the limb
#   angles and eq. (10)'s slip at waypoint 1 all equal their mirror at waypoint N), so the two forms have
#   the same optima. :meth:`Stagewise.to_full` rebuilds waypoint 1 from waypoint N.
#
# The constraint functions are those of :mod:`.problem` (the waypoint, interval and slip functions),
# called on the stage's symbols: both forms share every equation.

E_SCALE = 10.0  # [J] the energy state (a half step costs 5-30 J)


@dataclass
class Stagewise:
    """The stage-wise NLP of a :class:`~.problem.Transcription`, with the maps between the two forms."""

    full: Transcription
    nlp: dict
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    nx: list[int]  # states of each stage (K = N stages)
    nu: list[int]  # controls of each stage
    ng: list[int]  # path constraints of each stage
    to_full_fn: ca.Function
    to_stagewise_fn: ca.Function

    def fatrop_structure(self) -> dict:
        """Fatrop's manual structure options: N intervals, nx, nu, ng of each of the N + 1 stages."""
        return {"structure_detection": "manual", "N": len(self.nx) - 1, "nx": self.nx, "nu": self.nu, "ng": self.ng}

    def to_full(self, z, p) -> np.ndarray:
        """A stage-wise point to the full form's decision vector (waypoint 1's u and lam from waypoint N)."""
        return np.asarray(self.to_full_fn(z, p)).ravel()

    def to_stagewise(self, x, p) -> np.ndarray:
        """A full-form point to the stage-wise decision vector (E summed, waypoint 1 copied)."""
        return np.asarray(self.to_stagewise_fn(x, p)).ravel()


def build_stagewise(tr: Transcription) -> Stagewise:
    """The stage-wise form of ``tr`` (same configuration, same equations, same optima)."""
    config, robot, dyn, L = tr.config, tr.robot, tr.dyn, tr.layout
    N, nv = config.N, L.nv
    nc = L.nu + L.nl + L.ns  # torques, contact variables, slacks of one waypoint
    ix = robot.index("x_h")
    skip = {ix} | ({robot.index("wheel")} if robot.has_wheel else set())
    keep = [j for j in range(nv) if j not in skip]
    nk = len(keep)
    nx0 = 2 * nv + 1  # stage 0: q_1, v_1, h
    nxs = 2 * nv + 2 + nk + nv  # later stages: q, v, h, E, q_1[keep], v_1
    nuk = nv + nc  # v, u, lam, s of the next waypoint

    wp = waypoint_function(config, robot, dyn, L)
    iv = interval_function(config, robot, dyn, L)
    sl = slip_function(L)
    p = ca.SX.sym("p", len(PARAMETERS))
    eps, mu, delta, c = p[0], p[PARAMETERS.index("mu")], p[2], p[3:]

    def stage(first: bool):
        xk = ca.SX.sym("x", nx0 if first else nxs)
        uk = ca.SX.sym("u", nuk)
        q, v, h_s = xk[:nv], xk[nv:2 * nv], xk[2 * nv]
        h = H_SCALE * h_s
        v1 = uk[:nv]
        q1 = q + h * v1  # eq. (3)
        w_prev = ca.vertcat(q, v, ca.SX.zeros(nc))
        w = ca.vertcat(q1, v1, uk[nv:])
        Iv = iv(w_prev=w_prev, w=w, h=h, delta=delta, c=c)
        P0, P1 = wp(w=w_prev, mu=mu), wp(w=w, mu=mu)
        slip = sl(P0["feet"], P1["feet"], w, h)
        E = (0.0 if first else xk[2 * nv + 1]) + h * Iv["power"] / E_SCALE
        copy = ca.vertcat(q[keep], v) if first else xk[2 * nv + 2:]
        F = ca.vertcat(q1, v1, h_s, E, copy)
        path = ca.vertcat(Iv["mom"], Iv["slack"], P1["cone"], P1["normal"], P1["feet"][1], P1["feet"][3],
                          P1["comp_height"] - eps, P1["comp_knee"] - eps, slip - eps, -slip - eps, P1["thigh"], P1["shank"])
        return ca.Function("stage0" if first else "stage", [xk, uk, p], [F, path], ["x", "u", "p"], ["F", "path"])

    S0, S = stage(True), stage(False)
    ng_stage = S.size1_out(1)

    # terminal stage (waypoint N): periodicity, the step length, the fixed speed or step length
    xT = ca.SX.sym("x", nxs)
    qT, vT, hT, ET = xT[:nv], xT[nv:2 * nv], H_SCALE * xT[2 * nv], E_SCALE * xT[2 * nv + 1]
    q1k, v1 = xT[2 * nv + 2:2 * nv + 2 + nk], xT[2 * nv + 2 + nk:]
    Pm = ca.DM(robot.swap_legs())
    d_s = qT[ix]
    term = [(qT - Pm @ ca.vertcat(*[q1k[keep.index(j)] if j in keep else 0.0 for j in range(nv)]))[keep],
            vT - Pm @ v1, d_s]
    t_lb, t_ub = [np.zeros(nk), np.zeros(nv), [config.step_min]], [np.zeros(nk), np.zeros(nv), [config.step_max]]
    mode = mode_of(config)
    if mode == "speed":
        term.append(d_s - p[1] * (N - 1) * hT * math.sqrt(GRAVITY * LEG_LENGTH))
        t_lb.append([0.0]), t_ub.append([0.0])
    elif mode == "step_length":
        term.append(d_s - p[1] * LEG_LENGTH)
        t_lb.append([0.0]), t_ub.append([0.0])
    mass = robot.total_mass if config.robot == "base" else robot.total_mass - config.added_mass + p[PARAMETERS.index("added_mass")]
    T = ca.Function("terminal", [xT, p], [ca.vertcat(*term), OBJECTIVE_SCALE * ET / (mass * GRAVITY * d_s)])
    ng_term = T.size1_out(0)

    # the decision vector: x_0, u_0, [x_k, u_k] k = 1..N-2, x_{N-1}
    n_mid = N - 2
    nZ = nx0 + nuk + n_mid * (nxs + nuk) + nxs
    Z = ca.MX.sym("z", nZ)
    P = ca.MX.sym("p", len(PARAMETERS))
    x0, u0 = Z[:nx0], Z[nx0:nx0 + nuk]
    mid = ca.reshape(Z[nx0 + nuk:nZ - nxs], nxs + nuk, n_mid)
    Xm, Um = mid[:nxs, :], mid[nxs:, :]
    xN = Z[nZ - nxs:]
    F0, path0 = S0(x0, u0, P)
    Fm, pathm = S.map(n_mid)(Xm, Um, P)
    nextm = ca.horzcat(Xm[:, 1:], xN)
    gT, fT = T(xN, P)
    g = ca.vertcat(Xm[:, 0] - F0, path0, ca.vec(ca.vertcat(nextm - Fm, pathm)), gT)

    # bounds: the full form's, waypoint by waypoint
    lbw, ubw = tr.lbx[:-1].reshape(N, L.block), tr.ubx[:-1].reshape(N, L.block)
    h_lb, h_ub = tr.lbx[-1], tr.ubx[-1]
    inf = np.full(nk + nv, np.inf)

    def xb(i, first=False):
        lo, hi = [lbw[i, :2 * nv], [h_lb]], [ubw[i, :2 * nv], [h_ub]]
        if not first:
            lo += [[-np.inf], -inf]
            hi += [[np.inf], inf]
        return np.concatenate(lo), np.concatenate(hi)

    def ub_(i):
        return lbw[i, nv:], ubw[i, nv:]

    lo, hi = [], []
    for k in range(N - 1):
        for a, b in (xb(k, k == 0), ub_(k + 1)):
            lo.append(a), hi.append(b)
    a, b = xb(N - 1)
    lo.append(a), hi.append(b)
    lbx, ubx = np.concatenate(lo), np.concatenate(hi)

    s = np.linspace(0.0, 1.0, N)
    clear = C.clearance(s, config.clearance_max, config.clearance_scale) if config.clearance else np.zeros(N)
    lbg, ubg = [], []
    for k in range(N - 1):
        lbg.append(np.zeros(nxs)), ubg.append(np.zeros(nxs))  # the gap to stage k + 1
        inf_n = np.inf
        lo_k = np.concatenate([np.zeros(nv), np.zeros(L.ns), np.zeros(4), [config.lambda_min], [0.0], [clear[k + 1]],
                               np.full(2 + 2 + 8, -inf_n), np.full(4, -config.limb_angle_max)])
        hi_k = np.concatenate([np.zeros(nv), np.full(L.ns, inf_n), np.full(4, inf_n), [inf_n], [inf_n], [inf_n],
                               np.zeros(2 + 2 + 8), np.full(4, config.limb_angle_max)])
        assert lo_k.size == ng_stage
        lbg.append(lo_k), ubg.append(hi_k)
    lbg.append(np.concatenate(t_lb)), ubg.append(np.concatenate(t_ub))
    lbg_v, ubg_v = np.concatenate(lbg), np.concatenate(ubg)
    assert lbg_v.size == g.shape[0], (lbg_v.size, g.shape[0])

    # maps between the forms
    X = ca.MX.sym("x", N * L.block + 1)
    W = ca.reshape(X[:-1], L.block, N)
    hs = X[-1]
    Iv = iv.map(N - 1)(w_prev=W[:, :-1], w=W[:, 1:], h=H_SCALE * hs, delta=P[2], c=P[3:])
    Ecum = ca.cumsum(H_SCALE * hs * Iv["power"] / E_SCALE, 1)  # after waypoints 2..N, (1, N - 1)
    copy = ca.vertcat(W[keep, 0], W[nv:2 * nv, 0])
    Xs = ca.vertcat(W[:2 * nv, 1:], ca.repmat(hs, 1, N - 1), Ecum, ca.repmat(copy, 1, N - 1))  # stages 1..N-1
    Us = W[nv:, 1:]  # (v, u, lam, s) of waypoints 2..N
    z_of_x = ca.vertcat(W[:2 * nv, 0], hs, Us[:, 0], ca.vec(ca.vertcat(Xs[:, :-1], Us[:, 1:])), Xs[:, -1])
    to_stagewise_fn = ca.Function("to_stagewise", [X, P], [z_of_x])

    P_u = robot.B.T @ robot.swap_legs() @ robot.B
    P_lam = np.eye(L.nl)[list(C.SWAP_CONTACTS)]
    lastU = Um[:, -1]  # waypoint N's (v, u, lam, s)
    w1 = ca.vertcat(x0[:2 * nv], ca.DM(P_u) @ lastU[nv:nv + L.nu], ca.DM(P_lam) @ lastU[nv + L.nu:nv + L.nu + L.nl],
                    ca.DM.zeros(L.ns))
    Wq = ca.horzcat(Xm[:2 * nv, :], xN[:2 * nv])  # q, v of waypoints 2..N
    Wc = ca.horzcat(u0[nv:], Um[nv:, :])
    W_full = ca.horzcat(w1, ca.vertcat(Wq, Wc))
    x_of_z = ca.vertcat(ca.vec(W_full), x0[2 * nv])
    to_full_fn = ca.Function("to_full", [Z, P], [x_of_z])

    nx = [nx0] + [nxs] * (N - 1)
    nu = [nuk] * (N - 1) + [0]
    ng = [ng_stage] * (N - 1) + [ng_term]
    nlp = {"x": Z, "p": P, "f": fT, "g": g}
    return Stagewise(tr, nlp, lbx, ubx, lbg_v, ubg_v, nx, nu, ng, to_full_fn, to_stagewise_fn)


# -- the velocity-eliminated form ------------------------------------------------------------
# The transcription of :mod:`.problem` with the velocities eliminated (issue 21, lever 2; measured, not kept).
#
# Under backward Euler, eq. (3) gives v_i = (q_i - q_{i-1}) / h for i = 2..N, so the velocities of
# waypoints 2..N need not be decision variables: this form keeps q, u, lam, s of every waypoint, v_1
# (eq. (4) at waypoint 2 and the periodicity need it) and h, and evaluates the full form's NLP on the
# reconstructed decision vector. Eq. (3) drops out (it holds identically), and the joint-rate bounds of
# waypoints 2..N become constraints of g.

@dataclass
class Eliminated:
    """The velocity-eliminated NLP of a :class:`~.problem.Transcription` and the maps between the forms."""

    full: Transcription
    nlp: dict
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    to_full_fn: ca.Function
    keep: np.ndarray  # indices of the full x that this form keeps, in its order

    def to_full(self, y, p=None) -> np.ndarray:
        return np.asarray(self.to_full_fn(y)).ravel()

    def to_eliminated(self, x, p=None) -> np.ndarray:
        return np.asarray(x, dtype=float).ravel()[self.keep]


def build_eliminated(tr: Transcription) -> Eliminated:
    """The velocity-eliminated form of ``tr`` (same configuration, same equations, same optima)."""
    N, L = tr.N, tr.layout
    B = L.block
    idx = np.arange(N * B + 1)
    blocks = idx[:-1].reshape(N, B)
    v_cols = blocks[1:, L.v].ravel()
    keep = np.setdiff1d(idx, v_cols)  # sorted: waypoint by waypoint, h last
    Y = ca.MX.sym("y", keep.size)
    # the full x, with v_i = (q_i - q_{i-1}) / h at i = 2..N
    X = ca.MX.zeros(N * B + 1, 1)
    X[keep] = Y
    h = H_SCALE * X[-1]
    Q = ca.reshape(X[:-1], B, N)[L.q, :]
    V = (Q[:, 1:] - Q[:, :-1]) / h
    X[v_cols] = ca.vec(V)
    F = ca.Function("nlp_full", [tr.nlp["x"], tr.nlp["p"]], [tr.nlp["f"], tr.nlp["g"]])
    f, g = F(X, tr.nlp["p"])
    pos = next(grp for grp in tr.groups if grp.name == "dynamics_position")
    rows = np.r_[0:pos.start, pos.stop:tr.lbg.size]
    rate_lb, rate_ub = tr.lbx[v_cols], tr.ubx[v_cols]
    bounded = np.isfinite(rate_lb) | np.isfinite(rate_ub)
    g_new = ca.vertcat(g[rows], ca.vec(V)[np.flatnonzero(bounded).tolist()])
    nlp = {"x": Y, "p": tr.nlp["p"], "f": f, "g": g_new}
    lbg = np.concatenate([tr.lbg[rows], rate_lb[bounded]])
    ubg = np.concatenate([tr.ubg[rows], rate_ub[bounded]])
    return Eliminated(tr, nlp, tr.lbx[keep], tr.ubx[keep], lbg, ubg, ca.Function("to_full", [Y], [X]), keep)


# -- the full form without waypoint 1's duplicate rows ----------------------------------------------
# Under the periodicity (u_1 = P u_N, lam_1 = P lam_N, q_N = P q_1, v_N = P v_1) waypoint 1's cone, normal force,
# heights, complementarity products (eq. (10)'s slip included) and limb angles repeat waypoint N's with the legs
# swapped: where active, they make the active constraints' Jacobian rank deficient.
PER_WAYPOINT = ("friction_cone", "min_normal_force", "foot_height", "swing_clearance", "complementarity_height",
                "complementarity_knee", "thigh_angle", "shank_angle")


@dataclass
class Deduplicated:
    nlp: dict
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray


def build_deduplicated(tr: Transcription) -> Deduplicated:
    """``tr`` without waypoint 1's rows of the per-waypoint groups and of eq. (10) (same variables, same optima)."""
    drop = []
    for grp in tr.groups:
        n = grp.stop - grp.start
        if grp.name in PER_WAYPOINT:  # rows ordered waypoint by waypoint
            drop += range(grp.start, grp.start + n // tr.N)
        elif grp.name == "complementarity_slip":  # (slip - eps, -slip - eps), four rows per waypoint each
            drop += [*range(grp.start, grp.start + 4), *range(grp.start + n // 2, grp.start + n // 2 + 4)]
    rows = np.setdiff1d(np.arange(tr.lbg.size), drop)
    nlp = {k: tr.nlp[k] for k in ("x", "p", "f")}  # not the full NLP's derivative functions
    return Deduplicated({**nlp, "g": tr.nlp["g"][rows.tolist()]}, tr.lbx, tr.ubx, tr.lbg[rows], tr.ubg[rows])


# -- measuring ------------------------------------------------------------------------------
CASES = {
    "base": ProblemConfig(robot="base", speed=0.18),
    "point mass 10 kg": ProblemConfig(robot="point-mass", added_mass=10.0, speed=0.18),
    "wheel 10 kg, eta_neg 1": ProblemConfig(robot="wheel", added_mass=10.0, eta_neg_wheel=1.0, speed=0.18),
}
LEVERS = ("full/ipopt", "stagewise/fatrop", "stagewise/ipopt", "eliminated/ipopt", "deduplicated/ipopt")
COLD_PLAN = ((1e-1, "cold"), (1e-4, "warm"))  # then the final stage, as ernie_rws.solve's cold plan
# Fatrop has no dual warm start (later stages: a small mu_init); measured: 841 iterations for the first stage of the
# base case at N = 60 (IPOPT: 91), so each stage is capped at 1000
FATROP_OPTIONS = {"tol": 1e-8, "max_iter": 1000, "print_level": 0}
FATROP_WARM = {"mu_init": 1e-5, "bound_push": 1e-9, "bound_frac": 1e-9}  # after the first stage


def compiled(nlp: dict, plugin: str, opts: dict, folder: Path) -> str:
    """The NLP's functions as the ``plugin`` calls them, compiled like the package's (codegen.CFLAGS)."""
    F = codegen.nlp_function(nlp)
    key = hashlib.sha256((F.serialize() + plugin + repr(sorted(opts.items()))).encode()).hexdigest()[:20]
    path = folder / f"{plugin}_{key}.so"
    if not path.exists():
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=folder) as tmp:
            solver = ca.nlpsol("nlp", plugin, F, {**opts, "print_time": False})
            cwd = os.getcwd()
            try:
                os.chdir(tmp)
                solver.generate_dependencies("nlp.c")
            finally:
                os.chdir(cwd)
            subprocess.run([codegen.compiler(), *codegen.CFLAGS, f"{tmp}/nlp.c", "-o", str(path), "-lm"], check=True)
    return str(path)


@dataclass
class Run:
    lever: str
    status: str
    iterations: int
    stages: str
    wall: float  # [s]
    cpu: float  # [s]
    functions_cpu: float  # [s]
    corrections: int  # IPOPT's inertia-corrected iterations (Fatrop does not report them)
    cost_of_transport: float
    residual: float
    violation: float


def run_lever(lever: str, cfg: ProblemConfig, tr: Transcription, folder: Path) -> Run:
    """The cold homotopy of ``cfg`` from the built-in seed on one form under one solver."""
    form, plugin = lever.split("/")
    seed = pendulum_seed(cfg, tr.robot)
    x = np.clip(tr.pack(seed.q, seed.v, seed.u, seed.lam, seed.h), tr.lbx, tr.ubx)
    if form == "full":
        F, to_form, to_full = tr, (lambda x, p: x), (lambda z, p: z)
    elif form == "deduplicated":
        F = build_deduplicated(tr)
        to_form, to_full = (lambda x, p: x), (lambda z, p: z)
    elif form == "stagewise":
        F = build_stagewise(tr)
        to_form, to_full = F.to_stagewise, F.to_full
    else:
        F = build_eliminated(tr)
        to_form, to_full = F.to_eliminated, F.to_full
    structure = F.fatrop_structure() if plugin == "fatrop" else {}
    library = compiled(F.nlp, plugin, structure, folder)
    plan = [*COLD_PLAN, (0.9 * cfg.complementarity_tol, "final")]
    z = np.clip(to_form(x, tr.parameters(plan[0][0], cfg)), F.lbx, F.ubx)
    lam_x = lam_g = None
    iters, cpu_f, corr, counts, status = 0, 0.0, 0, [], ""
    t0, c0 = time.perf_counter(), time.process_time()
    for eps, kind in plan:
        p = tr.parameters(eps, cfg)
        if plugin == "ipopt":
            solver = ca.nlpsol("s", "ipopt", library, solve_module._ipopt_options(cfg, **solve_module.STAGE_OPTIONS[kind]))
        else:
            fo = {**FATROP_OPTIONS, **(FATROP_WARM if kind != "cold" else {})}
            solver = ca.nlpsol("s", "fatrop", library, {**structure, "fatrop": fo, "print_time": False})
        args = {"x0": z, "lbx": F.lbx, "ubx": F.ubx, "lbg": F.lbg, "ubg": F.ubg, "p": p}
        if kind != "cold" and plugin == "ipopt":
            args.update(lam_x0=lam_x, lam_g0=lam_g)
        sol = solver(**args)
        stats = solver.stats()
        z, lam_x, lam_g = (np.asarray(sol[k]).ravel() for k in ("x", "lam_x", "lam_g"))
        status = str(stats.get("return_status"))
        counts.append(int(stats["iter_count"]))
        iters += counts[-1]
        cpu_f += sum(v for k, v in stats.items() if k.startswith("t_proc_nlp_"))
        corr += sum(1 for r in stats.get("iterations", {}).get("regularization_size", []) if r > 0.0)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    xf = tr.project(to_full(z, p))
    return Run(lever, status, iters, " + ".join(map(str, counts)), wall, cpu, cpu_f, corr,
               float(tr.functions["cost_of_transport"](xf, p)), float(tr.functions["complementarity"](xf, p)),
               max(tr.violations(xf, p).values()))


def table(rows: list[tuple[str, Run]]) -> str:
    lines = ["| case | form / solver | status | iterations | stages | wall [s] | CPU [s] | functions CPU [s] | "
             "linear algebra CPU [s] | inertia-corrected iterations | c_et | residual | max violation |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    last = None
    for case, r in rows:
        lines.append(f"| {case if case != last else ''} | {r.lever} | {r.status} | {r.iterations} | {r.stages} | {r.wall:.2f} | "
                     f"{r.cpu:.2f} | {r.functions_cpu:.2f} | {r.cpu - r.functions_cpu:.2f} | "
                     f"{r.corrections if r.lever.endswith('ipopt') else 'n/a'} | {r.cost_of_transport:.5f} | "
                     f"{r.residual:.1e} | {r.violation:.1e} |")
        last = case
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="*", choices=list(CASES), default=list(CASES))
    parser.add_argument("--levers", nargs="*", choices=LEVERS, default=list(LEVERS))
    parser.add_argument("-N", type=int, default=60, help="waypoints (default 60)")
    parser.add_argument("--cache", type=Path, default=None, help="folder of the compiled forms (default: levers/ in the library cache)")
    args = parser.parse_args(argv)
    folder = args.cache or codegen.cache_dir() / "levers"
    rows = []
    for case in args.cases:
        cfg = CASES[case].replace(N=args.N)
        robot = model_of(cfg)
        tr = build_transcription(cfg, robot, build_dynamics(robot))
        for lever in args.levers:
            rows.append((case, run_lever(lever, cfg, tr, folder)))
            print(f"{case}: {rows[-1][1]}", file=sys.stderr, flush=True)
    print(table(rows))
    print(f"\nCold homotopy eps {', '.join(str(e) for e, _ in COLD_PLAN)}, then 0.9 complementarity_tol; N = {args.N}; "
          f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} (1, 5, 15 min).")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
