"""The per-gait measurement table of a simulated walk (issue item 3).

Over the second half of the walk (the half steps after the first ``SETTLE_FRACTION``: the start from the
plan's touchdown state, and the event-based push-off settling, are a transient of about ten half steps): mean normalized speed; the electrical energy of eqs. (12)-(14) integrated at every
simulation step from the applied torques and the simulated joint rates, as c_et = E / (m g d) with
d the distance walked; beside the optimiser's c_et with both rate rules of eq. (14) (the paper's
trapezoid, w_i = B^T (v_{i-1} + v_i) / 2, and w_i = B^T v_i, the rate at which backward Euler moves
the joints); peak torques and rates against Table I's limits; the feedback effort, RMS(u - u_ff) /
RMS(u_ff) over all motors, with u_ff the plan's torques at the current phase.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..model import build_model, cost_of_transport, froude_speed
from ..result import GaitResult
from ..transcription.energy import motor_constants, motor_power, motor_rates
from .reference import build_reference
from .run import EDGE, Walker, WalkLog

TRANSITION = 0.1  # [-] share of a half step's duration at each end counted as the touchdown transition
SETTLE_FRACTION = 0.5  # [-] share of the walk's half steps left out of the averages


@dataclass
class SimMeasurement:
    """Figures of one walk; units: speeds normalized v* = v / sqrt(g l) [-], c_et [-], torques [N m],
    rates [rad/s], effort [-]; per-motor dicts keyed by actuator name."""

    half_steps_walked: int
    fell: bool
    stop_reason: str
    mean_speed: float
    planned_speed: float
    cost_of_transport_sim: float
    cost_of_transport_plan: float
    cost_of_transport_plan_rate_v: float
    energy_per_step_sim: float
    energy_edge_per_step_sim: float
    energy_per_step_plan: float
    energy_edge_per_step_plan: float
    energy_per_step_plan_rate_v: float
    energy_edge_per_step_plan_rate_v: float
    feedback_effort: float
    feedback_effort_mid_stance: float
    peak_torque: dict
    torque_limit: dict
    peak_rate: dict
    rate_limit: dict
    max_floquet_modulus: float | None = None

    def to_json(self) -> dict:
        return asdict(self)

    def table(self) -> str:
        """A plain-text table (the CLI prints it)."""
        lines = [
            f"half steps walked        {self.half_steps_walked}{' (fell)' if self.fell else ''}: {self.stop_reason}",
            f"mean speed v*            {self.mean_speed:.4f}   plan {self.planned_speed:.4f}"
            f"   ({100 * (self.mean_speed / self.planned_speed - 1):+.1f} %)" if math.isfinite(self.mean_speed) else
            f"mean speed v*            n/a   plan {self.planned_speed:.4f}",
            f"c_et simulated           {self.cost_of_transport_sim:.4f}",
            f"c_et plan, trapezoid     {self.cost_of_transport_plan:.4f}   (eq. 14, the optimiser's)",
            f"c_et plan, w = v_i       {self.cost_of_transport_plan_rate_v:.4f}",
            (f"energy per half step [J] sim {self.energy_per_step_sim:.2f} (near touchdown {self.energy_edge_per_step_sim:.2f}), "
            f"plan trapezoid {self.energy_per_step_plan:.2f} ({self.energy_edge_per_step_plan:.2f}), "
            f"plan w = v_i {self.energy_per_step_plan_rate_v:.2f} ({self.energy_edge_per_step_plan_rate_v:.2f})"),
            f"feedback effort          {self.feedback_effort:.3f}   RMS(u - u_ff) / RMS(u_ff)",
            f"  in mid-stance          {self.feedback_effort_mid_stance:.3f}   (leaving out the first and last {100 * TRANSITION:.0f} % of each half step)",
            "motor         peak |u| / limit [N m]   peak |w| / limit [rad/s]",
        ]
        for name in self.peak_torque:
            lines.append(f"  {name:11s} {self.peak_torque[name]:7.2f} / {self.torque_limit[name]:5.1f}"
                         f"            {self.peak_rate[name]:7.2f} / {self.rate_limit[name]:5.1f}")
        if self.max_floquet_modulus is not None:
            lines.append(f"max |Floquet multiplier| {self.max_floquet_modulus:.3f}")
        return "\n".join(lines)


def _plan_interval_energy(gait: GaitResult, robot, rule: str) -> np.ndarray:
    """The plan's energy of each interval i = 2..N [J], eqs. (12)-(14) with the rate ``rule``."""
    order = [gait.coordinate_names.index(n) for n in robot.coordinate_names]
    v = gait.v[:, order]
    u = gait.u[:, [gait.actuator_names.index(n) for n in robot.actuator_names]]
    m = motor_constants(gait.config, robot)
    w = motor_rates(v, robot.B, rule)
    return gait.h * motor_power(u[1:], w, m.resistive, m.eta_pos, m.eta_neg, None).sum(axis=1)


def plan_energy_split(gait: GaitResult) -> dict[str, float]:
    """The plan's energy per half step [J], with both rate rules of eq. (14), and the part of each spent in the
    intervals whose end waypoint lies within ``run.EDGE`` of either end of the phase range (near touchdown)."""
    robot = build_model(gait.urdf)
    ref = build_reference(gait, robot)
    s = np.array([ref.progress(th) for th in ref.theta])[1:]
    edge = (s < EDGE) | (s > 1.0 - EDGE)
    out = {}
    for key, rule in (("trapezoid", "trapezoid"), ("rate_v", "backward-euler")):
        per_interval = _plan_interval_energy(gait, robot, rule)
        out[key], out[f"{key}_edge"] = float(per_interval.sum()), float(per_interval[edge].sum())
    return out


def plan_cost_of_transport_rate_v(gait: GaitResult) -> float:
    """The optimiser's c_et re-evaluated with w_i = B^T v_i instead of the trapezoid rule [-]."""
    energy = float(_plan_interval_energy(gait, build_model(gait.urdf), "backward-euler").sum())
    return cost_of_transport(energy, gait.total_mass, gait.step_length)


def measure(walker: Walker, log: WalkLog, settle: int | None = None) -> SimMeasurement:
    """The table of item 3 for a walk started at the plan (``Walker.reset_to_plan``); ``settle`` half steps
    (default: ``SETTLE_FRACTION`` of those walked) are left out of the averages."""
    settle = int(SETTLE_FRACTION * len(log.half_steps)) if settle is None else settle
    gait, cfg, names = walker.gait, walker.gait.config, walker.robot.actuator_names
    steps = log.half_steps[settle:] if len(log.half_steps) > settle else []
    if steps:
        dist = sum(s.x1 - s.x0 for s in steps)
        dur = sum(s.t1 - s.t0 for s in steps)
        speed = froude_speed(dist, dur)
        energy = sum(float(s.energy.sum()) for s in steps)
        energy_edge = sum(float(s.energy_edge.sum()) for s in steps)
        cet = cost_of_transport(energy, walker.sim.total_mass, dist)
        t_from = steps[0].t0
    else:
        speed = cet = energy = energy_edge = float("nan")
        t_from = 0.0
    t = np.asarray(log.t)
    keep = t >= t_from
    u, uff = np.asarray(log.u)[keep], np.asarray(log.u_ff)[keep]
    effort = _effort(u, uff)
    # the share of the walk's time in the middle of its half steps (TRANSITION away from either touchdown)
    mid = np.zeros(len(t), dtype=bool)
    for hs in steps:
        span = hs.t1 - hs.t0
        mid |= (t >= hs.t0 + TRANSITION * span) & (t <= hs.t1 - TRANSITION * span)
    effort_mid = _effort(np.asarray(log.u)[mid], np.asarray(log.u_ff)[mid])
    split = plan_energy_split(gait)
    all_steps = log.half_steps
    peak_u = np.max([s.peak_torque for s in all_steps], axis=0) if all_steps else np.abs(np.asarray(log.u)).max(axis=0)
    peak_w = np.max([s.peak_rate for s in all_steps], axis=0) if all_steps else np.zeros(len(names))
    rate_lim = [cfg.wheel_rate_max if n == "wheel" else cfg.joint_rate_max for n in names]
    return SimMeasurement(
        half_steps_walked=len(log.half_steps), fell=bool(log.fell), stop_reason=log.stop_reason,
        mean_speed=float(speed), planned_speed=float(gait.speed), cost_of_transport_sim=float(cet),
        cost_of_transport_plan=float(gait.cost_of_transport), cost_of_transport_plan_rate_v=plan_cost_of_transport_rate_v(gait),
        energy_per_step_sim=energy / max(len(steps), 1), energy_edge_per_step_sim=energy_edge / max(len(steps), 1),
        energy_per_step_plan=split["trapezoid"], energy_edge_per_step_plan=split["trapezoid_edge"],
        energy_per_step_plan_rate_v=split["rate_v"], energy_edge_per_step_plan_rate_v=split["rate_v_edge"],
        feedback_effort=effort, feedback_effort_mid_stance=effort_mid, peak_torque=dict(zip(names, map(float, peak_u))), torque_limit=dict(zip(names, map(float, walker.limits))),
        peak_rate=dict(zip(names, map(float, peak_w))), rate_limit=dict(zip(names, map(float, rate_lim))),
    )


def _effort(u: np.ndarray, uff: np.ndarray) -> float:
    """RMS(u - u_ff) / RMS(u_ff) over all motors and samples [-]."""
    if not len(u):
        return float("nan")
    return float(np.sqrt(np.mean((u - uff) ** 2)) / np.sqrt(np.mean(uff**2)))


def simulate_gait(gait: GaitResult, half_steps: int = 50, pushes=(), terrain=(), **walker_options
                  ) -> tuple[SimMeasurement, Walker, WalkLog]:
    """Walk ``gait`` from its touchdown state for ``half_steps`` half steps and measure the walk.

    ``pushes``/``terrain``: :class:`~.run.Push` / :class:`~.run.TerrainStep` events; ``walker_options``
    go to :class:`~.run.Walker` (``wheel_feedback``, ``feedforward_scale``, ``options``, ``gains``).
    """
    walker = Walker(gait, **walker_options)
    walker.reset_to_plan()
    log = walker.run(half_steps, pushes=tuple(pushes), terrain=tuple(terrain))
    return measure(walker, log), walker, log
