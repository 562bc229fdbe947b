"""The hybrid problem solved in its stage-wise form (:mod:`~ernie_rws.transcription.hybrid_stagewise`), with Fatrop
(Riccati-based, shipped with CasADi) or with IPOPT on the same form: an option beside the default (IPOPT with MUMPS
on the full form), measured by ``benchmarks/fast_solve.py``.

Measured (issue 41, N_h = 4 and 10, the point mass at v* 0.18): IPOPT on the stage-wise form ends on the full
form's optimum; Fatrop 1.1.8 (CasADi 3.7) does not return: after its iteration 0 it stays in its augmented-system
solver (``AugSystemSolver::solve``, stack sampled with gdb) for minutes. So it is not the hybrid default.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..transcription.hybrid import HybridTranscription
from ..transcription.hybrid_stagewise import StagewiseHybrid, build_stagewise
from .solver import _ipopt_options

FATROP_OPTIONS = {"tol": 1e-8, "max_iter": 1000, "print_level": 0}


@dataclass
class StagewiseRun:
    solver: str
    status: str
    iterations: int
    seconds: float  # [s] wall time of the solve (the instance built before)
    cost_of_transport: float
    violation: float  # the largest violation of the full form's constraints and bounds at the solution
    x: np.ndarray  # the solution in the full form's decision vector


def stagewise_solver(form: StagewiseHybrid, plugin: str, config, options: dict | None = None) -> ca.Function:
    """The ``plugin`` ("fatrop" or "ipopt") instance of the stage-wise NLP, expanded to SX (the virtual machine)."""
    if plugin == "fatrop":
        opts = {**form.structure(), "expand": True, "print_time": False, "fatrop": {**FATROP_OPTIONS, **(options or {})}}
    else:
        opts = {**_ipopt_options(config, mu_strategy="adaptive", bound_push=1e-6, bound_frac=1e-6), "expand": True}
    return ca.nlpsol(f"stagewise_{plugin}", plugin, form.nlp, opts)


def solve_stagewise(tr: HybridTranscription, x0: np.ndarray, config, plugin: str = "ipopt",
                    form: StagewiseHybrid | None = None, solver: ca.Function | None = None) -> StagewiseRun:
    """``config`` (the structure of ``tr``, built with its graph) from the full form's point ``x0``, stage-wise."""
    form = build_stagewise(tr) if form is None else form
    solver = stagewise_solver(form, plugin, config) if solver is None else solver
    p = tr.parameters(0.0, config)
    z0 = np.clip(form.to_stagewise(np.clip(x0, tr.lbx, tr.ubx), p), form.lbx, form.ubx)
    t0 = time.perf_counter()
    sol = solver(x0=z0, lbx=form.lbx, ubx=form.ubx, lbg=form.lbg, ubg=form.ubg, p=p)
    seconds = time.perf_counter() - t0
    stats = solver.stats()
    x = form.to_full(np.asarray(sol["x"]).ravel(), p)
    return StagewiseRun(plugin, str(stats.get("return_status")), int(stats.get("iter_count", 0)), seconds,
                        float(tr.functions["cost_of_transport"](x, p)), max(tr.violations(x, p).values()), x)
