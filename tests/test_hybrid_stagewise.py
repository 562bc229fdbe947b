"""Issue 41: the hybrid problem in its stage-wise form (``transcription/hybrid_stagewise.py``) has the full form's
optimum: solved from the same point it ends on the full form's c_et to 1e-6, satisfying every constraint of it."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from ernie_rws.solve import build_solver, refine_gait
from ernie_rws.solve.stagewise import solve_stagewise
from ernie_rws.transcription.hybrid_stagewise import build_stagewise

from conftest import solved


@pytest.fixture(scope="module")
def full():
    """The hybrid point mass at v* 0.18 on N_h = 4 intervals, refined from its N = 20 optimum, and its transcription."""
    result = refine_gait(solved("point_mass"), 4)
    assert result.success
    return result, build_solver(result.config).transcription


def test_the_forms_map_into_each_other_and_agree_on_cost_and_constraints(full):
    """At the full form's optimum: to_full(to_stagewise(x)) = x (to the full form's tolerance), the same objective, and the stage-wise constraints
    as satisfied as the full ones (within IPOPT's 1e-8 on the full form's rows)."""
    result, tr = full
    form = build_stagewise(tr)
    p = tr.parameters(0.0, result.config)
    x = np.clip(tr.pack_seed(tr.seed(result, result.config)), tr.lbx, tr.ubx)
    z = form.to_stagewise(x, p)
    # knot k+1's (q, v) come back from the transition, Simpson's rows, which x satisfies to IPOPT's 1e-8
    residual = np.abs(form.to_full(z, p) - x)
    assert residual.max() < 1e-7 and np.count_nonzero(residual > 1e-12) < 0.05 * x.size
    F = ca.Function("F", [form.nlp["x"], form.nlp["p"]], [form.nlp["f"], form.nlp["g"]])
    f, g = (np.asarray(v).ravel() for v in F(z, p))
    assert f[0] / 10.0 == pytest.approx(result.cost_of_transport, rel=0, abs=1e-12)
    full_violation = max(tr.violations(x, p).values())
    violation = np.maximum(np.maximum(form.lbg - g, 0.0), np.maximum(g - form.ubg, 0.0)).max()
    assert violation <= full_violation + 1e-9
    assert sum(form.nx) + sum(form.nu) == z.size and sum(form.ng) + sum(form.nx[1:]) == g.size


def test_the_stagewise_form_reaches_the_full_forms_optimum(full):
    """IPOPT on the stage-wise form from the refined optimum perturbed by 1 % in h: c_et to 1e-6 of the full form's,
    every full-form constraint within 1e-6."""
    result, tr = full
    x0 = np.clip(tr.pack_seed(tr.seed(result, result.config)), tr.lbx, tr.ubx)
    x0[-1] *= 1.01
    run = solve_stagewise(tr, x0, result.config, "ipopt")
    assert run.status == "Solve_Succeeded"
    assert run.cost_of_transport == pytest.approx(result.cost_of_transport, rel=0, abs=1e-6)
    assert run.violation < 1e-6
