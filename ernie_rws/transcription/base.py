"""What every transcription of the gait problem shares: the NLP base class, its constraint groups, the
decision variables' scales, the parameter vector, and the terms both transcriptions state alike (the
total mass, the cost of transport, the study's fixed speed or step length).

A transcription is a subclass of :class:`NLP` registered under its :class:`~ernie_rws.config.TranscriptionKind`
(:data:`ernie_rws.transcription.REGISTRY`). Besides its graph and bounds it provides what the one solver
(:mod:`ernie_rws.solve`) asks of it: ``build`` (the NLP of a configuration), ``seed`` (an initial guess
from nothing, a gait or a :class:`~ernie_rws.transcription.seeds.Seed`), ``pack_seed`` / ``unpack`` (one
seed object to and from the decision vector), ``gait_fields`` (the result's trajectories and energy),
and, as class attributes, its homotopy (``HOMOTOPY``, ``FIRST_STAGE``, ``MAX_RETRIES``, ``PRIMAL_FALLBACK``);
a start from a neighbour's multipliers is taken where ``HOMOTOPY`` has a plan for it (``Start.DUAL``).
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from enum import Enum
from typing import ClassVar

import casadi as ca
import numpy as np

from ..config import ProblemConfig, TranscriptionKind
from ..dynamics import Dynamics
from ..model import GRAVITY, LEG_LENGTH, ErnieModel, cost_of_transport
from .seeds import Seed, Start

# variable scales: physical = scale * decision variable
U_SCALE = 0.3  # [N m] measured: ~20 % fewer IPOPT iterations than 10 N m (the blend's curvature in u shrinks)
LAM_SCALE = 100.0  # [N]
H_SCALE = 0.01  # [s]
S_SCALE = 1.0  # [W] energy-split slack
MOMENTUM_SCALE = 1.0 / 0.015  # eq. (4) is in N m s; divide by a typical h to get N m
SLACK_SCALE = 0.1  # the split's constraint s - u w >= 0 in units of 10 W
OBJECTIVE_SCALE = 10.0  # c_et is of order 0.1
# the per-waypoint functions' derivatives where CasADi differentiates the MX graph itself (nlpsol's
# nlp_grad, for the parameters' multipliers; benchmarks/compile.py's AD path): reverse mode only, and
# forward-over-reverse off for the Hessian; measured when the package took all its derivatives so: the
# generated C of the wheel's N = 60 NLP shrank from 14.6 MB to 10.8 MB and compiled 2.3x faster
DERIVATIVE_OPTIONS = {"enable_forward": False, "reverse_options": {"enable_forward": False}}
# the NLP's parameter vector: the homotopy's and the sweep's values, then configuration constants kept
# out of the compiled code so that one library serves every mass, friction and motor of a structure
PARAMETERS = ("eps", "target", "eta_band", "added_mass", "mu", "ra_over_kt2", "eta_pos", "eta_neg_limbs", "eta_neg_wheel")

# readable names of the constraint groups of g (Transcription.groups), equalities marked
GROUP_NAMES = {
    "dynamics_position": ("dynamics (3)", True), "dynamics_momentum": ("dynamics (4)", True),
    "friction_cone": ("friction cone (6)", False), "min_normal_force": ("minimum normal force (7)", False),
    "foot_height": ("stance foot height (8)", False), "swing_clearance": ("swing clearance (11)", False),
    "complementarity_height": ("complementarity: foot height (9)", False),
    "complementarity_knee": ("complementarity: knee stop (9)", False),
    "complementarity_slip": ("complementarity: sticking (10)", False),
    "thigh_angle": ("limb angles: thigh", False), "shank_angle": ("limb angles: shank", False),
    "periodicity": ("periodicity", True), "step_length": ("step bound", False),
    "speed": ("fixed speed", True), "fixed_step_length": ("fixed step length", True),
    "energy_split": ("energy split s >= u w", False),
}


class StageKind(str, Enum):
    """The kinds of IPOPT solve a plan is made of; each has its options (``ernie_rws.solve.STAGE_OPTIONS``)."""

    COLD = "cold"  # the first stage from a constructed guess
    WARM = "warm"  # a later homotopy stage: primal and dual warm start
    FINAL = "final"  # the last stage (also the first of a primal-dual start from a neighbour)
    NEIGHBOUR = "neighbour"  # the first stage from a neighbouring optimum without its multipliers
    FEASIBLE = "feasible"  # the first stage from a point feasible as it is
    REFINE = "refine"  # the one stage of a problem without relaxation, from a nearby gait
    REFINE_FEASIBLE = "refine-feasible"  # the same from a feasible point of known cost (a small barrier)
    REFINE_WARM = "refine-warm"  # the same from a neighbouring optimum with its multipliers (primal-dual warm start)


@dataclass
class Group:
    """A named block of constraints g with bounds lb <= g <= ub."""

    name: str
    start: int
    stop: int


@dataclass
class NLP:
    """What every transcription's NLP has: its CasADi graph (``nlp``: x, p, f, g), bounds, named
    constraint groups and numeric functions. A transcription restored without its graph
    (:meth:`from_numeric_state`) has ``dyn`` and ``nlp`` None."""

    config: ProblemConfig
    robot: ErnieModel
    dyn: Dynamics | None
    mode: str  # "speed", "step_length" or "free"
    layout: object
    nlp: dict | None
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    groups: list[Group]
    functions: dict[str, ca.Function] = field(default_factory=dict)

    # -- what a transcription declares --------------------------------------------------------
    KIND: ClassVar[TranscriptionKind]
    HOMOTOPY: ClassVar[dict]  # Start -> eps of the homotopy stages before the final one
    # Start -> the StageKind of the first stage. A start with multipliers (Start.DUAL, Start.DUAL_FEASIBLE; taken
    # where HOMOTOPY has a plan for it) uses it when its plan is that one stage; its longer plans run WARM stages,
    # then the FINAL one
    FIRST_STAGE: ClassVar[dict]
    MAX_RETRIES: ClassVar[int] = 0  # per solve: a stalled stage resumed, a failed one repeated
    PRIMAL_FALLBACK: ClassVar[tuple] = ()  # the starts whose failed plan is re-run as the primal neighbour plan
    BUILT_IN_SEED: ClassVar[bool] = False  # whether ``seed(None, ...)`` constructs a guess
    EAGER_STAGES: ClassVar[tuple] = ()  # the StageKinds whose IPOPT instances are built with the solver

    @classmethod
    def build(cls, config: ProblemConfig, robot: ErnieModel, dyn: Dynamics) -> NLP:
        """The NLP of ``config``."""
        raise NotImplementedError

    @classmethod
    def check(cls, config: ProblemConfig) -> None:
        """Refuse what this transcription does not model, naming the field (nothing by default)."""

    @classmethod
    def point_count(cls, config: ProblemConfig) -> int:
        """How many points a gait of ``config`` has (the rows of its trajectories)."""
        raise NotImplementedError

    @classmethod
    def intervals(cls, config: ProblemConfig) -> int:
        """How many intervals the half step of ``config`` is divided into."""
        raise NotImplementedError

    @classmethod
    def describe(cls, config: ProblemConfig) -> str:
        """How this transcription books the energy, for a result's summary."""
        raise NotImplementedError

    @classmethod
    def rate_label(cls, config: ProblemConfig) -> str:
        """The rate rule a gait's energy is booked under (the transcription's name where it has none)."""
        return config.rate_rule

    def seed(self, source, config: ProblemConfig) -> Seed:
        """An initial guess for ``config`` from ``source``: None (the built-in guess), a gait, or a :class:`Seed`."""
        raise NotImplementedError

    def pack_seed(self, seed: Seed) -> np.ndarray:
        """The decision vector of ``seed`` (not yet clipped to the bounds)."""
        raise NotImplementedError

    def unpack(self, x) -> dict:
        raise NotImplementedError

    def project(self, x: np.ndarray) -> np.ndarray:
        """x moved onto the bounds where that only tightens the constraints (nothing by default)."""
        return x

    def gait_fields(self, x: np.ndarray, p: np.ndarray, config: ProblemConfig) -> dict:
        """The trajectories, energy and cost of transport of the optimum x, as :class:`~ernie_rws.result.GaitResult` fields."""
        raise NotImplementedError

    def as_seed(self, x: np.ndarray, label: str, start: Start) -> Seed:
        """The point x as a seed of this transcription's problems."""
        raise NotImplementedError

    def parameters(self, eps: float = 0.0, config: ProblemConfig | None = None, delta: float | None = None) -> np.ndarray:
        """NLP parameters (:data:`PARAMETERS`): relaxation eps (a transcription without complementarity ignores
        it), the fixed speed or step length, the eta-blend width, and the constants that the compiled code
        leaves open (mass, friction, motor)."""
        cfg = self.config if config is None else config
        target = cfg.speed if self.mode == "speed" else cfg.step_length if self.mode == "step_length" else 0.0
        constants = [getattr(cfg, name) for name in PARAMETERS[3:]]
        return np.array([eps, target, cfg.eta_band if delta is None else delta, *constants], dtype=float)

    def violations(self, x, p) -> dict[str, float]:
        """Largest violation of each named constraint group and of the variable bounds (0 when satisfied)."""
        g = np.asarray(self.functions["g"](x, p)).ravel()
        viol = np.maximum(np.maximum(self.lbg - g, 0.0), np.maximum(g - self.ubg, 0.0))
        out = {grp.name: float(viol[grp.start : grp.stop].max(initial=0.0)) for grp in self.groups}
        xv = np.asarray(x, dtype=float).ravel()
        out["variable_bounds"] = float(np.maximum(np.maximum(self.lbx - xv, xv - self.ubx), 0.0).max())
        return out

    # without the graph ------------------------------------------------------------------
    LAYOUT: ClassVar[type] = object  # the layout's dataclass (a subclass's)
    NUMERIC_FUNCTIONS: ClassVar[tuple[str, ...]] = ()  # the functions of x and p besides g that a solve evaluates

    def numeric_state(self) -> dict[str, np.ndarray]:
        """What a solve needs of this NLP but its graph, as arrays (one of them JSON, as bytes): the
        bounds, the constraint groups, the layout, the mode and the serialized :data:`NUMERIC_FUNCTIONS`.
        With its compiled library (which holds ``g``) it is the transcription that
        :meth:`from_numeric_state` restores without building the graph (``ernie_rws.solve``)."""
        meta = {"mode": self.mode, "layout": dataclasses.asdict(self.layout),
                "groups": [[grp.name, grp.start, grp.stop] for grp in self.groups],
                "functions": {name: self.functions[name].serialize() for name in self.NUMERIC_FUNCTIONS}}
        text = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
        return {"lbx": self.lbx, "ubx": self.ubx, "lbg": self.lbg, "ubg": self.ubg, "meta": text}

    @classmethod
    def from_numeric_state(cls, config: ProblemConfig, robot: ErnieModel, state, g: ca.Function):
        """The NLP of :meth:`numeric_state`, with ``g`` (x, p) -> g (the compiled library's): no graph
        (``nlp`` and ``dyn`` are None), so it serves a solve on that library, nothing else."""
        meta = json.loads(np.asarray(state["meta"], dtype=np.uint8).tobytes().decode())
        layout = cls.LAYOUT(**{k: tuple(v) if isinstance(v, list) else v for k, v in meta["layout"].items()})
        functions = {"g": g, **{name: ca.Function.deserialize(text) for name, text in meta["functions"].items()}}
        return cls(config, robot, None, meta["mode"], layout, None,
                   *(np.asarray(state[k], dtype=float) for k in ("lbx", "ubx", "lbg", "ubg")),
                   [Group(*grp) for grp in meta["groups"]], functions)


def stack_groups(parts) -> tuple[ca.MX, list[Group], np.ndarray, np.ndarray]:
    """(name, expression, lower, upper) parts to the constraint vector g, its named groups and bounds."""
    groups, exprs, lbg, ubg, start = [], [], [], [], 0
    for name, expr, lb, ub in parts:
        expr = ca.vec(expr)
        n = expr.shape[0]
        groups.append(Group(name, start, start + n))
        exprs.append(expr)
        lbg.append(np.broadcast_to(lb, n).astype(float))
        ubg.append(np.broadcast_to(ub, n).astype(float))
        start += n
    return ca.vertcat(*exprs), groups, np.concatenate(lbg), np.concatenate(ubg)


def mode_of(config: ProblemConfig) -> str:
    return "speed" if config.speed is not None else "step_length" if config.step_length is not None else "free"


def total_mass(config: ProblemConfig, robot: ErnieModel, added_mass):
    """The robot's total mass [kg] with the added mass as the NLP parameter ``added_mass`` (the base biped adds none)."""
    return robot.total_mass if config.robot == "base" else robot.total_mass - config.added_mass + added_mass


def cost_of_transport_of(config: ProblemConfig, robot: ErnieModel, E, d_s, p):
    """c_et = E / (m g d_s) of the NLP's energy E [J] and step d_s [m], the mass from the parameters p."""
    return cost_of_transport(E, total_mass(config, robot, p[PARAMETERS.index("added_mass")]), d_s)


def progress(config: ProblemConfig, d_s, T, target) -> list:
    """Forward motion within Table I's step bounds, and the study's fixed speed or step length ``target``
    (the parameter p[1]) over the half step's duration T [s]."""
    parts = [("step_length", d_s, config.step_min, config.step_max)]
    mode = mode_of(config)
    if mode == "speed":
        parts.append(("speed", d_s - target * T * math.sqrt(GRAVITY * LEG_LENGTH), 0.0, 0.0))
    elif mode == "step_length":
        parts.append(("fixed_step_length", d_s - target * LEG_LENGTH, 0.0, 0.0))
    return parts
