"""The constraints that bind an optimum: IPOPT's multipliers read against the transcription's groups.

:func:`binding_constraints` names the constraint groups (and kinds of variable bound) that hold a gait
back, strongest first, from :attr:`GaitResult.duals`; :func:`limit_bindings` does so for the last
feasible gait of each bisection of :mod:`~ernie_rws.studies.limits`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..config import FINAL_EPS_MARGIN
from ..errors import ConfigError
from ..result import GaitResult
from ..robot import WHEEL
from ..solve import build_solver, solve_gait
from ..transcription import CONTACT_NAMES
from ..transcription.base import GROUP_NAMES
from .execution.continuation import Solve

if TYPE_CHECKING:  # limits imports the elastic verdict, which names its groups from here
    from .limits import FeasibilityLimit



# the contact model's own inequalities (complementarity and its sign conditions): active on every gait
# by construction; the others are the limits of Table I and of the problem (what a longer step hits)
CONTACT_STRUCTURE = frozenset({
    "complementarity: foot height (9)", "complementarity: knee stop (9)", "complementarity: sticking (10)",
    "stance foot height (8)", "normal force >= 0 (5)", "knee stop torque >= 0", "energy split s >= u w",
    "energy split s >= 0"})


@dataclass(frozen=True)
class Binding:
    """How hard one constraint group (or one kind of variable bound) pushes on the optimum.

    weight: max over the group's rows of |multiplier| times the norm of the row's gradient, over the
    norm of the objective's gradient (all in the NLP's scaled variables) [-]: invariant to how a
    constraint is scaled, 1 when one row alone balances the whole objective gradient.
    share: the norm of the group's total force J_k^T lam_k over the objective gradient's norm [-].
    max_multiplier: max |multiplier| in the NLP's own units (objective 10 c_et per constraint unit).
    active: rows within 1e-6 of a bound with a nonzero weight (> 1e-6); equality: always on.
    limit: a limit of Table I or of the problem rather than the contact model's own structure
    (:data:`CONTACT_STRUCTURE`) or an equality.
    """

    name: str
    kind: str  # "constraint", "bound" or "equality"
    rows: int
    active: int
    weight: float
    share: float
    max_multiplier: float

    @property
    def limit(self) -> bool:
        return self.kind != "equality" and self.name not in CONTACT_STRUCTURE


def _bound_names(tr) -> np.ndarray:
    """A readable name for every decision variable's bounds (empty where a variable is free)."""
    L, robot, N = tr.layout, tr.robot, tr.N
    names = np.full((N, L.block), "", dtype=object)
    coords = robot.coordinate_names
    for j, c in enumerate(coords):
        names[:, j] = {"z_h": "hip height", "pitch": "torso pitch"}.get(c, "knee flexion" if "knee" in c else "")
        names[:, L.nv + j] = "wheel rate" if c == WHEEL else ("joint rate" if ("hip" in c or "knee" in c) else "")
    names[0, robot.index("x_h")] = "pinned start"
    if robot.has_wheel:
        names[0, robot.index(WHEEL)] = "pinned start"
    for k, a in enumerate(robot.actuator_names):
        names[:, L.u.start + k] = "wheel torque" if a == WHEEL else "joint torque"
    for k, c in enumerate(CONTACT_NAMES):
        names[:, L.lam.start + k] = "knee stop torque >= 0" if "stop" in c else ("normal force >= 0 (5)" if c.endswith("_z") else "")
    names[:, L.s] = "energy split s >= 0"
    return np.concatenate([names.ravel(), ["time step"]])


def binding_constraints(result: GaitResult, solver=None) -> list[Binding]:
    """The constraint groups and bound kinds of ``result``'s NLP, strongest first (inequalities
    before equalities), from the multipliers IPOPT left (:attr:`GaitResult.duals`).

    ``solver``: the :class:`~ernie_rws.solve.GaitSolver` of the result's structure (built if None).
    """
    if result.duals is None:
        raise ConfigError("result.duals", None, "a result that carries IPOPT's multipliers (a solve of this session)")
    solver = build_solver(result.config) if solver is None else solver
    tr, cfg = solver.transcription, result.config
    lam_x, lam_g = (np.asarray(d, dtype=float).ravel() for d in result.duals)
    x = tr.pack(result.q, result.v, result.u, result.lam, result.h)
    p = tr.parameters(FINAL_EPS_MARGIN * cfg.complementarity_tol, cfg)
    ipopt = solver.nlpsol("final")
    grad_f = np.asarray(ipopt.get_function("nlp_grad_f")(x, p)[-1]).ravel()
    jac = ipopt.get_function("nlp_jac_g")(x, p)[-1]
    J = np.asarray(jac.full())  # dense: a few thousand squared at N = 60, tens of MB
    g = np.asarray(tr.functions["g"](x, p)).ravel()
    fnorm = max(float(np.linalg.norm(grad_f)), 1e-12)
    row_norm = np.linalg.norm(J, axis=1)
    out = []
    for grp in tr.groups:
        sl = slice(grp.start, grp.stop)
        name, equality = GROUP_NAMES.get(grp.name, (grp.name, False))
        lam, w = lam_g[sl], np.abs(lam_g[sl]) * row_norm[sl] / fnorm
        force = float(np.linalg.norm(J[sl].T @ lam)) / fnorm
        near = (np.abs(g[sl] - tr.lbg[sl]) <= 1e-6 * (1 + np.abs(tr.lbg[sl]))) | \
               (np.abs(g[sl] - tr.ubg[sl]) <= 1e-6 * (1 + np.abs(tr.ubg[sl])))
        active = int(np.sum(near & (w > 1e-6))) if not equality else grp.stop - grp.start
        out.append(Binding(name, "equality" if equality else "constraint", grp.stop - grp.start, active,
                           float(w.max(initial=0.0)), force, float(np.abs(lam).max(initial=0.0))))
    names = _bound_names(tr)
    bounded = np.isfinite(tr.lbx) | np.isfinite(tr.ubx)
    near = (np.abs(x - tr.lbx) <= 1e-6 * (1 + np.abs(tr.lbx))) | (np.abs(x - tr.ubx) <= 1e-6 * (1 + np.abs(tr.ubx)))
    merged: dict[str, list[int]] = {}
    for i in np.flatnonzero(bounded):
        if names[i]:
            merged.setdefault(str(names[i]), []).append(int(i))
    for name, idx in merged.items():
        w = np.abs(lam_x[idx]) / fnorm
        equality = name == "pinned start"
        out.append(Binding(name, "equality" if equality else "bound", len(idx),
                           len(idx) if equality else int(np.sum(near[idx] & (w > 1e-6))), float(w.max(initial=0.0)),
                           float(np.linalg.norm(lam_x[idx])) / fnorm, float(np.abs(lam_x[idx]).max(initial=0.0))))
    return sorted(out, key=lambda b: (b.kind == "equality", -b.weight))


def limit_bindings(limits: list[FeasibilityLimit], solve: Solve | None = None, resolve: bool = True
                   ) -> dict[str, list[Binding]]:
    """:func:`binding_constraints` of each case's last feasible gait, by case label; a gait without its
    multipliers (a gait file of an old version) is re-solved from itself first (``solve``: default
    :func:`~ernie_rws.solve.solve_gait`), or left out with ``resolve=False`` (a report that must not solve)."""
    out = {}
    for lim in limits:
        result = lim.result
        if lim.last_feasible is None or result is None:
            continue
        if result.duals is None:
            if not resolve:
                continue
            solve = solve_gait if solve is None else solve
            result = solve(lim.trial_config(lim.last_feasible), seed=result)
            if not result.success:
                continue
        out[lim.label] = binding_constraints(result)
    return out


def binding_summary(bindings: list[Binding], top: int = 3) -> str:
    """The ``top`` strongest active limits (:attr:`Binding.limit`) as ``name (weight)``."""
    act = [b for b in bindings if b.limit and b.active > 0][:top]
    return ", ".join(f"{b.name} ({b.weight:.2g})" for b in act) or "none active"
