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

The wheel robot's fifth row (its fifth motor) is one of ``WHEEL_MODES``:

- ``"plan"``: the wheel's rate follows the plan's rate at the current phase,
  wd = d/dt w_plan(theta) - k_w (w - w_plan) (the wheel does only what the optimiser planned);
- ``"phase"``: the wheel regulates the zero dynamics, the one state the limb motors
  cannot reach: wd = d/dt w_plan(theta) - k_w (w - w_plan) - k_theta (thetad_plan(theta) - thetad). A slow
  robot spins the wheel backwards, whose reaction torque tips the body forwards over the stance foot.
  The k_w term returns the wheel to its planned rate, which bounds it;
- ``"balance"``: the wheel balances the body about the stance foot: it takes up the body's angular
  momentum error. With L the robot's angular momentum about the stance foot and S = I_w (pitchd + w)
  the wheel's spin about its axle, the body's share L - S should be the nominal orbit's L_b(theta) at
  the same phase, and the wheel's rate the nominal orbit's w_n(theta). The nominal orbit is the
  undisturbed closed loop of the ``"plan"`` mode on the nominal model (``run.balance_reference``), not
  the backward-Euler plan: along the plan, the simulated L - S differs from the plan's by up to 1.2
  kg m^2/s within a half step (measured), half the wheel's whole capacity I_w w_max = 2.5 kg m^2/s, and
  a wheel balancing against it ran at its rate bound and fell. With the wheel at w_n the body's error
  would be E = L - L_b(theta) - I_w (pitchd + w_n(theta)); the wheel takes it up: its rate target is
  w_des = w_n + (E - E_bias) / I_w, held within ``gains.wheel_rate_use`` of its rate limit, tracked as
  wd = d/dt w_n + k_bal (w_des - w). E_bias is a washout: at each section it moves by ``gains.washout``
  towards that section's E, so that a lasting error (a changed ground height, a model error) is handed
  back to the body over a few half steps instead of parking the wheel at its rate limit. With the body
  held at its nominal momentum, the phase rate no longer shows an energy deficit; the push-off's PI
  (``update_push_off``) therefore acts on -E / L_b in this mode, so that the deficit the wheel holds is
  made up by the stance knee. The wheel torque saturates at its limit like every other.

The stance foot's contact (``ControllerGains.contact``, one of ``CONTACT_LAWS``):

- ``"pinned"``: as above; the foot force lam = lam0 + L u that the torques need is not looked at. After a
  perturbed impact (a step) it needs the foot to pull on the ground (-100 to -840 N, measured), and the
  landing foot hops and skids;
- ``"landing"``: for ``landing_window`` after each touchdown, torques whose needed force lies in a cone
  (|lam_x| <= cone_mu lam_z, lam_z >= normal_min) within the torque limits, the closest in least squares
  to the outputs' accelerations (``_solve_cone``); and, while the plant has the landing foot in the air
  (the soft impact's rebound), the free model's torques that drive it back to its touchdown point
  (``_free_foot``). Outside the window, ``"pinned"``;
- ``"cone"``: the same everywhere.

The reference past the plan's phase range (``ControllerGains.beyond``, one of ``reference.BEYOND_MODES``):
``"continue"`` (default) holds the stance leg and keeps the swing leg reaching for the ground, never past a
knee's stop; ``"linear"`` is the earlier end-tangent extrapolation (see ``reference.py``). In the
``"continue"`` mode every knee's reference (the push-off's offset included) is also kept ``KNEE_FLOOR``
from its stop.

The swing leg and the ground (``ControllerGains.swing``, one of ``SWING_MODES``):

- ``"blind"``: the swing foot follows the plan, which assumes flat ground;
- ``"sensed"`` (default): the walker gives the controller, as a robot's height sensor would, the ground's
  height at the next foothold (one planned step length ahead of the stance foot) and at the swing foot's
  lift-off point, relative to the stance foot's ground, and where the ground changes between them
  (:meth:`WalkingController.set_terrain`). The swing foot's path is then shifted vertically
  (:meth:`WalkingController.ground_shift`, inverse kinematics of the swing leg in the world frame at the
  plan's torso pitch): towards a higher foothold it rises by the difference before it reaches the edge
  (``swing_margin`` short of it), so that it keeps the plan's clearance over the raised ground and lands at
  the step's height at the end of the plan. Towards a lower foothold the plan's swing is kept: the late
  touchdown (``beyond``) reaches the lower ground; lowering the foot as well drove the fast-extending swing
  knee past its stop (measured, see ``set_terrain``). A swing foot that lifts off from ground lower than the stance foot's starts from there and rejoins the plan
  before the edge behind the stance foot; from higher ground it stays up until past that edge. The shift
  fades in smoothly from the phase at which the ground became known (in this simulation: mid-stance, where
  the next foothold is laid), never with a jump.

Every torque saturates at its Table I limit (``limits``). The plan's torques at the current phase
are the feedforward against which the feedback effort is measured: computed torque does not use them,
so a physically consistent plan shows as a small difference between the two.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.optimize import lsq_linear, minimize

from ..errors import ConfigError
from ..model import ErnieModel
from .reference import BEYOND_MODES, KNEE_FLOOR, Reference, leg_bend, leg_knee, leg_length, wheel_axle_inertia

WHEEL_MODES = ("plan", "phase", "balance")
CONTACT_LAWS = ("pinned", "landing", "cone")
SWING_MODES = ("blind", "sensed")


@dataclass(frozen=True)
class BalanceReference:
    """The nominal closed-loop orbit the ``"balance"`` mode holds: functions of theta [m] of the body's angular
    momentum about the stance foot without the wheel's spin [kg m^2/s] and of the wheel's rate [rad/s]."""

    body_momentum: object
    wheel_rate: object


@dataclass(frozen=True)
class ControllerGains:
    """Gains of the output dynamics and of the wheel row.

    kp [1/s^2], kd [1/s]: ydd = -kp y - kd yd (critically damped at 20 rad/s by default).
    k_wheel [1/s]: wheel-rate return to the plan. k_theta [rad/s^2 per m/s]: wheel feedback on the
    phase rate (``"phase"`` mode). k_balance, washout, wheel_rate_use: the ``"balance"`` mode.
    contact, cone_mu, normal_min: the contact law (``CONTACT_LAWS``, see :meth:`WalkingController.compute`).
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
    k_balance: float = 20.0  # [1/s] wheel-rate tracking of the balance target ("balance" mode)
    washout: float = 0.3  # [-] share of the momentum error moved into the balance mode's bias at each section
    wheel_rate_use: float = 0.8  # [-] share of the wheel's rate limit the balance target may use
    contact: str = "pinned"  # one of CONTACT_LAWS: how the stance foot's contact force enters the torques
    foot_damping: float = 0.0  # [1/s] the "landing" and "cone" laws bring the stance foot to rest: J a + Jdot v = -k J v
    foot_kp: float = 40000.0  # [1/s^2] "landing": a landing foot that MuJoCo has in the air is driven back to its touchdown point
    foot_kd: float = 400.0  # [1/s] its damping
    foot_weight: float = 100.0  # [-] weight of that foot task against the outputs' accelerations (m/s^2 against rad/s^2)
    foot_press: float = 0.001  # [m] the foot task's target lies this far below the touchdown point (the foot presses down)
    landing_window: float = 0.05  # [s] after a touchdown in which the "landing" law keeps the foot force in the cone
    cone_mu: float = 0.6  # [-] friction coefficient the "cone" law keeps the commanded foot force within (plant: 0.9)
    normal_min: float = 30.0  # [N] least normal force the "cone" law commands (the foot stays loaded)
    beyond: str = "continue"  # one of reference.BEYOND_MODES: the outputs past the plan's phase range
    swing: str = "sensed"  # one of SWING_MODES: the swing path follows the sensed ground, or the plan's flat ground
    swing_margin: float = 0.03  # [m] the swing foot is at a higher foothold's height this far before the edge


def _smoothstep(s: float, a: float, b: float) -> float:
    """0 before a, 1 after b, 3 x^2 - 2 x^3 between (x = (s - a) / (b - a))."""
    if s <= a:
        return 0.0
    if s >= b:
        return 1.0
    x = (s - a) / (b - a)
    return x * x * (3.0 - 2.0 * x)


class WalkingController:
    """Computed torque on the virtual constraints of a :class:`Reference` (see the module docstring).

    ``compute(q, v)`` takes the canonical state (toolkit order, leg 1 in stance) and returns the
    saturated torques (toolkit actuator order) [N m] and the plan's feedforward at the same phase.
    """

    def __init__(self, robot: ErnieModel, reference: Reference, limits: np.ndarray, gains: ControllerGains | None = None,
                 wheel_mode: str = "phase", wheel_rate_max: float | None = None, balance: BalanceReference | None = None):
        if wheel_mode not in WHEEL_MODES:
            raise ConfigError("wheel_mode", wheel_mode, f"one of {WHEEL_MODES}")
        self.robot, self.ref, self.limits = robot, reference, np.asarray(limits, dtype=float)
        self.gains = gains or ControllerGains()
        if self.gains.contact not in CONTACT_LAWS:
            raise ConfigError("ControllerGains.contact", self.gains.contact, f"one of {CONTACT_LAWS}")
        if self.gains.beyond not in BEYOND_MODES:
            raise ConfigError("ControllerGains.beyond", self.gains.beyond, f"one of {BEYOND_MODES}")
        if self.gains.swing not in SWING_MODES:
            raise ConfigError("ControllerGains.swing", self.gains.swing, f"one of {SWING_MODES}")
        self.wheel_mode = wheel_mode
        if wheel_mode == "balance" and robot.has_wheel and balance is None:
            raise ConfigError("balance", None, "the nominal orbit's BalanceReference for wheel_mode 'balance'")
        self.balance = balance
        self.wheel_rate_max = wheel_rate_max
        self.inertia = wheel_axle_inertia(robot) if robot.has_wheel else 0.0
        self.ipitch = robot.index("pitch")
        # to_pinocchio_q's index maps, once (it loops over the joints at every call)
        copy_q, copy_v, rev_q, rev_v = [], [], [], []
        for j in self.robot.model.joints[1:]:
            if j.nq == j.nv:
                copy_q += range(j.idx_q, j.idx_q + j.nq)
                copy_v += range(j.idx_v, j.idx_v + j.nv)
            else:
                rev_q.append(j.idx_q)
                rev_v.append(j.idx_v)
        self._maps = (np.array(copy_q, int), np.array(copy_v, int), np.array(rev_q, int), np.array(rev_v, int))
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
        self.momentum_bias = 0.0  # [kg m^2/s] the balance mode's washout (a state of the closed loop)
        self.knee_row = list(reference.output_index).index(robot.index("left_knee"))
        self.foot_force = np.zeros(2)  # [N] the stance foot's force (x, z) the last torques need on the pinned model
        self.cone_solves = 0  # control updates at which the "cone" law's constraints were active
        self.since_touchdown = np.inf  # [s] time since the stance began (the walker sets it before each update)
        self.foot_contact = True  # the plant has the stance foot in contact (the walker sets it before each update)
        self.foot_target = np.zeros(2)  # [m] (x, z) of the stance foot's touchdown point (set by the walker)
        self.free_foot_updates = 0  # control updates of the "landing" law with the stance foot in the air
        self.terrain: tuple | None = None  # the sensed ground's ramps (set_terrain); None: the plan's flat ground
        # the plan's swing foot x relative to the stance foot [m] over the phase progress (set_terrain's edges)
        self._s_grid = np.linspace(0.0, 1.3, 261)
        self._foot_x = np.array([self._swing_foot(self._theta_of(si))[0] for si in self._s_grid])

    def _theta_of(self, s: float) -> float:
        return self.ref.theta_start + s * (self.ref.theta_end - self.ref.theta_start)

    def _swing_foot(self, theta: float, hd: np.ndarray | None = None) -> np.ndarray:
        """The swing foot point relative to the stance foot [m] (x, z), in the reference at theta (plan's pitch;
        the stance leg's hip-to-foot vector reversed)."""
        hd = self.ref.desired(theta, self.gains.beyond)[0] if hd is None else hd
        pitch = float(self.ref.pitch.value(theta))
        return self._leg_vector(pitch, hd[2], hd[3]) - self._leg_vector(pitch, hd[0], hd[1])

    def _leg_vector(self, pitch: float, hip: float, knee: float) -> np.ndarray:
        """Hip-to-foot vector (x, z) [m] in the world frame."""
        l1, l2 = self.ref.links
        a1 = pitch + hip
        return -np.array([l1 * np.sin(a1) + l2 * np.sin(a1 + knee), l1 * np.cos(a1) + l2 * np.cos(a1 + knee)])

    def set_terrain(self, dz_back: float, edge_back: float, dz_front: float, edge_front: float, s_known: float) -> None:
        """The ground the ``"sensed"`` swing follows, relative to the stance foot: the swing foot's lift-off
        ground ``dz_back`` [m] above the stance foot's, changing at ``edge_back`` [m] (x relative to the stance
        foot), and the next foothold's ``dz_front`` above it, from ``edge_front`` on; known from phase progress
        ``s_known``. Sets the ramps of :meth:`ground_shift` (see the module docstring)."""
        if self.gains.swing != "sensed" or (abs(dz_back) < 1e-9 and abs(dz_front) < 1e-9):
            self.terrain = None
            return
        m, sg, fx = self.gains.swing_margin, self._s_grid, self._foot_x

        def first(x: float, after: float) -> float:
            idx = np.nonzero((fx >= x) & (sg >= after))[0]
            return float(sg[idx[0]]) if len(idx) else 1.0

        back = (0.0, 0.0, 1.0)
        if dz_back < -1e-9:  # from lower ground: rejoin the plan before the edge behind the stance foot
            back = (dz_back, 0.0, max(first(edge_back - m, 0.0), 0.05))
        elif dz_back > 1e-9:  # from higher ground: stay up until past the edge
            a = first(edge_back + m, 0.0)
            back = (dz_back, a, a + 0.15)
        front = (0.0, 0.0, 1.0)
        if dz_front > 1e-9:  # up: at the new height before the edge
            front = (dz_front, s_known, max(first(edge_front - m, s_known), s_known + 0.1))
        # down: the plan's swing, unchanged. Sinking the foot once past the edge was tried: the swing knee is
        # extending fast at the end of the plan, the extra extension (at most 6 mm of leg length before the knee's
        # floor) drove it past its stop on the 10 and 20 mm steps down (hybrid point mass), where the blind swing
        # reached the lower ground by the late touchdown of the "continue" reference
        self.terrain = (back, front) if back[0] or front[0] else None

    def _ground_offset(self, s: float) -> float:
        """The swing foot's vertical offset from the plan at phase progress s [m] (``set_terrain``'s ramps)."""
        (zb, ab, bb), (zf, af, bf) = self.terrain
        return zb * (1.0 - _smoothstep(s, ab, bb)) + zf * _smoothstep(s, af, bf)

    def ground_shift(self, theta: float, hd: np.ndarray) -> np.ndarray:
        """The change of the swing leg's outputs (rows 2, 3: hip, knee) that moves its foot by the sensed ground's
        offset vertically at theta [rad] (inverse kinematics at the plan's pitch, no knee past KNEE_FLOOR)."""
        out = np.zeros(len(hd))
        z = self._ground_offset(self.ref.progress(theta))
        if z == 0.0:
            return out
        pitch = float(self.ref.pitch.value(theta))
        r = self._leg_vector(pitch, hd[2], hd[3])
        r[1] += z
        length = min(float(np.hypot(r[0], r[1])), leg_length(self.ref.links, KNEE_FLOOR))
        knee = leg_knee(self.ref.links, length)
        hip = float(np.arctan2(-r[0], -r[1])) - leg_bend(self.ref.links, knee) - pitch
        out[2], out[3] = hip - hd[2], knee - hd[3]
        return out

    def base(self, theta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The reference before the push-off and the post-impact correction: the plan's outputs (past its range
        in the ``beyond`` mode) with the sensed ground's shift of the swing leg, and their theta-derivatives."""
        hd, dhd, ddhd = self.ref.desired(theta, self.gains.beyond)
        if self.terrain is None:
            return hd, dhd, ddhd
        h = 1e-4
        c = self.ground_shift(theta, hd)
        cp = self.ground_shift(theta + h, self.ref.desired(theta + h, self.gains.beyond)[0])
        cm = self.ground_shift(theta - h, self.ref.desired(theta - h, self.gains.beyond)[0])
        return hd + c, dhd + (cp - cm) / (2 * h), ddhd + (cp - 2 * c + cm) / h**2

    def start_step(self, q: np.ndarray, v: np.ndarray) -> None:
        """Post-impact correction (Westervelt et al. 2007, sec. 6.6): the outputs' error and its theta-slope
        at the start of the stance, faded out smoothly over ``gains.blend`` of the phase range, so the
        impact's velocity jump is not fought with saturated torques. Called during the impact."""
        theta, thetad = self._theta(q, v)
        hd, dhd, _ = self.base(theta)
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
        if self.wheel_mode == "balance" and self.balance is not None:
            # the wheel holds the body at the nominal momentum: the energy deficit shows in E, not in thetad
            qp = self._qp(q)
            pin.framesForwardKinematics(self.model, self.data, qp)
            error = self._momentum_error(qp, v, theta, float(self.balance.wheel_rate.value(theta)))
            e = -error / abs(float(self.balance.body_momentum.value(theta)))
        else:
            plan = float(self.ref.theta_rate.value(theta))
            e = (plan - thetad) / plan
        self.push_int = float(np.clip(self.push_int - g.k_push * e, -g.push_max, g.push_max))
        self.push_off = float(np.clip(self.push_int - g.k_push_p * e, -g.push_max, g.push_max))

    def _qp(self, q: np.ndarray) -> np.ndarray:
        """``ErnieModel.to_pinocchio_q`` through precomputed index maps."""
        cq, cv, rq, rv = self._maps
        out = np.empty(self.model.nq)
        out[cq] = q[cv]
        out[rq], out[rq + 1] = np.cos(q[rv]), np.sin(q[rv])
        return out

    def clear_step(self) -> None:
        self.correction = None

    def _theta(self, q, v):
        qp = self._qp(q)
        pin.computeJointJacobians(self.model, self.data, qp)
        pin.updateFramePlacements(self.model, self.data)
        J = pin.getFrameJacobian(self.model, self.data, self.foot, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        theta = float(q[self.ix] - self.data.oMf[self.foot].translation[0])
        return theta, float(v[self.ix] - J[0] @ v)

    def desired(self, theta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """h_d and its first two theta-derivatives, with the post-impact correction [rad, rad/m, rad/m^2]."""
        hd, dhd, ddhd = self.base(theta)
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
        if self.gains.beyond == "continue":
            for row in (1, 3):  # the knees: never commanded within KNEE_FLOOR of the stop
                if hd[row] < KNEE_FLOOR:
                    hd, dhd, ddhd = hd.copy(), dhd.copy(), ddhd.copy()
                    hd[row], dhd[row], ddhd[row] = KNEE_FLOOR, 0.0, 0.0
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
        pin.framesForwardKinematics(self.model, self.data, self._qp(q))
        return float(q[self.ix] - self.data.oMf[self.foot].translation[0])

    def _dynamics(self, q: np.ndarray, v: np.ndarray):
        """M, b, the foot's J (x, z rows) and Jdot v, theta at the canonical state (the controller's nominal model)."""
        model, data = self.model, self.data
        qp = self._qp(q)
        M = pin.crba(model, data, qp)
        M = np.triu(M) + np.triu(M, 1).T
        b = pin.nonLinearEffects(model, data, qp, v)
        pin.forwardKinematics(model, data, qp, v, np.zeros_like(v))
        pin.computeJointJacobians(model, data, qp)
        pin.updateFramePlacements(model, data)
        J = pin.getFrameJacobian(model, data, self.foot, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[[0, 2], :]
        jdv = pin.getFrameClassicalAcceleration(model, data, self.foot, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).linear[[0, 2]]
        theta = float(q[self.ix] - data.oMf[self.foot].translation[0])
        return qp, M, b, J, jdv, theta

    def compute(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """Torques u [N m], feedforward u_ff [N m], phase theta [m] at the canonical state (q, v)."""
        qp, M, b, J, jdv, theta = self._dynamics(q, v)

        Minv = np.linalg.inv(M)
        MJ = Minv @ J.T
        Lam = np.linalg.inv(J @ MJ)
        Nproj = Minv - MJ @ Lam @ MJ.T
        A = Nproj @ self.B  # a = a0 + A u
        g = self.gains
        # the foot's acceleration: -Jdot v on the pinned model; the other laws also stop a foot that still moves
        # (the soft impact leaves the landing foot rebounding and skidding at 0.1-0.3 m/s for ~10 ms, measured)
        constrained = g.contact == "cone" or (g.contact == "landing" and self.since_touchdown < g.landing_window)
        foot_acc = jdv + g.foot_damping * (J @ v) if constrained else jdv
        a0 = -Nproj @ b - MJ @ (Lam @ foot_acc)

        J_theta = -J[0].copy()
        J_theta[self.ix] += 1.0
        thetad = float(J_theta @ v)
        hd, dhd, ddhd = self.desired(theta)
        y = self.H @ q - hd
        yd = self.H @ v - dhd * thetad
        S = self.H - np.outer(dhd, J_theta)
        rhs = -g.kp * y - g.kd * yd - S @ a0 - dhd * jdv[0] + ddhd * thetad**2
        rows, targets = [S @ A], [rhs]
        accel_rows, accel_targets = [S], [rhs + S @ a0]  # the same tasks on the accelerations a: C a = c
        if self.iw is not None:
            wd = self._wheel_acceleration(qp, v, theta, thetad)
            rows.append(A[self.iw][None, :])
            targets.append(np.array([wd - a0[self.iw]]))
            accel_rows.append(np.eye(len(v))[self.iw][None, :])
            accel_targets.append(np.array([wd]))
        R, r = np.vstack(rows), np.concatenate(targets)
        if constrained and not self.foot_contact:
            u = self._free_foot(M, b, J, jdv, v, np.vstack(accel_rows), np.concatenate(accel_targets))
            self.foot_force = np.zeros(2)
            return u, np.asarray(self.ref.torque.value(theta)), theta
        u = np.linalg.solve(R, r)
        # the stance foot's force the pinned model needs for u: lam = lam0 + Lu u [N] (x, z; on the foot)
        JM = MJ.T
        Lu = -Lam @ JM @ self.B
        lam0 = Lam @ (JM @ b - foot_acc)
        if constrained and not self._admissible(u, lam0 + Lu @ u):
            u = self._solve_cone(R, r, lam0, Lu, u)
        u = np.clip(u, -self.limits, self.limits)
        self.foot_force = lam0 + Lu @ u
        u_ff = self.ref.torque.value(theta)  # held, not extrapolated
        return u, np.asarray(u_ff), theta

    def _wheel_acceleration(self, qp: np.ndarray, v: np.ndarray, theta: float, thetad: float) -> float:
        """The wheel's desired acceleration [rad/s^2]: the plan's, with rate (and phase-rate) feedback, or,
        balancing, the rate that takes up the body's angular-momentum error, within the rate bound."""
        g = self.gains
        if self.wheel_mode == "balance":
            w_n, dw_n, _ = self.balance.wheel_rate(theta)
            w_n, dw_n = float(w_n), float(dw_n)
            error = self._momentum_error(qp, v, theta, w_n) - self.momentum_bias
            bound = g.wheel_rate_use * self.wheel_rate_max
            w_des = float(np.clip(w_n + error / self.inertia, -bound, bound))
            return dw_n * thetad + g.k_balance * (w_des - v[self.iw])
        w_plan, dw_plan, _ = self.ref.wheel_rate(theta)
        wd = float(dw_plan) * thetad - g.k_wheel * (v[self.iw] - float(w_plan))
        if self.wheel_mode == "phase":
            wd -= g.k_theta * (float(self.ref.theta_rate.value(theta)) - thetad)
        return wd

    def _free_foot(self, M: np.ndarray, b: np.ndarray, J: np.ndarray, jdv: np.ndarray, v: np.ndarray, C: np.ndarray,
                   c: np.ndarray) -> np.ndarray:
        """The ``"landing"`` law while the plant has the landing foot in the air (it rebounds off the soft
        contact, or skids): no contact force, M a + b = B u, and the torques within their limits that best
        give, in weighted least squares, the foot's return to its touchdown point
        (J a + Jdot v = kp (p* - p) - kd J v, p* ``foot_press`` below it) and the outputs' (and wheel's) tasks
        C a = c, with a = af0 + Af u."""
        g = self.gains
        Minv = np.linalg.inv(M)
        Af, af0 = Minv @ self.B, -Minv @ b
        rows_out, target_out = C @ Af, c - C @ af0
        p = self.data.oMf[self.foot].translation[[0, 2]]
        target = self.foot_target - np.array([0.0, g.foot_press])
        acc = g.foot_kp * (target - p) - g.foot_kd * (J @ v)
        rows_f, target_f = g.foot_weight * (J @ Af), g.foot_weight * (acc - jdv - J @ af0)
        res = lsq_linear(np.vstack([rows_f, rows_out]), np.concatenate([target_f, target_out]), bounds=(-self.limits, self.limits))
        self.free_foot_updates += 1
        return res.x

    def _admissible(self, u: np.ndarray, lam: np.ndarray) -> bool:
        """u within the torque limits and the foot force it needs within the law's cone, above its least load."""
        g = self.gains
        return bool(np.all(np.abs(u) <= self.limits) and lam[1] >= g.normal_min and abs(lam[0]) <= g.cone_mu * lam[1])

    def _solve_cone(self, R: np.ndarray, r: np.ndarray, lam0: np.ndarray, Lu: np.ndarray, u0: np.ndarray) -> np.ndarray:
        """The ``"cone"`` law: the torques closest to the output accelerations in least squares,
        min |R u - r|^2 subject to |u| <= limits, lam_z >= normal_min and |lam_x| <= cone_mu lam_z with
        lam = lam0 + Lu u (a contact-consistent inverse dynamics: the pinned foot is then a consistent
        hypothesis, a unilateral contact with friction gives that force). SLSQP on the 4-5 torques; where
        the cone cannot be met within the limits, its last iterate (the least violation it reached)."""
        g = self.gains
        G = np.vstack([Lu[1], Lu[1] * g.cone_mu - Lu[0], Lu[1] * g.cone_mu + Lu[0]])
        h = np.array([lam0[1] - g.normal_min, g.cone_mu * lam0[1] - lam0[0], g.cone_mu * lam0[1] + lam0[0]])
        scale = 1.0 / max(np.linalg.norm(r), 1.0)
        RtR, Rtr = scale * R.T @ R, scale * R.T @ r
        start = np.clip(u0, -self.limits, self.limits)
        res = minimize(lambda u: 0.5 * u @ RtR @ u - Rtr @ u, start, jac=lambda u: RtR @ u - Rtr, method="SLSQP",
                       bounds=list(zip(-self.limits, self.limits)),
                       constraints=[{"type": "ineq", "fun": lambda u: G @ u + h, "jac": lambda u: G}],
                       options={"maxiter": 50, "ftol": 1e-10})
        self.cone_solves += 1
        return res.x if np.all(np.isfinite(res.x)) else start

    def _momentum_error(self, qp: np.ndarray, v: np.ndarray, theta: float, w_plan: float) -> float:
        """E = L - L_b(theta) - I_w (pitchd + w_plan) [kg m^2/s] (see the module docstring); needs compute()'s
        frame placements at the same configuration."""
        model, data = self.model, self.data
        h = pin.computeCentroidalMomentum(model, data, qp, v)
        r = data.com[0] - data.oMf[self.foot].translation
        L = float(h.angular[1] + r[2] * h.linear[0] - r[0] * h.linear[2])
        return L - float(self.balance.body_momentum.value(theta)) - self.inertia * (float(v[self.ipitch]) + w_plan)

    def update_balance(self, q: np.ndarray, v: np.ndarray) -> None:
        """The balance mode's washout, once per half step at the section (canonical state)."""
        if self.wheel_mode != "balance":
            return
        qp = self._qp(q)
        pin.framesForwardKinematics(self.model, self.data, qp)
        theta = float(q[self.ix] - self.data.oMf[self.foot].translation[0])
        error = self._momentum_error(qp, v, theta, float(self.balance.wheel_rate.value(theta)))
        self.momentum_bias += self.gains.washout * (error - self.momentum_bias)
