"""Walking the gait in MuJoCo: the hybrid loop (stance phases, touchdown events, leg swap), pushes,
terrain, model errors, fall criteria, and the recorded trajectory.

A :class:`Walker` holds the plant (MuJoCo), the controller (on the nominal Pinocchio model) and
the hybrid state: which leg is in stance. The controller works in the gait file's canonical frame
(leg 1, the left, in stance); on a right-leg stance the state is mirrored in and the torques out.

Events, checked at every simulation step of ``SimOptions.timestep``, located within the step so that
the stride map is a continuous function of the state (``stability.py`` needs that):

- touchdown: the swing foot, armed after ``TOUCHDOWN_ARM`` of the phase range and having left the
  ground, is predicted to reach the ground within the next step; a partial step of the fraction
  that takes it ``TOUCHDOWN_DEPTH`` below the ground's surface is taken, the contact begins at once
  and the legs swap roles there (not at the first full step with contact, which quantised the event
  to the 2e-4 s step). The controller's first update of the new stance comes ``TOUCHDOWN_HOLD`` (one)
  simulation step later, the last command held over it: at the located state no contact force has
  acted yet, the landing foot still moves at its pre-impact velocity (the phase rate about it is 0.06
  m/s against 0.26 m/s one step later and 0.83 m/s after the impact, on the v* 0.18 hybrid gait), and
  the pinned-foot computed torque and post-impact correction taken from that state saturated all four
  motors for a control period at every touchdown (+6 % c_et, twice the feedback; the pre-rewrite loop
  read the contacts of the step before and so took its first update there too);
- section: the phase progress crosses ``MID_STANCE``; the state there is interpolated between the
  two simulation steps around the crossing, and the controller's push-off is updated from it,
  exactly once per half step whatever the perturbation does to the phase afterwards;
- pushes: at a given phase progress of a given half step, a force impulse / ``PUSH_DURATION`` on x_h;
- terrain: at the section of a given half step, the ground beyond half a step length ahead of the
  stance foot is laid at a given height (the next touchdown lands there);
- falls (:data:`FALL_MODES`, checked at the control rate): hip low, torso pitch beyond ``FALL_PITCH``, stance-foot slip beyond
  ``FALL_SLIP`` and stance-foot lift-off beyond ``FALL_LIFT`` (both from the end of the impact,
  ``IMPACT_WINDOW`` after touchdown: the landing foot's skid and bounce during the soft impact are
  not a slip, and measured 2-3 mm on the undisturbed walks), a knee beyond its stop by
  ``FALL_KNEE``, a swing-foot scuff before the touchdown arm lasting ``SCUFF_STALL``, a stall (no
  touchdown after ``MAX_STEP_FACTOR`` T), a shuffle (a half step under ``MIN_STEP_FRACTION`` of the
  plan's length), the wheel beyond ``WHEEL_RATE_FACTOR`` times its rate limit.

Model errors of the controller's view (the plant's errors are in :class:`~.plant.SimOptions`):
Gaussian noise on the joint rates it reads (``rate_noise`` [rad/s], seeded), and an actuation delay
(``delay`` [s], whole simulation steps) between its torque command and the motors.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import mujoco
import numpy as np

from ..errors import ConfigError, SimulationError
from ..model import ErnieModel, build_model
from ..result import GaitResult
from ..transcription.energy import motor_constants
from .controller import WHEEL_MODES, BalanceReference, ControllerGains, WalkingController
from .plant import MujocoRobot, SimOptions, build_mujoco
from .qp import QPController, QPGains
from .reference import Reference, angular_momentum_about_foot, build_reference, wheel_axle_inertia

CONTROL_PERIOD = 5  # simulation steps per control update (1 kHz at the default 2e-4 s step)
IMPACT_WINDOW = 0.01  # [s] after a touchdown the post-impact correction follows the state (the soft impact's duration)
TOUCHDOWN_ARM = 0.5  # [-] phase progress before which a swing-foot contact is a scuff, not a touchdown
TOUCHDOWN_DEPTH = 2e-6  # [m] the located touchdown puts the foot this far below the surface (the contact is on at once)
TOUCHDOWN_HOLD = 1  # simulation steps after the located touchdown before the new stance's first control update (see below)
EDGE = 0.1  # [-] phase progress near either touchdown (s < EDGE or s > 1 - EDGE) whose energy is also booked apart
MID_STANCE = 0.5  # [-] phase progress of the Poincare section
FALL_HIP_HEIGHT = 0.35  # [m] hip above the ground under the stance foot
FALL_PITCH = 0.3  # [rad] |torso pitch| (the plan keeps it within 0.1)
FALL_SLIP = 0.005  # [m] stance-foot travel along the ground since its touchdown
FALL_LIFT = 0.002  # [m] stance foot above the ground (its sphere rests about 0.1 mm into it)
FALL_KNEE = 0.02  # [rad] knee extension beyond its hardstop (the soft joint limit yields a few mrad under load)
SCUFF_STALL = 0.05  # [s] swing-foot contact before the touchdown arm lasting this long stalls the swing (a 20 ms drag at the start of a step-up swing recovers)
MAX_STEP_FACTOR = 3.0  # [-] a half step this many times the planned duration is a stall
WHEEL_RATE_FACTOR = 2.0  # [-] the wheel beyond twice its rate limit has run away
MIN_STEP_FRACTION = 0.5  # [-] a half step shorter than this share of the planned step length is a shuffle: a fall
PUSH_DURATION = 0.01  # [s] a push of impulse p [N s] is a force p / PUSH_DURATION on x_h for this long
BALANCE_SETTLE = 10  # half steps of the nominal walk before the one the balance reference is taken from
CONTROLLER_KINDS = ("hzd", "qp")  # the virtual-constraint law of .controller, the whole-body QP of .qp
FALL_MODES = ("hip_low", "pitch", "slip", "lift_off", "knee_stop", "scuff", "stall", "shuffle", "wheel_runaway")


@dataclass(frozen=True)
class Push:
    """A horizontal impulse [N s] at the hip (positive forwards) in half step ``step`` (counted from 0),
    when the phase progress crosses ``phase`` [-] (default mid-stance)."""

    impulse: float
    step: int
    phase: float = MID_STANCE

    def __post_init__(self):
        if not (isinstance(self.impulse, (int, float)) and np.isfinite(self.impulse)):
            raise ConfigError("Push.impulse", self.impulse, "a finite impulse [N s]")
        if not (isinstance(self.phase, (int, float)) and 0.0 <= self.phase < 1.0):
            raise ConfigError("Push.phase", self.phase, "a phase progress in [0, 1)")


@dataclass(frozen=True)
class TerrainStep:
    """The ground at ``height`` [m] (absolute, positive up) from half a step length ahead of the stance foot,
    laid at the section of half step ``step``: the touchdown that ends that half step lands on it."""

    height: float
    step: int

    def __post_init__(self):
        if not (isinstance(self.height, (int, float)) and abs(self.height) <= 0.2):
            raise ConfigError("TerrainStep.height", self.height, "a ground height in [-0.2, 0.2] m")


def rough_terrain(sigma: float, seed: int, first_step: int, half_steps: int) -> tuple[TerrainStep, ...]:
    """Every foothold of half steps ``first_step`` .. ``first_step + half_steps - 1`` at a height drawn from
    N(0, sigma) [m], independently (numpy's default generator, seeded by ``seed``)."""
    if not (isinstance(sigma, (int, float)) and 0.0 <= sigma <= 0.05):
        raise ConfigError("rough terrain sigma", sigma, "a standard deviation in [0, 0.05] m")
    heights = np.random.default_rng(seed).normal(0.0, sigma, half_steps)
    return tuple(TerrainStep(float(np.clip(z, -0.2, 0.2)), first_step + k) for k, z in enumerate(heights))


@dataclass
class Snapshot:
    """A full simulation state at an event: MuJoCo time [s], qpos, qvel, stance leg (0 left, 1 right),
    half steps completed; the controller's push-off integral before the section's update; the half step's
    start time [s], hip x [m] and stance-foot x at its touchdown [m]."""

    time: float
    qpos: np.ndarray
    qvel: np.ndarray
    stance: int
    step: int
    push_off: float = 0.0
    step_t0: float = 0.0
    step_x0: float = 0.0
    foot_x0: float = 0.0
    momentum_bias: float = 0.0  # [kg m^2/s] the balance controller's washout before the section's update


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
    slip: float = 0.0  # [m] largest stance-foot travel since its touchdown
    peak_pitch: float = 0.0  # [rad] largest |torso pitch|


@dataclass(eq=False)
class WalkLog:
    """What a walk recorded, at every control update: time [s], q, v (toolkit order), torque u and
    feedforward u_ff [N m] (toolkit actuator order), stance leg; the half steps; the section
    snapshots (interpolated at the crossing); why it stopped: ``fall_mode`` (one of FALL_MODES, or
    "" without a fall) and ``fall_step`` (the half step, counted from 1, in which it fell)."""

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
    fall_mode: str = ""
    fall_step: int = 0
    energy: float = 0.0  # [J] all motors, eqs. (12)-(13), over the whole walk (also a partial last half step)
    wheel_energy: float = 0.0  # [J] the wheel motor's share


@dataclass(eq=False)
class _Loop:
    """The running state of one call of :meth:`Walker.run`: the log, the simulation step dt [s], the impact window
    in steps, the pushes still to come and the terrain by half step, the delayed commands; the energies [J], peak
    torques [N m] and rates [rad/s] of the half step; the phase progress now and one step before [-]; the push's
    force [N] and end time [s]; slip [m], peak pitch [rad] and scuff time [s] of the half step; the simulation
    steps since the last control update's schedule; the state and time before the last step; the command and the
    applied torques [N m]."""

    log: WalkLog
    dt: float
    impact_steps: int
    pushes: list
    terrain_at: dict
    commands: deque
    energy: np.ndarray
    energy_edge: np.ndarray
    peak_u: np.ndarray
    peak_w: np.ndarray
    command: np.ndarray
    u: np.ndarray
    s: float
    prev_s: float
    qpos0: np.ndarray
    qvel0: np.ndarray
    t0: float
    push_force: float = 0.0
    push_until: float = -1.0
    slip: float = 0.0
    peak_pitch: float = 0.0
    scuff_time: float = 0.0
    k: int = 0


def torque_scales(torque_scale: float | dict, names) -> np.ndarray:
    """The factor on each actuator's torque limit, in the order of ``names``: one factor for all, or factors by
    actuator name (a name not given keeps its limit). Each factor in (0, 100]; an unknown name is refused."""
    by_name = dict(torque_scale) if isinstance(torque_scale, dict) else None
    factors = list(by_name.values()) if by_name is not None else [torque_scale]
    if not all(isinstance(f, (int, float)) and not isinstance(f, bool) and 0.0 < f <= 100.0 for f in factors):
        raise ConfigError("torque_scale", torque_scale, "a factor in (0, 100], or a dict of them by actuator name")
    if by_name is None:
        return np.full(len(names), float(torque_scale))
    unknown = set(by_name) - set(names)
    if unknown:
        raise ConfigError("torque_scale", sorted(unknown), f"actuator names among {tuple(names)}")
    return np.array([float(by_name.get(n, 1.0)) for n in names])


def _check_walker_options(controller: str, wheel_mode: str, rate_noise: float, delay: float, fall_slip: float) -> None:
    """Refuse a Walker option out of its range, naming it, its value and what is allowed."""
    if controller not in CONTROLLER_KINDS:
        raise ConfigError("controller", controller, f"one of {CONTROLLER_KINDS}")
    if wheel_mode not in WHEEL_MODES:
        raise ConfigError("wheel_mode", wheel_mode, f"one of {WHEEL_MODES}")
    if not (isinstance(rate_noise, (int, float)) and 0.0 <= rate_noise < 10.0):
        raise ConfigError("rate_noise", rate_noise, "a standard deviation in [0, 10) rad/s")
    if not (isinstance(delay, (int, float)) and 0.0 <= delay <= 0.02):
        raise ConfigError("delay", delay, "an actuation delay in [0, 0.02] s")
    if not (isinstance(fall_slip, (int, float)) and fall_slip > 0.0):
        raise ConfigError("fall_slip", fall_slip, "a distance > 0 m")


class Walker:
    """The closed loop: plant, controller, hybrid state. See the module docstring.

    gait: the optimal half step; options: MuJoCo settings (and the plant's model errors);
    wheel_mode: the wheel robot's fifth row (``WHEEL_MODES`` of :mod:`.controller`); feedforward_scale:
    scales the plan's torques used as the reference feedforward (1 = the plan); rate_noise [rad/s]:
    standard deviation of the noise on the joint rates the controller reads; delay [s]: actuation delay;
    seed: of the noise; balance: the ``"balance"`` mode's nominal orbit (default: ``balance_reference(gait)``,
    computed on the nominal plant, so a plant with model errors is balanced about the nominal orbit);
    foot_falls: False leaves stance-foot slip and lift-off out of the fall criteria (a foot that hops or
    skids and lands again is then not a fall; the diagnostic of what limits the margins).
    torque_scale: every motor's torque limit times this, in the plant (MuJoCo's ctrlrange) and the controller's
    clip alike (a counterfactual of what limits the margins; 1 = Table I); or a dict of factors by actuator name
    (``{"wheel": 2.0}``: the wheel's only; a name not given keeps its limit). fall_slip [m]: the stance-foot slip
    that is a fall (default ``FALL_SLIP``; another value only as a diagnostic). controller: one of
    ``CONTROLLER_KINDS``: ``"hzd"`` the virtual constraints' computed torque (:mod:`.controller`), ``"qp"`` the
    whole-body QP on the same reference (:mod:`.qp`, its weights ``qp_gains``).
    """

    def __init__(self, gait: GaitResult, options: SimOptions | None = None, gains: ControllerGains | None = None,
                 wheel_mode: str = "phase", feedforward_scale: float = 1.0, robot: ErnieModel | None = None,
                 speed_correction: bool = True, rate_noise: float = 0.0, delay: float = 0.0, seed: int = 0,
                 balance: BalanceReference | None = None, foot_falls: bool = True, torque_scale: float | dict = 1.0,
                 fall_slip: float = FALL_SLIP, controller: str = "hzd", qp_gains: QPGains | None = None):
        _check_walker_options(controller, wheel_mode, rate_noise, delay, fall_slip)
        self.fall_slip = float(fall_slip)
        self.gait = gait
        self.foot_falls = bool(foot_falls)
        self.speed_correction = speed_correction
        self.robot = robot or build_model(gait.urdf)
        self.sim: MujocoRobot = build_mujoco(self.robot, options)
        self.ref: Reference = build_reference(gait, self.robot, feedforward_scale)
        cfg = gait.config
        limits = np.array([cfg.wheel_torque_max if n == "wheel" else cfg.joint_torque_max for n in self.robot.actuator_names])
        scale = torque_scales(torque_scale, self.robot.actuator_names)
        self.limits = np.minimum(limits, self.sim.limits) * scale
        if np.any(scale != 1.0):
            self.sim.model.actuator_ctrlrange[self.sim.actuator_index] = np.column_stack([-self.limits, self.limits])
        rate_limit = cfg.wheel_rate_max if self.robot.has_wheel else None
        self.wheel_mode = wheel_mode if self.robot.has_wheel else "none"
        if self.wheel_mode == "balance" and balance is None:
            balance = balance_reference(gait, gains, controller=controller, qp_gains=qp_gains)
        self.controller_kind = controller
        if controller == "qp":
            self.controller = QPController(self.robot, self.ref, self.limits, gains, wheel_mode, wheel_rate_max=rate_limit,
                                           balance=balance, qp_gains=qp_gains)
        else:
            self.controller = WalkingController(self.robot, self.ref, self.limits, gains, wheel_mode, wheel_rate_max=rate_limit,
                                                balance=balance)
        self.P = self.robot.swap_legs()
        self.swing_x0, self._sensed = None, None  # the sensed ground (sense_ground)
        names = self.robot.actuator_names
        swap = {"left_hip": "right_hip", "right_hip": "left_hip", "left_knee": "right_knee", "right_knee": "left_knee"}
        self.Pu = np.eye(len(names))[[names.index(swap.get(n, n)) for n in names]]
        self.act_dofs = self.sim.dof_index[[self.robot.index(n) for n in names]]
        self.joint_coords = np.array([self.robot.index(n) for n in names])  # the rates a joint encoder measures
        motors = motor_constants(cfg, self.robot)  # eqs. (12)-(13), per actuator
        self.resistive = motors.resistive  # R_a / (k_t N_r)^2 [W/(N m)^2]
        self.eta_pos = np.full(len(names), motors.eta_pos)
        self.eta_neg = motors.eta_neg
        self.ix, self.ipitch = self.robot.index("x_h"), self.robot.index("pitch")
        self.iz = self.robot.index("z_h")
        self.iw = self.robot.index("wheel") if self.robot.has_wheel else None
        self.knee_q = [int(self.sim.qpos_index[self.robot.index(n)]) for n in ("left_knee", "right_knee")]
        self.rate_noise, self.rng = float(rate_noise), np.random.default_rng(seed)
        self.delay_steps = int(round(delay / self.sim.model.opt.timestep))
        self.data = self.sim.data
        self.stance = 0
        self.step = 0
        self.step_t0 = 0.0
        self.step_x0 = 0.0
        self.foot_x0 = 0.0
        self.since_touchdown = 0  # simulation steps since the last touchdown
        self.swing_lifted = False  # the swing foot has left the ground since the stance began
        self.section_seen = False  # the section event of this half step has happened

    # -- state --------------------------------------------------------------------------------
    def reset_to_plan(self) -> None:
        """The plan's waypoint 1 (canonical, left stance): touchdown, with the pre-impact velocity; flat ground."""
        order = [self.gait.coordinate_names.index(n) for n in self.robot.coordinate_names]
        q, v = self.gait.q[0, order].copy(), self.gait.v[0, order].copy()
        mujoco.mj_resetData(self.sim.model, self.data)
        self.sim.reset_ground(self.data)
        self.sim.set_state(q, v)
        self.stance, self.step = 0, 0
        self.step_t0, self.step_x0, self.since_touchdown = 0.0, float(q[self.ix]), 0
        self.foot_x0 = float(self.data.xpos[self.sim.foot_bodies[0]][0])
        self.controller.clear_step()
        self.controller.push_off = self.controller.push_int = self.controller.momentum_bias = 0.0
        self.swing_lifted = False
        self.section_seen = False
        self._forget_ground(None)

    def snapshot(self, qpos: np.ndarray | None = None, qvel: np.ndarray | None = None, time: float | None = None) -> Snapshot:
        d = self.data
        return Snapshot(float(d.time if time is None else time), (d.qpos if qpos is None else qpos).copy(),
                        (d.qvel if qvel is None else qvel).copy(), self.stance, self.step, self.controller.push_int,
                        self.step_t0, self.step_x0, self.foot_x0, self.controller.momentum_bias)

    def _at_section(self, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """The section event: the controller's speed correction (``WalkingController.update_push_off``), once."""
        self.section_seen = True
        q, v = self.canonical(np.asarray(qpos)[self.sim.qpos_index]), self.canonical(np.asarray(qvel)[self.sim.dof_index])
        if self.speed_correction:
            self.controller.update_push_off(q, v)
        self.controller.update_balance(q, v)

    def restore(self, snap: Snapshot) -> None:
        """Continue from a section snapshot on flat ground (its half step's start time and hip position included)."""
        mujoco.mj_resetData(self.sim.model, self.data)
        self.sim.reset_ground(self.data)
        self.data.time = snap.time
        self.data.qpos[:] = snap.qpos
        self.data.qvel[:] = snap.qvel
        mujoco.mj_forward(self.sim.model, self.data)
        self.stance, self.step = snap.stance, snap.step
        self.step_t0, self.step_x0, self.foot_x0 = snap.step_t0, snap.step_x0, snap.foot_x0
        self.since_touchdown = 10**9  # mid-stance: the post-impact window (IMPACT_WINDOW) is long past
        self.controller.clear_step()  # and the post-impact correction has faded out (MID_STANCE > blend)
        self.controller.push_int = self.controller.push_off = snap.push_off
        self.controller.momentum_bias = snap.momentum_bias
        self.swing_lifted = True  # at mid-stance the swing foot is in the air
        self._forget_ground(None)  # flat ground behind (a snapshot's lift-off point is not kept)
        self._at_section(snap.qpos, snap.qvel)  # a snapshot is taken at the section, before its event

    def _forget_ground(self, swing_x0: float | None) -> None:
        """A new stance (or a restored state): the swing foot lifts off at world x ``swing_x0`` [m] (None: unknown,
        flat ground behind); the sensed ground is read afresh at the next control update."""
        self.swing_x0 = swing_x0
        self._sensed = None
        self.controller.terrain = None

    def sense_ground(self, s: float) -> None:
        """The ``"sensed"`` swing's height sensor: the ground at the next foothold (one planned step length ahead
        of the stance foot) and at the swing foot's lift-off point, relative to the stance foot's ground, and
        where it changes (bisection on the ground's height); given to the controller when it changed."""
        sim, d = self.sim, self.data
        x_st = float(d.xpos[sim.foot_bodies[self.stance]][0])
        h_st = sim.ground_at(x_st, d)
        x_f = x_st + self.ref.step_length
        dz_f = sim.ground_at(x_f, d) - h_st
        dz_b = 0.0 if self.swing_x0 is None else sim.ground_at(self.swing_x0, d) - h_st
        key = (self.step, round(dz_f, 9), round(dz_b, 9))
        if key == self._sensed:
            return
        self._sensed = key

        def edge(a: float, b: float) -> float:
            ha = sim.ground_at(a, d)
            for _ in range(30):
                mid = 0.5 * (a + b)
                if abs(sim.ground_at(mid, d) - ha) < 1e-9:
                    a = mid
                else:
                    b = mid
            return 0.5 * (a + b)

        e_f = edge(x_st, x_f) - x_st if abs(dz_f) > 1e-9 else 0.0
        e_b = edge(x_st, self.swing_x0) - x_st if abs(dz_b) > 1e-9 else 0.0
        self.controller.set_terrain(dz_b, e_b, dz_f, e_f, s)

    def canonical(self, x: np.ndarray) -> np.ndarray:
        return self.P @ x if self.stance else x

    def _progress(self, qpos: np.ndarray) -> float:
        """Phase progress s of the current stance [-] (the stance foot's x from MuJoCo's last kinematics)."""
        foot = self.sim.foot_bodies[self.stance]
        return self.ref.progress(float(qpos[self.sim.qpos_index[self.ix]] - self.data.xpos[foot][0]))

    def progress(self) -> float:
        return self._progress(self.data.qpos)

    def stance_contact(self) -> bool:
        """The plant has the stance foot's sphere touching the ground (MuJoCo's contact list)."""
        geom = self.sim.foot_geoms[self.stance]
        d = self.data
        return any((d.contact[i].geom1 == geom or d.contact[i].geom2 == geom) and d.contact[i].dist < 0 for i in range(d.ncon))

    def swing_contact(self) -> bool:
        geom = self.sim.foot_geoms[1 - self.stance]
        d = self.data
        for i in range(d.ncon):
            c = d.contact[i]
            if (c.geom1 == geom or c.geom2 == geom) and c.dist < 0:
                return True
        return False

    def _fall(self, log: WalkLog, mode: str, text: str) -> WalkLog:
        log.fell, log.fall_mode, log.fall_step = True, mode, self.step + 1
        log.stop_reason = f"fell ({mode}) in half step {self.step + 1}: {text}"
        return log

    # -- the loop -----------------------------------------------------------------------------
    def run(self, half_steps: int, *, pushes: tuple[Push, ...] = (), terrain: tuple[TerrainStep, ...] = (),
            log: WalkLog | None = None, record: bool = True, stop_at_section: int | None = None) -> WalkLog:
        """Walk until ``half_steps`` half steps are completed (counted from 0 at the plan's start), or a fall.

        ``stop_at_section``: stop at the section of that half step instead (its snapshot, interpolated at the
        crossing, is the last of ``log.mid_stance``; the walk is left at the step after the crossing).
        """
        lp = self._loop(log or WalkLog(), pushes, terrain)
        m, d = self.sim.model, self.data
        while self.step < half_steps:
            mujoco.mj_step1(m, d)  # kinematics, contacts and velocities at the current state
            lp.s = self._progress(d.qpos)
            self._push_events(lp)
            if self._section_event(lp, stop_at_section):
                return self._book(lp.log, lp.energy)
            lp.prev_s = lp.s
            fall = self._fall_check(lp)
            contact = self.swing_contact()
            armed = self.swing_lifted and lp.s > TOUCHDOWN_ARM
            fall = fall or self._scuff_check(lp, contact, armed)
            if fall:
                return self._book(self._fall(lp.log, *fall), lp.energy)
            self.swing_lifted = self.swing_lifted or not contact
            if armed and contact:  # touchdown (located by the partial step before, when the foot came down in the air)
                fall = self._touchdown(lp)
                if fall:
                    return self._book(self._fall(lp.log, *fall), lp.energy)
                if self.step >= half_steps:
                    break
                armed = False
            if lp.k % CONTROL_PERIOD == 0:
                self._control(lp, record)
            self._advance(lp, armed)
        lp.log.stop_reason = f"walked {self.step} half steps"
        return self._book(lp.log, lp.energy)

    def _loop(self, log: WalkLog, pushes: tuple[Push, ...], terrain: tuple[TerrainStep, ...]) -> _Loop:
        """The running state of a call of :meth:`run`, at the current state of the plant."""
        d, nu = self.data, self.robot.nu
        dt = float(self.sim.model.opt.timestep)
        s = self.progress()
        return _Loop(log=log, dt=dt, impact_steps=int(round(IMPACT_WINDOW / dt)) + 1,
                     pushes=[p for p in pushes if p.step >= self.step], terrain_at={ts.step: ts.height for ts in terrain},
                     commands=deque([np.zeros(nu)] * self.delay_steps, maxlen=self.delay_steps + 1),
                     energy=np.zeros(nu), energy_edge=np.zeros(nu), peak_u=np.zeros(nu), peak_w=np.zeros(nu),
                     command=np.zeros(nu), u=np.zeros(nu), s=s, prev_s=s, qpos0=d.qpos.copy(), qvel0=d.qvel.copy(),
                     t0=float(d.time))

    def _push_events(self, lp: _Loop) -> None:
        """A pending push whose phase the progress crossed in this step starts now."""
        for p in list(lp.pushes):
            if p.step == self.step and lp.prev_s < p.phase <= lp.s:
                lp.push_force, lp.push_until = p.impulse / PUSH_DURATION, float(self.data.time) + PUSH_DURATION
                lp.pushes.remove(p)

    def _section_event(self, lp: _Loop, stop_at_section: int | None) -> bool:
        """The section crossing (snapshot interpolated at it, the controller's update, the terrain ahead laid);
        True if the walk stops there (``stop_at_section``)."""
        d, sim = self.data, self.sim
        if self.section_seen or not (lp.prev_s < MID_STANCE <= lp.s):
            return False
        a = (MID_STANCE - lp.prev_s) / (lp.s - lp.prev_s)  # the crossing, linearly between the two steps
        qpos_c, qvel_c = lp.qpos0 + a * (d.qpos - lp.qpos0), lp.qvel0 + a * (d.qvel - lp.qvel0)
        lp.log.mid_stance.append(self.snapshot(qpos_c, qvel_c, lp.t0 + a * (float(d.time) - lp.t0)))
        self._at_section(qpos_c, qvel_c)
        if self.step in lp.terrain_at:
            foot_x = float(d.xpos[sim.foot_bodies[self.stance]][0])
            sim.set_ground_ahead(foot_x + 0.5 * self.ref.step_length, lp.terrain_at[self.step], d)
        if stop_at_section is not None and self.step == stop_at_section:
            lp.log.stop_reason = "section"
            return True
        return False

    def _fall_check(self, lp: _Loop) -> tuple[str, str] | None:
        """The fall criteria at the control rate (cheap enough, fine enough): (mode, text) of a fall, or None."""
        d, sim = self.data, self.sim
        if self.since_touchdown == lp.impact_steps:  # slip is measured from where the foot is after the impact
            self.foot_x0 = float(d.xpos[sim.foot_bodies[self.stance]][0])
        if lp.k % CONTROL_PERIOD != 0:
            return None
        stance_foot = d.xpos[sim.foot_bodies[self.stance]]
        ground = sim.ground_at(float(stance_foot[0]), d)
        pitch = float(d.qpos[sim.qpos_index[self.ipitch]])
        lp.peak_pitch = max(lp.peak_pitch, abs(pitch))
        hip = float(d.qpos[sim.qpos_index[self.iz]]) - ground
        if hip < FALL_HIP_HEIGHT:
            return "hip_low", f"hip {hip:.3f} m above the ground"
        if abs(pitch) > FALL_PITCH:
            return "pitch", f"torso pitch {pitch:.3f} rad"
        if self.foot_falls and self.since_touchdown >= lp.impact_steps:  # the impact's skid and bounce are not yet a slip
            lp.slip = max(lp.slip, abs(float(stance_foot[0]) - self.foot_x0))
            if lp.slip > self.fall_slip:
                return "slip", f"stance foot slid {1e3 * lp.slip:.1f} mm"
            lift = float(stance_foot[2]) - ground
            if lift > FALL_LIFT:
                return "lift_off", f"stance foot {1e3 * lift:.1f} mm above the ground"
        knee = min(float(d.qpos[self.knee_q[0]]), float(d.qpos[self.knee_q[1]]))
        if knee < -FALL_KNEE:
            return "knee_stop", f"knee at {knee:.3f} rad, beyond its stop at 0"
        if self.iw is not None and abs(d.qvel[sim.dof_index[self.iw]]) > self.gait.config.wheel_rate_max * WHEEL_RATE_FACTOR:
            return "wheel_runaway", f"wheel at {d.qvel[sim.dof_index[self.iw]]:.1f} rad/s"
        if d.time - self.step_t0 > MAX_STEP_FACTOR * self.ref.duration:
            return "stall", f"no touchdown after {MAX_STEP_FACTOR:g} T"
        return None

    def _scuff_check(self, lp: _Loop, contact: bool, armed: bool) -> tuple[str, str] | None:
        """A swing foot on the ground before the touchdown arm for ``SCUFF_STALL``: (mode, text), or None."""
        if contact and self.swing_lifted and not armed:
            lp.scuff_time += float(self.data.time) - lp.t0
            if lp.scuff_time >= SCUFF_STALL:
                return "scuff", f"swing foot on the ground for {1e3 * lp.scuff_time:.0f} ms at phase {lp.s:.2f}, before touchdown"
        else:
            lp.scuff_time = 0.0
        return None

    def _touchdown(self, lp: _Loop) -> tuple[str, str] | None:
        """The legs swap roles at a touchdown: the half step is booked and the new stance begins; a shuffle's
        (mode, text) instead, or None."""
        d, sim = self.data, self.sim
        x = float(d.qpos[sim.qpos_index[self.ix]])
        if x - self.step_x0 < MIN_STEP_FRACTION * self.ref.step_length:
            return "shuffle", f"a step of {x - self.step_x0:.3f} m (plan {self.ref.step_length:.3f} m)"
        lp.log.half_steps.append(HalfStep(self.step_t0, float(d.time), self.step_x0, x, self.stance, lp.energy.copy(),
                                          lp.energy_edge.copy(), lp.peak_u.copy(), lp.peak_w.copy(), lp.slip, lp.peak_pitch))
        self._book(lp.log, lp.energy)
        lp.energy_edge[:], lp.peak_u[:], lp.peak_w[:] = 0.0, 0.0, 0.0
        lp.slip, lp.peak_pitch, lp.scuff_time = 0.0, 0.0, 0.0
        self._forget_ground(float(d.xpos[sim.foot_bodies[self.stance]][0]))  # the old stance foot swings next
        self.stance, self.step = 1 - self.stance, self.step + 1
        self.step_t0, self.step_x0, self.since_touchdown = float(d.time), x, 0
        self.foot_x0 = float(d.xpos[sim.foot_bodies[self.stance]][0])
        self.controller.foot_target = np.array([self.foot_x0, sim.ground_at(self.foot_x0, d)])
        self.swing_lifted = False
        self.section_seen = False
        # the new stance's first torques one simulation step after the located touchdown (TOUCHDOWN_HOLD),
        # then every control period; the step in between keeps the last command
        lp.k = CONTROL_PERIOD - TOUCHDOWN_HOLD
        lp.prev_s = lp.s = self._progress(d.qpos)
        return None

    def _control(self, lp: _Loop, record: bool) -> None:
        """A control update: the controller's torques from the (noisy) state it reads, recorded."""
        sim, d, log = self.sim, self.data, lp.log
        q, v = sim.q(d), sim.v(d)
        v_read = v
        if self.rate_noise:
            v_read = v.copy()
            v_read[self.joint_coords] += self.rng.normal(0.0, self.rate_noise, len(self.joint_coords))
        if self.controller.gains.swing == "sensed":
            self.sense_ground(lp.s)
        if self.since_touchdown - TOUCHDOWN_HOLD < lp.impact_steps:  # from the first update; counted in steps (a time comparison flips with rounding)
            self.controller.start_step(self.canonical(q), self.canonical(v_read))
        self.controller.since_touchdown = self.since_touchdown * lp.dt
        self.controller.foot_contact = self.stance_contact()
        uc, uffc, _ = self.controller.compute(self.canonical(q), self.canonical(v_read))
        lp.command = self.Pu @ uc if self.stance else uc
        if record:
            log.t.append(float(d.time))
            log.q.append(q)
            log.v.append(v)
            log.u.append(lp.command.copy())
            log.u_ff.append(self.Pu @ uffc if self.stance else uffc)
            log.stance.append(self.stance)

    def _advance(self, lp: _Loop, armed: bool) -> None:
        """One simulation step under the (delayed) command and the push, shortened so that an armed swing foot
        arriving within it stops just below the surface; its energy (eqs. 12-13) and peaks booked."""
        m, d, sim, dt = self.sim.model, self.data, self.sim, lp.dt
        if self.delay_steps:
            lp.commands.append(lp.command)
            lp.u = lp.commands[0]
        else:
            lp.u = lp.command
        u = lp.u
        d.ctrl[sim.actuator_index] = u
        d.qfrc_applied[sim.dof_index[self.ix]] = lp.push_force if d.time < lp.push_until else 0.0
        fraction = 1.0
        if armed:
            swing = sim.foot_bodies[1 - self.stance]
            h_swing = float(d.xpos[swing][2]) - sim.ground_at(float(d.xpos[swing][0]), d)
            vz = self._swing_vz(swing)
            if vz < 0.0 and h_swing > 0.0 and h_swing + vz * dt < -TOUCHDOWN_DEPTH:
                fraction = (h_swing + TOUCHDOWN_DEPTH) / (-vz * dt)
        lp.qpos0, lp.qvel0, lp.t0 = d.qpos.copy(), d.qvel.copy(), float(d.time)
        if fraction < 1.0:
            m.opt.timestep = fraction * dt
            try:
                mujoco.mj_step2(m, d)
            finally:
                m.opt.timestep = dt
        else:
            mujoco.mj_step2(m, d)
        step_dt = float(d.time) - lp.t0
        lp.k += 1
        self.since_touchdown += 1
        w = d.qvel[self.act_dofs]
        mech = u * w
        power = self.resistive * u * u + np.where(mech > 0.0, self.eta_pos, self.eta_neg) * mech  # eqs. (12)-(13) [W]
        lp.energy += step_dt * power
        np.maximum(lp.peak_u, np.abs(u), out=lp.peak_u)
        np.maximum(lp.peak_w, np.abs(w), out=lp.peak_w)
        if lp.s < EDGE or lp.s > 1.0 - EDGE:
            lp.energy_edge += step_dt * power

    def _book(self, log: WalkLog, energy: np.ndarray) -> WalkLog:
        """Add the energy spent since the last booking (``energy`` is then cleared by the caller or left behind)."""
        log.energy += float(energy.sum())
        if self.iw is not None:
            log.wheel_energy += float(energy[self.robot.actuator_names.index("wheel")])
        energy[:] = 0.0
        return log

    def _swing_vz(self, body: int) -> float:
        """Vertical velocity of a foot point [m/s] (MuJoCo's body velocity at the state of the last kinematics)."""
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(self.sim.model, self.data, mujoco.mjtObj.mjOBJ_BODY, body, vel, 0)
        return float(vel[5])


class _PiecewiseLinear:
    """Linear interpolation of samples (x increasing), held beyond the ends: ``f(x)`` -> (value, slope, 0)."""

    def __init__(self, x: np.ndarray, y: np.ndarray):
        self.x, self.y = np.asarray(x, float), np.asarray(y, float)
        self.slope = np.diff(self.y) / np.diff(self.x)

    def value(self, x: float) -> float:
        return float(np.interp(x, self.x, self.y))

    def __call__(self, x: float) -> tuple[float, float, float]:
        i = int(np.clip(np.searchsorted(self.x, x) - 1, 0, len(self.slope) - 1))
        inside = self.x[0] <= x <= self.x[-1]
        return self.value(x), float(self.slope[i]) if inside else 0.0, 0.0


_BALANCE_CACHE: dict = {}


def balance_reference(gait: GaitResult, gains: ControllerGains | None = None, options: SimOptions | None = None,
                      controller: str = "hzd", qp_gains: QPGains | None = None) -> BalanceReference:
    """The nominal orbit of the balance controller: the ``"plan"`` mode walked on the nominal plant
    (``options``, default ``SimOptions()``) for ``BALANCE_SETTLE`` half steps under the same ``controller``
    (``CONTROLLER_KINDS``); from the next (left-stance) half step, every 5th control sample of theta, the body's
    angular momentum about the stance foot without the wheel's spin, and the wheel's rate. Cached per gait object."""
    key = (id(gait), gains, options, controller, qp_gains)
    if key in _BALANCE_CACHE:
        return _BALANCE_CACHE[key][1]
    walker = Walker(gait, options=options, gains=gains, wheel_mode="plan", controller=controller, qp_gains=qp_gains)
    walker.reset_to_plan()
    settle = BALANCE_SETTLE + BALANCE_SETTLE % 2  # an even count: the next half step is a left stance
    log = walker.run(settle + 1)
    if log.fell:
        raise SimulationError(f"the nominal walk for the balance reference fell: {log.stop_reason}")
    hs = log.half_steps[settle]
    robot, c = walker.robot, walker.controller
    inertia = wheel_axle_inertia(robot)
    ip, iw = robot.index("pitch"), robot.index("wheel")
    rows = []
    for t, q, v, st in zip(log.t[::5], log.q[::5], log.v[::5], log.stance[::5]):
        if hs.t0 <= t < hs.t1 and st == 0:
            rows.append((c.phase(q), angular_momentum_about_foot(robot, q, v, c.data) - inertia * (v[ip] + v[iw]), v[iw]))
    rows = np.array(sorted(rows))
    keep = np.concatenate([[True], np.diff(rows[:, 0]) > 1e-9])
    rows = rows[keep]
    ref = BalanceReference(_PiecewiseLinear(rows[:, 0], rows[:, 1]), _PiecewiseLinear(rows[:, 0], rows[:, 2]))
    _BALANCE_CACHE[key] = (gait, ref)
    return ref
