"""The walking controller: hybrid-zero-dynamics virtual constraints with input-output linearisation.

Why this one. ERNIE is underactuated by one in single support (five degrees of freedom over the
pinned stance foot, four limb motors; the wheel adds a sixth degree of freedom and a fifth motor).
A clock-indexed joint PD around the plan's torques falls in the third half step: the unactuated
rotation about the stance foot runs ahead of or behind the clock, and nothing corrects the torso's
lean (its stride map has a multiplier of about 12). The field's answer for this class of robot -
ERNIE's own lineage (RABBIT, MABEL, ERNIE at Michigan; Westervelt, Grizzle et al., "Feedback
Control of Dynamic Bipedal Robot Locomotion", 2007) - is to index the plan by a monotonic function
of the configuration instead of time, and to zero the four outputs

    y = q_a - h_d(theta),  q_a = (hip_1, knee_1, hip_2, knee_2),  theta = x_h - x_stance foot [m]

by computed torque on the stance-constrained dynamics. With y = 0 the robot moves on a one degree
of freedom surface (the hybrid zero dynamics) on which the optimal gait is a periodic orbit; the
impacts make that orbit attractive, and the torso's pitch is fixed by theta and the outputs, so it
cannot drift. Stability is then measured (``stability.py``), not assumed. A transverse LQR would
need the gait's linearisation along a continuous-time orbit that the backward-Euler plan only
approximates, and a gain schedule re-derived for every gait; the virtual constraints need only the
plan and the model.

The law, at every control step (canonical frame: leg 1 in stance):

- constrained dynamics with the stance foot pinned: M a + b = B u + J^T lam, J a + Jdot v = 0,
  so a = a0 + A u (Pinocchio's crba, nonLinearEffects, frame Jacobian and classical acceleration
  of the controller's own, nominal model - the plant's errors are not known to it);
- output dynamics: ydd = S a + h_d'(theta) (Jdot v)_x - h_d''(theta) thetad^2 with S = H - h_d' J_theta;
- solve (S A) u = -Kp y - Kd yd - (the rest) for the four limb torques.

The wheel robot's fifth row (its fifth motor) is one of two:

- ``wheel_feedback=False``: the wheel's rate follows the plan's rate at the current phase,
  wd = d/dt w_plan(theta) - k_w (w - w_plan) (the wheel does only what the optimiser planned);
- ``wheel_feedback=True``: the wheel regulates the zero dynamics, the one state the limb motors
  cannot reach: wd = d/dt w_plan(theta) - k_w (w - w_plan) - k_theta (thetad_plan(theta) - thetad). A slow
  robot spins the wheel backwards, whose reaction torque tips the body forwards over the stance foot.
  The k_w term returns the wheel to its planned rate, which bounds it.

Every torque saturates at its Table I limit (``limits``). The plan's torques at the current phase
are the feedforward against which the feedback effort is measured: computed torque does not use them,
so a physically consistent plan shows as a small difference between the two.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..model import ErnieModel
from .reference import Reference


@dataclass(frozen=True)
class ControllerGains:
    """Gains of the output dynamics and of the wheel row.

    kp [1/s^2], kd [1/s]: ydd = -kp y - kd yd (critically damped at 20 rad/s by default).
    k_wheel [1/s]: wheel-rate return to the plan. k_theta [rad/s^2 per m/s]: wheel feedback on the
    phase rate (used with ``wheel_feedback``).
    """

    kp: float = 400.0
    kd: float = 40.0
    k_wheel: float = 2.0
    k_theta: float = 60.0
    blend: float = 0.3  # [-] share of the phase range over which the post-impact correction fades out
    k_push: float = 0.03  # [rad per unit relative phase-rate error] integral gain of the push-off, per half step
    k_push_p: float = 0.1  # [rad per unit relative phase-rate error] its proportional gain
    push_max: float = 0.35  # [rad] bound of the push-off offset
    push_start: float = 0.5  # [-] phase progress where the push-off offset starts to ramp in


class WalkingController:
    """Computed torque on the virtual constraints of a :class:`Reference` (see the module docstring).

    ``compute(q, v)`` takes the canonical state (toolkit order, leg 1 in stance) and returns the
    saturated torques (toolkit actuator order) [N m] and the plan's feedforward at the same phase.
    """

    def __init__(self, robot: ErnieModel, reference: Reference, limits: np.ndarray, gains: ControllerGains | None = None,
                 wheel_feedback: bool = True):
        self.robot, self.ref, self.limits = robot, reference, np.asarray(limits, dtype=float)
        self.gains = gains or ControllerGains()
        self.wheel_feedback = bool(wheel_feedback) and robot.has_wheel
        self.model = robot.model
        self.data = self.model.createData()
        self.foot = self.model.getFrameId(robot.foot_frames[0])
        self.ix = robot.index("x_h")
        self.iw = robot.index("wheel") if robot.has_wheel else None
        nv = robot.nv
        self.H = np.zeros((len(reference.output_index), nv))
        self.H[np.arange(len(reference.output_index)), reference.output_index] = 1.0
        self.B = robot.B
        self.correction: tuple | None = None
        self.push_off = 0.0  # [rad] event-based offset of the stance knee in late stance (negative: extension)
        self.push_int = 0.0  # [rad] its integral part (a state of the closed loop)
        self.knee_row = list(reference.output_index).index(robot.index("left_knee"))

    def start_step(self, q: np.ndarray, v: np.ndarray) -> None:
        """Post-impact correction (Westervelt et al. 2007, sec. 6.6): the outputs' error and its theta-slope
        at the start of the stance, faded out smoothly over ``gains.blend`` of the phase range, so the
        impact's velocity jump is not fought with saturated torques. Called during the impact."""
        theta, thetad = self._theta(q, v)
        hd, dhd, _ = self.ref.outputs(theta)
        y = self.H @ q - hd
        dy = (self.H @ v) / max(thetad, 1e-3) - dhd
        self.correction = (theta, y, dy, self.gains.blend * (self.ref.theta_end - self.ref.theta_start))

    def update_push_off(self, q: np.ndarray, v: np.ndarray) -> None:
        """Event-based speed correction, once per half step at mid-stance (the Poincare section): PI action on
        the relative error e = (thetad_plan(theta) - thetad) / thetad_plan of the phase rate, the one state
        the virtual constraints leave free. The stance knee's late-stance offset is
        push_off = push_int - k_push_p e, with push_int <- push_int - k_push e; a slow robot extends the
        stance knee more (a stronger push-off), which returns the energy that the continuous-time impact
        takes beyond the plan's one-interval impulse (the plan's stance knee pushes at the torque limit
        during its last interval only)."""
        g = self.gains
        theta, thetad = self._theta(q, v)
        plan = float(self.ref.theta_rate(theta)[0])
        e = (plan - thetad) / plan
        self.push_int = float(np.clip(self.push_int - g.k_push * e, -g.push_max, g.push_max))
        self.push_off = float(np.clip(self.push_int - g.k_push_p * e, -g.push_max, g.push_max))

    def clear_step(self) -> None:
        self.correction = None

    def _theta(self, q, v):
        qp = self.robot.to_pinocchio_q(q)
        pin.computeJointJacobians(self.model, self.data, qp)
        pin.updateFramePlacements(self.model, self.data)
        J = pin.getFrameJacobian(self.model, self.data, self.foot, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        theta = float(q[self.ix] - self.data.oMf[self.foot].translation[0])
        return theta, float(v[self.ix] - J[0] @ v)

    def desired(self, theta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """h_d and its first two theta-derivatives, with the post-impact correction [rad, rad/m, rad/m^2]."""
        hd, dhd, ddhd = self.ref.outputs(theta)
        if self.push_off:
            width = (1.0 - self.gains.push_start) * (self.ref.theta_end - self.ref.theta_start)
            sigma = (theta - self.ref.theta_start) / width - self.gains.push_start / (1.0 - self.gains.push_start)
            if sigma > 0.0:
                sc = min(sigma, 1.0)
                b, db, ddb = (3 * sc**2 - 2 * sc**3, (6 * sc - 6 * sc**2) / width, (6 - 12 * sc) / width**2) if sigma < 1 else (1.0, 0.0, 0.0)
                hd, dhd, ddhd = hd.copy(), dhd.copy(), ddhd.copy()
                hd[self.knee_row] += self.push_off * b
                dhd[self.knee_row] += self.push_off * db
                ddhd[self.knee_row] += self.push_off * ddb
        if self.correction is None:
            return hd, dhd, ddhd
        theta0, y0, dy0, width = self.correction
        sigma = (theta - theta0) / width
        if sigma >= 1.0:
            return hd, dhd, ddhd
        sigma = max(sigma, 0.0)
        # c(theta) = (y0 + dy0 (theta - theta0)) beta(sigma), beta = 1 - 3 sigma^2 + 2 sigma^3
        lin, dlin = y0 + dy0 * (theta - theta0), dy0
        beta, dbeta, ddbeta = 1 - 3 * sigma**2 + 2 * sigma**3, (-6 * sigma + 6 * sigma**2) / width, (-6 + 12 * sigma) / width**2
        return (hd + lin * beta, dhd + dlin * beta + lin * dbeta, ddhd + 2 * dlin * dbeta + lin * ddbeta)

    def phase(self, q: np.ndarray) -> float:
        """theta = x_h - x of the stance foot [m] (canonical q)."""
        pin.framesForwardKinematics(self.model, self.data, self.robot.to_pinocchio_q(q))
        return float(q[self.ix] - self.data.oMf[self.foot].translation[0])

    def compute(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """Torques u [N m], feedforward u_ff [N m], phase theta [m] at the canonical state (q, v)."""
        model, data = self.model, self.data
        qp = self.robot.to_pinocchio_q(q)
        M = pin.crba(model, data, qp)
        M = np.triu(M) + np.triu(M, 1).T
        b = pin.nonLinearEffects(model, data, qp, v)
        pin.forwardKinematics(model, data, qp, v, np.zeros_like(v))
        pin.computeJointJacobians(model, data, qp)
        pin.updateFramePlacements(model, data)
        J = pin.getFrameJacobian(model, data, self.foot, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[[0, 2], :]
        jdv = pin.getFrameClassicalAcceleration(model, data, self.foot, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).linear[[0, 2]]
        theta = float(q[self.ix] - data.oMf[self.foot].translation[0])

        Minv = np.linalg.inv(M)
        MJ = Minv @ J.T
        Lam = np.linalg.inv(J @ MJ)
        Nproj = Minv - MJ @ Lam @ MJ.T
        A = Nproj @ self.B  # a = a0 + A u
        a0 = -Nproj @ b - MJ @ (Lam @ jdv)

        J_theta = -J[0].copy()
        J_theta[self.ix] += 1.0
        thetad = float(J_theta @ v)
        hd, dhd, ddhd = self.desired(theta)
        y = self.H @ q - hd
        yd = self.H @ v - dhd * thetad
        S = self.H - np.outer(dhd, J_theta)
        g = self.gains
        rhs = -g.kp * y - g.kd * yd - S @ a0 - dhd * jdv[0] + ddhd * thetad**2
        rows, targets = [S @ A], [rhs]
        if self.iw is not None:
            w_plan, dw_plan, _ = self.ref.wheel_rate(theta)
            wd = float(dw_plan[()] * thetad) - g.k_wheel * (v[self.iw] - float(w_plan))
            if self.wheel_feedback:
                wd -= g.k_theta * (float(self.ref.theta_rate(theta)[0]) - thetad)
            rows.append(A[self.iw][None, :])
            targets.append(np.array([wd - a0[self.iw]]))
        u = np.linalg.solve(np.vstack(rows), np.concatenate(targets))
        u = np.clip(u, -self.limits, self.limits)
        u_ff = self.ref.torque.s(min(max(theta, self.ref.torque.x0), self.ref.torque.x1))  # held, not extrapolated
        return u, np.asarray(u_ff), theta
