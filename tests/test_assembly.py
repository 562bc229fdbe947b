"""The NLP's assembled derivatives (transcription/assembly.py) equal CasADi's automatic differentiation
of the same NLP, for both transcriptions and every robot; bad inputs to the assembly are refused."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from ernie_rws.config import ProblemConfig
from ernie_rws.dynamics import build_dynamics
from ernie_rws.model import model_of
from ernie_rws.transcription import contact_implicit as problem
from ernie_rws.transcription import hybrid
from ernie_rws.transcription.assembly import Assembly

ROBOTS = ("base", "point-mass", "wheel")
BUILDERS = {"contact-implicit": problem.build_transcription, "hybrid": hybrid.build_hybrid_transcription}
AD = {"grad_f": "nlp_grad_f", "jac_g": "nlp_jac_g", "hess_lag": "nlp_hess_l"}


def _dense(value) -> np.ndarray:
    return np.asarray(ca.densify(ca.DM(value)))


def _assert_equal_to_ad(derivatives: dict, ad: ca.Function, x, p, lam_g) -> None:
    """The NLP's own ``derivatives`` equal those nlpsol ``ad`` generates by AD, at (x, p) and lam_g, to 1e-12."""
    for key, name in AD.items():
        args = (x, p) if key != "hess_lag" else (x, p, 0.7, lam_g)
        mine, theirs = derivatives[key](*args), ad.get_function(name)(*args)
        mine = mine if isinstance(mine, (list, tuple)) else [mine]
        theirs = theirs if isinstance(theirs, (list, tuple)) else [theirs]
        for a, b in zip(mine, theirs):
            a, b = _dense(a), _dense(b)
            assert a.shape == b.shape
            assert np.max(np.abs(a - b)) <= 1e-12 * max(1.0, np.max(np.abs(b))), (key, np.max(np.abs(a - b)))
        assert np.max(np.abs(_dense(theirs[-1]))) > 0.0  # the derivative is not trivially zero


@pytest.mark.parametrize("form", sorted(BUILDERS))
@pytest.mark.parametrize("robot_kind", ROBOTS)
def test_assembled_derivatives_equal_automatic_differentiation(form, robot_kind):
    cfg = ProblemConfig(robot=robot_kind, added_mass=10.0, eta_neg_wheel=0.5, speed=0.18, N=5)
    robot = model_of(cfg)
    tr = BUILDERS[form](cfg, robot, build_dynamics(robot, None))
    bare = {k: tr.nlp[k] for k in ("x", "p", "f", "g")}  # without the assembled functions: nlpsol differentiates it
    ad = ca.nlpsol("ad", "ipopt", bare, {"print_time": False, "ipopt.print_level": 0})
    rng = np.random.default_rng(3)
    x = np.clip(rng.uniform(-1.0, 1.0, tr.lbx.shape[0]), tr.lbx, tr.ubx)
    x[-1] = 0.5 * (tr.lbx[-1] + tr.ubx[-1])
    p = np.asarray(tr.parameters(1e-2) if form == "contact-implicit" else tr.parameters(), dtype=float)
    p[2] = max(p[2], 0.5)  # a blend width that is not 0
    _assert_equal_to_ad(tr.nlp["derivatives"], ad, x, p, rng.standard_normal(tr.lbg.shape[0]))
    # (AD's structural nonzeros outside the assembled pattern are zeros: the values above agree) and the
    # assembled pattern has hardly more: no dense blocks in IPOPT's KKT matrix
    for key in ("jac_g", "hess_lag"):
        F = tr.nlp["derivatives"][key]
        theirs = ad.get_function(AD[key]).sparsity_out(F.n_out() - 1)
        assert F.sparsity_out(F.n_out() - 1).nnz() <= 1.05 * theirs.nnz()


def test_waypoint_one_slip_predecessor_is_the_swapped_waypoint():
    """The slip rate at waypoint 1 takes its predecessor's feet from waypoint N-1 through the leg swap, shifted
    back by the step: the feet of the leg-swapped configuration are the swapped feet (the legs are alike)."""
    cfg = ProblemConfig(robot="wheel", added_mass=10.0, speed=0.18, N=5)
    robot = model_of(cfg)
    dyn = build_dynamics(robot, None)
    feet = ca.Function("feet", [q := ca.SX.sym("q", robot.nv)], [dyn.foot_position(q)])
    rng = np.random.default_rng(4)
    ix = robot.index("x_h")
    for _ in range(5):
        q, d = rng.uniform(-1.0, 1.0, robot.nv), rng.uniform(0.1, 0.6)
        swapped = robot.swap_legs() @ q
        swapped[ix] -= d
        xL, zL, xR, zR = np.asarray(feet(q)).ravel()
        assert np.allclose(np.asarray(feet(swapped)).ravel(), [xR - d, zR, xL - d, zL], atol=1e-12)


def _function():
    z = ca.SX.sym("z", 2)
    return ca.Function("F", [z], [ca.sin(z)], ["z"], ["y"])


def test_assembly_refuses_inputs_that_are_not_affine_or_depend_on_outputs():
    x, p = ca.MX.sym("x", 4), ca.MX.sym("p", 1)
    asm = Assembly(x, p)
    with pytest.raises(ValueError, match="inputs of F: not affine in x"):
        asm.map(_function(), 2, z=ca.reshape(x * x, 2, 2))
    out = asm.map(_function(), 2, z=ca.reshape(x, 2, 2))
    with pytest.raises(ValueError, match="depend on the outputs of F"):
        asm.map(_function(), 2, z=out["y"])
    with pytest.raises(ValueError, match=r"input z of F: shape \(4, 1\), allowed: \(2, 2\) or \(2, 1\)"):
        asm.map(_function(), 2, z=x)
    with pytest.raises(ValueError, match="allowed and required"):
        asm.map(_function(), 2, w=x[:2])


def test_assembly_of_a_small_nlp_matches_its_hand_derivatives():
    """f = p x0 sum(y), g = y, y = sin(z), z the columns of x: gradient, Jacobian and Hessian by hand."""
    x, p = ca.MX.sym("x", 4), ca.MX.sym("p", 1)
    asm = Assembly(x, p)
    y = asm.map(_function(), 2, z=ca.reshape(x, 2, 2))["y"]
    f, g = p * x[0] * ca.sum2(ca.sum1(y)), ca.vec(y)
    D = asm.derivatives(f, g)
    xv, pv, lam = np.array([0.3, -0.2, 0.5, 1.1]), 2.0, np.array([0.4, -1.0, 0.7, 0.2])
    s, c = np.sin(xv), np.cos(xv)
    grad = pv * xv[0] * c
    grad[0] += pv * s.sum()
    assert np.allclose(np.asarray(D["grad_f"](xv, pv)[1]).ravel(), grad, atol=1e-14)
    assert np.allclose(_dense(D["jac_g"](xv, pv)[1]), np.diag(c), atol=1e-14)
    H = np.diag(-s * (0.5 * pv * xv[0] + lam))
    H[0, :] += 0.5 * pv * c
    H[:, 0] += 0.5 * pv * c
    assert np.allclose(_dense(D["hess_lag"](xv, pv, 0.5, lam)), np.triu(H), atol=1e-14)


def test_the_library_key_tells_assembled_from_bare_and_one_structure_from_another(monkeypatch, tmp_path):
    from ernie_rws import codegen

    keys = []
    for robot_kind in ("point-mass", "point-mass", "wheel"):
        cfg = ProblemConfig(robot=robot_kind, added_mass=10.0, speed=0.18, N=5)
        robot = model_of(cfg)
        tr = problem.build_transcription(cfg, robot, build_dynamics(robot, None))
        keys.append(codegen.library_key(tr.nlp))
    assert keys[0] == keys[1] != keys[2]  # rebuilt: the same library; another structure: another
    bare = {k: tr.nlp[k] for k in ("x", "p", "f", "g")}
    bare_key = codegen.library_key(bare)
    assert bare_key != keys[2]  # nlpsol's own derivatives: another library
    assert set(codegen.derivative_options(tr.nlp)) == {"grad_f", "jac_g", "hess_lag"} and not codegen.derivative_options(bare)
    # other code assembling the derivatives (the assembly's or the elastic problem's): another library
    edited = tmp_path / "elastic.py"
    edited.write_bytes(codegen.DERIVATIVE_CODE[1].read_bytes() + b"\n# edited\n")
    monkeypatch.setattr(codegen, "DERIVATIVE_CODE", (codegen.DERIVATIVE_CODE[0], edited))
    assert codegen.library_key(tr.nlp) != keys[2] and codegen.library_key(bare) == bare_key  # (AD's: no such code)


@pytest.mark.parametrize("form", sorted(BUILDERS))
def test_the_elastic_problem_s_derivatives_equal_automatic_differentiation_and_stay_finite_at_a_zero_step(form):
    """The elastic problem's gradient, Jacobian and Hessian (from the gait NLP's constraint derivatives) equal
    nlpsol's AD of its graph; at d_s = 0, where c_et = E / (m g d_s) is singular, its Hessian is finite (it
    never evaluates the objective)."""
    from types import SimpleNamespace

    from ernie_rws.solve.elastic import elastic_nlp

    cfg = ProblemConfig(robot="wheel", added_mass=10.0, eta_neg_wheel=0.5, speed=0.18, N=5)
    robot = model_of(cfg)
    tr = BUILDERS[form](cfg, robot, build_dynamics(robot, None))
    nlp = elastic_nlp(SimpleNamespace(transcription=tr))
    ad = ca.nlpsol("ad", "ipopt", {k: nlp[k] for k in ("x", "p", "f", "g")}, {"print_time": False, "ipopt.print_level": 0})
    n = tr.lbg.shape[0]
    rng = np.random.default_rng(5)
    x = np.clip(rng.uniform(-1.0, 1.0, tr.lbx.shape[0]), tr.lbx, tr.ubx)
    x[-1] = 0.5 * (tr.lbx[-1] + tr.ubx[-1])
    p = np.asarray(tr.parameters(1e-2) if form == "contact-implicit" else tr.parameters(), dtype=float)
    lam_g = rng.standard_normal(n)
    X = np.concatenate([x, rng.uniform(0.0, 1.0, 2 * n)])
    _assert_equal_to_ad(nlp["derivatives"], ad, X, p, lam_g)
    if form == "contact-implicit":
        ix = robot.index("x_h")
        X0 = X.copy()
        X0[(cfg.N - 1) * tr.block + ix] = X0[ix]  # d_s = 0
        assert not np.isfinite(float(tr.functions["cost_of_transport"](X0[: len(x)], p)))
        assert np.all(np.isfinite(_dense(nlp["derivatives"]["hess_lag"](X0, p, 0.0, lam_g))))
        gait_hessian = _dense(tr.nlp["derivatives"]["hess_lag"](X0[: len(x)], p, 0.0, lam_g))
        assert not np.all(np.isfinite(gait_hessian))  # what the constraint-only Hessian avoids
