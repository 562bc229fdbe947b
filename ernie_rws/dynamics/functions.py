"""The dynamics interface: named CasADi functions of minimal coordinates (q, v), each of length nv.

==================  =====================  ==========================================================
function            inputs -> outputs      meaning
==================  =====================  ==========================================================
``mass_matrix``     q -> M                 M(q), nv x nv (equals ``pinocchio.crba``)
``bias``            q, v -> b              C(q, v) v + G(q) (equals ``pinocchio.nonLinearEffects``)
``gravity``         q -> g                 G(q) (equals ``pinocchio.computeGeneralizedGravity``)
``foot_position``   q -> p                 world (x, z) of each foot, stacked [x1, z1, x2, z2] [m]
``foot_jacobian``   q -> J                 d p / d q, (2 n_feet) x nv (x, z rows of the
                                           LOCAL_WORLD_ALIGNED frame Jacobian)
``foot_velocity``   q, v -> pdot           J(q) v [m/s]
==================  =====================  ==========================================================
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import ConfigError
from ..model import ErnieModel, build_model, config_description
from .rnea_casadi import CasadiRBD


def available_backends() -> tuple[str, ...]:
    """Backends that work in this environment, preferred first."""
    try:
        import pinocchio.casadi  # noqa: F401
    except ImportError:
        return ("casadi-rnea",)
    return ("pinocchio-casadi", "casadi-rnea")


@dataclass(frozen=True, eq=False)
class Dynamics:
    """CasADi functions of one robot model (see the module docstring for the table)."""

    robot: ErnieModel
    backend: str
    mass_matrix: ca.Function
    bias: ca.Function
    gravity: ca.Function
    foot_position: ca.Function
    foot_jacobian: ca.Function
    foot_velocity: ca.Function

    @property
    def nv(self) -> int:
        return self.robot.nv


def _pinocchio_q(robot: ErnieModel, q):
    """Minimal coordinates to Pinocchio's q, symbolically ((cos, sin) for unbounded joints)."""
    parts = []
    for joint in robot.model.joints[1:]:
        qi = q[joint.idx_v : joint.idx_v + joint.nv]
        parts.append(qi if joint.nq == joint.nv else ca.vertcat(ca.cos(qi), ca.sin(qi)))
    return ca.vertcat(*parts)


def _expressions_casadi_rnea(robot: ErnieModel, q, v):
    rbd = CasadiRBD(robot.model)
    zero = ca.SX.zeros(robot.nv)
    a = ca.SX.sym("a", robot.nv)
    # RNEA is linear in a: M is its Jacobian with velocity and gravity removed
    M = ca.jacobian(rbd.rnea(q, zero, a, gravity=np.zeros(3)), a)
    bias = rbd.rnea(q, v, zero)
    grav = rbd.rnea(q, zero, zero)
    feet = [rbd.frame_position(q, robot.foot_frame_id(f)) for f in robot.foot_frames]
    return M, bias, grav, feet


def _expressions_pinocchio_casadi(robot: ErnieModel, q, v):
    import pinocchio.casadi as cpin

    cmodel = cpin.Model(robot.model)
    cdata = cmodel.createData()
    qp = _pinocchio_q(robot, q)
    M = cpin.crba(cmodel, cdata, qp)
    M = ca.triu(M) + ca.triu(M, False).T  # crba fills the upper triangle only
    bias = cpin.nonLinearEffects(cmodel, cdata, qp, v)
    grav = cpin.computeGeneralizedGravity(cmodel, cdata, qp)
    cpin.framesForwardKinematics(cmodel, cdata, qp)
    feet = [cdata.oMf[robot.foot_frame_id(f)].translation for f in robot.foot_frames]
    return M, bias, grav, feet


def build_dynamics(robot: ErnieModel, backend: str | None = None) -> Dynamics:
    """CasADi dynamics of ``robot``; ``backend`` is ``"pinocchio-casadi"``, ``"casadi-rnea"`` or
    None for the first of :func:`available_backends`."""
    backends = available_backends()
    backend = backends[0] if backend is None else backend
    if backend not in backends:
        raise ConfigError("backend", backend, f"available here: {list(backends)}")
    q = ca.SX.sym("q", robot.nv)
    v = ca.SX.sym("v", robot.nv)
    build = _expressions_pinocchio_casadi if backend == "pinocchio-casadi" else _expressions_casadi_rnea
    M, bias, grav, feet = build(robot, q, v)
    # x and z only: the motion is planar
    p = ca.vertcat(*[ca.vertcat(f[0], f[2]) for f in feet])
    J = ca.jacobian(p, q)  # dq/dt = v in minimal coordinates, so dp/dt = J v
    return Dynamics(
        robot=robot,
        backend=backend,
        mass_matrix=ca.Function("mass_matrix", [q], [M], ["q"], ["M"]),
        bias=ca.Function("bias", [q, v], [bias], ["q", "v"], ["b"]),
        gravity=ca.Function("gravity", [q], [grav], ["q"], ["g"]),
        foot_position=ca.Function("foot_position", [q], [p], ["q"], ["p"]),
        foot_jacobian=ca.Function("foot_jacobian", [q], [J], ["q"], ["J"]),
        foot_velocity=ca.Function("foot_velocity", [q, v], [J @ v], ["q", "v"], ["pdot"]),
    )


@dataclass(frozen=True, eq=False)
class MassDynamics:
    """M(q, m) and C(q, v) v + G(q, m) of a robot variant as functions of its added mass m [kg].

    Both are linear in the inertial parameters of each body, and the added body's (a point mass at the
    hip, or a ring of fixed radius on the hip axis) are proportional to m, so the variant's dynamics
    at two reference masses give them exactly at every m: f(m) = f(1) + (m - 1) (f(2) - f(1)). One
    compiled NLP then serves every mass of a sweep (the mass is an NLP parameter).
    """

    mass_matrix: ca.Function  # (q, m) -> M
    bias: ca.Function  # (q, v, m) -> b


def build_mass_dynamics(config, backend: str | None = None) -> MassDynamics:
    """The mass-parametric dynamics of ``config``'s variant (``"point-mass"`` or ``"wheel"``; its wheel radius and
    rotor inertia: the rotors' reflected inertia does not depend on the mass, so it passes through unchanged)."""
    one, two = (build_dynamics(build_model(config_description(config, m)), backend) for m in (1.0, 2.0))
    nv = one.nv
    q, v, m = ca.SX.sym("q", nv), ca.SX.sym("v", nv), ca.SX.sym("m")
    M1, M2 = one.mass_matrix(q), two.mass_matrix(q)
    b1, b2 = one.bias(q, v), two.bias(q, v)
    M, b = ca.cse(M1 + (m - 1.0) * (M2 - M1)), ca.cse(b1 + (m - 1.0) * (b2 - b1))
    return MassDynamics(ca.Function("mass_matrix_m", [q, m], [M], ["q", "m"], ["M"]),
                        ca.Function("bias_m", [q, v, m], [b], ["q", "v", "m"], ["b"]))
