"""The virtual constraints of a gait: its joint angles, wheel rate and torques as functions of the phase.

The phase variable is theta = x_h - x_foot, the hip's horizontal position relative to the stance
foot [m]. It increases monotonically through every optimal half step (the hip moves forwards), does
not depend on time (so a late or early robot is not pulled back to a clock), and with the stance foot
pinned its rate is the hip's horizontal speed. The plan's waypoints give theta_i; the outputs are
cubic splines of theta (not-a-knot), extended linearly beyond the planned range so that a late
touchdown continues the swing foot's descent instead of freezing it above the ground.

All in the canonical frame of the gait file: leg 1 (left) in stance.
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from ..errors import GaitFileError
from ..model import ErnieModel
from ..result import GaitResult

OUTPUT_JOINTS = ("left_hip", "left_knee", "right_hip", "right_knee")  # the four limb motors' joints


class _Linear:
    """A cubic spline over [theta_0, theta_N], continued by its end tangents outside (C1).

    Evaluated from the spline's piecewise-polynomial coefficients directly (a bisection and Horner's rule,
    about 10 us against 60 us for scipy's ``PPoly.__call__`` at every control update)."""

    def __init__(self, x: np.ndarray, y: np.ndarray):
        self.s = CubicSpline(x, y, axis=0, bc_type="not-a-knot")
        self.ds, self.dds = self.s.derivative(1), self.s.derivative(2)
        self.x0, self.x1 = float(x[0]), float(x[-1])
        self._x = [float(t) for t in x]
        self._c = np.asarray(self.s.c)  # (4, n - 1, ...): c[0] dx^3 + c[1] dx^2 + c[2] dx + c[3]

    def _eval(self, xc: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        i = min(max(bisect_right(self._x, xc) - 1, 0), len(self._x) - 2)
        dx = xc - self._x[i]
        c3, c2, c1, c0 = self._c[0, i], self._c[1, i], self._c[2, i], self._c[3, i]
        return ((c3 * dx + c2) * dx + c1) * dx + c0, (3.0 * c3 * dx + 2.0 * c2) * dx + c1, 6.0 * c3 * dx + 2.0 * c2

    def value(self, x: float) -> np.ndarray:
        """The value at x, held at the ends (not extrapolated)."""
        return self._eval(min(max(x, self.x0), self.x1))[0]

    def __call__(self, x: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Value, first and second derivative with respect to theta at x."""
        xc = min(max(x, self.x0), self.x1)
        y, dy, ddy = self._eval(xc)
        if xc != x:
            return y + dy * (x - xc), dy, np.zeros_like(dy)
        return y, dy, ddy


@dataclass
class Reference:
    """Virtual constraints of one half step.

    theta: the plan's phase at each waypoint [m]; step_length d_s [m]; duration T [s];
    ``outputs(theta)``: the desired OUTPUT_JOINTS angles [rad] and their first and second
    theta-derivatives; ``wheel_rate(theta)`` [rad/s]; ``torque(theta)`` the feedforward u [N m];
    ``theta_rate(theta)`` the planned d theta / dt [m/s].
    """

    theta: np.ndarray
    step_length: float
    duration: float
    outputs: _Linear
    wheel_rate: _Linear | None
    torque: _Linear
    theta_rate: _Linear
    output_index: np.ndarray

    @property
    def theta_start(self) -> float:
        return float(self.theta[0])

    @property
    def theta_end(self) -> float:
        return float(self.theta[-1])

    def progress(self, theta: float) -> float:
        """s = (theta - theta_0) / (theta_N - theta_0) [-]: 0 at touchdown, 1 at the next."""
        return (theta - self.theta_start) / (self.theta_end - self.theta_start)


def build_reference(gait: GaitResult, robot: ErnieModel, feedforward_scale: float = 1.0) -> Reference:
    """The virtual constraints of ``gait`` for ``robot`` (its Pinocchio model, toolkit order).

    ``feedforward_scale`` multiplies the plan's torques (0.5 in the test that the simulation is
    not a replay). Refuses a gait whose phase is not strictly increasing.
    """
    order = [gait.coordinate_names.index(n) for n in robot.coordinate_names]
    q, v = gait.q[:, order], gait.v[:, order]
    u = gait.u[:, [gait.actuator_names.index(n) for n in robot.actuator_names]] * feedforward_scale
    ix = robot.index("x_h")
    theta = np.array([qi[ix] - robot.foot_positions(qi)[0, 0] for qi in q])
    if not np.all(np.diff(theta) > 0):
        k = int(np.argmin(np.diff(theta)))
        raise GaitFileError("gait", f"the hip does not move forwards over the stance foot at waypoint {k + 2} "
                                    f"(theta {theta[k]:.4f} -> {theta[k + 1]:.4f} m); the phase must increase strictly")
    output_index = np.array([robot.index(n) for n in OUTPUT_JOINTS])
    # waypoint 1 holds the pre-impact velocity (v_1 = P v_N); its torque does not enter the plan (eq. 14 sums i >= 2)
    rate = v[1:, ix]
    wheel = _Linear(theta[1:], v[1:, robot.index("wheel")]) if robot.has_wheel else None
    return Reference(theta=theta, step_length=gait.step_length, duration=gait.duration,
                     outputs=_Linear(theta, q[:, output_index]), wheel_rate=wheel, torque=_Linear(theta[1:], u[1:]),
                     theta_rate=_Linear(theta[1:], rate), output_index=output_index)


def wheel_axle_inertia(robot: ErnieModel) -> float:
    """The wheel's moment of inertia about its axle (the y axis) [kg m^2], from the Pinocchio model."""
    from ..robot import WHEEL_JOINT

    return float(robot.model.inertias[robot.model.getJointId(WHEEL_JOINT)].inertia[1, 1])


def angular_momentum_about_foot(robot: ErnieModel, q: np.ndarray, v: np.ndarray, data=None) -> float:
    """The robot's angular momentum about its leg-1 (left) foot point, y component [kg m^2/s] (canonical q, v)."""
    import pinocchio as pin

    model = robot.model
    data = data or model.createData()
    qp = robot.to_pinocchio_q(q)
    h = pin.computeCentroidalMomentum(model, data, qp, v)
    pin.framesForwardKinematics(model, data, qp)
    r = data.com[0] - data.oMf[model.getFrameId(robot.foot_frames[0])].translation
    return float(h.angular[1] + r[2] * h.linear[0] - r[0] * h.linear[2])
