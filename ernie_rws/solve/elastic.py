"""The elastic (phase-1) feasibility problem: is there any gait of a configuration at all?

The gait NLP's objective is switched off and every constraint row gets two slacks, s+ and s- >= 0,
so that g(x) - s+ + s- lies within [lbg, ubg]; the problem minimises the l1 violation sum(s+ + s-)
(each row in its own units) under the variable bounds, at the final complementarity relaxation.
It always has a feasible point, so IPOPT converges rather than wandering (a gait solve from an
infeasible configuration ran 3000-5000 iterations before giving up). A configuration is judged
infeasible from a seed when the optimal violation stays above a tolerance; the rows still violated
name the constraints that make it so.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .. import codegen
from ..config import FINAL_EPS_MARGIN, ProblemConfig
from ..result import GaitResult
from ..transcription import NLP
from ..transcription.base import GROUP_NAMES
from ..transcription.seeds import Seed
from .solver import GaitSolver, build_solver

# l1 violation (sum over the rows, each in its own units) above which no gait exists. Measured (N = 20, 30):
# feasible steps end at 1e-7-2e-6 (IPOPT's per-row tolerances summed over ~2000 rows), infeasible ones at 0.1-1.3
VIOLATION_TOL = 1e-4
# IPOPT on the elastic problem: started near the seed with a small barrier parameter and tight bound pushes,
# no gradient scaling (the slacks are in the rows' own units). Measured from a converged N = 20 optimum:
# 193 iterations to 9e-8 (20 s); with IPOPT's defaults 611 iterations to 0.04 (127 s), an elastic local optimum
ELASTIC_IPOPT = {"mu_strategy": "adaptive", "mu_init": 1e-6, "warm_start_init_point": "yes", "bound_push": 1e-9,
                 "bound_frac": 1e-9, "slack_bound_push": 1e-9, "slack_bound_frac": 1e-9, "nlp_scaling_method": "none",
                 "max_iter": 1000, "max_cpu_time": 300.0}  # [s] CPU time per verdict
FEASIBLE_START = "Feasible_Start"  # the status of a verdict whose start already met the constraints: nothing solved
CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level", FEASIBLE_START)


@dataclass(frozen=True)
class ElasticVerdict:
    """The elastic problem of one configuration from one seed.

    violation: the optimal l1 violation; worst: ``(constraint group, its l1 violation)`` of the groups
    still violated, largest first; status and iterations: IPOPT's; seconds: wall time of the solve [s];
    cpu_seconds: its CPU time (this process) [s], the solver's build and compile left out.
    point: the elastic optimum as a seed (``start="feasible"``: it meets the constraints to ``tol``); on the
    hybrid transcription a hybrid gait.
    """

    config: ProblemConfig
    seed: str
    violation: float
    status: str
    iterations: int
    seconds: float
    worst: tuple[tuple[str, float], ...]
    tol: float = VIOLATION_TOL
    cpu_seconds: float = 0.0
    point: Seed | GaitResult | None = field(default=None, repr=False, compare=False)

    @property
    def feasible(self) -> bool:
        """Whether the constraints can be met (to ``tol``) from this seed's basin: a violation within ``tol``
        proves it whatever IPOPT's status (the point is there)."""
        return self.violation <= self.tol

    @property
    def converged(self) -> bool:
        """Whether IPOPT found the elastic optimum (only then does a violation above ``tol`` prove anything)."""
        return self.status in CONVERGED

    @property
    def infeasible(self) -> bool:
        """Whether this seed's elastic optimum proves the constraints unmet: converged, violation above ``tol``."""
        return self.converged and not self.feasible

    def record(self) -> dict:
        """The verdict as a stored attempt (:func:`~ernie_rws.studies.storage.records.attempt_record`'s fields and the elastic ones)."""
        return {"seed": f"elastic|{self.seed}", "success": self.feasible, "status": self.status,
                "cost_of_transport": None, "iterations": self.iterations, "solve_time_s": self.seconds,
                "cpu_time_s": self.cpu_seconds, "elastic": True, "violation": self.violation,
                "worst": [list(w) for w in self.worst]}


def elastic_nlp(solver: GaitSolver) -> dict:
    """The elastic problem of ``solver``'s transcription: x, then s+ and s- (one each per row of g).

    Its ``derivatives`` come from the gait NLP's assembled constraint derivatives
    (:meth:`~ernie_rws.transcription.assembly.Assembly.constraint_derivatives`): the gradient is
    (0, 1, 1), the Jacobian (J_g, -I, I), the Hessian that of lam' g padded with zeros (f is linear).
    A transcription without an assembly leaves them to nlpsol's AD of the graph."""
    tr = solver.transcription
    x, p, g = tr.nlp["x"], tr.nlp["p"], tr.nlp["g"]
    n = g.shape[0]
    sp, sm = ca.MX.sym("s_plus", n), ca.MX.sym("s_minus", n)
    nlp = {"x": ca.vertcat(x, sp, sm), "p": p, "f": ca.sum1(sp + sm), "g": g - sp + sm}
    if "assembly" in tr.nlp:
        nlp["derivatives"] = _elastic_derivatives(tr.nlp["assembly"].constraint_derivatives(), x.shape[0], n, p.shape[0])
    return nlp


def _elastic_derivatives(gait: dict[str, ca.Function], nx: int, n: int, n_p: int) -> dict[str, ca.Function]:
    """``grad_f``, ``jac_g`` and ``hess_lag`` of the elastic problem (signatures as nlpsol's) from the gait
    NLP's constraint derivatives ``gait`` (``jac_g``, ``hess_lag`` of lam' g alone)."""
    X, p = ca.MX.sym("x", nx + 2 * n), ca.MX.sym("p", n_p)
    x, sp, sm = X[:nx], X[nx : nx + n], X[nx + n :]
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", n)
    g, J = gait["jac_g"](x, p)
    eye = ca.DM(ca.Sparsity.diag(n), 1.0)
    H = gait["hess_lag"](x, p, 0.0, lam_g)
    grad = ca.DM(np.concatenate([np.zeros(nx), np.ones(2 * n)]))
    return {
        "grad_f": ca.Function("nlp_grad_f", [X, p], [ca.sum1(sp + sm), grad], ["x", "p"], ["f", "grad_f_x"]),
        "jac_g": ca.Function("nlp_jac_g", [X, p], [g - sp + sm, ca.horzcat(J, -eye, eye)], ["x", "p"], ["g", "jac_g_x"]),
        "hess_lag": ca.Function("nlp_hess_l", [X, p, lam_f, lam_g], [ca.diagcat(H, ca.MX(2 * n, 2 * n))],
                                ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]),
    }


def elastic_solver(solver: GaitSolver, compiled: bool | None = None) -> ca.Function:
    """The elastic problem's IPOPT instance for ``solver``'s transcription (built on first use).

    ``compiled``: its functions from a compiled library (:mod:`ernie_rws.codegen`, cached on disk like the
    gait NLP's; compiled here on first use) or CasADi's virtual machine; None: compiled where a C compiler is.
    """
    compiled = codegen.enabled() if compiled is None else compiled
    tr = solver.transcription
    name = f"elastic_solver_{'compiled' if compiled else 'vm'}"  # kept with the transcription (not by id(), reused)
    if name not in tr.functions:
        nlp = elastic_nlp(solver)
        opts = {"ipopt": {**solver.config.ipopt_options(), **ELASTIC_IPOPT}, "print_time": False}
        if compiled:
            tr.functions[name] = ca.nlpsol("ernie_elastic", "ipopt", codegen.compiled_library(nlp), opts)
        else:
            opts.update(codegen.derivative_options(nlp))
            tr.functions[name] = ca.nlpsol("ernie_elastic", "ipopt", codegen.nlp_function(nlp), opts)
    return tr.functions[name]


def _solve_elastic(solver: GaitSolver, x0: np.ndarray, p: np.ndarray, compiled: bool | None,
                   tol: float = VIOLATION_TOL):
    """The elastic optimum from ``x0`` (the slacks started at the violation there): x, IPOPT's stats, wall
    and CPU seconds, the l1 violation at x and the worst groups. A start whose violation is within ``tol``
    already is that optimum (to ``tol``) and is returned unsolved (status :data:`FEASIBLE_START`): measured, at
    N = 60 IPOPT started on a converged gait of the same constraints (violation 1.7e-5) wandered for 977
    iterations to an elastic local optimum of 0.013, a refusal of a step that gait walks."""
    tr = solver.transcription
    v0 = _violation(tr, x0, p)
    if v0 <= tol:
        return x0, {"return_status": FEASIBLE_START, "iter_count": 0}, 0.0, 0.0, v0, _worst_groups(tr, x0, p)
    g0 = np.asarray(tr.functions["g"](x0, p)).ravel()
    sp0, sm0 = np.maximum(g0 - tr.ubg, 0.0), np.maximum(tr.lbg - g0, 0.0)
    n = len(g0)
    ipopt = elastic_solver(solver, compiled)
    t0, c0 = time.perf_counter(), time.process_time()
    sol = ipopt(x0=np.concatenate([x0, sp0, sm0]), p=p, lbg=tr.lbg, ubg=tr.ubg,
                lbx=np.concatenate([tr.lbx, np.zeros(2 * n)]), ubx=np.concatenate([tr.ubx, np.full(2 * n, np.inf)]))
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    x = np.asarray(sol["x"]).ravel()[: len(x0)]
    return x, ipopt.stats(), seconds, cpu, _violation(tr, x, p), _worst_groups(tr, x, p)


def elastic_verdict(config: ProblemConfig, seed: GaitResult | Seed | None = None, label: str = "built-in",
                    tol: float = VIOLATION_TOL, compiled: bool | None = None) -> ElasticVerdict:
    """Solve the elastic problem of ``config`` from ``seed`` (None: the built-in seed of a transcription
    that has one; the hybrid one needs a gait, :meth:`~ernie_rws.transcription.hybrid.HybridTranscription.seed`).

    ``compiled``: see :func:`elastic_solver` (the same iterates either way, the library about 5x faster).
    The elastic optimum comes back as a seed of the energy problem (``point``): at the final relaxation
    it is a feasible point of it (``start="feasible"``); on the hybrid transcription a neighbour to refine.
    """
    solver = build_solver(config, compiled=False)
    tr = solver.transcription
    x0 = np.clip(tr.pack_seed(tr.seed(seed, config)), tr.lbx, tr.ubx)
    p = tr.parameters(FINAL_EPS_MARGIN * config.complementarity_tol, config)
    x, stats, seconds, cpu, violation, worst = _solve_elastic(solver, x0, p, compiled, tol)
    point = tr.as_seed(x, f"elastic|{label}") if np.all(np.isfinite(x)) else None
    return ElasticVerdict(config, label, violation, stats.get("return_status", "unknown"),
                          int(stats.get("iter_count", 0)), seconds, worst, tol, cpu, point)


hybrid_elastic_verdict = elastic_verdict  # the same verdict (the transcription comes from the configuration)


def _row_violations(tr: NLP, x: np.ndarray, p: np.ndarray) -> np.ndarray:
    g = np.asarray(tr.functions["g"](x, p)).ravel()
    return np.maximum(np.maximum(tr.lbg - g, g - tr.ubg), 0.0)


def _violation(tr: NLP, x: np.ndarray, p: np.ndarray) -> float:
    """The l1 violation of the constraints at ``x`` (the slacks' optimum, recomputed from x itself)."""
    return float(_row_violations(tr, x, p).sum())


def _worst_groups(tr: NLP, x: np.ndarray, p: np.ndarray, top: int = 3) -> tuple[tuple[str, float], ...]:
    viol = _row_violations(tr, x, p)
    by_group = [(GROUP_NAMES.get(grp.name, (grp.name, False))[0], float(viol[grp.start:grp.stop].sum()))
                for grp in tr.groups]
    return tuple(sorted((g for g in by_group if g[1] > 0.0), key=lambda g: -g[1])[:top])
