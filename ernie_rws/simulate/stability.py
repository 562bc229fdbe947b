"""Stability: the closed loop's stride map at a Poincare section, its fixed point and Floquet multipliers.

Section: mid-stance of a left-leg stance, the phase progress at ``run.MID_STANCE``; the state there is
interpolated between the two simulation steps around the crossing (``Walker.run``). A stride is two
half steps (left stance, right stance) back to that section. The map's state is the stance-pinned
configuration and rate, in minimal coordinates

    x = (pitch, hip_1, knee_1, hip_2, knee_2, their five rates[, wheel rate], push-off integral[, momentum bias])

(the hip position and velocity follow from the stance foot staying where it is with zero velocity;
x_h and the wheel angle are cyclic and left out; the controller's event-based push-off integral, and
the balance mode's washout, are states of the closed loop, updated exactly once per half step).

- Fixed point: Newton's method on F(x) = P(x) - x from the section state after ``SETTLE_STRIDES``
  strides, with the Jacobian of that state (a chord method), until |F|_inf < ``NEWTON_TOL``
  (:func:`newton_fixed_point`). It stops early, keeping its best iterate, when a residual is larger than the
  best one so far (the chord Jacobian no longer points to the fixed point) or when the stride from an iterate
  falls; ``FloquetResult.newton_stop`` says which. Before, it went on for all its iterations, and on the hybrid
  wheel gait it walked away until a stride fell; the fall was raised and the residuals were lost.
- Jacobian at the fixed point by central differences at two step sizes, ``STEPS`` and ``STEPS /
  STEP_RATIO``; the multipliers are the eigenvalues of each, and their spread (the largest distance
  between matched multipliers) says how far the difference quotients are converged.

The events are located within the step (touchdown by a partial step, the section by interpolation),
the post-impact window is counted in steps, and the contact solver runs to ``TOLERANCE``; before issue
18 a perturbation shifted the touchdown by whole 2e-4 s steps and each Jacobian column was off by
about 15 %. P is still not smooth below about 1e-4: along a line of pitch-rate perturbations 5e-5
rad/s apart, P(x) jumps by up to 2e-4 rad/s, and the jumps begin at the touchdown impact (measured by
comparing the trajectories; the touchdown time itself moves continuously, by 3e-5 s per step). The
soft contact's time-stepped impact (the trailing foot's contact breaking at a step boundary is the
likely source) is where the map is not continuous. So Newton stalls at a residual of about 1e-4
rather than reaching ``NEWTON_TOL``: the result keeps the best iterate and says which residual it
reached, and the two step sizes' spread shows what the jumps do to the Jacobian. On the hybrid wheel gait
(``wheel_10kg_optimal_hybrid``) the jumps are far larger in some coordinates. The balancing law moves the wheel by
1/I_w = 10 rad/s per kg m^2/s of the body's momentum error, and a pitch-rate offset of 1e-4 rad/s moves the
wheel's rate a stride on by 0.05 one way and 0.001 the other. For the wheel following its plan, the swing hip's
rate carries them. The Jacobians at h and h/4 then differ in entries by factors of up to 36, and there are no
multipliers to be had by finite differences (docs/reproduction/stability.md, first section).

Where difference quotients are not derivatives, :func:`regression_multipliers` fits the stride map instead, as
gait studies do with measured strides: P(x0 + d) = c + J d by least squares over random perturbations d of
``REGRESSION_SCALES`` times ``STEPS`` (``REGRESSION_SAMPLES`` strides per coordinate and amplitude) about the
settled section state x0. For a smooth map J tends to dP/dx as the amplitude shrinks; where P jumps, the jumps
enter as noise that the fit averages out rather than divides by the step. The result gives J's eigenvalues at
each amplitude and their spread, each fit's R^2 (of all coordinates and of each), a bootstrap interval of the
largest modulus, and the fitted fixed point x0 + (I - J)^-1 (c - x0) with its residual |P(x*) - x*| walked.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin
from scipy.optimize import linear_sum_assignment

from ..errors import SimulationError
from ..result import GaitResult
from .plant import SimOptions
from .run import Snapshot, Walker, WalkLog

STEPS = {"angle": 1e-3, "rate": 1e-2, "push": 1e-3, "bias": 1e-3}  # [rad], [rad/s], [rad], [kg m^2/s]
STEP_RATIO = 4.0  # [-] the second Jacobian's steps are STEPS / STEP_RATIO
SETTLE_STRIDES = 8  # strides walked from the plan's touchdown state before Newton starts
NEWTON_TOL = 1e-8  # [rad, rad/s] inf-norm of P(x) - x at the fixed point
NEWTON_ITERATIONS = 8
TOLERANCE = 1e-12  # MuJoCo's solver tolerance for the stride map (SimOptions.tolerance)
REGRESSION_SCALES = (1.0, 4.0)  # [-] the fits' perturbation amplitudes, in units of STEPS
REGRESSION_SAMPLES = 4  # strides per coordinate and amplitude
BOOTSTRAP = 400  # resamples of the bootstrap interval of the largest modulus
MINIMAL = ("pitch", "left_hip", "left_knee", "right_hip", "right_knee")


@dataclass
class FloquetResult:
    """Multipliers at the fixed point (complex, sorted by modulus, largest first) from the Jacobian with the
    steps ``steps``; the same from steps / STEP_RATIO (``multipliers_fine``) and the spread between the two
    sets (largest distance between matched multipliers); the fixed point x*, its residual |P(x*) - x*|_inf,
    the Newton residual history, and the coordinates of x."""

    multipliers: np.ndarray
    multipliers_fine: np.ndarray
    spread: float
    jacobian: np.ndarray
    fixed_point: np.ndarray
    residual: float
    residuals: list
    steps: np.ndarray
    coordinates: tuple[str, ...]
    newton_stop: str = ""  # why Newton stopped: "converged", "iterations", "residual grew" or "fell: <stop reason>"

    @property
    def max_modulus(self) -> float:
        return float(np.abs(self.multipliers).max())

    @property
    def max_modulus_fine(self) -> float:
        return float(np.abs(self.multipliers_fine).max())

    @property
    def converged(self) -> bool:
        return self.residual < NEWTON_TOL


class StrideMap:
    """x -> x after one stride, for one walker (its plant, controller and options)."""

    def __init__(self, walker: Walker, section: Snapshot):
        self.w, self.base = walker, section
        r = walker.robot
        self.iq = [r.index(n) for n in MINIMAL]
        self.iv = self.iq + ([r.index("wheel")] if r.has_wheel else [])
        self.balance = walker.wheel_mode == "balance"
        self.coordinates = (tuple(MINIMAL) + tuple(f"d{n}" for n in MINIMAL) + (("dwheel",) if r.has_wheel else ())
                            + ("push_off",) + (("momentum_bias",) if self.balance else ()))
        q = walker.sim.q(self._data_of(section))
        self.foot = r.foot_positions(q)[0]  # stance (left) foot at the section [m]
        self.calls = 0

    def _data_of(self, snap: Snapshot):
        d = self.w.data
        d.qpos[:] = snap.qpos
        d.qvel[:] = snap.qvel
        return d

    def state(self, snap: Snapshot) -> np.ndarray:
        d = self._data_of(snap)
        q, v = self.w.sim.q(d), self.w.sim.v(d)
        extra = [snap.push_off] + ([snap.momentum_bias] if self.balance else [])
        return np.concatenate([q[self.iq], v[self.iv], extra])

    def steps(self, scale: float = 1.0) -> np.ndarray:
        nq, nv = len(self.iq), len(self.iv)
        return scale * np.concatenate([np.full(nq, STEPS["angle"]), np.full(nv, STEPS["rate"]), [STEPS["push"]],
                                       [STEPS["bias"]] if self.balance else []])

    def snapshot(self, x: np.ndarray) -> Snapshot:
        """The full state with minimal coordinates x, the stance foot where it is at the section, at rest."""
        r, sim = self.w.robot, self.w.sim
        d = self._data_of(self.base)
        q, v = sim.q(d), sim.v(d)
        nq, nv = len(self.iq), len(self.iv)
        q[self.iq] = x[:nq]
        v[self.iv] = x[nq:nq + nv]
        q[[0, 1]] = 0.0
        rel = r.foot_positions(q)[0]
        q[[0, 1]] = self.foot - rel
        data = r.model.createData()
        qp = r.to_pinocchio_q(q)
        pin.computeJointJacobians(r.model, data, qp)
        pin.updateFramePlacements(r.model, data)
        J = pin.getFrameJacobian(r.model, data, r.model.getFrameId(r.foot_frames[0]), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[[0, 2]]
        v[[0, 1]] = 0.0
        v[[0, 1]] = -np.linalg.solve(J[:, :2], J @ v)
        qpos, qvel = self.base.qpos.copy(), self.base.qvel.copy()
        qpos[sim.qpos_index] = q
        qvel[sim.dof_index] = v
        bias = float(x[nq + nv + 1]) if self.balance else self.base.momentum_bias
        return replace(self.base, qpos=qpos, qvel=qvel, push_off=float(x[nq + nv]), momentum_bias=bias,
                       foot_x0=float(self.foot[0]))

    def __call__(self, x: np.ndarray) -> np.ndarray:
        snap = self.snapshot(x)
        self.w.restore(snap)
        self.calls += 1
        log = self.w.run(snap.step + 3, record=False, stop_at_section=snap.step + 2)
        if log.stop_reason != "section":
            raise SimulationError(f"the stride from the section state x did not return to the section: {log.stop_reason}")
        return self.state(log.mid_stance[-1])

    def jacobian(self, x: np.ndarray, steps: np.ndarray) -> np.ndarray:
        """dP/dx at x by central differences with per-coordinate ``steps``."""
        n = len(x)
        J = np.zeros((n, n))
        for k in range(n):
            e = np.zeros(n)
            e[k] = steps[k]
            J[:, k] = (self(x + e) - self(x - e)) / (2 * steps[k])
        return J


def _multipliers(J: np.ndarray) -> np.ndarray:
    mult = np.linalg.eigvals(J)
    return mult[np.argsort(-np.abs(mult))]


def multiplier_spread(a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance between the multipliers of ``a`` and ``b`` matched one to one (least total distance)."""
    cost = np.abs(a[:, None] - b[None, :])
    rows, cols = linear_sum_assignment(cost)
    return float(cost[rows, cols].max())


def newton_fixed_point(P, x: np.ndarray, A: np.ndarray, progress=None, iterations: int = NEWTON_ITERATIONS,
                       tol: float = NEWTON_TOL) -> tuple[np.ndarray, float, list, str]:
    """Chord Newton on F(x) = P(x) - x with the fixed matrix ``A`` (an estimate of dP/dx - I) from ``x``.

    Returns the best iterate, its residual |F|_inf, every residual, and why it stopped: ``"converged"`` (below
    ``tol``), ``"iterations"``, ``"residual grew"`` (a residual above the best so far: the chord matrix no longer
    leads to the fixed point, and going on walks away from it), or ``"fell: ..."`` (P raised
    :class:`SimulationError` at an iterate: the stride from it fell)."""
    residuals, best, stop = [], (np.inf, x), "iterations"
    for _ in range(iterations):
        try:
            F = P(x) - x
        except SimulationError as exc:
            stop = f"fell: {exc}"
            break
        residuals.append(float(np.abs(F).max()))
        if progress:
            progress(f"  Newton |P(x) - x| = {residuals[-1]:.2e}")
        if residuals[-1] > best[0]:
            stop = "residual grew"
            break
        best = (residuals[-1], x)
        if residuals[-1] < tol:
            stop = "converged"
            break
        x = x - np.linalg.solve(A, F)
    return best[1], best[0], residuals, stop


def settled_walk(gait: GaitResult, strides: int = SETTLE_STRIDES, **walker_options) -> tuple[Walker, WalkLog]:
    """A walker of ``gait`` that has walked ``2 strides`` half steps from the plan's touchdown state and stopped at
    the section after them (``log.mid_stance[-1]``), where the stride map starts. ``walker_options`` go to
    :class:`~.run.Walker` (default plant ``SimOptions(tolerance=TOLERANCE)``). Raises :class:`SimulationError`
    if the walk falls before."""
    walker_options = dict(walker_options)
    walker_options.setdefault("options", SimOptions(tolerance=TOLERANCE))
    walker = Walker(gait, **walker_options)
    walker.reset_to_plan()
    log = walker.run(2 * strides + 1, record=False, stop_at_section=2 * strides)
    if log.stop_reason != "section":
        raise SimulationError(f"the controller did not walk {2 * strides} half steps: {log.stop_reason}")
    return walker, log


def floquet_multipliers(gait: GaitResult, scale: float = 1.0, progress=None, **walker_options) -> FloquetResult:
    """Fixed point (Newton) and Floquet multipliers (two step sizes) of the closed loop walking ``gait``.

    ``scale`` multiplies ``STEPS``; ``walker_options`` go to :class:`~.run.Walker` (default plant
    ``SimOptions(tolerance=TOLERANCE)``). Raises :class:`SimulationError` if the settling walk or a stride of the
    finite differences falls; a fall of a Newton iterate's stride ends Newton instead (``newton_stop``)."""
    walker, log = settled_walk(gait, **walker_options)
    P = StrideMap(walker, log.mid_stance[-1])
    x = P.state(log.mid_stance[-1])
    steps = P.steps(scale)
    J0 = P.jacobian(x, steps)
    # the best iterate: where P jumps (see the module docstring) Newton stalls above the tolerance
    x, residual, residuals, stop = newton_fixed_point(P, x, J0 - np.eye(len(x)), progress)
    J = P.jacobian(x, steps)
    J_fine = P.jacobian(x, steps / STEP_RATIO)
    mult, mult_fine = _multipliers(J), _multipliers(J_fine)
    return FloquetResult(mult, mult_fine, multiplier_spread(mult, mult_fine), J, x, residual, residuals, steps,
                         P.coordinates, stop)


@dataclass
class MapFit:
    """The least-squares affine fit P(x0 + d) = intercept + jacobian d over ``samples`` strides with
    perturbations d uniform in +-``scale`` * STEPS; ``r2`` per output coordinate and ``r2_all`` of all of them in
    units of their steps, ``modulus_ci`` the bootstrap
    95 % interval of the largest multiplier modulus, ``falls`` the perturbed strides that fell (left out)."""

    scale: float
    jacobian: np.ndarray
    intercept: np.ndarray
    multipliers: np.ndarray
    r2: np.ndarray
    r2_all: float
    modulus_ci: tuple[float, float]
    samples: int
    falls: int

    @property
    def max_modulus(self) -> float:
        return float(np.abs(self.multipliers).max())


def fit_map(P, x0: np.ndarray, steps: np.ndarray, samples: int, rng: np.random.Generator,
            bootstrap: int = BOOTSTRAP, scale: float = 1.0) -> MapFit:
    """Fit ``P`` about ``x0`` by least squares over ``samples`` random perturbations uniform in +-``steps``.

    A perturbed stride that falls (:class:`SimulationError`) is counted and left out. Raises
    :class:`SimulationError` if fewer strides than unknowns per row (len(x0) + 1) are left."""
    n = len(x0)
    D, Y, falls = [], [], 0
    for u in rng.uniform(-1.0, 1.0, (samples, n)):
        try:
            Y.append(P(x0 + u * steps))
        except SimulationError:
            falls += 1
            continue
        D.append(u)
    if len(D) < n + 1:
        raise SimulationError(f"only {len(D)} of {samples} perturbed strides walked; the fit needs {n + 1}")
    U, Y = np.array(D), np.array(Y)
    A = np.hstack([np.ones((len(U), 1)), U])

    def solve(rows):
        coef = np.linalg.lstsq(A[rows], Y[rows], rcond=None)[0]
        return coef[0], coef[1:].T / steps[None, :]  # the slope per unit of x, not of u

    c, J = solve(np.arange(len(U)))
    res = Y - (c + (U * steps) @ J.T)
    tot = ((Y - Y.mean(axis=0)) ** 2).sum(axis=0)
    r2 = 1.0 - (res ** 2).sum(axis=0) / np.where(tot > 0, tot, np.inf)
    # all coordinates together, each in units of its step: a coordinate the section barely moves (a multiplier
    # near 0) has a small response and a low R^2 of its own without the fit being poor
    r2_all = 1.0 - ((res / steps) ** 2).sum() / (((Y - Y.mean(axis=0)) / steps) ** 2).sum()
    boot = [np.abs(np.linalg.eigvals(solve(rng.integers(0, len(U), len(U)))[1])).max() for _ in range(bootstrap)]
    ci = (float(np.percentile(boot, 2.5)), float(np.percentile(boot, 97.5))) if bootstrap else (np.nan, np.nan)
    return MapFit(scale, J, c, _multipliers(J), r2, float(r2_all), ci, len(U), falls)


@dataclass
class RegressionResult:
    """The stride map fitted at each amplitude of ``fits`` about the settled section state ``x0``; ``spread``
    between the first two fits' multipliers; the first fit's fixed point and its walked residual."""

    fits: list
    spread: float
    x0: np.ndarray
    residual_x0: float  # |P(x0) - x0|_inf, walked
    fixed_point: np.ndarray
    residual: float  # |P(x*) - x*|_inf at the first fit's fixed point, walked (nan if that stride fell)
    coordinates: tuple[str, ...]
    fixed_point_stop: str = ""  # "" or why the stride from the fitted fixed point did not return


def regression_multipliers(gait: GaitResult, scales=REGRESSION_SCALES, samples: int = REGRESSION_SAMPLES,
                           seed: int = 0, progress=None, **walker_options) -> RegressionResult:
    """Floquet multipliers of the closed loop walking ``gait`` from least-squares fits of its stride map (see the
    module docstring): ``samples`` strides per coordinate at each amplitude of ``scales`` (units of STEPS),
    perturbations drawn with ``seed``. ``walker_options`` go to :class:`~.run.Walker`. Raises
    :class:`SimulationError` if the settling walk or the stride from x0 falls."""
    walker, log = settled_walk(gait, **walker_options)
    P = StrideMap(walker, log.mid_stance[-1])
    x0 = P.state(log.mid_stance[-1])
    r0 = float(np.abs(P(x0) - x0).max())
    rng = np.random.default_rng(seed)
    fits = []
    for s in scales:
        fits.append(fit_map(P, x0, P.steps(s), samples * len(x0), rng, scale=s))
        if progress:
            f = fits[-1]
            progress(f"  fit at {s:g} x STEPS: max |mu| {f.max_modulus:.3f} (95 % {f.modulus_ci[0]:.3f}-"
                     f"{f.modulus_ci[1]:.3f}), R^2 {f.r2_all:.3f} (worst coordinate {f.r2.min():.3f}), {f.falls} falls")
    spread = multiplier_spread(fits[0].multipliers, fits[1].multipliers) if len(fits) > 1 else float("nan")
    f = fits[0]
    x_star = x0 + np.linalg.solve(np.eye(len(x0)) - f.jacobian, f.intercept - x0)
    try:
        residual, stop = float(np.abs(P(x_star) - x_star).max()), ""
    except SimulationError as exc:
        residual, stop = float("nan"), str(exc)
    return RegressionResult(fits, spread, x0, r0, x_star, residual, P.coordinates, stop)
