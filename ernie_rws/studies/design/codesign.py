"""The wheel a designer should build (issue 20, item 6): its gear ratio, mass and radius, each chosen
jointly with the gait.

- The wheel motor's gear ratio N_r sets the wheel's resistive term R_a / (k_t N_r)^2 u^2 and, with the
  motor's own torque and speed fixed, its joint-side limits: the torque limit grows as N_r, the rate
  limit falls as 1 / N_r (``ernie_rws.studies.design.parametric.WHEEL_MOTOR_RATIO``). A higher ratio wastes less in the
  windings until the rate limit binds.
- The wheel's mass m adds weight (c_et's denominator, the legs' load) and axle inertia m r^2.
- Its radius r adds axle inertia alone.

:func:`optimal_parameter` minimises c_et over one of them jointly with the gait: min over p of the gait
optimum J*(p), by a safeguarded secant search on g = d J* / d ln p, whose every value is the envelope
derivative at a re-solved optimum (:mod:`ernie_rws.studies.design.parametric`, verified against central differences in
the tests). J* is the gait NLP's minimum at each p, so the search's minimum is a (local) minimum of the
joint problem in (gait, p). :func:`optimal_wheel` cycles through the three (coordinate descent) until a
round lowers c_et by less than :data:`DESIGN_RTOL`.

The searched box (:data:`DESIGN_BOUNDS`) is this toolkit's choice, not the paper's: ratios 10-400, masses
0.5-20 kg (Fig. 8 spans 1-10 kg), radii 0.05-0.3 m (Table I's wheel is 0.1 m; at 0.3 m the disc on the
hip axis still clears the ground by the hip height's margin). A design on a bound of the box is reported
as such: there the box, not the robot, decides.

The rotor's reflected inertia J_rotor N_r^2 on the wheel joint grows with the ratio when the configuration has a
rotor inertia (``ProblemConfig.rotor_inertia``; 0 by default, the paper's model): its share of d c_et / d N_r is
:func:`~ernie_rws.studies.design.parametric.wheel_rotor_derivative`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from ...errors import ConfigError
from ...result import GaitResult
from ...solve import build_solver, hybrid_config, solve_gait, solve_hybrid
from ...transcription.hybrid import DEFAULT_INTERVALS
from ..refinement import as_robot
from .parametric import WHEEL_MOTOR_RATIO, WHEEL_RADIUS, parameter_value, parametric_sensitivities, perturbed

RATIO_BOUNDS = (10.0, 400.0)  # [-] the searched range of the wheel's gear ratio
DESIGN_PARAMETERS = (WHEEL_MOTOR_RATIO, "added_mass", WHEEL_RADIUS)  # what optimal_wheel chooses, in this order
DESIGN_BOUNDS = {WHEEL_MOTOR_RATIO: RATIO_BOUNDS, "added_mass": (0.5, 20.0), WHEEL_RADIUS: (0.05, 0.3)}
RATIO_RTOL = 0.01  # [-] the search stops when the bracket is this narrow (relative, in p)
MAX_SOLVES = 14  # per one-parameter search
DESIGN_RTOL = 1e-4  # [-] optimal_wheel stops after a round that lowers c_et by less than this (relative)
MAX_ROUNDS = 4
# the bracketing steps, a factor per parameter (the gear ratio's: 2, as measured in the README)
STEP_FACTOR = {WHEEL_MOTOR_RATIO: 2.0, "added_mass": 1.25, WHEEL_RADIUS: 1.25}


@dataclass(frozen=True)
class DesignPoint:
    """One gait optimum at a value of a design parameter: c_et [-], d c_et / d p [1 / p's unit], the solve's status."""

    parameter: str
    value: float
    cost_of_transport: float
    derivative: float
    status: str
    iterations: int
    cpu_seconds: float
    result: GaitResult | None = None

    @property
    def slope(self) -> float:
        """d c_et / d ln p [-]."""
        return self.value * self.derivative

    @property
    def ratio(self) -> float:
        """The value (the gear ratio, for a search of :data:`~ernie_rws.studies.design.parametric.WHEEL_MOTOR_RATIO`)."""
        return self.value



@dataclass(frozen=True)
class DesignSearch:
    """Every optimum the search visited (in order) and the cheapest; ``bracketed``: whether g changed sign
    (False: it stopped at a bound of the searched range, or at a failed solve)."""

    parameter: str
    bounds: tuple[float, float]
    points: tuple[DesignPoint, ...]
    bracketed: bool

    @property
    def best(self) -> DesignPoint:
        return min((p for p in self.points if math.isfinite(p.cost_of_transport)), key=lambda p: p.cost_of_transport)

    @property
    def on_bound(self) -> bool:
        """Whether the best point sits on a bound of the searched range."""
        return any(math.isclose(self.best.value, b, rel_tol=1e-9) for b in self.bounds)



def _evaluate(result: GaitResult, parameter: str, value: float, seed: GaitResult, compiled: bool) -> DesignPoint:
    target = perturbed(result.config, parameter, value)
    solver = build_solver(target, compiled=compiled, wait=True)
    c0 = time.process_time()
    solved = solver.solve(target, seed)
    cpu = time.process_time() - c0
    if not solved.is_optimal():
        return DesignPoint(parameter, value, math.nan, math.nan, solved.status, solved.iterations, cpu)
    d = parametric_sensitivities(solved, (parameter,), solver)[parameter].derivative
    return DesignPoint(parameter, value, solved.cost_of_transport, d, solved.status, solved.iterations, cpu, solved)


def _start(result: GaitResult, parameter: str) -> DesignPoint:
    value = parameter_value(result.config, parameter)
    d = parametric_sensitivities(result, (parameter,))[parameter].derivative
    return DesignPoint(parameter, value, result.cost_of_transport, d, result.status, 0, 0.0, result)


def optimal_ratio(result: GaitResult, bounds: tuple[float, float] = RATIO_BOUNDS, rtol: float = RATIO_RTOL,
                  max_solves: int = MAX_SOLVES, compiled: bool = False, progress=None) -> DesignSearch:
    """The wheel gear ratio minimising c_et at ``result``'s problem, gait and ratio jointly (limits following the
    motor): :func:`optimal_parameter` of :data:`~ernie_rws.studies.design.parametric.WHEEL_MOTOR_RATIO`."""
    return optimal_parameter(result, WHEEL_MOTOR_RATIO, bounds, rtol, max_solves, compiled, progress)


def optimal_parameter(result: GaitResult, parameter: str, bounds: tuple[float, float] | None = None,
                      rtol: float = RATIO_RTOL, max_solves: int = MAX_SOLVES, compiled: bool = False,
                      progress=None) -> DesignSearch:
    """The value of the design ``parameter`` (of :data:`DESIGN_PARAMETERS`) minimising c_et at ``result``'s
    problem (a wheel optimum), gait and parameter jointly; ``bounds``: the searched range (default
    :data:`DESIGN_BOUNDS`'s).

    From the optimum's value, steps of a factor 2 in the descent direction of g = d c_et / d ln p until
    g changes sign (or a bound or a failed solve stops it), then the Illinois variant of regula falsi on
    g in ln p until the bracket is ``rtol`` wide. Each solve is warm-started from the nearest optimum (the
    neighbour plan). J*(p) has many branches, and a step can end on another: measured (N = 20, the eta_neg 0
    wheel), from the optimum at r = 0.1 m the re-solve at 0.125 m ended 2.3e-5 above its first-order prediction
    (the same from the neighbour plan and straight at the final relaxation), on a branch where c_et no longer
    depends on r.
    ``compiled``: a ratio or a radius is a new NLP; the virtual machine (default) spares its compilation.
    """
    if not result.config.has_wheel:
        raise ConfigError("result.config.robot", result.config.robot, "'wheel' (only a wheel has a wheel motor)")
    if parameter not in DESIGN_BOUNDS:
        raise ConfigError("parameter", parameter, f"one of {list(DESIGN_PARAMETERS)}")
    lo, hi = DESIGN_BOUNDS[parameter] if bounds is None else bounds
    if not (0 < lo < hi and math.isfinite(hi)):
        raise ConfigError("bounds", (lo, hi), "0 < lower < upper, finite")
    points = [_start(result, parameter)]

    def visit(value: float) -> DesignPoint:
        seed = min((p for p in points if p.result is not None), key=lambda p: abs(math.log(p.value / value))).result
        point = _evaluate(result, parameter, value, seed, compiled)
        points.append(point)
        if progress is not None:
            progress(point)
        return point

    def done(bracketed: bool) -> DesignSearch:
        return DesignSearch(parameter, (lo, hi), tuple(points), bracketed)

    outer, inner = _bracket(points, visit, STEP_FACTOR[parameter], lo, hi, max_solves)
    if outer is None:
        return done(False)
    _regula_falsi(inner, outer, points, visit, rtol, max_solves)
    return done(True)


def _bracket(points: list[DesignPoint], visit, factor: float, lo: float, hi: float, max_solves: int):
    """Steps of ``factor`` from the first point in the descent direction of its slope until the slope changes
    sign: (the point past the change, the last before it); (None, last) at a bound or a failed solve."""
    direction = 1.0 if points[0].slope < 0 else -1.0
    inner = points[0]
    while len(points) <= max_solves:
        value = min(max(inner.value * factor ** direction, lo), hi)
        if value == inner.value:
            break
        p = visit(value)
        if not math.isfinite(p.slope):
            break
        if p.slope * direction > 0:
            return p, inner
        inner = p
    return None, inner


def _regula_falsi(inner: DesignPoint, outer: DesignPoint, points: list[DesignPoint], visit, rtol: float,
                  max_solves: int) -> None:
    """The Illinois variant of regula falsi on the slope in ln p, between a bracket's two ends, until it is
    ``rtol`` wide (or ``max_solves`` or a failed solve stop it)."""
    a, b = (inner, outer) if inner.value < outer.value else (outer, inner)  # a.slope < 0 < b.slope, a.value < b.value
    ga, gb, last = a.slope, b.slope, None
    while len(points) <= max_solves and b.value / a.value > 1.0 + rtol:
        p = visit(math.exp((math.log(a.value) * gb - math.log(b.value) * ga) / (gb - ga)))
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


@dataclass(frozen=True)
class WheelDesign:
    """The outcome of :func:`optimal_wheel`: the best optimum found (its configuration is the design), every
    one-parameter search in order, and whether the last round lowered c_et by less than :data:`DESIGN_RTOL`."""

    start: GaitResult
    result: GaitResult
    searches: tuple[DesignSearch, ...]
    converged: bool

    @property
    def values(self) -> dict[str, float]:
        """The design: each parameter of the searches at the best optimum."""
        return {name: parameter_value(self.result.config, name) for name in dict.fromkeys(s.parameter for s in self.searches)}

    @property
    def on_bounds(self) -> tuple[str, ...]:
        """The parameters whose last search ended on a bound of its range."""
        last = {s.parameter: s for s in self.searches}
        return tuple(name for name, s in last.items() if s.on_bound)


def optimal_wheel(result: GaitResult, parameters: tuple[str, ...] = DESIGN_PARAMETERS,
                  bounds: dict[str, tuple[float, float]] | None = None, rtol: float = RATIO_RTOL,
                  max_solves: int = MAX_SOLVES, rounds: int = MAX_ROUNDS, compiled: bool = False,
                  progress=None) -> WheelDesign:
    """The wheel (gear ratio, mass, radius: ``parameters``) minimising c_et at ``result``'s problem, jointly with
    the gait: rounds of :func:`optimal_parameter` over each parameter in turn, each from the best optimum so far,
    until a round lowers c_et by less than :data:`DESIGN_RTOL` (relative) or ``rounds`` are done."""
    bad = [p for p in parameters if p not in DESIGN_BOUNDS]
    if bad or not parameters:
        raise ConfigError("parameters", parameters, f"some of {list(DESIGN_PARAMETERS)}")
    box = {**DESIGN_BOUNDS, **(bounds or {})}
    current, searches, converged = result, [], False
    for _ in range(rounds):
        before = current.cost_of_transport
        for name in parameters:
            search = optimal_parameter(current, name, box[name], rtol, max_solves, compiled, progress)
            searches.append(search)
            best = search.best
            if best.result is not None and best.cost_of_transport < current.cost_of_transport:
                current = best.result
        if current.cost_of_transport > before * (1.0 - DESIGN_RTOL):
            converged = True
            break
    return WheelDesign(result, current, tuple(searches), converged)


def point_mass_of(design: GaitResult) -> GaitResult:
    """The point-mass optimum of ``design``'s problem with the wheel replaced by a point mass of its mass: solved
    from the built-in seed and from ``design``'s gait with the wheel dropped, the cheaper converged kept (the
    last attempt if neither converged)."""
    target = design.config.replace(robot="point-mass")
    results = [solve_gait(target), solve_gait(target, design)]
    converged = [r for r in results if r.success]
    return min(converged, key=lambda r: r.cost_of_transport) if converged else results[-1]


def hybrid_design(design: GaitResult, point_mass: GaitResult | None = None, intervals: int | None = None,
                  wait: bool | None = None) -> tuple[GaitResult, GaitResult | None]:
    """The design's optimum and its point mass re-solved on the hybrid transcription (physically consistent
    gaits; ``intervals``: N_h, default :data:`~ernie_rws.transcription.hybrid.DEFAULT_INTERVALS`): the wheel from the design's
    optimum; the point mass (if given: :func:`point_mass_of`'s optimum) from its own optimum and from the
    wheel's hybrid optimum with the wheel dropped, the cheaper converged kept (the last attempt if neither
    converged). The design itself is not re-optimised on the hybrid transcription: ``parametric`` differentiates
    the contact-implicit NLP only. ``wait``: as :func:`~ernie_rws.solve.solve_hybrid`'s."""
    n = DEFAULT_INTERVALS if intervals is None else intervals
    wheel = solve_hybrid(hybrid_config(design.config, n), design, wait=wait)
    if point_mass is None:
        return wheel, None
    target = hybrid_config(point_mass.config, n)
    seeds = [point_mass] + ([as_robot(wheel, target)] if wheel.success else [])
    results = [solve_hybrid(target, seed, wait=wait) for seed in seeds]
    converged = [r for r in results if r.success]
    return wheel, (min(converged, key=lambda r: r.cost_of_transport) if converged else results[-1])

