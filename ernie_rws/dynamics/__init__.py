"""Dynamics: CasADi functions of the equations of motion (1) and the foot kinematics.

One interface, two backends: ``pinocchio.casadi`` when it imports (conda builds of Pinocchio),
otherwise :mod:`ernie_rws.dynamics.rnea_casadi`, this package's own CasADi evaluation of
Pinocchio's algorithms over the same ``pinocchio.Model``.
"""

from .functions import Dynamics, available_backends, build_dynamics

__all__ = ["Dynamics", "available_backends", "build_dynamics"]
