"""Walking the gait in MuJoCo: the hybrid loop (stance phases, touchdown events, leg swap), pushes,
terrain steps, and the recorded trajectory.

A :class:`Walker` holds the plant (MuJoCo), the controller (on the nominal Pinocchio model) and
the hybrid state: which leg is in stance. The controller works in the gait file's canonical frame
(leg 1, the left, in stance); on a right-leg stance the state is mirrored in and the torques out.

Events (checked at every simulation step of ``SimOptions.timestep``):

- touchdown: the swing foot's sphere touches the ground after half the planned phase range, having
  left it since the stance began; the legs swap roles;
- fall: hip below ``FALL_HIP_HEIGHT``, torso pitch beyond ``FALL_PITCH``, a half step longer than
  ``MAX_STEP_FACTOR`` times the plan's or shorter than ``MIN_STEP_FRACTION`` of its length, or the
  wheel beyond ``WHEEL_RATE_FACTOR`` times its limit;
- mid-stance: the phase crosses ``MID_STANCE`` of its range (pushes and Poincare sections).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from ..model import ErnieModel, build_model
from ..result import GaitResult
from ..transcription.energy import motor_constants
from .controller import ControllerGains, WalkingController
from .model import MujocoRobot, SimOptions, build_mujoco
from .reference import Reference, build_reference

CONTROL_PERIOD = 5  # simulation steps per control update (1 kHz at the default 2e-4 s step)
IMPACT_WINDOW = 0.01  # [s] after a touchdown the post-impact correction follows the state (the soft impact's duration)
TOUCHDOWN_ARM = 0.5  # [-] phase progress before which a swing-foot contact is a scuff, not a touchdown
EDGE = 0.1  # [-] phase progress near either touchdown (s < EDGE or s > 1 - EDGE) whose energy is also booked apart
MID_STANCE = 0.5  # [-] phase progress of the Poincare section and of the pushes
FALL_HIP_HEIGHT = 0.35  # [m]
FALL_PITCH = 0.6  # [rad]
MAX_STEP_FACTOR = 3.0  # [-] a half step this many times the planned duration is a stall
WHEEL_RATE_FACTOR = 2.0  # [-] the wheel beyond twice its rate limit has run away
MIN_STEP_FRACTION = 0.5  # [-] a half step shorter than this share of the planned step length is a shuffle: a fall
PUSH_DURATION = 0.01  # [s] a push of impulse p [N s] is a force p / PUSH_DURATION on x_h for this long


@dataclass
class Push:
    """A horizontal impulse [N s] at the hip (positive forwards), at mid-stance of half step ``step``."""

    impulse: float
    step: int


@dataclass
class TerrainStep:
    """A ground height change [m] (positive up) under the touchdown that ends half step ``step``."""

    height: float
    step: int


@dataclass
class Snapshot:
    """A full simulation state at an event: MuJoCo time [s], qpos, qvel, stance leg (0 left, 1 right),
    half steps completed, and the stance foot's x [m]."""

    time: float
    qpos: np.ndarray
    qvel: np.ndarray
    stance: int
    step: int
    push_off: float = 0.0  # [rad] the controller's integral push-off state before the section's event
    step_t0: float = 0.0
    step_x0: float = 0.0


@dataclass
class HalfStep:
    """One completed half step: start and end time [s], hip x at both touchdowns [m], stance leg."""

    t0: float
    t1: float
    x0: float
    x1: float
    stance: int
    energy: np.ndarray  # [J] per motor (toolkit actuator order), eq. (12) integrated over the simulation steps
    energy_edge: np.ndarray  # [J] per motor, the part spent within EDGE of either end of the phase range
    peak_torque: np.ndarray  # [N m] per motor
    peak_rate: np.ndarray  # [rad/s] per motor (joint rate; the wheel's relative to the torso)


@dataclass(eq=False)
class WalkLog:
    """What a walk recorded, at every control update: time [s], q, v (toolkit order), torque u and
    feedforward u_ff [N m] (toolkit actuator order), stance leg; the half steps; the mid-stance
    snapshots; why it stopped."""

    t: list = field(default_factory=list)
    q: list = field(default_factory=list)
    v: list = field(default_factory=list)
    u: list = field(default_factory=list)
    u_ff: list = field(default_factory=list)
    stance: list = field(default_factory=list)
    half_steps: list[HalfStep] = field(default_factory=list)
    mid_stance: list[Snapshot] = field(default_factory=list)
    stop_reason: str = ""
    fell: bool = False


class Walker:
    """The closed loop: plant, controller, hybrid state. See the module docstring.

    gait: the optimal half step; options: MuJoCo settings (and the plant's torso mass error);
    wheel_feedback: the wheel robot's fifth row (see :mod:`.controller`); feedforward_scale: scales
    the plan's torques used as the reference feedforward (1 = the plan).
    """

    def __init__(self, gait: GaitResult, options: SimOptions | None = None, gains: ControllerGains | None = None,
                 wheel_feedback: bool = True, feedforward_scale: float = 1.0, robot: ErnieModel | None = None,
                 speed_correction: bool = True):
        self.gait = gait
        self.speed_correction = speed_correction
        self.robot = robot or build_model(gait.urdf)
        self.sim: MujocoRobot = build_mujoco(self.robot, options)
        self.ref: Reference = build_reference(gait, self.robot, feedforward_scale)
        cfg = gait.config
        limits = np.array([cfg.wheel_torque_max if n == "wheel" else cfg.joint_torque_max for n in self.robot.actuator_names])
        self.limits = np.minimum(limits, self.sim.limits)
        self.controller = WalkingController(self.robot, self.ref, self.limits, gains, wheel_feedback)
        self.P = self.robot.swap_legs()
        names = self.robot.actuator_names
        swap = {"left_hip": "right_hip", "right_hip": "left_hip", "left_knee": "right_knee", "right_knee": "left_knee"}
        self.Pu = np.eye(len(names))[[names.index(swap.get(n, n)) for n in names]]
        self.act_dofs = self.sim.dof_index[[self.robot.index(n) for n in names]]
        motors = motor_constants(cfg, self.robot)  # eqs. (12)-(13), per actuator
        self.resistive = motors.resistive  # R_a / (k_t N_r)^2 [W/(N m)^2]
        self.eta_pos = np.full(len(names), motors.eta_pos)
        self.eta_neg = motors.eta_neg
        self.ix, self.ipitch = self.robot.index("x_h"), self.robot.index("pitch")
        self.iz = self.robot.index("z_h")
        self.iw = self.robot.index("wheel") if self.robot.has_wheel else None
        self.data = self.sim.data
        self.stance = 0
        self.step = 0
        self.step_t0 = 0.0
        self.step_x0 = 0.0
        self.after_touchdown = True  # the current stance began with a touchdown (not a restored snapshot)
        self.swing_lifted = False  # the swing foot has left the ground since the stance began

    # -- state --------------------------------------------------------------------------------
    def reset_to_plan(self) -> None:
        """The plan's waypoint 1 (canonical, left stance): touchdown, with the pre-impact velocity."""
        order = [self.gait.coordinate_names.index(n) for n in self.robot.coordinate_names]
        q, v = self.gait.q[0, order].copy(), self.gait.v[0, order].copy()
        mujoco.mj_resetData(self.sim.model, self.data)
        self.sim.set_state(q, v)
        self.stance, self.step = 0, 0
        self.step_t0, self.step_x0, self.after_touchdown = 0.0, float(q[self.ix]), True
        self.controller.clear_step()
        self.controller.push_off = self.controller.push_int = 0.0
        self.swing_lifted = False

    def snapshot(self) -> Snapshot:
        return Snapshot(float(self.data.time), self.data.qpos.copy(), self.data.qvel.copy(), self.stance, self.step,
                        self.controller.push_int, self.step_t0, self.step_x0)

    def _at_section(self) -> None:
        """The mid-stance event: the controller's speed correction (see ``WalkingController.update_push_off``)."""
        if self.speed_correction:
            self.controller.update_push_off(self.canonical(self.sim.q(self.data)), self.canonical(self.sim.v(self.data)))

    def restore(self, snap: Snapshot) -> None:
        """Continue from a mid-stance snapshot (its half step's start time and hip position included)."""
        mujoco.mj_resetData(self.sim.model, self.data)
        self.data.time = snap.time
        self.data.qpos[:] = snap.qpos
        self.data.qvel[:] = snap.qvel
        mujoco.mj_forward(self.sim.model, self.data)
        self.stance, self.step = snap.stance, snap.step
        self.step_t0, self.step_x0 = snap.step_t0, snap.step_x0
        self.after_touchdown = True  # mid-stance: the post-impact window (IMPACT_WINDOW) is long past
        self.controller.clear_step()  # and the post-impact correction has faded out (MID_STANCE > blend)
        self.controller.push_int = self.controller.push_off = snap.push_off
        self.swing_lifted = True  # at mid-stance the swing foot is in the air
        self._at_section()  # a snapshot is taken at the section, before its event

    def canonical(self, x: np.ndarray) -> np.ndarray:
        return self.P @ x if self.stance else x

    def progress(self) -> float:
        """Phase progress s of the current stance [-] from MuJoCo's kinematics."""
        d = self.data
        foot = self.sim.foot_bodies[self.stance]
        theta = float(d.qpos[self.sim.qpos_index[self.ix]] - d.xpos[foot][0])
        return self.ref.progress(theta)

    def swing_contact(self) -> bool:
        geom = self.sim.foot_geoms[1 - self.stance]
        d = self.data
        for i in range(d.ncon):
            c = d.contact[i]
            if (c.geom1 == geom or c.geom2 == geom) and c.dist < 0:
                return True
        return False

    # -- the loop -----------------------------------------------------------------------------
    def run(self, half_steps: int, *, pushes: tuple[Push, ...] = (), terrain: tuple[TerrainStep, ...] = (),
            log: WalkLog | None = None, record: bool = True, stop_at_section: int | None = None,
            start_push: bool = False, start_terrain: bool = False) -> WalkLog:
        """Walk until ``half_steps`` half steps are completed (counted from 0 at the plan's start), or a fall.

        ``stop_at_section``: stop at the mid-stance crossing of that half step instead (its snapshot
        is the last of ``log.mid_stance``). ``start_push``/``start_terrain``: apply the first push /
        terrain step at once (the walk was restored at a section, whose crossing is not seen again).
        """
        log = log or WalkLog()
        m, d, sim = self.sim.model, self.data, self.sim
        dt = m.opt.timestep
        T = self.ref.duration
        push_force, push_until = 0.0, -1.0
        if start_push and pushes:
            push_force, push_until = pushes[0].impulse / PUSH_DURATION, float(d.time) + PUSH_DURATION
        if start_terrain and terrain:
            sim.set_terrain(float(d.xpos[sim.foot_bodies[self.stance]][0]) + 0.5 * self.ref.step_length, terrain[0].height)
        prev_s = self.progress()
        u = np.zeros(self.robot.nu)
        energy, energy_edge = np.zeros(self.robot.nu), np.zeros(self.robot.nu)
        peak_u, peak_w = np.zeros(self.robot.nu), np.zeros(self.robot.nu)
        k = 0
        rate_limit = self.gait.config.wheel_rate_max * WHEEL_RATE_FACTOR
        while self.step < half_steps:
            if k % CONTROL_PERIOD == 0:
                q, v = sim.q(d), sim.v(d)
                if self.after_touchdown and d.time - self.step_t0 <= IMPACT_WINDOW:
                    self.controller.start_step(self.canonical(q), self.canonical(v))
                uc, uffc, _ = self.controller.compute(self.canonical(q), self.canonical(v))
                u = self.Pu @ uc if self.stance else uc
                uff = self.Pu @ uffc if self.stance else uffc
                d.ctrl[sim.actuator_index] = u
                if record:
                    log.t.append(float(d.time))
                    log.q.append(q)
                    log.v.append(v)
                    log.u.append(u.copy())
                    log.u_ff.append(uff)
                    log.stance.append(self.stance)
            d.qfrc_applied[sim.dof_index[self.ix]] = push_force if d.time < push_until else 0.0
            mujoco.mj_step(m, d)
            k += 1
            w = d.qvel[self.act_dofs]
            mech = u * w
            power = self.resistive * u * u + np.where(mech > 0.0, self.eta_pos, self.eta_neg) * mech  # eqs. (12)-(13) [W]
            energy += dt * power
            np.maximum(peak_u, np.abs(u), out=peak_u)
            np.maximum(peak_w, np.abs(w), out=peak_w)
            s = self.progress()
            if s < EDGE or s > 1.0 - EDGE:
                energy_edge += dt * power
            if prev_s < MID_STANCE <= s:
                log.mid_stance.append(self.snapshot())
                self._at_section()
                for p in pushes:
                    if p.step == self.step:
                        push_force, push_until = p.impulse / PUSH_DURATION, float(d.time) + PUSH_DURATION
                for ts in terrain:
                    if ts.step == self.step:
                        foot_x = float(d.xpos[sim.foot_bodies[self.stance]][0])
                        sim.set_terrain(foot_x + 0.5 * self.ref.step_length, ts.height)
                if stop_at_section is not None and self.step == stop_at_section:
                    log.stop_reason = "section"
                    return log
            prev_s = s
            qz = d.qpos[sim.qpos_index[self.iz]] - _ground_below(sim, d, self.stance)
            pitch = d.qpos[sim.qpos_index[self.ipitch]]
            if qz < FALL_HIP_HEIGHT or abs(pitch) > FALL_PITCH:
                log.fell, log.stop_reason = True, (f"fell in half step {self.step + 1}: hip height {qz:.3f} m, "
                                                   f"torso pitch {pitch:.3f} rad")
                return log
            if self.iw is not None and abs(d.qvel[sim.dof_index[self.iw]]) > rate_limit:
                log.fell, log.stop_reason = True, (f"wheel ran away in half step {self.step + 1}: "
                                                   f"{d.qvel[sim.dof_index[self.iw]]:.1f} rad/s")
                return log
            if d.time - self.step_t0 > MAX_STEP_FACTOR * T:
                log.fell, log.stop_reason = True, f"stalled in half step {self.step + 1}: no touchdown after {MAX_STEP_FACTOR:g} T"
                return log
            contact = self.swing_contact()
            self.swing_lifted = self.swing_lifted or not contact
            if s > TOUCHDOWN_ARM and contact and self.swing_lifted:
                x = float(d.qpos[sim.qpos_index[self.ix]])
                if x - self.step_x0 < MIN_STEP_FRACTION * self.ref.step_length:
                    log.fell, log.stop_reason = True, (f"shuffled in half step {self.step + 1}: a step of {x - self.step_x0:.3f} m "
                                                       f"(plan {self.ref.step_length:.3f} m)")
                    return log
                log.half_steps.append(HalfStep(self.step_t0, float(d.time), self.step_x0, x, self.stance, energy.copy(),
                                               energy_edge.copy(), peak_u.copy(), peak_w.copy()))
                energy[:], energy_edge[:], peak_u[:], peak_w[:] = 0.0, 0.0, 0.0, 0.0
                self.stance, self.step = 1 - self.stance, self.step + 1
                self.step_t0, self.step_x0, self.after_touchdown = float(d.time), x, True
                self.swing_lifted = False
                k = 0  # the new stance's torques from this step on, not up to a control period late
                prev_s = self.progress()
        log.stop_reason = f"walked {self.step} half steps"
        return log


def _ground_below(sim: MujocoRobot, d: mujoco.MjData, stance: int) -> float:
    """Ground height under the stance foot [m] (0 except after a terrain step)."""
    return float(d.xpos[sim.foot_bodies[stance]][2])
