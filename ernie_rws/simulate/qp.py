"""The whole-body QP walking controller (``--controller qp``): inverse dynamics that respects the stance contact.

Why. The virtual-constraint law of :mod:`.controller` solves the output dynamics exactly on the pinned-foot
model and never looks at the stance foot's force that its torques need; after a perturbed impact or on rough
ground that force pulls on the ground or leaves the friction cone, the foot unloads and slides (871 of 883
falls of the robustness study were slips). Here the same tasks are the cost of a quadratic program whose
constraints are the physics the foot can deliver, solved at every control update (1 kHz):

decision variables x = (a, lam, u): the generalised accelerations [m/s^2, rad/s^2] (nv), the stance foot's
force (x, z) [N] on the robot, the motor torques [N m] (nu);

- equalities: the equations of motion M a + b = B u + J^T lam (Pinocchio's crba, nonLinearEffects and the
  foot frame's Jacobian of the controller's own nominal model, at the MuJoCo state), and the stance foot's
  acceleration J a + Jdot v = -k_f J v (pinned; ``foot_damping`` k_f stops a foot that still moves after the
  soft impact);
- inequalities: the friction pyramid |lam_x| <= mu lam_z with the controller's ``mu`` (below the plant's 0.9:
  a margin for the model's errors), lam_z >= ``normal_min`` (the foot stays loaded; ``normal_min_landing`` for
  ``landing_window`` after a touchdown, where the soft contact's rebound otherwise unloaded the landing foot and it
  slid on 10 mm steps down), |u| <= the torque limits, and a knee-stop barrier (each knee's acceleration keeps it
  above ``knee_floor`` over ``knee_horizon``);
- cost: the virtual constraints' output accelerations of :class:`.controller.WalkingController` (the plan as a
  function of its phase theta = x_h - x_stance foot: the four limb joints, i.e. the hip and torso posture and
  the swing foot's path in joint space, shifted for the sensed ground), ydd = -kp y - kd yd, with weight
  ``w_output``; for the wheel robot the wheel's acceleration task of its wheel mode with weight ``w_wheel``
  (in the ``"balance"`` mode the one that takes up the body's angular-momentum error about the stance foot,
  :meth:`.controller.WalkingController._wheel_acceleration`); the torques' distance from that law's computed
  torque u_ct on the pinned model (``w_computed``, the dominant term); the torques' distance from the plan's at the
  same phase (``w_torque``); tiny regularisations of a and lam (a strictly convex problem).

Where no constraint binds, the optimum is u_ct: the QP is the computed-torque law, and spends nothing on its own.
Why the computed torque's distance dominates rather than the output tasks alone: where only a torque limit binds
(the stance knee's push-off at its limit), least squares on the output accelerations moved the other joints'
torques to make up for it (the stance hip to its limit in the last 3 % of the stance) and the point mass spent
about a fifth more energy per half step in 10 half steps; the torque-space distance keeps the others where the law
puts them, as the hzd law's clip does, and leaves the output tasks to resolve ties.

The touchdown switch is the walker's (the swing foot's sensed contact ends the half step, the legs swap roles).
For ``landing_window`` after it, while the plant has the landing foot in the air (the soft contact's rebound)
the contact rows become lam = 0 and a landing task drives the foot back to its touchdown point (weight
``w_landing``). Where the constraints cannot all be met (the robot is falling: no torque within the limits keeps
the pinned foot's force in the cone), the foot's acceleration moves from the equalities into the cost with
weight ``w_contact`` and the QP is solved again (``relaxed_updates`` counts these); if that does not solve either,
the computed torque, clipped (``fallback_updates``), so a torque is always returned.

Why proxsuite (ProxQP, dense backend) and not TSID: both resolve from PyPI on this machine (``uv pip install
proxsuite``: one wheel, numpy its only dependency; ``uv pip install --dry-run tsid``: tsid with libtsid and
eiquadprog on the installed Pinocchio). TSID brings its own task, contact and solver layers, formulated for a
floating base with 6-D or 3-D contacts; this model's root is a planar composite joint and its foot a point with a
2-D force, and the reference and wheel laws already live in :mod:`.controller`. The QP here has 13-14 variables,
which the controller's own Pinocchio calls fill directly, and ProxQP re-solves it warm-started well inside the
control period (measured by ``benchmarks/qp_controller.py``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, fields

import numpy as np
import proxsuite

from ..errors import ConfigError
from ..model import ErnieModel
from .controller import BalanceReference, ControllerGains, WalkingController
from .reference import Reference

INF = 1e20  # proxsuite's "no bound"


@dataclass(frozen=True)
class QPGains:
    """Weights and limits of the whole-body QP (the reference's gains stay in :class:`.controller.ControllerGains`).

    mu [-]: friction coefficient of the controller's pyramid (the plant's is 0.9).
    normal_min [N]: least normal force on the stance foot.
    w_output [(rad/s^2)^-2]: weight of the four output-acceleration tasks (the reference).
    w_wheel [(rad/s^2)^-2]: weight of the wheel's acceleration task.
    w_torque [(N m)^-2]: weight of u - u_plan (the plan's torques at the same phase).
    w_computed [(N m)^-2]: weight of u - u_ct, the virtual constraints' computed torque on the pinned model.
    w_force [N^-2], w_accel [-]: regularisations of lam and a.
    foot_damping [1/s]: the stance foot's acceleration is -foot_damping times its velocity (0: pinned).
    landing_window [s]: after a touchdown, the landing task applies while the foot is off the ground.
    normal_min_landing [N]: the least normal force within ``landing_window`` of a touchdown.
    knee_floor [rad], knee_horizon [s]: each knee's acceleration keeps it above that angle (the stop is at 0) over
        that horizon.
    landing_kp [1/s^2], landing_kd [1/s]: the landing task's PD on the foot point (to its touchdown point).
    w_landing [(m/s^2)^-2]: weight of the landing task.
    w_contact [(m/s^2)^-2]: weight of the foot's acceleration when it cannot be an equality (infeasible QP).
    eps_abs [-]: ProxQP's absolute tolerance.
    """

    mu: float = 0.6
    normal_min: float = 20.0
    w_output: float = 1.0
    w_wheel: float = 1.0
    w_torque: float = 1e-4
    w_computed: float = 100.0
    w_force: float = 1e-8
    w_accel: float = 1e-8
    foot_damping: float = 20.0
    landing_window: float = 0.03
    normal_min_landing: float = 150.0
    knee_floor: float = 0.01
    knee_horizon: float = 0.02
    landing_kp: float = 2500.0
    landing_kd: float = 100.0
    w_landing: float = 10.0
    w_contact: float = 1e4
    eps_abs: float = 1e-7

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            positive = f.name in ("mu", "eps_abs", "landing_window", "knee_horizon")
            if not (isinstance(value, (int, float)) and not isinstance(value, bool) and np.isfinite(value)
                    and (value > 0 if positive else value >= 0)):
                raise ConfigError(f"QPGains.{f.name}", value, "a finite number " + ("> 0" if positive else ">= 0"))
        if self.mu > 2.0:
            raise ConfigError("QPGains.mu", self.mu, "a friction coefficient in (0, 2]")


@dataclass
class QPSolution:
    """The last QP's solution: a [m/s^2, rad/s^2], lam (x, z) [N], u [N m]; whether the pinned contact was an
    equality (False: infeasible, relaxed into the cost) and the foot in contact; ProxQP's iterations; the solve's
    wall time [s] (proxsuite's update and solve only) and the whole update's [s]."""

    a: np.ndarray
    lam: np.ndarray
    u: np.ndarray
    pinned: bool
    contact: bool
    iterations: int
    solve_time: float
    update_time: float


class QPController(WalkingController):
    """The whole-body QP on the reference of a :class:`WalkingController` (see the module docstring).

    Same interface as the walker's other controller: ``compute(q, v)`` on the canonical state returns the torques
    [N m], the plan's torques at the phase [N m] and theta [m]. ``last`` holds the last :class:`QPSolution`;
    ``solve_times`` the proxsuite time of every update [s] when ``record_times`` is set.
    """

    def __init__(self, robot: ErnieModel, reference: Reference, limits: np.ndarray, gains: ControllerGains | None = None,
                 wheel_mode: str = "phase", wheel_rate_max: float | None = None, balance: BalanceReference | None = None,
                 qp_gains: QPGains | None = None):
        super().__init__(robot, reference, limits, gains, wheel_mode, wheel_rate_max, balance)
        self.qp_gains = qp_gains or QPGains()
        nv, nu = robot.nv, robot.nu
        self.n = nv + 2 + nu
        self.ia, self.il, self.iu = slice(0, nv), slice(nv, nv + 2), slice(nv + 2, self.n)
        self._solvers = {}  # pinned -> [a proxsuite dense QP of that shape (warm-started from its last solution), initialised]
        self.last: QPSolution | None = None
        self.record_times = False
        self.solve_times: list[float] = []
        self.relaxed_updates = 0  # updates at which the pinned contact could not be met (the robot falling)
        self.fallback_updates = 0  # updates at which no QP solved (the computed torque, clipped, instead)
        self.update_times: list[float] = []
        self._knees = np.array([robot.index("left_knee"), robot.index("right_knee")])
        self._rows_u = np.zeros((nu, self.n))
        self._rows_u[:, self.iu] = np.eye(nu)
        self._C = self._inequalities()

    def clear_step(self) -> None:
        """A walk restarts (``Walker.reset_to_plan``, ``Walker.restore``): besides the post-impact correction, the
        solvers' warm starts are dropped, so that a trial's torques do not depend on the trials walked before it."""
        super().clear_step()
        self._solvers.clear()  # a new QP object: init() of an old one still starts from its previous result

    def _solver(self, pinned: bool):
        if pinned not in self._solvers:
            n_eq = self.robot.nv + (2 if pinned else 0)
            qp = proxsuite.proxqp.dense.QP(self.n, n_eq, 5 + self.robot.nu)
            qp.settings.eps_abs = self.qp_gains.eps_abs
            qp.settings.eps_rel = 0.0
            qp.settings.max_iter = 200
            qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            self._solvers[pinned] = [qp, False]
        return self._solvers[pinned]

    def _tasks(self, q: np.ndarray, qp: np.ndarray, v: np.ndarray, J: np.ndarray, jdv: np.ndarray, theta: float, u_ff: np.ndarray):
        """The cost's rows on x: [(rows, targets, weight)] - outputs, wheel, torques to the plan's."""
        g, w = self.gains, self.qp_gains
        nv = self.robot.nv
        J_theta = -J[0].copy()
        J_theta[self.ix] += 1.0
        thetad = float(J_theta @ v)
        hd, dhd, ddhd = self.desired(theta)
        y = self.H @ q - hd
        yd = self.H @ v - dhd * thetad
        S = self.H - np.outer(dhd, J_theta)
        rows = np.zeros((len(hd), self.n))
        rows[:, self.ia] = S
        tasks = [(rows, -g.kp * y - g.kd * yd - dhd * jdv[0] + ddhd * thetad**2, w.w_output)]
        if self.iw is not None:
            row = np.zeros((1, self.n))
            row[0, self.iw] = 1.0
            tasks.append((row, np.array([self._wheel_acceleration(qp, v, theta, thetad)]), w.w_wheel))
        tasks.append((self._rows_u, np.asarray(u_ff, float), w.w_torque))
        rows_l = np.zeros((2, self.n))
        rows_l[:, self.il] = np.eye(2)
        tasks.append((rows_l, np.zeros(2), w.w_force))
        rows_a = np.zeros((nv, self.n))
        rows_a[:, self.ia] = np.eye(nv)
        tasks.append((rows_a, np.zeros(nv), w.w_accel))
        return tasks

    def compute(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """Torques u [N m], the plan's torques u_ff [N m] and theta [m] at the canonical state (q, v)."""
        t_start = time.perf_counter()
        w = self.qp_gains
        qp, M, b, J, jdv, theta = self._dynamics(q, v)
        u_ff = np.asarray(self.ref.torque.value(theta))
        tasks = self._tasks(q, qp, v, J, jdv, theta, u_ff)
        landing = not self.foot_contact and self.since_touchdown < w.landing_window
        foot_acc = -jdv - w.foot_damping * (J @ v)
        u_ct = None
        if landing:
            tasks.append(self._landing_task(J, jdv, v))
        else:
            u_ct = self._computed_torque(M, b, J, foot_acc, tasks)
            if w.w_computed:
                tasks.append((self._rows_u, u_ct, w.w_computed))
        normal_min = w.normal_min_landing if self.since_touchdown < w.landing_window else w.normal_min
        knees = self._knee_floor(q, v)
        sol = self._solve(M, b, J, foot_acc, tasks, normal_min if not landing else None, knees, pinned=not landing)
        if sol is None:  # the pinned contact in its cone cannot be met within the torque limits: relax it into the cost
            self.relaxed_updates += 1
            rows = np.zeros((2, self.n))
            rows[:, self.ia] = J
            sol = self._solve(M, b, J, foot_acc, tasks + [(rows, foot_acc, w.w_contact)], normal_min, None, pinned=False)
        if sol is None:  # not even that solved (ProxQP's iteration limit): the computed torque, clipped
            self.fallback_updates += 1
            u0 = u_ct if u_ct is not None else u_ff
            sol = QPSolution(np.zeros(self.robot.nv), np.zeros(2), np.asarray(u0, float), False, not landing, 0, 0.0, 0.0)
        u = np.clip(sol.u, -self.limits, self.limits)
        self.foot_force = sol.lam.copy()
        sol.update_time = time.perf_counter() - t_start
        self.last = sol
        if self.record_times:
            self.solve_times.append(sol.solve_time)
            self.update_times.append(sol.update_time)
        return u, u_ff, theta

    def _knee_floor(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The least acceleration of each knee [rad/s^2] that keeps it above ``knee_floor`` [rad] over the next
        ``knee_horizon`` tau [s] at constant acceleration: q + v tau + a tau^2 / 2 >= floor."""
        w = self.qp_gains
        tau = w.knee_horizon
        return 2.0 * (w.knee_floor - q[self._knees] - v[self._knees] * tau) / (tau * tau)

    def _computed_torque(self, M, b, J, foot_acc, tasks) -> np.ndarray:
        """u_ct [N m]: the torques that give the output (and wheel) tasks exactly on the pinned model, J a = foot_acc
        (the law of :class:`.controller.WalkingController`, unclipped)."""
        k = 2 if self.iw is not None else 1
        Ca = np.vstack([rows[:, self.ia] for rows, _, _ in tasks[:k]])
        c = np.concatenate([t for _, t, _ in tasks[:k]])
        Minv = np.linalg.inv(M)
        MJ = Minv @ J.T
        Lam = np.linalg.inv(J @ MJ)
        Nproj = Minv - MJ @ Lam @ MJ.T
        a0 = -Nproj @ b + MJ @ (Lam @ foot_acc)
        return np.linalg.solve(Ca @ Nproj @ self.B, c - Ca @ a0)

    def _landing_task(self, J: np.ndarray, jdv: np.ndarray, v: np.ndarray):
        """The landing foot, in the air, driven back to its touchdown point: J a + Jdot v = kp (p* - p) - kd J v."""
        w = self.qp_gains
        p = self.data.oMf[self.foot].translation[[0, 2]]
        acc = w.landing_kp * (self.foot_target - p) - w.landing_kd * (J @ v)
        rows = np.zeros((2, self.n))
        rows[:, self.ia] = J
        return rows, acc - jdv, w.w_landing

    def _solve(self, M, b, J, foot_acc, tasks, normal_min: float | None, knees: np.ndarray | None,
               pinned: bool) -> QPSolution | None:
        """One ProxQP solve; None if it did not solve (infeasible constraints). ``normal_min`` [N]: the foot in
        contact, its force in the pyramid above that load (None: no contact, lam = 0); ``knees``: the knees' least
        accelerations (None: left out); ``pinned``: the foot's acceleration an equality."""
        H, g = np.zeros((self.n, self.n)), np.zeros(self.n)
        for rows, target, weight in tasks:
            H += weight * rows.T @ rows
            g -= weight * rows.T @ target
        nv = self.robot.nv
        A = np.zeros((nv + (2 if pinned else 0), self.n))
        A[:nv, self.ia], A[:nv, self.il], A[:nv, self.iu] = M, -J.T, -self.B
        beq = np.zeros(len(A))
        beq[:nv] = -b
        if pinned:
            A[nv:, self.ia] = J
            beq[nv:] = foot_acc
        lo, hi = self._bounds(normal_min, knees)
        entry = self._solver(pinned)
        solver, started = entry
        t0 = time.perf_counter()
        if started:
            solver.update(H, g, A, beq, self._C, lo, hi)
        else:
            solver.init(H, g, A, beq, self._C, lo, hi)
            entry[1] = True
        solver.solve()
        elapsed = time.perf_counter() - t0
        res = solver.results
        if res.info.status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED:
            del self._solvers[pinned]  # the next solve starts afresh (its warm start is an infeasible iterate)
            return None
        x = np.array(res.x)
        return QPSolution(x[self.ia], x[self.il], x[self.iu], pinned, normal_min is not None, int(res.info.iter), elapsed, 0.0)

    def _bounds(self, normal_min: float | None, knees: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of the inequality rows ``_C``: lam_z, lam_x -/+ mu lam_z, the torques, the knees."""
        lim = self.limits
        free = np.full(2, -INF) if knees is None else knees
        if normal_min is None:  # no contact: the force rows hold lam at zero
            return (np.concatenate([np.zeros(3), -lim, free]), np.concatenate([np.zeros(3), lim, np.full(2, INF)]))
        return (np.concatenate([[normal_min, -INF, 0.0], -lim, free]),
                np.concatenate([[INF, 0.0, INF], lim, np.full(2, INF)]))

    def _inequalities(self) -> np.ndarray:
        """The inequality rows on x: lam_z; lam_x - mu lam_z; lam_x + mu lam_z; the torques; the two knees' accelerations."""
        nu, il = self.robot.nu, self.il.start
        C = np.zeros((5 + nu, self.n))
        C[0, il + 1] = 1.0
        C[1, il], C[1, il + 1] = 1.0, -self.qp_gains.mu
        C[2, il], C[2, il + 1] = 1.0, self.qp_gains.mu
        C[3:3 + nu, self.iu] = np.eye(nu)
        C[3 + nu, self._knees[0]] = 1.0
        C[4 + nu, self._knees[1]] = 1.0
        return C
