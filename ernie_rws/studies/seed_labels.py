"""The seeds of the studies beyond the built-in one, and the one home of seed labels.

Wheel seeds: the paper attributes the wheel's gains to a strong wheel torque shortly before
touchdown, the momentum being recharged earlier in the step. :func:`wheel_seeds` imposes such a
torque profile on the built-in seed (or on a neighbour's result) with a wheel rate consistent with
it; a gait in which the wheel idles is another local optimum (:func:`idle_wheel_seed`).
:func:`search_seeds` draws the K labelled seeds of a multi-start search reproducibly.

Labels: every attempt in a store names its seed by a label ``<kind>[:<source>...]``, the kind one
of :class:`SeedKind`. :func:`seed_label` writes them and :func:`label_kind` reads a stored one back;
nothing else builds or parses them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from ..config import ProblemConfig
from ..errors import ConfigError
from ..model import model_of
from ..result import GaitResult
from ..robot import WHEEL, wheel_axle_inertia
from ..transcription.seeds import DEFAULT_SPEED, DEFAULT_STEP, Seed, pendulum_seed, seed_from_result


class SeedKind(Enum):
    """What a seed was made from (the first field of its label)."""

    BUILT_IN = "built-in"  # pendulum_seed, unperturbed
    PREVIOUS = "previous"  # a chain's converged predecessor (solve_chain), by its key
    NEIGHBOUR_BEFORE = "neighbour-before"  # the predecessor along a continuation chain
    NEIGHBOUR_AFTER = "neighbour-after"  # the successor (the backward pass)
    WHEEL_KICK = "wheel-kick"  # a kick before touchdown imposed on a seed
    WHEEL_KICK_REVERSED = "wheel-kick-reversed"
    IDLE_WHEEL = "idle-wheel"  # a point-mass gait with the wheel idling
    IDLE_WHEEL_FEASIBLE = "idle-wheel-feasible"  # the same, started at the final relaxation (it is feasible)
    CROSS = "cross"  # another robot's gait, as it is
    FEASIBLE = "feasible"  # another case's gait that is feasible here (started at the final relaxation)
    NEAREST = "nearest"  # the nearest feasible optimum of a bisection, by its step
    RESULT = "result"  # another variant's optimum (a search)
    PENDULUM = "pendulum"  # a perturbed pendulum seed (a search)
    SEARCH = "search"  # seed <index> of a multi-start search
    REFINED = "refined"  # a contact-implicit optimum refined on the hybrid transcription, by its rate rule and key
    SIBLING = "sibling"  # a feasible optimum of a template with the same constraints (a bisection's), by its step and key


def seed_label(kind: SeedKind, *sources) -> str:
    """The label of a seed: ``kind``'s value, then each source (a key, a step, an index) after a colon."""
    return ":".join([kind.value, *(str(s) for s in sources)])


def label_fields(label: str | None) -> list[str]:
    """A stored label's fields: its kind, then its sources (``seed_label``'s inverse; "unknown" for no label)."""
    return (label or "unknown").split(":")


def label_kind(label: str | None) -> str:
    """The kind of a stored label (its first field), as text: stores may hold kinds of older versions."""
    return label_fields(label)[0]

KICK_CENTRE, RECHARGE_CENTRE, WIDTH = 0.85, 0.4, 0.15  # [-] fractions of the step
AMPLITUDE = 0.6  # of the torque and rate limits


def _bump(s: np.ndarray, centre: float, width: float) -> np.ndarray:
    x = np.clip((s - centre) / width, -1.0, 1.0)
    return np.cos(0.5 * np.pi * x) ** 2


def wheel_torque_profile(config: ProblemConfig, N: int, h: float, sign: float = 1.0, *, kick_centre: float = KICK_CENTRE,
                         recharge_centre: float = RECHARGE_CENTRE, width: float = WIDTH,
                         amplitude: float = AMPLITUDE) -> tuple[np.ndarray, np.ndarray]:
    """Wheel torque [N m] and relative rate [rad/s] of a kick before touchdown with an earlier recharge.

    The two bumps (centres and half-width ``width`` as fractions of the step [-]) have equal impulse,
    so the wheel rate is periodic over the step; ``amplitude`` [-] is the fraction of the torque or
    rate limit (whichever binds first) that the profile reaches.
    """
    s = np.linspace(0.0, 1.0, N)
    shape = _bump(s, kick_centre, width) - _bump(s, recharge_centre, width)
    shape -= shape.mean()
    inertia = wheel_axle_inertia(config.added_mass, config.wheel_radius)
    rate_shape = np.concatenate([[0.0], np.cumsum(shape[1:]) * h]) / inertia
    rate_shape -= 0.5 * (rate_shape.max() + rate_shape.min())
    scale = amplitude * min(config.wheel_torque_max / np.abs(shape).max(), config.wheel_rate_max / np.abs(rate_shape).max())
    return sign * scale * shape, sign * scale * rate_shape


def _with_wheel_profile(base: Seed, robot, u_w: np.ndarray, w: np.ndarray, label: str) -> Seed:
    """``base`` with the wheel's torque and relative rate replaced (its angle integrated, eq. (3))."""
    iw = robot.index(WHEEL)
    ku = robot.actuator_names.index(WHEEL)
    q, v, u = base.q.copy(), base.v.copy(), base.u.copy()
    v[:, iw] = w
    q[:, iw] = np.concatenate([[0.0], np.cumsum(w[1:]) * base.h])  # eq. (3)
    u[:, ku] = u_w
    return Seed(q, v, u, base.lam.copy(), base.h, label)


def wheel_seeds(config: ProblemConfig, from_result: GaitResult | None = None) -> list[tuple[str, Seed]]:
    """Labelled seeds with the wheel kicking before touchdown, and kicking the other way."""
    if not config.has_wheel:
        return []
    robot = model_of(config)
    base = pendulum_seed(config, robot) if from_result is None else seed_from_result(from_result, config, robot)
    seeds = []
    for sign, kind in ((1.0, SeedKind.WHEEL_KICK), (-1.0, SeedKind.WHEEL_KICK_REVERSED)):
        u_w, w = wheel_torque_profile(config, config.N, base.h, sign)
        full = seed_label(kind, "result" if from_result is not None else "pendulum")
        seeds.append((full, _with_wheel_profile(base, robot, u_w, w, full)))
    return seeds


def idle_wheel_seed(baseline: GaitResult, config: ProblemConfig) -> Seed:
    """The point-mass gait ``baseline`` as a wheel gait whose wheel idles (u_w = 0, no absolute spin).

    With no torque the wheel keeps its absolute angular velocity (zero here), so it exerts nothing on
    the torso and costs nothing: the point-mass optimum is a feasible wheel gait of equal cost (the
    wheel's relative rate is minus the torso's pitch rate). A wheel optimum above its point-mass
    baseline is therefore a local optimum, and this seed leads out of it.
    """
    robot = model_of(config)
    seed = seed_from_result(baseline, config, robot)
    iw, ip, ku = robot.index(WHEEL), robot.index("pitch"), robot.actuator_names.index(WHEEL)
    seed.q[:, iw] = -(seed.q[:, ip] - seed.q[0, ip])
    seed.v[:, iw] = -seed.v[:, ip]
    seed.u[:, ku] = 0.0
    seed.label = seed_label(SeedKind.IDLE_WHEEL, baseline.config.key())
    return seed


SEARCH_SEEDS = 64  # seeds of a full search (issue 10, item 4)
# ranges of the random perturbations, uniform unless said otherwise
DURATION_RANGE = (0.8, 1.25)  # [-] factor on the seed's free step length or speed (log-uniform): step timing
TIMING_RANGE = (-0.3, 0.3)  # [-] phase warp of pendulum_seed: mid-stance earlier (+) or later (-)
HIP_DROP_RANGE = (0.0, 0.05)  # [m] hip lowered at mid-step
PITCH_RANGE = (-0.15, 0.15)  # [rad] torso pitch (about +-8.6 deg)
KICK_AMPLITUDE_RANGE = (0.2, 0.9)  # [-] of the wheel's torque or rate limit
KICK_CENTRE_RANGE = (0.55, 0.95)  # [-] fraction of the step at the kick's peak
RECHARGE_CENTRE_RANGE = (0.15, 0.5)  # [-] fraction of the step at the recharge's peak
KICK_WIDTH_RANGE = (0.08, 0.25)  # [-] half-width of each bump, fraction of the step


@dataclass(frozen=True)
class SearchSeed:
    """One seed of a search: its place, a label, its parameters (JSON-able floats and strings) and the guess."""

    index: int
    label: str
    params: dict
    seed: Seed = field(repr=False, compare=False)

    def record(self) -> dict:
        """What the store keeps of the seed: ``{"label", "params"}``."""
        return {"label": self.label, "params": dict(self.params)}


def _pendulum_params(rng: np.random.Generator) -> dict:
    lo, hi = np.log(DURATION_RANGE)
    return {"duration": float(np.exp(rng.uniform(lo, hi))), "timing": float(rng.uniform(*TIMING_RANGE)),
            "hip_drop": float(rng.uniform(*HIP_DROP_RANGE)), "pitch": float(rng.uniform(*PITCH_RANGE))}


def _kick_params(rng: np.random.Generator) -> dict:
    return {"amplitude": float(rng.uniform(*KICK_AMPLITUDE_RANGE)), "sign": float(rng.choice((-1.0, 1.0))),
            "kick_centre": float(rng.uniform(*KICK_CENTRE_RANGE)),
            "recharge_centre": float(rng.uniform(*RECHARGE_CENTRE_RANGE)), "width": float(rng.uniform(*KICK_WIDTH_RANGE))}


def perturbed_pendulum_seed(config: ProblemConfig, robot, duration: float = 1.0, timing: float = 0.0,
                            hip_drop: float = 0.0, pitch: float = 0.0) -> Seed:
    """The built-in seed with its free step length (speed fixed) or speed (step fixed, or both free)
    scaled by ``duration`` [-] - the step's timing - and :func:`pendulum_seed`'s perturbations."""
    step = speed = None
    if duration != 1.0:
        if config.speed is not None and config.step_length is None:
            step = DEFAULT_STEP * duration  # [m] a longer step at the fixed speed: a longer step time
        else:
            speed = DEFAULT_SPEED / duration  # [-] a slower walk over the (fixed or default) step
    return pendulum_seed(config, robot, step=step, speed=speed, hip_drop=hip_drop, pitch=pitch, timing=timing)


def _other_seed(config: ProblemConfig, robot, other: GaitResult) -> tuple[Seed, SeedKind]:
    """A seed from another variant's optimum: its wheel idling for a wheel from a point mass, else by name."""
    if config.has_wheel and not other.config.has_wheel:
        return idle_wheel_seed(other, config), SeedKind.IDLE_WHEEL
    return seed_from_result(other, config, robot), SeedKind.RESULT


def search_seeds(config: ProblemConfig, K: int = SEARCH_SEEDS, seed: int = 0,
                 others: Sequence[GaitResult] = ()) -> list[SearchSeed]:
    """The K labelled seeds of a multi-start search of ``config``, reproducibly.

    Index 0 is the built-in seed (:func:`pendulum_seed`, unperturbed); then the optima of other
    variants ``others`` (point mass <-> wheel, another regeneration, a neighbouring speed), as many
    as fit; then random seeds drawn from ``numpy.random.default_rng(seed)``: perturbed pendulum seeds
    (step timing, phase warp, hip height, torso pitch) and, for a wheel, every second one a wheel kick
    (random amplitude, sign, kick and recharge centres, width) on a perturbed pendulum seed. The
    random draws do not depend on ``others``: the j-th random seed is the same whatever comes before.
    """
    if not (isinstance(K, (int, np.integer)) and not isinstance(K, bool) and K >= 1):
        raise ConfigError("K", K, "a number of seeds >= 1")
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
        raise ConfigError("seed", seed, "an integer >= 0 for numpy.random.default_rng")
    robot = model_of(config)
    out = [SearchSeed(0, seed_label(SeedKind.BUILT_IN), {"kind": SeedKind.BUILT_IN.value}, pendulum_seed(config, robot))]
    for other in list(others)[: K - 1]:
        guess, kind = _other_seed(config, robot, other)
        params = {"kind": kind.value, "source": other.config.key(), "robot": other.config.robot,
                  "eta_neg_wheel": float(other.config.eta_neg_wheel),
                  "speed": float(other.speed), "step_length": float(other.step_length_normalized),
                  "cost_of_transport": float(other.cost_of_transport)}
        index = len(out)
        label = seed_label(kind, other.config.key())
        guess.label = seed_label(SeedKind.SEARCH, index, label)
        out.append(SearchSeed(index, label, params, guess))
    rng = np.random.default_rng(int(seed))
    j = 0
    while len(out) < K:
        params = _pendulum_params(rng)
        kick = config.has_wheel and j % 2 == 1
        kick_params = _kick_params(rng) if kick else {}
        guess = perturbed_pendulum_seed(config, robot, **params)
        kind = SeedKind.WHEEL_KICK if kick else SeedKind.PENDULUM
        index = len(out)
        label = seed_label(kind, seed, j)
        if kick:
            u_w, w = wheel_torque_profile(config, config.N, guess.h, kick_params["sign"], kick_centre=kick_params["kick_centre"],
                                          recharge_centre=kick_params["recharge_centre"], width=kick_params["width"],
                                          amplitude=kick_params["amplitude"])
            guess = _with_wheel_profile(guess, robot, u_w, w, label)
        guess.label = seed_label(SeedKind.SEARCH, index, label)
        out.append(SearchSeed(index, label, {"kind": kind.value, "rng_seed": int(seed), "draw": j, **params, **kick_params}, guess))
        j += 1
    return out
