"""The NLP's derivatives assembled from the derivatives of its mapped SX functions.

A transcription's NLP is a few small SX functions (one of a waypoint, one of an interval, ...), each
mapped over the grid on inputs that are affine in the decision vector x, and an MX "glue" around
their outputs: concatenations, the periodicity, the objective. Left to CasADi's automatic
differentiation of the whole MX graph, the constraint Jacobian and the Hessian of the Lagrangian
come from forward and reverse sweeps through the mapped functions, which generate 10 MB of C
(``benchmarks/compile.py``). Here they are assembled by the chain rule instead. With each mapped
function's outputs y = F(z), z = A x + c(p) (A constant, checked), the glue f, g = G(x, y, p):

    jac_g = G_x + G_y J_y,                 J_y = blockdiag_i(F'(z_i)) A
    hess  = L_xx + L_xy J_y + J_y' L_yx + J_y' L_yy J_y + sum_F A' blockdiag_i(d2(mu_i . F)(z_i)) A

for the Lagrangian L = sigma f + lam' g of the glue and mu = dL/dy. The SX Jacobian and Hessian of
one instance of each function are the only large bodies (each generated once, mapped); the glue's
own derivatives come from CasADi's AD of the small graph without the maps; the rest is products of
sparse matrices with constant ones. The values are the same as AD's, up to rounding
(``tests/test_assembly.py``).

Usage: ``asm = Assembly(x, p)``; ``out = asm.map(F, M, name=input, ...)`` in place of
``F.map(M)(name=input, ...)`` (inputs of one column are repeated); build f and g from ``out``; then
``asm.nlp(f, g)`` gives the NLP dict: x, p, f, g with the maps in place, and ``derivatives``, the
functions ``grad_f``, ``jac_g``, ``hess_lag`` that ``casadi.nlpsol`` takes as options
(:mod:`ernie_rws.codegen` compiles them into the NLP's library).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np


@dataclass
class _Term:
    flat: ca.Function  # z -> y, both dense columns: one instance
    M: int  # instances
    Z: ca.MX  # (nz, M) the instances' inputs, affine in x
    A: ca.DM  # d vec(Z) / dx, constant
    y: ca.MX  # (ny M) placeholder symbol of the outputs, instance after instance
    real: ca.MX  # (ny M) the outputs: the mapped function on Z

    @property
    def ny(self) -> int:
        return self.flat.size1_out(0)


class Assembly:
    """Mapped SX functions of an NLP and the chain rule through them (see the module's docstring)."""

    def __init__(self, x: ca.MX, p: ca.MX, options: dict | None = None):
        """``options``: of the mapped functions, for where CasADi differentiates the NLP's graph itself
        (nlpsol's ``nlp_grad``, an NLP built on this one such as the elastic problem)."""
        self.x, self.p = x, p
        self.options = dict(options or {})
        self.terms: list[_Term] = []

    # -- building ----------------------------------------------------------------------------
    def map(self, F: ca.Function, M: int, **inputs) -> dict[str, ca.MX]:
        """``F.map(M)(**inputs)``, recorded: each input (dense, F's rows by M columns, or one column
        repeated) must be affine in x; returns F's outputs by name, each (rows, M)."""
        missing = sorted(set(F.name_in()) - set(inputs))
        if missing or set(inputs) - set(F.name_in()):
            raise ValueError(f"inputs of {F.name()}: {sorted(inputs)}; allowed and required: {F.name_in()}")
        cols = []
        for i, name in enumerate(F.name_in()):
            e = ca.MX(inputs[name])
            if not F.sparsity_in(i).is_dense() or F.size2_in(i) != 1:
                raise ValueError(f"input {name} of {F.name()}: {F.sparsity_in(i).dim()}, allowed: dense columns")
            if e.shape == (F.size1_in(i), 1) and M > 1:
                e = ca.repmat(e, 1, M)
            if e.shape != (F.size1_in(i), M):
                raise ValueError(f"input {name} of {F.name()}: shape {e.shape}, allowed: ({F.size1_in(i)}, {M}) or ({F.size1_in(i)}, 1)")
            cols.append(ca.densify(e))
        Z = ca.vertcat(*cols)
        for t in self.terms:
            if ca.depends_on(ca.vec(Z), t.y):
                raise ValueError(f"inputs of {F.name()} depend on the outputs of {t.flat.name()}: allowed, x and p only")
        z = ca.SX.sym("z", Z.shape[0])
        args = ca.vertsplit(z, np.cumsum([0] + [F.size1_in(i) for i in range(F.n_in())]).tolist())
        outs = F.call(args)
        flat = ca.Function(F.name(), [z], [ca.vertcat(*[ca.vec(ca.densify(o)) for o in outs])], self.options)
        y = ca.MX.sym(f"y_{F.name()}_{len(self.terms)}", flat.size1_out(0) * M)
        term = _Term(flat, M, Z, self._affine(F.name(), Z), y, ca.vec(flat.map(M)(Z)))
        self.terms.append(term)
        Y = ca.reshape(y, term.ny, M)
        offsets = np.cumsum([0] + [o.numel() for o in outs])
        return {F.name_out(k): Y[int(offsets[k]) : int(offsets[k + 1]), :] for k in range(F.n_out())}

    def _affine(self, name: str, Z: ca.MX) -> ca.DM:
        """d vec(Z) / dx as a constant; a clear error if it is not constant."""
        J = ca.Function("A", [self.x, self.p], [ca.jacobian(ca.vec(Z), self.x)])
        rng = np.random.default_rng(0)
        A0, A1 = (J(rng.standard_normal(self.x.shape[0]), rng.standard_normal(self.p.shape[0])) for _ in range(2))
        if float(ca.mmax(ca.fabs(A0 - A1))) > 0.0:
            raise ValueError(f"inputs of {name}: not affine in x; allowed: affine (slices, scales, constant maps)")
        return ca.sparsify(A0)

    def real(self, *exprs: ca.MX) -> list[ca.MX]:
        """``exprs`` with the outputs' placeholders replaced by the mapped functions."""
        return ca.substitute(list(exprs), [t.y for t in self.terms], [t.real for t in self.terms])

    def nlp(self, f: ca.MX, g: ca.MX) -> dict:
        """The NLP dict of f and g (built on the placeholders): x, p, f, g with the maps in place,
        ``derivatives`` (:meth:`derivatives`) and ``assembly``, this object (for
        :meth:`constraint_derivatives`, of an NLP built on this one's constraints)."""
        f_real, g_real = self.real(f, g)
        self._g = g
        return {"x": self.x, "p": self.p, "f": f_real, "g": g_real, "derivatives": self.derivatives(f, g), "assembly": self}

    def constraint_derivatives(self) -> dict[str, ca.Function]:
        """:meth:`derivatives` of the constraints of :meth:`nlp` alone, with a zero objective: ``jac_g``, and
        ``hess_lag`` the Hessian of lam_g' g only. An objective with a singular point (c_et's 1/d_s at
        d_s = 0) would make ``hess_lag`` NaN there even at lam_f = 0; this one never evaluates it."""
        return self.derivatives(ca.MX(1, 1), self._g)

    # -- derivatives -------------------------------------------------------------------------
    def _jacobian_y(self) -> ca.MX:
        """J_y = d y / dx: for each function the block diagonal of its instances' Jacobians, times A."""
        blocks = []
        for t in self.terms:
            jac = _sx_jacobian(t.flat)
            nz = jac.map(t.M)(t.Z)  # (ny, nz M), instance after instance
            diag = ca.diagcat(*[ca.DM(jac.sparsity_out(0), 1.0)] * t.M).sparsity()
            blocks.append(ca.mtimes(ca.MX(diag, ca.vec(nz.nz[:])), t.A))  # vec: a one-row function's nonzeros come as a row
        return ca.vertcat(*blocks)

    def derivatives(self, f: ca.MX, g: ca.MX) -> dict[str, ca.Function]:
        """``grad_f``, ``jac_g`` and ``hess_lag`` of the NLP f(x), g(x) (built on the placeholders),
        with the signatures of the functions ``casadi.nlpsol`` generates."""
        x, p = self.x, self.p
        y = ca.vertcat(*[t.y for t in self.terms])
        Jy = self._jacobian_y()
        sigma, lam = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", g.shape[0])
        V = ca.vertcat(x, y)
        nx = x.shape[0]

        G = ca.jacobian(g, V)
        jac_g = G[:, :nx] + ca.mtimes(G[:, nx:], Jy)
        F = ca.gradient(f, V)
        grad_f = F[:nx] + ca.mtimes(Jy.T, F[nx:])

        lag = sigma * f + ca.dot(lam, g)
        dL = ca.gradient(lag, V)
        H = ca.jacobian(dL, V, {"symmetric": True})
        Hxx, Hxy, Hyy = H[:nx, :nx], H[:nx, nx:], H[nx:, nx:]
        hess = Hxx + ca.mtimes(Hxy, Jy)
        hess = hess + hess.T - Hxx  # L_xx + L_xy J_y + its transpose
        if Hyy.nnz():
            hess = hess + ca.mtimes(Jy.T, ca.mtimes(Hyy, Jy))
        mu = dL[nx:]
        start = 0
        for t in self.terms:
            n = t.ny * t.M
            hfun = _sx_hessian(t.flat)
            blocks = hfun.map(t.M)(t.Z, ca.reshape(mu[start : start + n], t.ny, t.M))  # (nz, nz M)
            start += n
            diag = ca.diagcat(*[ca.DM(hfun.sparsity_out(0), 1.0)] * t.M).sparsity()
            Hb = ca.MX(diag, blocks.nz[:])
            hess = hess + ca.mtimes(t.A.T, ca.mtimes(Hb, t.A))
        hess = ca.triu(hess)

        f_r, g_r, grad_r, jac_r, hess_r = self.real(f, g, grad_f, jac_g, hess)
        return {
            "grad_f": ca.Function("nlp_grad_f", [x, p], [f_r, grad_r], ["x", "p"], ["f", "grad_f_x"]),
            "jac_g": ca.Function("nlp_jac_g", [x, p], [g_r, jac_r], ["x", "p"], ["g", "jac_g_x"]),
            "hess_lag": ca.Function("nlp_hess_l", [x, p, sigma, lam], [hess_r], ["x", "p", "lam_f", "lam_g"],
                                    ["triu_hess_gamma_x_x"]),
        }


def _sx_jacobian(flat: ca.Function) -> ca.Function:
    z = ca.SX.sym("z", flat.size1_in(0))
    return ca.Function(f"{flat.name()}_jac", [z], [ca.jacobian(flat(z), z)])


def _sx_hessian(flat: ca.Function) -> ca.Function:
    z, mu = ca.SX.sym("z", flat.size1_in(0)), ca.SX.sym("mu", flat.size1_out(0))
    return ca.Function(f"{flat.name()}_hess", [z, mu], [ca.hessian(ca.dot(mu, flat(z)), z)[0]])
