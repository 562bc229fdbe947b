"""Stability: the closed loop's stride map at a Poincare section and its Floquet multipliers.

Section: mid-stance of a left-leg stance, theta = x_h - x_foot at ``MID_STANCE`` of the planned
phase range (``run.MID_STANCE``). A stride is two half steps (left stance, right stance) back to
that section. The map's state is the stance-pinned configuration and rate, in minimal coordinates

    x = (pitch, hip_1, knee_1, hip_2, knee_2, their five rates[, wheel rate], push-off offset)

(the hip position and velocity follow from the stance foot staying where it is with zero velocity;
x_h itself and the wheel angle are cyclic and left out; the event-based push-off offset of the
controller is a state of the closed loop). Its fixed point is found by walking from the plan's
touchdown state until the stride map settles; the Jacobian is by central differences, with steps
``STEP_ANGLE`` [rad], ``STEP_RATE`` [rad/s] and ``STEP_PUSH`` [rad]. The multipliers are its
eigenvalues; the section removes one direction (the phase), so one multiplier is about zero.

The steps are not smaller because the map is smooth only above the simulation's event resolution:
a touchdown is detected at the first 2e-4 s step with contact, so a perturbation shifts it by whole
steps. With steps a quarter of these (1e-3 rad, 1e-2 rad/s) the largest modulus of the point-mass
optimum moved from 0.59 to 0.68 (measured); ``scale`` reruns at other steps to show the spread.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin

from ..errors import SimulationError
from ..result import GaitResult
from .run import Snapshot, Walker

STEP_ANGLE = 4e-3  # [rad]
STEP_RATE = 4e-2  # [rad/s]
STEP_PUSH = 4e-3  # [rad]
SETTLE_STRIDES = 12  # strides walked from the plan's touchdown state before the section state is taken
MINIMAL = ("pitch", "left_hip", "left_knee", "right_hip", "right_knee")


@dataclass
class FloquetResult:
    """Multipliers (complex, sorted by modulus, largest first), the Jacobian, the fixed point x*, the
    fixed-point residual |P(x*) - x*| (inf-norm) and the central-difference steps used."""

    multipliers: np.ndarray
    jacobian: np.ndarray
    fixed_point: np.ndarray
    residual: float
    steps: np.ndarray
    coordinates: tuple[str, ...]

    @property
    def max_modulus(self) -> float:
        return float(np.abs(self.multipliers).max())


class StrideMap:
    """x -> x after one stride, for one walker (its plant, controller and options)."""

    def __init__(self, walker: Walker, section: Snapshot):
        self.w, self.base = walker, section
        r = walker.robot
        self.iq = [r.index(n) for n in MINIMAL]
        self.iv = self.iq + ([r.index("wheel")] if r.has_wheel else [])
        self.coordinates = tuple(MINIMAL) + tuple(f"d{n}" for n in MINIMAL) + (("dwheel",) if r.has_wheel else ()) + ("push_off",)
        q = walker.sim.q(self._data_of(section))
        self.foot = r.foot_positions(q)[0]  # stance (left) foot at the section [m]

    def _data_of(self, snap: Snapshot):
        d = self.w.data
        d.qpos[:] = snap.qpos
        d.qvel[:] = snap.qvel
        return d

    def state(self, snap: Snapshot) -> np.ndarray:
        d = self._data_of(snap)
        q, v = self.w.sim.q(d), self.w.sim.v(d)
        return np.concatenate([q[self.iq], v[self.iv], [snap.push_off]])

    def snapshot(self, x: np.ndarray) -> Snapshot:
        """The full state with minimal coordinates x, the stance foot where it is at the section, at rest."""
        r, sim = self.w.robot, self.w.sim
        d = self._data_of(self.base)
        q, v = sim.q(d), sim.v(d)
        nq = len(self.iq)
        q[self.iq] = x[:nq]
        v[self.iv] = x[nq:nq + len(self.iv)]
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
        return replace(self.base, qpos=qpos, qvel=qvel, push_off=float(x[-1]))

    def __call__(self, x: np.ndarray) -> np.ndarray:
        snap = self.snapshot(x)
        self.w.restore(snap)
        log = self.w.run(snap.step + 3, record=False, stop_at_section=snap.step + 2)
        if log.stop_reason != "section":
            raise SimulationError(f"the stride from the perturbed section state did not return to the section: {log.stop_reason}")
        return self.state(log.mid_stance[-1])


def floquet_multipliers(gait: GaitResult, scale: float = 1.0, **walker_options) -> FloquetResult:
    """Floquet multipliers of the closed loop walking ``gait``; ``scale`` multiplies the default steps."""
    walker = Walker(gait, **walker_options)
    walker.reset_to_plan()
    log = walker.run(2 * SETTLE_STRIDES + 1, record=False, stop_at_section=2 * SETTLE_STRIDES)
    if log.stop_reason != "section":
        raise SimulationError(f"the controller did not walk {2 * SETTLE_STRIDES} half steps: {log.stop_reason}")
    P = StrideMap(walker, log.mid_stance[-1])
    x0 = P.state(log.mid_stance[-1])
    x1 = P(x0)
    n = len(x0)
    nq, nv = len(P.iq), len(P.iv)
    steps = scale * np.concatenate([np.full(nq, STEP_ANGLE), np.full(nv, STEP_RATE), [STEP_PUSH]])
    Jac = np.zeros((n, n))
    for k in range(n):
        e = np.zeros(n)
        e[k] = steps[k]
        Jac[:, k] = (P(x0 + e) - P(x0 - e)) / (2 * steps[k])
    mult = np.linalg.eigvals(Jac)
    mult = mult[np.argsort(-np.abs(mult))]
    return FloquetResult(mult, Jac, x0, float(np.abs(x1 - x0).max()), steps, P.coordinates)
