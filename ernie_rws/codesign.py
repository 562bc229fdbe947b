"""The wheel's gear ratio a designer should choose (issue 20, item 6, the ratio part of the co-design).

The wheel motor's gear ratio N_r sets the wheel's resistive term R_a / (k_t N_r)^2 u^2 and, with the
motor's own torque and speed fixed, its joint-side limits: the torque limit grows as N_r, the rate
limit falls as 1 / N_r (``ernie_rws.parametric.WHEEL_MOTOR_RATIO``). A higher ratio wastes less in the
windings until the rate limit binds. :func:`optimal_ratio` minimises c_et over N_r jointly with the
gait: min over N_r of the gait optimum J*(N_r), by a safeguarded secant search on
g = d J* / d ln N_r, whose every value is the envelope derivative at a re-solved optimum (verified
against central differences in the tests). J* is the gait NLP's minimum at each N_r, so the search's
minimum is a (local) minimum of the joint problem in (gait, N_r).

Not in this model: the rotor's reflected inertia (J_rotor N_r^2 on the wheel joint) and the wheel's
radius and mass as design variables.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from .errors import ConfigError
from .parametric import WHEEL_MOTOR_RATIO, parameter_value, parametric_sensitivities, perturbed
from .result import GaitResult
from .solve import build_solver

RATIO_BOUNDS = (10.0, 400.0)  # [-] the searched range of the wheel's gear ratio
RATIO_RTOL = 0.01  # [-] the search stops when the bracket is this narrow (relative, in N_r)
MAX_SOLVES = 14


@dataclass(frozen=True)
class RatioPoint:
    """One gait optimum at a gear ratio: c_et [-], d c_et / d N_r [-] (limits following the motor), the solve's status."""

    ratio: float
    cost_of_transport: float
    derivative: float
    status: str
    iterations: int
    cpu_seconds: float
    result: GaitResult | None = None

    @property
    def slope(self) -> float:
        """d c_et / d ln N_r [-]."""
        return self.ratio * self.derivative


@dataclass(frozen=True)
class RatioSearch:
    """Every optimum the search visited (in order) and the cheapest; ``bracketed``: whether g changed sign."""

    points: tuple[RatioPoint, ...]
    bracketed: bool

    @property
    def best(self) -> RatioPoint:
        return min((p for p in self.points if math.isfinite(p.cost_of_transport)), key=lambda p: p.cost_of_transport)


def _evaluate(result: GaitResult, ratio: float, seed: GaitResult, compiled: bool) -> RatioPoint:
    target = perturbed(result.config, WHEEL_MOTOR_RATIO, ratio)
    solver = build_solver(target, compiled=compiled, wait=True)
    c0 = time.process_time()
    solved = solver.solve(target, seed)
    cpu = time.process_time() - c0
    if not solved.is_optimal():
        return RatioPoint(ratio, math.nan, math.nan, solved.status, solved.iterations, cpu)
    d = parametric_sensitivities(solved, (WHEEL_MOTOR_RATIO,), solver)[WHEEL_MOTOR_RATIO].derivative
    return RatioPoint(ratio, solved.cost_of_transport, d, solved.status, solved.iterations, cpu, solved)


def _start(result: GaitResult) -> RatioPoint:
    ratio = parameter_value(result.config, WHEEL_MOTOR_RATIO)
    d = parametric_sensitivities(result, (WHEEL_MOTOR_RATIO,))[WHEEL_MOTOR_RATIO].derivative
    return RatioPoint(ratio, result.cost_of_transport, d, result.status, 0, 0.0, result)


def optimal_ratio(result: GaitResult, bounds: tuple[float, float] = RATIO_BOUNDS, rtol: float = RATIO_RTOL,
                  max_solves: int = MAX_SOLVES, compiled: bool = False, progress=None) -> RatioSearch:
    """The wheel gear ratio minimising c_et at ``result``'s problem (a wheel optimum), gait and ratio jointly.

    From the optimum's ratio, steps of a factor 2 in the descent direction of g = d c_et / d ln N_r until
    g changes sign (or a bound or a failed solve stops it), then the Illinois variant of regula falsi on
    g in ln N_r until the bracket is ``rtol`` wide. Each solve is warm-started from the nearest optimum.
    ``compiled``: each ratio is a new NLP; the virtual machine (default) spares its compilation.
    """
    if not result.config.has_wheel:
        raise ConfigError("result.config.robot", result.config.robot, "'wheel' (only a wheel has a wheel motor)")
    lo, hi = bounds
    if not (0 < lo < hi and math.isfinite(hi)):
        raise ConfigError("bounds", bounds, "0 < lower < upper, finite")
    points = [_start(result)]

    def visit(ratio: float) -> RatioPoint:
        seed = min((p for p in points if p.result is not None), key=lambda p: abs(math.log(p.ratio / ratio))).result
        point = _evaluate(result, ratio, seed, compiled)
        points.append(point)
        if progress is not None:
            progress(point)
        return point

    # bracket: a (g < 0, descent towards larger N_r) and b (g > 0)
    first = points[0]
    direction = 1.0 if first.slope < 0 else -1.0
    inner, outer = first, None
    while len(points) <= max_solves:
        ratio = min(max(inner.ratio * 2.0 ** direction, lo), hi)
        if ratio == inner.ratio:
            break
        p = visit(ratio)
        if not math.isfinite(p.slope):
            break
        if p.slope * direction > 0:
            outer = p
            break
        inner = p
    if outer is None:
        return RatioSearch(tuple(points), False)
    a, b = (inner, outer) if direction > 0 else (outer, inner)  # a.slope < 0 < b.slope, a.ratio < b.ratio
    ga, gb, last = a.slope, b.slope, None
    while len(points) <= max_solves and b.ratio / a.ratio > 1.0 + rtol:
        p = visit(math.exp((math.log(a.ratio) * gb - math.log(b.ratio) * ga) / (gb - ga)))
        if not math.isfinite(p.slope):
            break
        if p.slope < 0:
            a, ga = p, p.slope
            gb = gb / 2.0 if last == "a" else gb  # Illinois: the same end moved twice, halve the other's value
            last = "a"
        else:
            b, gb = p, p.slope
            ga = ga / 2.0 if last == "b" else ga
            last = "b"
    return RatioSearch(tuple(points), True)
