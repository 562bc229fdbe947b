"""Benchmark: the whole-body QP controller's solve time per control step, and its undisturbed walks against the plan.

Walks each hybrid gait of the robustness study (tests/data/gaits/: the 10 kg point mass and the
10 kg wheel with eta_neg 1, at the optimal speed) from its touchdown state for ``--half-steps`` half steps under
both controllers (``--controller hzd`` and ``qp`` of ``ernie-rws simulate``; the wheel following its plan and
balancing), and reports

- the QP's time per control update (median, p99, max): proxsuite's update and solve alone, and the whole update
  (Pinocchio's dynamics, the reference, the tasks, the solve), against the control period;
- the walk's c_et (eqs. 12-14 from the simulated torques and rates) against the plan's, and the feedback effort
  RMS(u - u_plan) / RMS(u_plan) over the walk and in mid-stance (the first and last 10 % of each half step left
  out), averaged over the second half of the walk (``simulate/measure.py``).

The report, ``docs/benchmarks/qp_controller.md``, opens with the machine it ran on; its figures come from this run.

    python benchmarks/qp_controller.py [--half-steps 30] [--out docs/benchmarks/qp_controller.md]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from ernie_rws.result import load_gait
from ernie_rws.simulate.measure import measure
from ernie_rws.simulate.run import CONTROL_PERIOD, Walker
from ernie_rws.studies.markdown import markdown_table

ROOT = Path(__file__).resolve().parents[1]
GAITS = ROOT / "tests" / "data" / "gaits"
CASES = (("point_mass_10kg_optimal_hybrid", "phase", "point mass"),
         ("wheel_10kg_optimal_hybrid", "plan", "wheel following its plan"),
         ("wheel_10kg_optimal_hybrid", "balance", "wheel balancing"))
TARGET_EFFORT = 0.05  # [-] issue 40: RMS(u - u_plan) / RMS(u_plan) in mid-stance at most this
TARGET_COT = 0.05  # [-] issue 40: the simulated c_et within this share of the plan's


def header() -> list[str]:
    """The machine and the code the figures below come from."""
    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT, capture_output=True,
                           text=True).stdout.strip()
    cpu = next((line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                if line.startswith("model name")), "unknown")
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    return [f"- commit: `{commit}`{' (with uncommitted changes)' if dirty else ''}",
            f"- date: {datetime.now(timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}",
            f"- CPU: {cpu}; {os.cpu_count()} cores; load average {load} (1, 5, 15 min) at the start"]


def walk(name: str, mode: str, controller: str, half_steps: int) -> dict:
    """One undisturbed walk: its measurement and, under the QP, the times of every control update [s]."""
    gait = load_gait(GAITS / f"{name}.npz")
    walker = Walker(gait, wheel_mode=mode, controller=controller)
    if controller == "qp":
        walker.controller.record_times = True
    walker.reset_to_plan()
    t0 = time.perf_counter()
    log = walker.run(half_steps)
    wall = time.perf_counter() - t0
    m = measure(walker, log)
    out = {"fell": m.fell, "stop_reason": m.stop_reason, "half_steps": m.half_steps_walked, "wall": wall,
           "cot_sim": m.cost_of_transport_sim, "cot_plan": m.cost_of_transport_plan, "effort": m.feedback_effort,
           "effort_mid": m.feedback_effort_mid_stance, "speed": m.mean_speed, "speed_plan": m.planned_speed,
           "period": CONTROL_PERIOD * float(walker.sim.model.opt.timestep)}
    if controller == "qp":
        c = walker.controller
        out.update(solve=list(map(float, c.solve_times)), update=list(map(float, c.update_times)),
                   relaxed=c.relaxed_updates, fallback=c.fallback_updates)
    return out


def timing_rows(results: dict) -> list[list[str]]:
    rows = []
    for (_name, _mode, label), r in results.items():
        if "solve" not in r:
            continue
        s, u = np.array(r["solve"]) * 1e6, np.array(r["update"]) * 1e6
        period = r["period"] * 1e6
        rows.append([label, str(len(s)), f"{np.median(s):.0f}", f"{np.percentile(s, 99):.0f}", f"{s.max():.0f}",
                     f"{np.median(u):.0f}", f"{np.percentile(u, 99):.0f}", f"{u.max():.0f}", f"{period:.0f}",
                     f"{100 * np.percentile(u, 99) / period:.0f} %", str(r["relaxed"]), str(r["fallback"])])
    return rows


def walk_rows(results: dict) -> list[list[str]]:
    rows = []
    for (_name, _mode, label, controller), r in results.items():
        dev = r["cot_sim"] / r["cot_plan"] - 1.0
        rows.append([label, controller, f"{r['half_steps']}" + (" (fell)" if r["fell"] else ""), f"{r['cot_sim']:.4f}",
                     f"{r['cot_plan']:.4f}", f"{100 * dev:+.1f} %", "yes" if abs(dev) <= TARGET_COT else "no",
                     f"{r['effort']:.3f}", f"{r['effort_mid']:.3f}", "yes" if r["effort_mid"] <= TARGET_EFFORT else "no",
                     f"{r['speed']:.4f}", f"{r['speed_plan']:.4f}"])
    return rows


def report(walks: dict, half_steps: int, head: list[str]) -> str:
    qp = {k[:3]: v for k, v in walks.items() if k[3] == "qp"}
    lines = ["# The whole-body QP controller: solve time and undisturbed walks", "", *head, "",
             f"Produced by `python benchmarks/qp_controller.py --half-steps {half_steps}`: each hybrid gait walked from its "
             f"touchdown state for {half_steps} half steps, undisturbed, in MuJoCo (2e-4 s step, control every "
             f"{CONTROL_PERIOD} steps).", "",
             "## Time per control update under the QP [us]", "",
             "proxsuite: ProxQP's update and solve (dense, warm-started); update: the whole controller update "
             "(Pinocchio's dynamics of the state, the reference and tasks, the computed torque, the solve). "
             "Relaxed: updates at which the pinned contact in its cone was infeasible within the torque limits "
             "(solved again with the contact in the cost); fallback: no QP solved.", "",
             markdown_table(["case", "updates", "proxsuite median", "p99", "max", "update median", "p99", "max",
                             "control period", "p99 update / period", "relaxed", "fallback"], timing_rows(qp)), "",
             "## Undisturbed walks against the plan", "",
             (f"Averages over the second half of the walk. Targets of issue 40: c_et within {100 * TARGET_COT:.0f} % of the "
              f"plan's, feedback effort in mid-stance at most {TARGET_EFFORT:g}."), "",
             markdown_table(["case", "controller", "half steps", "c_et sim", "c_et plan", "difference", "within 5 %",
                             "feedback effort", "in mid-stance", "<= 0.05", "v* sim", "v* plan"], walk_rows(walks)), ""]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--half-steps", type=int, default=30)
    parser.add_argument("--out", default=str(ROOT / "docs" / "benchmarks" / "qp_controller.md"))
    args = parser.parse_args()
    head = header()
    walks = {}
    for name, mode, label in CASES:
        for controller in ("hzd", "qp"):
            walks[(name, mode, label, controller)] = r = walk(name, mode, controller, args.half_steps)
            print(f"{label}, {controller}: {r['stop_reason']} in {r['wall']:.1f} s, c_et {r['cot_sim']:.4f} "
                  f"(plan {r['cot_plan']:.4f}), effort in mid-stance {r['effort_mid']:.3f}", flush=True)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(report(walks, args.half_steps, head))
    raw = {" | ".join(k): {key: v for key, v in r.items() if key not in ("solve", "update")} for k, r in walks.items()}
    out.with_suffix(".json").write_text(json.dumps(raw, indent=1))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
