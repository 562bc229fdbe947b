"""The report section "Stability and robustness (beyond the paper)": the walks and their Floquet multipliers.

:func:`write_stability_report` simulates each gait (the wheel robot under each of its wheel modes),
computes the Floquet multipliers (Newton fixed point, two step sizes) and writes ``stability.md``
and ``stability_floquet.png`` into a folder. Without gaits it solves the four of the issue (10 kg
point mass and 10 kg wheel with eta_neg 1, at the optimal speed and at v* 0.18) with the current
solver. ``ernie-rws simulate --report DIR`` calls it. The robustness sweeps (issue 18) are
:mod:`.robustness` and their section :mod:`.robustness_report`.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import ProblemConfig
from ..result import GaitResult, json_default
from ..solve import solve_gait
from .controller import WHEEL_MODES
from .measure import SimMeasurement, simulate_gait
from .stability import STEP_RATIO, STEPS, FloquetResult, floquet_multipliers

HALF_STEPS = 50


def issue_gaits() -> dict[str, GaitResult]:
    """The four gaits of the issue, solved now."""
    configs = {
        "point mass 10 kg, optimal speed": ProblemConfig(robot="point-mass", added_mass=10.0, speed=None),
        "wheel 10 kg, optimal speed": ProblemConfig(robot="wheel", added_mass=10.0, eta_neg_wheel=1.0, speed=None),
        "point mass 10 kg, v* 0.18": ProblemConfig(robot="point-mass", added_mass=10.0, speed=0.18),
        "wheel 10 kg, v* 0.18": ProblemConfig(robot="wheel", added_mass=10.0, eta_neg_wheel=1.0, speed=0.18),
    }
    return {label: solve_gait(cfg) for label, cfg in configs.items()}


@dataclass
class Case:
    label: str
    gait: GaitResult
    wheel_mode: str
    measurement: SimMeasurement | None = None
    floquet: FloquetResult | None = None

    @property
    def name(self) -> str:
        if not self.gait.config.has_wheel:
            return self.label
        return f"{self.label}, wheel {self.wheel_mode}"


def build_cases(gaits: dict[str, GaitResult]) -> list[Case]:
    cases = []
    for label, gait in gaits.items():
        for mode in WHEEL_MODES if gait.config.has_wheel else ("phase",):
            cases.append(Case(label, gait, mode))
    return cases


def _f(x, fmt=".4f"):
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, fmt)


def write_stability_report(out_dir: str | Path, gaits: dict[str, GaitResult] | None = None, progress=print) -> Path:
    """Simulate, measure and write the section (see the module docstring); returns the markdown's path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.time()
    gaits = gaits or issue_gaits()
    cases = build_cases(gaits)
    for c in cases:
        opts = {"wheel_mode": c.wheel_mode}
        c.measurement, _, _ = simulate_gait(c.gait, HALF_STEPS, **opts)
        progress(f"simulated {c.name}: {c.measurement.stop_reason}")
        if not c.measurement.fell:
            c.floquet = floquet_multipliers(c.gait, **opts)
            c.measurement.max_floquet_modulus = c.floquet.max_modulus
            progress(f"  Floquet max |mu| {c.floquet.max_modulus:.3f} (h/{STEP_RATIO:g}: {c.floquet.max_modulus_fine:.3f})")
    _plot_floquet(cases, out / "stability_floquet.png")
    path = out / "stability.md"
    path.write_text(_markdown(cases, time.time() - t_start))
    (out / "stability.json").write_text(json.dumps([_case_json(c) for c in cases], indent=1, default=json_default))
    return path


def _case_json(c: Case) -> dict:
    """Everything measured for one case, JSON-ready (multipliers as [re, im] pairs)."""
    f = c.floquet
    return {"case": c.name, "wheel_mode": c.wheel_mode, "config": c.gait.config.to_dict(),
            "measurement": c.measurement.to_json() if c.measurement else None,
            "floquet": None if f is None else {"multipliers": [[z.real, z.imag] for z in f.multipliers],
                                               "multipliers_fine": [[z.real, z.imag] for z in f.multipliers_fine],
                                               "max_modulus": f.max_modulus, "spread": f.spread, "residual": f.residual,
                                               "steps": f.steps, "coordinates": list(f.coordinates)}}


def _markdown(cases: list[Case], elapsed: float) -> str:
    """The section's markdown: the walks, the energy split, the Floquet multipliers."""
    return "\n".join(_walks_table(cases, elapsed) + _energy_table(cases) + _floquet_table(cases))


def _walks_table(cases: list[Case], elapsed: float) -> list[str]:
    L = ["## Stability and robustness (beyond the paper)", "",
         ("Each optimal gait walked in MuJoCo (soft contact, 2e-4 s step, friction 0.9, elliptic cones, impratio 10; the "
         "model built from the optimiser's URDF text, its M(q) and bias equal to Pinocchio's to 1e-13) under the "
         "walking controller of `ernie_rws/simulate/controller.py`: virtual constraints on the four limb joints indexed "
         "by theta = x_h - x_stance foot, computed torque on the stance-pinned dynamics of the nominal model, a "
         "post-impact correction, an event-based (mid-stance, PI) push-off offset of the stance knee; torques saturate at "
         "Table I's limits. The wheel robot lets its wheel follow the planned rate (plan), uses it on the phase rate "
         "(phase), or balances the body's angular momentum about the stance foot with it (balance). Produced by `ernie-rws simulate --report docs/reproduction/` "
         f"({elapsed / 60:.0f} min on this machine)."), "",
         f"### Walks ({HALF_STEPS} half steps from the plan's touchdown state; averages over the second half)", "",
         ("| gait | half steps | stop | v* sim | v* plan | c_et sim | c_et plan (trapezoid) | c_et plan (w = v_i) | "
         "feedback effort | in mid-stance | peak torque / limit [N m] | peak rate / limit [rad/s] |"),
         "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in cases:
        m = c.measurement
        pu = ", ".join(f"{k} {m.peak_torque[k]:.1f}/{m.torque_limit[k]:.0f}" for k in m.peak_torque)
        pw = ", ".join(f"{k} {m.peak_rate[k]:.1f}/{m.rate_limit[k]:.1f}" for k in m.peak_rate)
        L.append(f"| {c.name} | {m.half_steps_walked} | {'fell' if m.fell else 'walked'} | {_f(m.mean_speed)} | {_f(m.planned_speed)} | "
                 f"{_f(m.cost_of_transport_sim)} | {_f(m.cost_of_transport_plan)} | {_f(m.cost_of_transport_plan_rate_v)} | "
                 f"{_f(m.feedback_effort, '.2f')} | {_f(m.feedback_effort_mid_stance, '.2f')} | {pu} | {pw} |")
    return L


def _energy_table(cases: list[Case]) -> list[str]:
    L = ["", "Energy per half step [J], and in brackets the part spent near touchdown (phase progress within 10 % of either end):", "",
          "| gait | simulated | plan, trapezoid | plan, w = v_i |", "|---|---|---|---|"]
    for c in cases:
        m = c.measurement
        L.append(f"| {c.name} | {_f(m.energy_per_step_sim, '.2f')} ({_f(m.energy_edge_per_step_sim, '.2f')}) | "
                 f"{_f(m.energy_per_step_plan, '.2f')} ({_f(m.energy_edge_per_step_plan, '.2f')}) | "
                 f"{_f(m.energy_per_step_plan_rate_v, '.2f')} ({_f(m.energy_edge_per_step_plan_rate_v, '.2f')}) |")
    ms = [c.measurement for c in cases if c.measurement and not c.measurement.fell]
    def mid(tot, edge):
        return float(np.mean([t - e for t, e in zip(tot, edge)]))
    sim_edge = float(np.mean([m.energy_edge_per_step_sim for m in ms]))
    sim_mid = mid([m.energy_per_step_sim for m in ms], [m.energy_edge_per_step_sim for m in ms])
    trap_edge = float(np.mean([m.energy_edge_per_step_plan for m in ms]))
    trap_mid = mid([m.energy_per_step_plan for m in ms], [m.energy_edge_per_step_plan for m in ms])
    v_edge = float(np.mean([m.energy_edge_per_step_plan_rate_v for m in ms]))
    v_mid = mid([m.energy_per_step_plan_rate_v for m in ms], [m.energy_edge_per_step_plan_rate_v for m in ms])
    L += ["", ("The simulated energy is eqs. (12)-(13) integrated at every simulation step from the applied torques and the "
               "simulated joint rates; it is above both of the optimiser's values, so the 20 % agreement asked for is not met. "
               f"Averaged over the walks, near touchdown the simulation spends {sim_edge:.2f} J per half step against the plan's "
               f"{trap_edge:.2f} J (trapezoid) and {v_edge:.2f} J (w = v_i): the two rate rules differ almost entirely there, as the "
               f"issue found, and the simulation sides with neither. The excess is in the rest of the stance: {sim_mid:.2f} J "
               f"against {trap_mid:.2f} J and {v_mid:.2f} J. There the controller's torques differ from the plan's by the mid-stance "
               "feedback effort of the first table (RMS about a quarter of the plan's): the event-based push-off offset of the "
               "stance knee (which replaces the plan's one-interval push at the torque limit before touchdown, a push a "
               "continuous-time robot cannot deliver in 15 ms) and the fading post-impact correction of the swing leg work "
               "against the plan's motion, and with eta_neg = 0 on the limbs every joule of negative work they add is lost. "
               "Which of the two dominates was not measured."),
          ("The feedback effort RMS(u - u_ff) / RMS(u_ff) is listed over the whole walk and over mid-stance only (the first "
           "and last 10 % of each half step left out): the difference between the two columns is what the touchdowns "
           "cost, where the plan's torques are those of its one-interval impulse and the controller's saturate."), ""]
    return L


def _floquet_table(cases: list[Case]) -> list[str]:
    L = ["### Floquet multipliers of the stride map", "",
          (f"Section: mid-stance of the left-leg stance (theta at half its planned range, the state interpolated at the "
          f"crossing). State: torso pitch, the four joint angles, their rates (and the wheel's), and the controller's "
          f"push-off integral (and the balance mode's washout). Fixed point by Newton on the stride map; Jacobian by central "
          f"differences with steps {STEPS['angle']:g} rad, {STEPS['rate']:g} rad/s, {STEPS['push']:g} rad and those / "
          f"{STEP_RATIO:g}; spread: largest distance between the two sets' matched multipliers."), "",
          "| gait | max abs(multiplier) | h / 4 | spread | stable | fixed-point residual | multipliers (modulus > 0.05) |",
          "|---|---|---|---|---|---|---|"]
    for c in cases:
        if c.floquet is None:
            L.append(f"| {c.name} | n/a | n/a | n/a | no (fell) | | |")
            continue
        f = c.floquet
        big = ", ".join(f"{z.real:.3f}{z.imag:+.3f}i" if abs(z.imag) > 1e-6 else f"{z.real:.3f}" for z in f.multipliers if abs(z) > 0.05)
        L.append(f"| {c.name} | {f.max_modulus:.3f} | {f.max_modulus_fine:.3f} | {f.spread:.3f} | "
                 f"{'yes' if max(f.max_modulus, f.max_modulus_fine) < 1 else 'no'} | {f.residual:.1e} | {big} |")
    L += ["", "![Floquet multipliers](stability_floquet.png)", ""]
    return L


def _plot_floquet(cases: list[Case], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 5.0))
    t = np.linspace(0, 2 * np.pi, 300)
    ax.plot(np.cos(t), np.sin(t), "k-", lw=0.8)
    markers = "osD^vP*X"
    for k, c in enumerate(x for x in cases if x.floquet is not None):
        z = c.floquet.multipliers
        ax.plot(z.real, z.imag, markers[k % len(markers)], ms=6, mfc="none", label=f"{c.name} (max {c.floquet.max_modulus:.2f})")
    ax.set_aspect("equal")
    ax.set_xlim(-1.2, 1.2)
    ax.set_ylim(-1.2, 1.2)
    ax.set_xlabel("Re")
    ax.set_ylabel("Im")
    ax.set_title("Floquet multipliers of the stride map")
    ax.legend(fontsize=6, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
