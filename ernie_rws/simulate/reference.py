"""The virtual constraints of a gait: its joint angles, wheel rate and torques as functions of the phase.

The phase variable is theta = x_h - x_foot, the hip's horizontal position relative to the stance
foot [m]. It increases monotonically through every optimal half step (the hip moves forwards), does
not depend on time (so a late or early robot is not pulled back to a clock), and with the stance foot
pinned its rate is the hip's horizontal speed. The plan's waypoints give theta_i; the outputs are
cubic splines of theta (not-a-knot).

Beyond the planned range (theta > theta_N: a late touchdown, as onto a lowered step) the outputs are
one of ``BEYOND_MODES`` (:meth:`Reference.desired`):

- ``"linear"`` (the earlier behaviour): every output continued along its end tangent. The plan's last
  interval holds the push-off and the swing leg's final extension, so the end tangents are steep (the
  stance knee -10.4 rad/m and the swing knee -3.0 rad/m on the contact-implicit point mass, the swing
  knee -11.3 rad/m on its hybrid gait): 0.02-0.05 m of phase past the end already commands a knee
  beyond its stop at 0 (measured: knee_stop falls on the steps down);
- ``"continue"`` (the default): the stance leg's two joints approach the values at the end of the plan,
  C1 (h = h_N + h'_N tau (1 - exp(-(theta - theta_N) / tau))), with tau at most ``BEYOND_TAU`` and small
  enough that a knee's limit value stays ``KNEE_FLOOR`` short of its stop; the swing leg keeps extending
  towards the ground: its length (hip to foot) goes on at its end rate and approaches, C1, its length at a
  knee of ``KNEE_FLOOR``; its angle to the torso approaches its end value like the stance leg's joints.
  This is what HZD walking controllers do past s = 1 - the phase variable is saturated, so the outputs hold
  their touchdown values and the robot keeps falling forwards about the stance foot until the impact comes
  (Westervelt et al., "Feedback Control of Dynamic Bipedal Robot Locomotion", 2007; the RABBIT and MABEL
  experiments) - with two changes: the hold is reached smoothly instead of with a jump of the outputs'
  velocity, and the swing leg is not frozen but keeps reaching for a ground that is lower than planned,
  never past the knee's stop. The next half step's reference (the periodic continuation with the legs
  swapped) is no option: it is indexed by the other foot's phase, and that foot is not yet on the ground.

All in the canonical frame of the gait file: leg 1 (left) in stance.
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.interpolate import CubicSpline

from ..errors import ConfigError, GaitFileError
from ..model import ErnieModel
from ..result import GaitResult
from ..robot import WHEEL_JOINT

OUTPUT_JOINTS = ("left_hip", "left_knee", "right_hip", "right_knee")  # the four limb motors' joints
BEYOND_MODES = ("linear", "continue")
BEYOND_TAU = 0.02  # [m] of phase: the "continue" mode's approach length (5 % of the optimal gaits' phase range)
KNEE_FLOOR = 0.05  # [rad] the "continue" mode keeps every knee at least this far from its stop at 0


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
    pitch: _Linear | None = None  # the plan's torso pitch [rad] (the swing leg's world vertical, ``controller``)
    links: tuple[float, float] = (0.36, 0.36)  # [m] thigh (hip to knee) and shank (knee to foot point) lengths

    @property
    def theta_start(self) -> float:
        return float(self.theta[0])

    @property
    def theta_end(self) -> float:
        return float(self.theta[-1])

    def progress(self, theta: float) -> float:
        """s = (theta - theta_0) / (theta_N - theta_0) [-]: 0 at touchdown, 1 at the next."""
        return (theta - self.theta_start) / (self.theta_end - self.theta_start)

    def desired(self, theta: float, beyond: str = "continue") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The outputs and their first two theta-derivatives, beyond theta_N in the mode ``beyond``
        (``BEYOND_MODES``, see the module docstring)."""
        if beyond == "linear" or theta <= self.theta_end:
            return self.outputs(theta)
        if beyond != "continue":
            raise ConfigError("beyond", beyond, f"one of {BEYOND_MODES}")
        h = 1e-4
        y, yp, ym = self._continued(theta), self._continued(theta + h), self._continued(theta - h)
        return y, (yp - ym) / (2 * h), (yp - 2 * y + ym) / h**2

    def _continued(self, theta: float) -> np.ndarray:
        """The ``"continue"`` mode's outputs at theta (a formula in theta - theta_N, smooth on both sides of it)."""
        y1, dy1, _ = self.outputs(self.theta_end)
        d = theta - self.theta_end
        out = np.array(y1, dtype=float)
        for i in (0, 1):  # the stance leg: hip, knee
            tau = BEYOND_TAU
            if i == 1 and dy1[i] < 0.0:
                tau = min(tau, max(y1[i] - KNEE_FLOOR, 0.0) / -dy1[i])
            out[i] = y1[i] + dy1[i] * _approach(d, tau)
        hip, knee, dhip, dknee = y1[2], y1[3], dy1[2], dy1[3]
        length, dlength = leg_length(self.links, knee), leg_length_slope(self.links, knee) * dknee
        psi = hip + leg_bend(self.links, knee)  # the hip-to-foot line's angle to the torso
        dpsi = dhip + (leg_bend(self.links, knee + 1e-6) - leg_bend(self.links, knee - 1e-6)) / 2e-6 * dknee
        longest = leg_length(self.links, KNEE_FLOOR)
        if dlength > 0.0 and length < longest:
            gap = longest - length
            length_c = longest - gap * np.exp(-dlength * d / gap)
        else:
            length_c = length + dlength * _approach(d, BEYOND_TAU)
        knee_c = leg_knee(self.links, length_c)
        out[3] = knee_c
        out[2] = psi + dpsi * _approach(d, BEYOND_TAU) - leg_bend(self.links, knee_c)
        return out


def _approach(d: float, tau: float) -> float:
    """tau (1 - exp(-d / tau)): slope 1 at d = 0, tending to tau (0 for tau = 0)."""
    return tau * (1.0 - np.exp(-d / tau)) if tau > 1e-9 else 0.0


def leg_length(links: tuple[float, float], knee: float) -> float:
    """Hip-to-foot distance [m] of a leg with thigh and shank ``links`` [m] at a knee angle [rad] (0: straight)."""
    l1, l2 = links
    return float(np.sqrt(l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * np.cos(knee)))


def leg_length_slope(links: tuple[float, float], knee: float) -> float:
    """d leg_length / d knee [m/rad]."""
    l1, l2 = links
    return float(-l1 * l2 * np.sin(knee) / leg_length(links, knee))


def leg_knee(links: tuple[float, float], length: float) -> float:
    """The knee angle [rad] in [0, pi] at which the leg is ``length`` [m] long (clipped to the reachable range)."""
    l1, l2 = links
    c = (length * length - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


def leg_bend(links: tuple[float, float], knee: float) -> float:
    """The angle [rad] from the thigh to the hip-to-foot line (positive like the joints)."""
    l1, l2 = links
    return float(np.arctan2(l2 * np.sin(knee), l1 + l2 * np.cos(knee)))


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
    links = robot.leg_segments
    return Reference(theta=theta, step_length=gait.step_length, duration=gait.duration,
                     outputs=_Linear(theta, q[:, output_index]), wheel_rate=wheel, torque=_Linear(theta[1:], u[1:]),
                     theta_rate=_Linear(theta[1:], rate), output_index=output_index,
                     pitch=_Linear(theta, q[:, robot.index("pitch")]), links=links)


def wheel_axle_inertia(robot: ErnieModel) -> float:
    """The wheel's moment of inertia about its axle (the y axis) [kg m^2], from the Pinocchio model."""
    return float(robot.model.inertias[robot.model.getJointId(WHEEL_JOINT)].inertia[1, 1])


def angular_momentum_about_foot(robot: ErnieModel, q: np.ndarray, v: np.ndarray, data=None) -> float:
    """The robot's angular momentum about its leg-1 (left) foot point, y component [kg m^2/s] (canonical q, v)."""
    model = robot.model
    data = data or model.createData()
    qp = robot.to_pinocchio_q(q)
    h = pin.computeCentroidalMomentum(model, data, qp, v)
    pin.framesForwardKinematics(model, data, qp)
    r = data.com[0] - data.oMf[model.getFrameId(robot.foot_frames[0])].translation
    return float(h.angular[1] + r[2] * h.linear[0] - r[0] * h.linear[2])
