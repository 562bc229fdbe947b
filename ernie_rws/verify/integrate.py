"""Does a plan's motion follow from its torques? Forward integration with numeric Pinocchio and SciPy.

The planned torques drive the robot with its stance foot (leg 1) pinned: the index-1 form of the
constrained dynamics,

    [ M    -J_1^T ] [ a   ]   [ B u - b(q, v) ]
    [ J_1    0    ] [ lam ] = [ -Jdot_1 v     ],

is integrated by an adaptive Runge-Kutta method (DOP853, tolerances 1e-10) from the plan's first
state, piece by piece between the plan's points so that the torque's interpolant is smooth on each
piece. Nothing here uses the NLP's CasADi functions: the model is rebuilt from the URDF text stored in
the result.

- A hybrid gait: u is the quadratic through knot, midpoint and knot on each interval (linear when the
  midpoint's torque is the knots' mean, as the transcription makes it), the integration
  runs over the whole single-support phase, then the impact map of the touchdown,
  [M -J_2^T; J_2 0] [v+; Lambda] = [M v-; 0], gives the state after the impact. Compared: the state
  before the impact with the plan's last point, and v+ with the plan's.
- A contact-implicit gait: u_i acts over its backward-Euler interval (t_{i-1}, t_i] (piecewise
  constant); the integration runs from waypoint 1 to waypoint N - 1, the last one before the
  touchdown interval, and compares the state there.

The pinned robot is unstable open loop: ``amplification`` measures by how much the half step
magnifies an error of the first state (about 1e4 on the optimal gaits), so the end-of-step gap of a
whole-step integration mostly shows that growth. The local errors, each interval integrated from the
plan's own state at its start, show the transcription's accuracy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

from ..model import ErnieModel, build_model
from ..result import GaitResult
from ..robot import load_description

RTOL = ATOL = 1e-10


@dataclass(frozen=True)
class IntegrationCheck:
    """The gap between a plan and its torques integrated forward (largest absolute entries)."""

    transcription: str
    duration: float  # [s] integrated
    q_error: float  # [m, rad] at the end of the integration
    v_error: float  # [m/s, rad/s] at the end of the integration (before the impact)
    v_plus_error: float  # [m/s, rad/s] after the impact (hybrid gaits; nan otherwise)
    stance_drift: float  # [m] largest displacement of the pinned stance foot along the way
    # per interval, integrated from the plan's own state at its start (local errors, not amplified):
    interval_q_errors: np.ndarray  # [m, rad] at the interval's end
    interval_v_errors: np.ndarray  # [m/s, rad/s] at the interval's end
    amplification: float  # |dx(T)| / |dx(0)| of a 1e-7 perturbation of the first state, largest over its entries [-]

    def summary(self) -> dict:
        out = {k: v for k, v in vars(self).items() if not isinstance(v, np.ndarray)}
        out["interval_q_error_max"] = float(self.interval_q_errors.max())
        out["interval_v_error_max"] = float(self.interval_v_errors.max())
        return out


class _Plant:
    """Numeric Pinocchio for one robot: the pinned-stance accelerations and the impact map."""

    def __init__(self, robot: ErnieModel):
        self.robot, self.data = robot, robot.model.createData()
        self.B = robot.B

    def _kinematics(self, q, v, foot: int):
        qp = self._update(q, v)
        return (qp, *self._frame(foot))

    def _update(self, q, v) -> np.ndarray:
        """Forward kinematics, joint Jacobians and frame placements at (q, v, a = 0); Pinocchio's q."""
        model, data, robot = self.robot.model, self.data, self.robot
        qp = robot.to_pinocchio_q(q)
        pin.forwardKinematics(model, data, qp, v, np.zeros(robot.nv))
        pin.computeJointJacobians(model, data, qp)
        pin.updateFramePlacements(model, data)
        return qp

    def _frame(self, foot: int):
        """(x, z) Jacobian, Jdot v and position of ``foot`` after :meth:`_update`."""
        model, data, robot = self.robot.model, self.data, self.robot
        fid = robot.foot_frame_id(robot.foot_frames[foot])
        J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[[0, 2], :]
        Jdot_v = pin.getFrameClassicalAcceleration(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).linear[[0, 2]]
        return J, Jdot_v, data.oMf[fid].translation[[0, 2]].copy()

    def _pinned(self, q, v, feet):
        """(Pinocchio's q, the stacked (x, z) Jacobians of ``feet`` (a foot or a tuple of feet), their Jdot v)."""
        qp = self._update(q, v)
        rows = [self._frame(f) for f in ((feet,) if isinstance(feet, int) else tuple(feet))]
        return qp, np.vstack([r[0] for r in rows]), np.concatenate([r[1] for r in rows])

    def mass(self, qp):
        M = pin.crba(self.robot.model, self.data, qp)
        return np.triu(M) + np.triu(M, 1).T

    def acceleration(self, q, v, u, foot=0) -> np.ndarray:
        """a of the robot with ``foot`` (a foot or a tuple of feet) pinned, under the torques u."""
        return self.pinned_dynamics(q, v, u, foot)[0]

    def pinned_dynamics(self, q, v, u, feet=0) -> tuple[np.ndarray, np.ndarray]:
        """(a, the pinned feet's forces (x, z) each) of the robot with ``feet`` pinned, under the torques u."""
        qp, J, Jdot_v = self._pinned(q, v, feet)
        M = self.mass(qp)
        b = pin.nonLinearEffects(self.robot.model, self.data, qp, v)
        nv, k = self.robot.nv, J.shape[0]
        K = np.block([[M, -J.T], [J, np.zeros((k, k))]])
        x = np.linalg.solve(K, np.concatenate([self.B @ u - b, -Jdot_v]))
        return x[:nv], x[nv:]

    def foot(self, q, foot: int = 0) -> np.ndarray:
        return self._kinematics(q, np.zeros(self.robot.nv), foot)[3]

    def foot_jacobian(self, q, foot: int = 0) -> np.ndarray:
        """The (x, z) Jacobian of ``foot`` at q."""
        return self._kinematics(q, np.zeros(self.robot.nv), foot)[1]

    def foot_velocity(self, q, v, foot: int = 0) -> np.ndarray:
        """J v of ``foot`` [m/s]."""
        return self._kinematics(q, v, foot)[1] @ v

    def foot_acceleration(self, q, v, a, foot: int = 0) -> np.ndarray:
        """J a + Jdot v of ``foot`` [m/s^2]."""
        _, J, Jdot_v, _ = self._kinematics(q, v, foot)
        return J @ a + Jdot_v

    def impact(self, q, v_minus, foot=1) -> np.ndarray:
        """v+ of a rigid, perfectly plastic touchdown of ``foot`` (a tuple of feet: those at rest after it)."""
        qp, J, _ = self._pinned(q, v_minus, foot)
        M = self.mass(qp)
        k = J.shape[0]
        K = np.block([[M, -J.T], [J, np.zeros((k, k))]])
        return np.linalg.solve(K, np.concatenate([M @ v_minus, np.zeros(k)]))[: self.robot.nv]


def _quadratic(t0, t1, u0, um, u1):
    """The quadratic through (t0, u0), ((t0 + t1) / 2, um), (t1, u1)."""
    def u(t):
        s = (t - t0) / (t1 - t0)
        return u0 * (1 - s) * (1 - 2 * s) + um * 4 * s * (1 - s) + u1 * s * (2 * s - 1)
    return u


def _integrate(plant: _Plant, x0: np.ndarray, pieces, stance_start: np.ndarray, feet=0) -> tuple[np.ndarray, float]:
    """Integrate over each (t0, t1, u(t)) in turn with ``feet`` pinned; the final state and the stance foot's largest drift [m]."""
    nv = plant.robot.nv
    x, drift = np.asarray(x0, dtype=float), 0.0
    for t0, t1, u in pieces:
        def rhs(t, y, u=u):
            return np.concatenate([y[nv:], plant.acceleration(y[:nv], y[nv:], u(t), feet)])
        sol = solve_ivp(rhs, (t0, t1), x, method="DOP853", rtol=RTOL, atol=ATOL)
        if not sol.success:
            raise RuntimeError(f"forward integration failed at t = {sol.t[-1]:.4f} s: {sol.message}")
        x = sol.y[:, -1]
        drift = max(drift, float(np.abs(plant.foot(x[:nv]) - stance_start).max()))
    return x, drift


def integrate_gait(result: GaitResult, amplification: bool = False) -> IntegrationCheck:
    """Integrate ``result``'s torques forward (see the module docstring) and compare with its plan;
    ``amplification``: also measure the half step's error growth (2 nv more integrations; else nan)."""
    robot = build_model(load_description(result.urdf))
    plant = _Plant(robot)
    n = single_support_points(result)  # a double-support phase is checked by double_support_check
    nv, q, v, u, t = robot.nv, result.q[:n], result.v[:n], result.u[:n], result.t[:n]
    hybrid = result.impact is not None  # a plan with an impact map: collocated, torques piecewise linear
    last = len(t) - 1 if hybrid else len(t) - 2  # contact-implicit: waypoint N - 1, before the touchdown interval
    if hybrid:
        pieces = [(t[k], t[k + 2], _quadratic(t[k], t[k + 2], u[k], u[k + 1], u[k + 2])) for k in range(0, len(t) - 2, 2)]
    else:
        pieces = [(t[i - 1], t[i], (lambda _t, ui=u[i]: ui)) for i in range(1, last + 1)]
    x0 = np.concatenate([q[0], v[0]])
    x, drift = _integrate(plant, x0, pieces, plant.foot(q[0]))
    ends = [int(np.searchsorted(t, t1)) for _, t1, _ in pieces]
    starts = [0, *ends[:-1]]
    local = np.array([np.abs(_integrate(plant, np.concatenate([q[i], v[i]]), [piece], plant.foot(q[i]))[0] - np.concatenate([q[j], v[j]]))
                      for piece, i, j in zip(pieces, starts, ends)])
    growth = 0.0 if amplification else float("nan")
    for k in range(2 * nv if amplification else 0):
        dx = np.zeros(2 * nv)
        dx[k] = 1e-7
        growth = max(growth, float(np.abs(_integrate(plant, x0 + dx, pieces, plant.foot(q[0]))[0] - x).max() / 1e-7))
    q_err = float(np.abs(x[:nv] - q[last]).max())
    v_err = float(np.abs(x[nv:] - v[last]).max())
    v_plus_err = float("nan")
    if hybrid:
        feet = 1 if n == len(result.t) else (1, 0)  # into double support: both feet at rest after the touchdown
        v_plus_err = float(np.abs(plant.impact(x[:nv], x[nv:], feet) - result.impact["v_plus"]).max())
    return IntegrationCheck(result.config.transcription, float(t[last] - t[0]), q_err, v_err, v_plus_err, drift,
                            local[:, :nv].max(axis=1), local[:, nv:].max(axis=1), growth)


def single_support_points(result: GaitResult) -> int:
    """How many of a gait's points are its single-support phase's (all but a hybrid gait's double-support phase)."""
    if result.impact is not None and "phases" in result.impact:
        return int(result.impact["phases"][0])
    return len(result.t)


def double_support_check(result: GaitResult) -> dict[str, np.ndarray | float]:
    """A hybrid gait's double-support phase, from numeric Pinocchio (both feet pinned, the plan's torques).

    ``drift`` [m] and ``speed`` [m/s] of both feet at each of its points (from where they stood at its first
    point); ``interval_q_errors`` [m, rad] and ``interval_v_errors`` [m/s, rad/s], each interval integrated
    from the plan's state at its start; ``v_plus_error``: the plan's v+ against the rigid touchdown with both
    feet at rest after it; ``normal_force`` (points, 2) [N] the feet's normal forces of the pinned dynamics at
    the plan's states and torques (stance foot, touched-down foot); ``liftoff_acceleration`` [m/s^2]: the
    trailing foot's vertical acceleration at the next single-support phase's first point (leg 2 there), its
    force gone.
    """
    robot = build_model(load_description(result.urdf))
    plant = _Plant(robot)
    n, nv, both = single_support_points(result), robot.nv, (0, 1)
    if n == len(result.t):
        raise ValueError("the gait has no double-support phase (impact['phases'])")
    q, v, u, t = result.q[n:], result.v[n:], result.u[n:], result.t[n:]
    start = np.concatenate([plant.foot(q[0], 0), plant.foot(q[0], 1)])
    feet = np.array([np.concatenate([plant.foot(qk, 0), plant.foot(qk, 1)]) for qk in q])
    speed = np.array([max(np.abs(plant.foot_velocity(qk, vk, 0)).max(), np.abs(plant.foot_velocity(qk, vk, 1)).max())
                      for qk, vk in zip(q, v)])
    local = []
    for k in range(0, len(t) - 2, 2):
        piece = (t[k], t[k + 2], _quadratic(t[k], t[k + 2], u[k], u[k + 1], u[k + 2]))
        x, _ = _integrate(plant, np.concatenate([q[k], v[k]]), [piece], plant.foot(q[k]), both)
        local.append(np.abs(x - np.concatenate([q[k + 2], v[k + 2]])))
    local = np.array(local)
    forces = np.array([plant.pinned_dynamics(qk, vk, uk, both)[1][[1, 3]] for qk, vk, uk in zip(q, v, u)])
    a0, _ = plant.pinned_dynamics(result.q[0], result.v[0], result.u[0], 0)
    v_plus = plant.impact(result.q[n - 1], result.v[n - 1], (1, 0))
    return {"drift": np.abs(feet - start).max(axis=1), "speed": speed, "interval_q_errors": local[:, :nv].max(axis=1),
            "interval_v_errors": local[:, nv:].max(axis=1), "v_plus_error": float(np.abs(v_plus - result.impact["v_plus"]).max()),
            "normal_force": forces, "liftoff_acceleration": float(plant.foot_acceleration(result.q[0], result.v[0], a0, 1)[1])}


def plan_inconsistency(result: GaitResult, samples: int = 400, window: tuple[float, float] = (0.1, 0.9)) -> dict:
    """How far the plan's torques are from those that produce its motion in continuous time.

    u_ID: the inverse dynamics of the stance-pinned robot along a cubic spline of the plan's q (its
    own phase rate: v and a are the spline's derivatives), solved with the stance force for
    B u_ID + J_1^T lam = M a + b in least squares (what no torque can supply is ``residual``, the
    unactuated directions). Returned, over ``samples`` times in the ``window`` of the phase (s = t / T):
    ``inconsistency`` RMS(u_ID - u_plan) / RMS(u_plan) [-], with u_plan interpolated linearly between
    the points (the hybrid transcription's torque; for a contact-implicit plan each u_i is placed at
    the middle of its interval), and ``residual`` RMS of the unactuated part [N m].
    """

    robot = build_model(load_description(result.urdf))
    plant = _Plant(robot)
    t, T = result.t, result.duration
    hybrid = result.impact is not None  # a plan with an impact map: collocated, torques piecewise linear
    spline = CubicSpline(t, result.q, axis=0)
    t_u = t if hybrid else np.concatenate([[0.0], t[1:] - result.h / 2])
    u_src = result.u if hybrid else np.vstack([result.u[1], result.u[1:]])
    ts = np.linspace(window[0] * T, window[1] * T, samples)
    du, up, res = [], [], []
    for tk in ts:
        q, v, a = spline(tk), spline(tk, 1), spline(tk, 2)
        qp, J, _, _ = plant._kinematics(q, v, 0)
        rhs = plant.mass(qp) @ a + pin.nonLinearEffects(robot.model, plant.data, qp, v)
        A = np.hstack([plant.B, J.T])
        sol, *_ = np.linalg.lstsq(A, rhs, rcond=None)
        u_plan = np.array([np.interp(tk, t_u, u_src[:, j]) for j in range(robot.nu)])
        du.append(sol[: robot.nu] - u_plan)
        up.append(u_plan)
        res.append(rhs - A @ sol)
    du, up, res = np.array(du), np.array(up), np.array(res)
    return {"inconsistency": float(np.sqrt((du**2).mean()) / np.sqrt((up**2).mean())),
            "residual": float(np.sqrt((res**2).sum(axis=1).mean()))}


def stance_pin(result: GaitResult) -> dict[str, np.ndarray]:
    """How well a plan pins its stance foot (leg 1), from numeric Pinocchio at each of its points.

    ``drift`` [m]: the foot's displacement from its position at the first point; ``speed`` [m/s]: its
    velocity's largest component; ``acceleration`` [m/s^2]: the largest component of J a + Jdot v (hybrid
    plans, which carry a). For a hybrid plan also, per interval, ``relaxation`` [m]: the largest entry of
    h J_1(q_m)^T gamma, how far the pin's slacks relax its q rows (q' = v) over the interval.
    """
    robot = build_model(load_description(result.urdf))
    plant = _Plant(robot)
    foot = np.array([plant.foot(q) for q in result.q])
    out = {"drift": np.abs(foot - foot[0]).max(axis=1), "speed": np.array([np.abs(plant.foot_velocity(q, v)).max()
                                                                             for q, v in zip(result.q, result.v)])}
    if result.impact is not None:
        out["acceleration"] = np.array([np.abs(plant.foot_acceleration(q, v, a)).max()
                                        for q, v, a in zip(result.q, result.v, result.impact["a"])])
        gamma = result.impact.get("pin_slack")
        if gamma is not None:
            widths = np.diff(result.t[0::2])
            out["relaxation"] = np.array([np.abs(h * plant.foot_jacobian(qm).T @ g.reshape(-1, 2).T).max()
                                          for h, qm, g in zip(widths, result.q[1::2], gamma)])
    return out
