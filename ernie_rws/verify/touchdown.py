"""Where a gait's energy goes at touchdown, and the work each rate rule books against the work the dynamics do.

Both from numeric Pinocchio and the gait's own arrays (no code of the NLP):

- :func:`touchdown_energy`: the kinetic energy before and after the touchdown. A hybrid gait's touchdown is a
  rigid, perfectly plastic impact (v- at its last point, v+ in ``impact["v_plus"]``), so the energy lost there is
  1/2 (v- - v+)' M (v- - v+) >= 0. A contact-implicit gait's touchdown is its last backward-Euler interval
  (waypoints N - 1 to N: the swing foot reaches the ground at its end, unloaded, and the trailing foot pushes off),
  in which the motors act: :func:`interval_energy` of that interval.
- :func:`interval_energy`: one backward-Euler interval's energy balance: the kinetic energy before and after it,
  the motors' work over it as the dynamics do it (u_i B' v_i h, since q_i - q_{i-1} = h v_i) and as the trapezoid
  rule books it, and what the contact forces and the integration took (the mechanical energy's drop, kinetic and
  potential, plus the motors' work). The foot that lands at waypoint N is stopped in interval 1 of the next half
  step (its normal force acts from waypoint 2 on): by the leg swap, interval 1 of the same gait.
- :func:`booked_work`: the motors' positive and net mechanical work over the half step under each rate rule and
  as the dynamics do it [J] (for a hybrid gait, Simpson's rule along its polynomials; there is no rate rule).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..model import build_model
from ..result import GaitResult
from ..robot import load_description
from ..transcription.hybrid import point_weights
from .integrate import single_support_points


def _mass(robot, q) -> np.ndarray:
    M = pin.crba(robot.model, robot.model.createData(), robot.to_pinocchio_q(q))
    return np.triu(M) + np.triu(M, 1).T


def _kinetic(M: np.ndarray, v: np.ndarray) -> float:
    return float(0.5 * v @ M @ v)


def _potential(robot, q) -> float:
    return float(pin.computePotentialEnergy(robot.model, robot.model.createData(), robot.to_pinocchio_q(q)))


def touchdown_energy(result: GaitResult) -> dict[str, float]:
    """Kinetic energy [J] before and after the touchdown and what became of the difference (see the module)."""
    robot = build_model(load_description(result.urdf))
    if result.impact is not None:
        n = single_support_points(result)  # the touchdown ends the single-support phase
        M = _mass(robot, result.q[n - 1])
        v_minus, v_plus = result.v[n - 1], np.asarray(result.impact["v_plus"])
        dv = v_minus - v_plus
        return {"before": _kinetic(M, v_minus), "after": _kinetic(M, v_plus), "lost": _kinetic(M, dv),
                "motor_work": 0.0, "motor_work_booked": 0.0}
    return interval_energy(result, result.N - 1, robot)


def interval_energy(result: GaitResult, i: int, robot=None) -> dict[str, float]:
    """The energy balance [J] of a contact-implicit gait's backward-Euler interval i (waypoints i - 1 to i, in
    1..N - 1; see the module): kinetic energy before and after, the motors' work as the dynamics do it and as the
    trapezoid rule books it, and ``lost``, what the contact forces and the integration took."""
    if result.impact is not None or not 1 <= i <= result.N - 1:
        raise ValueError(f"interval {i}: a contact-implicit gait's intervals are 1..{result.N - 1}")
    robot = robot or build_model(load_description(result.urdf))
    q0, q1, v0, v1 = result.q[i - 1], result.q[i], result.v[i - 1], result.v[i]
    before, after = _kinetic(_mass(robot, q0), v0), _kinetic(_mass(robot, q1), v1)
    work = float(result.h * result.u[i] @ (robot.B.T @ v1))
    booked = float(result.h * result.u[i] @ (robot.B.T @ (v0 + v1) / 2.0))
    drop = before + _potential(robot, q0) - after - _potential(robot, q1)
    return {"before": before, "after": after, "lost": drop + work, "motor_work": work, "motor_work_booked": booked}


def quadrature_weights(result: GaitResult) -> np.ndarray:
    """Simpson's weights [s] of a hybrid gait's points, each phase on its own intervals (a phase's duration over its
    intervals; the points' spacing is half an interval)."""
    cfg, n = result.config, single_support_points(result)
    h_double = (result.t[-1] - result.t[n]) / cfg.double_support if n < len(result.t) else None
    return point_weights(cfg, (result.t[n - 1] - result.t[0]) / cfg.N, h_double)


def booked_work(result: GaitResult) -> dict[str, float]:
    """The motors' mechanical work over the half step [J]: positive and net, as the dynamics do it and, for a
    contact-implicit gait, as the trapezoid rule books it."""
    robot = build_model(load_description(result.urdf))
    if result.impact is not None:
        power = result.u * (result.v @ robot.B)  # (points, nu) [W]
        weights = quadrature_weights(result)
        return {"dynamics_positive": float(weights @ np.maximum(power, 0.0).sum(axis=1)),
                "dynamics_net": float(weights @ power.sum(axis=1))}
    u, v, h = result.u[1:], result.v, result.h
    rates = {"dynamics": v[1:] @ robot.B, "trapezoid": (v[:-1] + v[1:]) / 2.0 @ robot.B}
    out = {}
    for name, w in rates.items():
        out[f"{name}_positive"] = float(h * np.maximum(u * w, 0.0).sum())
        out[f"{name}_net"] = float(h * (u * w).sum())
    return out
