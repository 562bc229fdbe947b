"""The problem configuration: every number that defines one energy-optimal gait problem.

A :class:`ProblemConfig` is frozen; derive variants with :func:`dataclasses.replace`. Its
:meth:`~ProblemConfig.key` (a hash of every field) names the problem in a results store.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field, fields, replace
from enum import Enum

from .errors import ConfigError
from .robot import BODY_MASS, LEG_MASS, ROBOT_KINDS, RPM, WHEEL, WHEEL_RADIUS, WHEEL_RATE_MAX, WHEEL_TORQUE_MAX

MOTOR_RA_OVER_KT2 = 319.0  # [W/(N m)^2] R_a / k_t^2 of the Maxon RE 40 148877, the stand-in for the paper's 136212
# [kg m^2] 142 g cm^2: the RE 40's rotor inertia as remembered from maxon's catalogue; no datasheet was reachable here to
# check it, so treat it as the order of magnitude. Not a default: ProblemConfig.rotor_inertia is 0, the paper's model
MOTOR_ROTOR_INERTIA = 1.42e-5
ENERGY_MODELS = ("split", "blend")  # how eq. (13) enters the NLP (ProblemConfig.energy)
RATE_RULES = ("trapezoid", "backward-euler")  # the motor rate of eq. (14) (ProblemConfig.rate_rule)

# Fields added after the store key was defined, with their defaults: ProblemConfig.key leaves each
# out while it holds its default, so that every stored result keeps its key (the one home of this list).
KEY_EXEMPT_DEFAULTS: dict[str, object] = {"wheel_reduction": None, "transcription": "contact-implicit", "mesh_grading": 0.0,
                                           "rotor_inertia": 0.0, "double_support": 0}
# "contact-implicit": the paper's (N waypoints, backward Euler); "hybrid": a collocated single-support
# phase and a rigid impact (N Hermite-Simpson intervals; ernie_rws.transcription.hybrid)


class TranscriptionKind(str, Enum):
    """The transcriptions of the gait problem (``ProblemConfig.transcription`` holds the value; the classes
    are registered in :data:`ernie_rws.transcription.REGISTRY`)."""

    CONTACT_IMPLICIT = "contact-implicit"  # the paper's: N waypoints, backward Euler, complementarity relaxed
    HYBRID = "hybrid"  # physically consistent: collocated single support, a rigid impact


TRANSCRIPTIONS = tuple(kind.value for kind in TranscriptionKind)

FINAL_EPS_MARGIN = 0.9  # the last homotopy stage at 0.9 complementarity_tol, so that IPOPT's own tolerance keeps the residual <= tol
DEFAULT_IPOPT: tuple[tuple[str, object], ...] = (
    ("linear_solver", "mumps"),
    ("hessian_approximation", "exact"),
    ("max_iter", 3000),
    ("tol", 1e-8),
    ("acceptable_tol", 1e-6),
    ("constr_viol_tol", 1e-8),
    ("print_level", 0),
)


@dataclass(frozen=True)
class ProblemConfig:
    """One gait problem (PROBLEM.md; Table I of the paper). Units in brackets.

    Robot
        robot: ``"base"``, ``"point-mass"`` or ``"wheel"``.
        added_mass: mass of the wheel, or of the point mass at the hip [kg] (ignored for base).
        wheel_radius: radius at which all of the wheel's mass sits [m].
        eta_neg_wheel: regenerative efficiency of the wheel motor, eta_neg in [0, 1] [-].
        wheel_reduction: gear ratio N_r of the wheel motor in eq. (12) [-], or None for the robot
            description's (45.5, robots/ernie.urdf: the paper's text halves the wheel's reduction); 91 gives
            the wheel the limbs' ratio (eq. (14) writes one symbol N_r for every motor).
        rotor_inertia: the rotor inertia J_rotor of every motor [kg m^2] (the same motor on every joint), which adds
            J_rotor N_r^2 to its joint's inertia (the armature; ``robot.Actuator``); 0, the default, is the paper's
            model. The stand-in Maxon RE 40 148877's rotor: 1.42e-5 (:data:`MOTOR_ROTOR_INERTIA`).
    Transcription
        transcription: ``"contact-implicit"`` (the paper's: N waypoints, backward Euler, the touchdown
            inside one interval) or ``"hybrid"`` (physically consistent: N Hermite-Simpson intervals of
            a single-support phase, then a rigid impact; :mod:`ernie_rws.transcription.hybrid`).
        N: waypoints of the half step [-] (>= 3; 60 in the paper); with ``"hybrid"``, collocation intervals.
        mesh_grading: ``"hybrid"`` only: a in [0, 1) of the mesh t / T = phi(k / N), phi(x) = x - a sin(2 pi x) / (2 pi):
            intervals (1 - a) h at the ends of the phase (the impact's transients), (1 + a) h mid-phase.
        double_support: ``"hybrid"`` only: the Hermite-Simpson intervals of a double-support phase after the
            touchdown, both feet pinned, which ends with the trailing foot's lift-off (0, the default: none; the
            half step is one single-support phase and the impact).
        speed: normalized speed v* = d_s / (T sqrt(g l)) [-], or None.
        step_length: normalized step length d_s / l [-], or None. At most one of the two may be
            given; with neither, both are free (the optimal gait).
        knee_flex: minimum knee flexion K_flex, both knees, every waypoint [deg] in [0, 90].
        clearance: whether the swing foot keeps the clearance parabola (11).
        clearance_max: C_max [m]; clearance_scale: k of c(s) = min(C_max, k 4 C_max s (1 - s)) [-].
        mu: friction coefficient [-]; lambda_min: minimum total normal force (7) [N].
    Bounds (Table I)
        h_min, h_max: time step [s] (with ``"hybrid"``: one collocation interval's duration);
            hip_height_min, hip_height_max [m];
        limb_angle_max: absolute thigh and shank angles [rad]; pitch_max: torso pitch [rad];
        joint_rate_max [rad/s] (120 rpm); wheel_rate_max, relative to the torso [rad/s] (240 rpm);
        joint_torque_max [N m]; wheel_torque_max [N m]; step_min, step_max: d_s [m].
    Energy (eqs. 12-14)
        ra_over_kt2: R_a / k_t^2 of the motor [W/(N m)^2] (Maxon RE 40 148877 stand-in: 319).
        eta_pos: efficiency of positive work [-]; eta_neg_limbs: regeneration of limb motors [-].
        energy: how eq. (13)'s switch enters the NLP: ``"split"`` (default; exact: a slack s >= max(u w, 0)
            per motor and waypoint, PROBLEM.md "Energy") or ``"blend"`` (the paper's C1 blend of eta).
        eta_band: half-width delta of the C1 blend of eta around zero power [W] (``energy="blend"`` only).
        rate_rule: the motor rate w_i of eq. (14): ``"trapezoid"`` (the paper's, (v_{i-1} + v_i) / 2) or
            ``"backward-euler"`` (w_i = v_i, the rate at which backward Euler moves the joints).
    Solver
        complementarity_tol: final relaxation eps of the homotopy, the largest allowed
            complementarity product [N m] / [N m/s]; ipopt: extra IPOPT options as (name, value) pairs.
    """

    robot: str = WHEEL
    added_mass: float = 10.0
    wheel_radius: float = WHEEL_RADIUS
    eta_neg_wheel: float = 1.0
    wheel_reduction: float | None = None
    rotor_inertia: float = 0.0

    N: int = 60
    speed: float | None = 0.18
    step_length: float | None = None
    knee_flex: float = 15.0
    clearance: bool = True
    clearance_max: float = 0.10
    clearance_scale: float = 2.0
    mu: float = 0.9
    lambda_min: float = 10.0

    h_min: float = 0.005
    h_max: float = 0.05
    hip_height_min: float = 0.43
    hip_height_max: float = 0.72
    limb_angle_max: float = math.pi / 2
    pitch_max: float = 0.1
    joint_rate_max: float = 120 * RPM
    wheel_rate_max: float = WHEEL_RATE_MAX
    joint_torque_max: float = 40.0
    wheel_torque_max: float = WHEEL_TORQUE_MAX
    step_min: float = 0.1
    step_max: float = 2.0

    ra_over_kt2: float = MOTOR_RA_OVER_KT2
    eta_pos: float = 1.0
    eta_neg_limbs: float = 0.0
    energy: str = "split"
    eta_band: float = 0.05
    rate_rule: str = "trapezoid"

    complementarity_tol: float = 1e-6
    transcription: str = "contact-implicit"
    mesh_grading: float = 0.0
    double_support: int = 0
    ipopt: tuple[tuple[str, object], ...] = field(default=())

    def __post_init__(self):
        validate(self)

    # -- derived ---------------------------------------------------------------------------
    @property
    def has_wheel(self) -> bool:
        return self.robot == WHEEL

    @property
    def extra_mass(self) -> float:
        """Mass this configuration adds to the base biped [kg]: ``added_mass``, or 0 for the base biped."""
        return 0.0 if self.robot == "base" else self.added_mass

    def ipopt_options(self) -> dict[str, object]:
        """IPOPT options: the defaults, overridden by ``ipopt``; ``sb`` silences IPOPT's banner (not in the key)."""
        return {"sb": "yes", **dict(DEFAULT_IPOPT), **dict(self.ipopt)}

    def to_dict(self) -> dict:
        d = asdict(self)
        d["ipopt"] = [list(p) for p in self.ipopt]
        return d

    @classmethod
    def from_dict(cls, data: dict) -> ProblemConfig:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError("configuration keys", unknown, f"known keys: {sorted(known)}")
        data = dict(data)
        if "ipopt" in data:
            data["ipopt"] = tuple(tuple(p) for p in data["ipopt"])
        return cls(**data)

    def key(self) -> str:
        """A stable hash of every field and of the solver settings that change results (IPOPT's
        default options, the final relaxation): the problem's name in a results store.

        A field added after the key was defined (:data:`KEY_EXEMPT_DEFAULTS`) enters the hash only
        when it differs from its default, so a configuration that leaves it alone keeps the key it had
        before the field existed and no stored result is orphaned.
        """
        solver = {"ipopt_defaults": [list(p) for p in DEFAULT_IPOPT], "final_eps_margin": FINAL_EPS_MARGIN}
        d = {k: v for k, v in self.to_dict().items() if not (k in KEY_EXEMPT_DEFAULTS and v == KEY_EXEMPT_DEFAULTS[k])}
        text = json.dumps({**d, "solver": solver}, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:20]

    def replace(self, **changes) -> ProblemConfig:
        return replace(self, **changes)


def mass_for_ratio(ratio: float, body_mass: float = BODY_MASS) -> float:
    """Point mass at the hip [kg] that gives a body-to-leg mass ratio (Fig. 4)."""
    return ratio * LEG_MASS - body_mass


def _positive(cfg, name, strict=True):
    value = getattr(cfg, name)
    ok = isinstance(value, (int, float)) and math.isfinite(value) and (value > 0 if strict else value >= 0)
    if not ok:
        raise ConfigError(name, value, "a finite number " + ("> 0" if strict else ">= 0"))


def validate(cfg: ProblemConfig) -> None:
    """Refuse an inconsistent or out-of-range configuration, naming the field."""
    if cfg.robot not in ROBOT_KINDS:
        raise ConfigError("robot", cfg.robot, f"one of {list(ROBOT_KINDS)}")
    if not isinstance(cfg.N, int) or isinstance(cfg.N, bool) or cfg.N < 3:
        raise ConfigError("N", cfg.N, "an integer number of waypoints >= 3")
    if cfg.speed is not None and cfg.step_length is not None:
        raise ConfigError("speed/step_length", (cfg.speed, cfg.step_length),
                          "fix at most one of speed and step_length (neither: both free)")
    for name in ("speed", "step_length"):
        value = getattr(cfg, name)
        if value is not None and not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ConfigError(name, value, "a finite normalized value > 0, or None")
    for name in ("added_mass",):
        _positive(cfg, name, strict=cfg.robot == WHEEL)
    for name in ("wheel_radius", "clearance_max", "clearance_scale", "mu", "h_min", "h_max", "hip_height_max",
                 "limb_angle_max", "pitch_max", "joint_rate_max", "wheel_rate_max", "joint_torque_max",
                 "wheel_torque_max", "step_min", "step_max", "ra_over_kt2", "eta_pos", "eta_band", "complementarity_tol"):
        _positive(cfg, name)
    if cfg.wheel_reduction is not None:
        _positive(cfg, "wheel_reduction")
    _positive(cfg, "rotor_inertia", strict=False)
    for name in ("lambda_min", "hip_height_min"):
        _positive(cfg, name, strict=False)
    for name in ("eta_neg_wheel", "eta_neg_limbs"):
        value = getattr(cfg, name)
        if not (isinstance(value, (int, float)) and 0.0 <= value <= 1.0):
            raise ConfigError(name, value, "a regenerative efficiency in [0, 1]")
    if cfg.energy not in ENERGY_MODELS:
        raise ConfigError("energy", cfg.energy, f"one of {list(ENERGY_MODELS)}")
    if not (isinstance(cfg.mesh_grading, (int, float)) and 0.0 <= cfg.mesh_grading < 1.0):
        raise ConfigError("mesh_grading", cfg.mesh_grading, "a number in [0, 1)")
    if not (isinstance(cfg.double_support, int) and not isinstance(cfg.double_support, bool) and cfg.double_support >= 0):
        raise ConfigError("double_support", cfg.double_support, "a whole number of collocation intervals >= 0 (0: no double support)")
    if cfg.transcription not in TRANSCRIPTIONS:
        raise ConfigError("transcription", cfg.transcription, f"one of {list(TRANSCRIPTIONS)}")
    if cfg.rate_rule not in RATE_RULES:
        raise ConfigError("rate_rule", cfg.rate_rule, f"one of {list(RATE_RULES)}")
    if cfg.energy == "split":
        for name in ("eta_neg_wheel", "eta_neg_limbs"):
            if getattr(cfg, name) > cfg.eta_pos:
                raise ConfigError(name, getattr(cfg, name), f"<= eta_pos = {cfg.eta_pos:g}: the exact split "
                                  "s >= max(u w, 0) equals eq. (13) only for eta_pos >= eta_neg (use energy='blend')")
    if not (isinstance(cfg.knee_flex, (int, float)) and 0.0 <= cfg.knee_flex <= 90.0):
        raise ConfigError("knee_flex", cfg.knee_flex, "a minimum knee flexion in [0, 90] deg")
    for lo, hi in (("h_min", "h_max"), ("hip_height_min", "hip_height_max"), ("step_min", "step_max")):
        if getattr(cfg, lo) >= getattr(cfg, hi):
            raise ConfigError(f"{lo}/{hi}", (getattr(cfg, lo), getattr(cfg, hi)), f"{lo} < {hi}")
    if not isinstance(cfg.ipopt, tuple) or any(not (isinstance(p, tuple) and len(p) == 2 and isinstance(p[0], str)) for p in cfg.ipopt):
        raise ConfigError("ipopt", cfg.ipopt, "a tuple of (option name, value) pairs")
