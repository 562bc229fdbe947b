"""The hybrid transcription stage by stage, for a Riccati-based interior-point solver (Fatrop, shipped with CasADi).

Fatrop solves an optimal control problem: variables ordered x_0, u_0, x_1, u_1, ..., x_K; constraints stage by
stage, each stage's gap ``x_{k+1} - F_k(x_k, u_k) = 0`` first, then its path constraints, which depend on
(x_k, u_k) alone. The hybrid NLP (:mod:`~ernie_rws.transcription.hybrid`) couples every point to the duration h,
the energy sum to the step length, the first point to the impact (periodicity), so this form (issue 41)

- makes stage k (k = 0..N-1) the collocation interval k: its state is knot k's (q, v, a, u), h and, but for
  stage 0, the energy E summed so far and a copy of knot 0's (q but x_h and the wheel angle, v), so that the
  periodicity is a constraint of the last stage; its control is the midpoint's block and knot k+1's (a, u, lam,
  s) (stage 0: also knot 0's lam, s; the last stage: also the tail, v+ and the impulse);
- makes Simpson's two quadrature rows the transition (v_{k+1} = v_k + h_k / 6 (a_k + 4 a_m + a_{k+1}), then
  q_{k+1} likewise) and every other row of the interval and of its points a path constraint of stage k, knot
  k+1's included; the last stage holds the touchdown, the impact and the leg swap into periodicity;
- ends in a terminal stage of state (x_h, h, E): the step bounds, the fixed speed or step length, and the
  objective E / (m g d_s).

The equations are the hybrid module's own (``point_function``, ``interval_function``, ``impact_function``, the
base's ``progress`` and ``cost_of_transport_of``), called on the stage's symbols, and every bound is read from the
full form's (lbx, ubx, lbg, ubg by constraint group and point), so both forms have the same optima
(``tests/test_hybrid_stagewise.py``). What this form does not know it refuses: a full form with a constraint group
or a tail variable it does not map (:data:`KNOWN_GROUPS`; issue 37's pinned stance adds both, and its slacks must
then be mapped into the stages' controls) raises ``NotImplementedError``.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from . import constraints as C
from .base import H_SCALE, OBJECTIVE_SCALE, PARAMETERS, cost_of_transport_of, progress
from .hybrid import (
    A_SCALE,
    IMPULSE_SCALE,
    SWING,
    HybridTranscription,
    impact_function,
    interval_function,
    mesh,
    point_function,
    simpson_weights,
)

E_SCALE = 10.0  # [J] the energy state (a half step costs 5-30 J)
# the point function's outputs stated as path constraints, with the full form's group of their bounds
POINT_ROWS = (("dynamics", "dynamics"), ("stance_acceleration", "stance_acceleration"), ("cone", "friction_cone"),
              ("normal", "min_normal_force"), ("swing_height", "swing_clearance"), ("thigh", "thigh_angle"),
              ("shank", "shank_angle"), ("slack", "energy_split"))
IMPACT_GROUPS = ("touchdown", "impact_momentum", "impact_new_stance_at_rest", "impact_old_stance_lifts",
                 "impact_friction_cone", "periodicity")
KNOWN_GROUPS = {"collocation", *(g for _, g in POINT_ROWS), *IMPACT_GROUPS, "step_length", "speed", "fixed_step_length"}


@dataclass
class StagewiseHybrid:
    """The stage-wise NLP of a :class:`~ernie_rws.transcription.hybrid.HybridTranscription` and the maps between the forms."""

    full: HybridTranscription
    nlp: dict
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    nx: list[int]
    nu: list[int]
    ng: list[int]
    to_full_fn: ca.Function
    to_stagewise_fn: ca.Function

    def structure(self) -> dict:
        """Fatrop's manual structure: K = N + 1 stages, nx, nu and ng of each."""
        return {"structure_detection": "manual", "N": len(self.nx) - 1, "nx": self.nx, "nu": self.nu, "ng": self.ng}

    def to_full(self, z, p) -> np.ndarray:
        return np.asarray(self.to_full_fn(z, p)).ravel()

    def to_stagewise(self, x, p) -> np.ndarray:
        return np.asarray(self.to_stagewise_fn(x, p)).ravel()


@dataclass(frozen=True)
class _Sizes:
    nv: int
    block: int
    nst: int  # a knot's state part (q, v, a, u)
    nk: int  # the carried copy of knot 0: q without x_h and the wheel angle, and v
    tail: int  # v+, the impulse
    keep: tuple[int, ...]
    ix: int


def _sizes(tr: HybridTranscription) -> _Sizes:
    L, robot = tr.layout, tr.robot
    unknown = sorted({g.name for g in tr.groups} - KNOWN_GROUPS)
    if unknown or L.tail() != L.nv + 3 or tr.lbx.size != tr.points * L.block + L.tail():
        raise NotImplementedError(f"the stage-wise form maps the hybrid NLP of v+, the impulse and h in the tail and the groups "
                                  f"{sorted(KNOWN_GROUPS)}; this one has {unknown or 'other tail variables'}")
    skip = {robot.index("x_h")} | ({robot.index("wheel")} if robot.has_wheel else set())
    keep = tuple(j for j in range(L.nv) if j not in skip)
    return _Sizes(L.nv, L.block, L.u.stop, len(keep) + L.nv, L.nv + 2, keep, robot.index("x_h"))


def _rows(tr: HybridTranscription, name: str, point: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The full form's bounds of group ``name``: all its rows, or those of one point (groups stated at every point)."""
    grp = next((g for g in tr.groups if g.name == name), None)
    if grp is None:
        return np.zeros(0), np.zeros(0)
    sl = slice(grp.start, grp.stop)
    if point is not None:
        m = (grp.stop - grp.start) // tr.points
        sl = slice(grp.start + point * m, grp.start + (point + 1) * m)
    return tr.lbg[sl], tr.ubg[sl]


def _point_rows(Pt: dict, has_slack: bool) -> list:
    out = dict(Pt)
    out["swing_height"] = Pt["feet"][2 * SWING + 1]
    return [out[name] for name, group in POINT_ROWS if has_slack or group != "energy_split"]


def _point_bounds(tr: HybridTranscription, point: int) -> list:
    return [_rows(tr, group, point) for _, group in POINT_ROWS]


def _stage_function(tr: HybridTranscription, S: _Sizes, first: bool, last: bool) -> ca.Function:
    """Stage k's transition, path constraints and knot k+1's block: (x, u, p, frac, weights) -> (F, path, w1)."""
    L, cfg = tr.layout, tr.config
    pf, itv = point_function(cfg, tr.robot, tr.dyn, L), interval_function(L)
    nalg = L.block - S.nst
    x = ca.SX.sym("x", S.nst + 1 + (0 if first else 1 + S.nk))
    u = ca.SX.sym("u", (nalg if first else 0) + L.block + (L.block - 2 * S.nv) + (S.tail if last else 0))
    p, frac, wts = ca.SX.sym("p", len(PARAMETERS)), ca.SX.sym("frac"), ca.SX.sym("weights", 3)
    c = p[3:]
    off = nalg if first else 0
    w0 = ca.vertcat(x[: S.nst], u[:nalg]) if first else None
    wm = u[off : off + L.block]
    nxt = u[off + L.block : off + 2 * L.block - 2 * S.nv]
    hs = x[S.nst]
    h = H_SCALE * hs
    hk = h * frac
    q0, v0, a0 = x[L.q], x[L.v], A_SCALE * x[L.a]
    vm, am, a1 = wm[L.v], A_SCALE * wm[L.a], A_SCALE * nxt[: S.nv]
    v1 = v0 + hk / 6 * (a0 + 4 * am + a1)
    q1 = q0 + hk / 6 * (v0 + 4 * vm + v1)
    w1 = ca.vertcat(q1, v1, nxt)
    wk = ca.vertcat(x[: S.nst], ca.SX.zeros(nalg)) if not first else w0  # knot k's lam, s enter no interval row
    defect = itv(wk, wm, w1, hk)
    interval_rows = ca.vertcat(defect[: 2 * S.nv], defect[4 * S.nv :])
    Pm, P1 = pf(w=wm, c=c), pf(w=w1, c=c)
    E = (0.0 if first else x[S.nst + 1]) + h / 6 * (wts[1] * Pm["power"] + wts[2] * P1["power"]) / E_SCALE
    path = [interval_rows]
    if first:
        P0 = pf(w=w0, c=c)
        E = E + h / 6 * wts[0] * P0["power"] / E_SCALE
        path += [x[list(_pinned(tr))]] + _point_rows(P0, L.ns > 0)
    path += _point_rows(Pm, L.ns > 0) + _point_rows(P1, L.ns > 0)
    carry = ca.vertcat(q0[list(S.keep)], v0) if first else x[S.nst + 2 :]
    if last:  # knot N's (q, v) is no state of the terminal stage: its bounds are path constraints here
        path += [w1[list(_last_knot_bounded(tr, S))]] + _impact_rows(tr, S, q1, v1, u[u.shape[0] - S.tail :], carry, p)
        F = ca.vertcat(q1[S.ix], hs, E)
    else:
        F = ca.vertcat(w1[: S.nst], hs, E, carry)
    name = "stage" + ("_first" if first else "") + ("_last" if last else "")
    return ca.Function(name, [x, u, p, frac, wts], [F, ca.vertcat(*path), w1], ["x", "u", "p", "frac", "weights"],
                       ["F", "path", "w1"])


def _pinned(tr: HybridTranscription) -> tuple[int, ...]:
    """Knot 0's pinned entries (x_h, the wheel angle: lb = ub), stated as equalities of stage 0: an interior-point
    method without IPOPT's fixed-variable treatment (Fatrop) cannot start strictly inside a bound of zero width."""
    nst = tr.layout.u.stop
    return tuple(int(j) for j in np.flatnonzero(tr.lbx[:nst] == tr.ubx[:nst]))


def _last_knot_bounded(tr: HybridTranscription, S: _Sizes) -> tuple[int, ...]:
    """The entries of knot N's (q, v) that the full form bounds."""
    n, L = tr.points, tr.layout
    lb, ub = tr.lbx[(n - 1) * L.block : (n - 1) * L.block + 2 * S.nv], tr.ubx[(n - 1) * L.block : (n - 1) * L.block + 2 * S.nv]
    return tuple(int(j) for j in np.flatnonzero(np.isfinite(lb) | np.isfinite(ub)))


def _impact_rows(tr: HybridTranscription, S: _Sizes, q, v, tail, carry, p) -> list:
    """The touchdown of knot N, the impact and the leg swap into periodicity (the hybrid module's ``_impact``)."""
    v_plus, impulse = tail[: S.nv], IMPULSE_SCALE * tail[S.nv : S.nv + 2]
    imp = impact_function(tr.config, tr.robot, tr.dyn)(q=q, v_minus=v, v_plus=v_plus, Lambda=impulse,
                                                       m=p[PARAMETERS.index("added_mass")])
    P = ca.DM(tr.robot.swap_legs())
    q_end_swapped = (P @ q)[list(S.keep)]
    nkq = len(S.keep)
    feet = tr.dyn.foot_position(q)
    return [feet[2 * SWING + 1], imp["momentum"], imp["new_stance_velocity"], imp["old_stance_lift"],
            C.friction_cone(impulse[0], impulse[1], p[PARAMETERS.index("mu")]),
            ca.vertcat(carry[:nkq] - q_end_swapped, carry[nkq:] - P @ v_plus)]


def _stage_bounds(tr: HybridTranscription, k: int, first: bool, last: bool) -> tuple[np.ndarray, np.ndarray]:
    """lbg, ubg of stage k's path constraints, from the full form's: collocation, points 2k (first), 2k+1, 2k+2, impact."""
    lo, hi = _rows(tr, "collocation", None)
    m = lo.size // tr.config.N
    nv = tr.layout.nv
    sel = np.r_[0 : 2 * nv, 4 * nv : m]
    parts = [(lo[k * m : (k + 1) * m][sel], hi[k * m : (k + 1) * m][sel])]
    if first:
        pinned = list(_pinned(tr))
        parts.append((tr.lbx[pinned], tr.ubx[pinned]))
    points = ([2 * k] if first else []) + [2 * k + 1, 2 * k + 2]
    for j in points:
        parts += _point_bounds(tr, j)
    if last:
        n, L = tr.points, tr.layout
        rows = np.asarray(_last_knot_bounded(tr, _sizes(tr)), dtype=int) + (n - 1) * L.block
        parts += [(tr.lbx[rows], tr.ubx[rows])] + [_rows(tr, name) for name in IMPACT_GROUPS]
    return np.concatenate([a for a, _ in parts]), np.concatenate([b for _, b in parts])


def _variable_bounds(tr: HybridTranscription, S: _Sizes) -> tuple[np.ndarray, np.ndarray]:
    """lbx, ubx of x_0, u_0, ..., x_N from the full form's, point by point."""
    L, N, n = tr.layout, tr.config.N, tr.points
    lb, ub = tr.lbx[: n * L.block].reshape(n, L.block), tr.ubx[: n * L.block].reshape(n, L.block)
    tail_lb, tail_ub = tr.lbx[n * L.block :], tr.ubx[n * L.block :]
    free = np.full(1 + S.nk, np.inf)
    lo, hi = [], []
    for k in range(N):
        first, last = k == 0, k == N - 1
        lo += [lb[2 * k, : S.nst], tail_lb[-1:]] + ([] if first else [-free])
        hi += [ub[2 * k, : S.nst], tail_ub[-1:]] + ([] if first else [free])
        lo += ([lb[0, S.nst :]] if first else []) + [lb[2 * k + 1], lb[2 * k + 2, 2 * S.nv :]] + ([tail_lb[: S.tail]] if last else [])
        hi += ([ub[0, S.nst :]] if first else []) + [ub[2 * k + 1], ub[2 * k + 2, 2 * S.nv :]] + ([tail_ub[: S.tail]] if last else [])
    lo.append(np.array([lb[-1, S.ix], tail_lb[-1], -np.inf]))
    hi.append(np.array([ub[-1, S.ix], tail_ub[-1], np.inf]))
    lo, hi = np.concatenate(lo), np.concatenate(hi)
    pinned = list(_pinned(tr))  # equalities of stage 0 instead (x_0 leads z)
    lo[pinned], hi[pinned] = -np.inf, np.inf
    return lo, hi


def build_stagewise(tr: HybridTranscription) -> StagewiseHybrid:
    """The stage-wise form of the hybrid ``tr`` (built with its graph): same configuration, equations and optima."""
    S, cfg, N = _sizes(tr), tr.config, tr.config.N
    fractions, sw = mesh(N, cfg.mesh_grading)[0], simpson_weights(N, cfg.mesh_grading)
    fns = {(k == 0, k == N - 1): None for k in range(N)}
    fns = {key: _stage_function(tr, S, *key) for key in fns}
    dims = [(fns[k == 0, k == N - 1].size1_in(0), fns[k == 0, k == N - 1].size1_in(1)) for k in range(N)]
    nZ = sum(a + b for a, b in dims) + 3
    Z, p = ca.MX.sym("z", nZ), ca.MX.sym("p", len(PARAMETERS))
    xs, us, off = [], [], 0
    for a, b in dims:
        xs.append(Z[off : off + a])
        us.append(Z[off + a : off + a + b])
        off += a + b
    xs.append(Z[off:])
    g, lbg, ubg, w1s = [], [], [], []
    for k in range(N):
        F, path, w1 = fns[k == 0, k == N - 1](xs[k], us[k], p, fractions[k], ca.DM(sw[2 * k : 2 * k + 3]))
        lo, hi = _stage_bounds(tr, k, k == 0, k == N - 1)
        g += [xs[k + 1] - F, path]
        lbg += [np.zeros(F.shape[0]), lo]
        ubg += [np.zeros(F.shape[0]), hi]
        w1s.append(w1)
    xN = xs[-1]
    d_s, h, E = xN[0], H_SCALE * xN[1], E_SCALE * xN[2]
    for _, expr, lo, hi in progress(cfg, d_s, N * h, p[1]):
        g.append(expr)
        lbg.append(np.atleast_1d(lo).astype(float))
        ubg.append(np.atleast_1d(hi).astype(float))
    f = OBJECTIVE_SCALE * cost_of_transport_of(cfg, tr.robot, E, d_s, p)
    lbx, ubx = _variable_bounds(tr, S)
    ng = [int(fns[k == 0, k == N - 1].size1_out(1)) for k in range(N)] + [sum(a.size for a in lbg[2 * N :])]
    nlp = {"x": Z, "p": p, "f": f, "g": ca.vertcat(*g)}
    to_full = _to_full(tr, S, Z, p, xs, us, w1s)
    return StagewiseHybrid(tr, nlp, lbx, ubx, np.concatenate(lbg), np.concatenate(ubg), [a for a, _ in dims] + [3],
                           [b for _, b in dims] + [0], ng, to_full, _to_stagewise(tr, S, sw))


def _to_full(tr: HybridTranscription, S: _Sizes, Z, p, xs, us, w1s) -> ca.Function:
    """z -> the full form's x: knot 0 from x_0 and u_0, the midpoints from the controls, knot k+1 from stage k's transition."""
    L, N = tr.layout, tr.config.N
    nalg = L.block - S.nst
    cols = [ca.vertcat(xs[0][: S.nst], us[0][:nalg])]
    for k in range(N):
        off = nalg if k == 0 else 0
        cols += [us[k][off : off + L.block], w1s[k]]
    tail = us[N - 1][us[N - 1].shape[0] - S.tail :]
    return ca.Function("to_full", [Z, p], [ca.vertcat(ca.vec(ca.horzcat(*cols)), tail, xs[0][S.nst])])


def _to_stagewise(tr: HybridTranscription, S: _Sizes, sw: np.ndarray) -> ca.Function:
    """The full form's x -> z: E summed by Simpson's weights point by point, knot 0 copied into every state."""
    L, N, n = tr.layout, tr.config.N, tr.points
    X, p = ca.MX.sym("x", tr.lbx.size), ca.MX.sym("p", len(PARAMETERS))
    W = ca.reshape(X[: n * L.block], L.block, n)
    tail, hs = X[n * L.block : n * L.block + S.tail], X[-1]
    power = point_function(tr.config, tr.robot, tr.dyn, L).map(n)(w=W, c=p[3:])["power"]
    E = ca.cumsum(H_SCALE * hs / 6 * power * ca.DM(sw).T, 1) / E_SCALE  # after each point
    carry = ca.vertcat(W[list(S.keep), 0], W[L.v, 0])
    parts = []
    for k in range(N):
        x = [W[: S.nst, 2 * k], hs] + ([] if k == 0 else [E[2 * k], carry])
        u = ([W[S.nst :, 0]] if k == 0 else []) + [W[:, 2 * k + 1], W[2 * S.nv :, 2 * k + 2]] + ([tail] if k == N - 1 else [])
        parts += x + u
    parts += [W[S.ix, n - 1], hs, E[n - 1]]
    return ca.Function("to_stagewise", [X, p], [ca.vertcat(*parts)])
