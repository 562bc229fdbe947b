"""Benchmark: do the gaits walk at their planned cost? Each gait file walked in MuJoCo under the
toolkit's controller (ernie_rws.simulate), beside its plan.

Per gait: the simulated and planned c_et, their ratio, the controller's feedback effort
RMS(u - u_ff) / RMS(u_ff) over the walk and in mid-stance, the share of control updates with a motor at
its torque limit outside the 20 ms after each touchdown, and the plan's inconsistency
RMS(u_ID - u_plan) / RMS(u_plan) in mid-stance (ernie_rws.verify.integrate.plan_inconsistency). With
--contact, the simulated c_et again with MuJoCo's contact time constant 2 ms and 5 ms and time step
1e-4 s and 2e-4 s.

    python benchmarks/hybrid_simulation.py GAIT.npz [...] [--steps 30] [--contact]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys

import numpy as np

from ernie_rws.result import load_gait
from ernie_rws.simulate.measure import simulate_gait
from ernie_rws.simulate.plant import SimOptions
from ernie_rws.verify.integrate import plan_inconsistency

AFTER_TOUCHDOWN = 0.02  # [s]


def saturation_share(walker, log) -> float:
    """Share of control updates, outside AFTER_TOUCHDOWN of a touchdown, with a motor at its limit."""
    t = np.asarray(log.t)
    u = np.abs(np.asarray(log.u))
    limit = np.array([walker.gait.config.wheel_torque_max if n == "wheel" else walker.gait.config.joint_torque_max
                      for n in walker.gait.actuator_names])
    touchdowns = np.array([h.t0 for h in log.half_steps] + [h.t1 for h in log.half_steps])
    near = np.zeros(len(t), dtype=bool)
    for td in touchdowns:
        near |= (t >= td) & (t < td + AFTER_TOUCHDOWN)
    saturated = (u >= limit * (1 - 1e-6)).any(axis=1)
    return float(saturated[~near].mean()) if (~near).any() else float("nan")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("gaits", nargs="+")
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--contact", action="store_true")
    args = ap.parse_args(argv)
    rows = []
    for path in args.gaits:
        gait = load_gait(path)
        m, walker, log = simulate_gait(gait, args.steps)
        row = {"gait": path, "transcription": gait.config.transcription, "N": gait.config.N, "robot": gait.config.robot,
               "eta_neg_wheel": gait.config.eta_neg_wheel, "speed": gait.speed, "walked": m.half_steps_walked, "fell": m.fell,
               "c_et plan": gait.cost_of_transport, "c_et sim": m.cost_of_transport_sim,
               "sim/plan": m.cost_of_transport_sim / gait.cost_of_transport, "feedback": m.feedback_effort,
               "feedback mid": m.feedback_effort_mid_stance, "saturated": saturation_share(walker, log),
               **{f"plan {k}": v for k, v in plan_inconsistency(gait).items()}}
        if args.contact:
            for label, opts in (("solref 2 ms", dict(solref=(0.002, 1.0))), ("solref 5 ms", dict(solref=(0.005, 1.0))),
                                ("dt 1e-4", dict(timestep=1e-4)), ("dt 2e-4", dict(timestep=2e-4))):
                mk, _, _ = simulate_gait(gait, args.steps, options=dataclasses.replace(SimOptions(), **opts))
                row[f"c_et sim, {label}"] = mk.cost_of_transport_sim
        rows.append(row)
        print(json.dumps(row), file=sys.stderr, flush=True)  # progress; the table is the report
    cols = [c for c in rows[0] if c != "gait"]
    print("| gait | " + " | ".join(cols) + " |")
    print("|" + "---|" * (len(cols) + 1))
    for r in rows:
        print(f"| {r['gait']} | " + " | ".join(f"{r[c]:.4g}" if isinstance(r[c], float) else str(r[c]) for c in cols) + " |")
    return 0


if __name__ == "__main__":
    from _report import report  # the script's folder, benchmarks/, is sys.path[0]

    with report("hybrid_simulation"):
        code = main()
    raise SystemExit(code)
