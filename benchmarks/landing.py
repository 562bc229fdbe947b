"""The landing law against the pinned-foot law (issue 18): step trials from the settled walk, per gait and
controller, with each trial's fall mode and the landing foot's largest slip and lift in the first 50 ms after
the touchdown onto the step.

    python benchmarks/landing.py GAIT.npz... [--controllers point_mass wheel_plan wheel_balance]
        [--laws pinned landing] [--steps -0.005 -0.01 -0.02 0.005 0.01] [--rough-seeds K] [--out FILE.jsonl]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from ernie_rws.result import load_gait
from ernie_rws.simulate.controller import ControllerGains
from ernie_rws.simulate.robustness import Case, SweepPlan, Trial, controllers_for, landing_excursion


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("gaits", nargs="+")
    ap.add_argument("--controllers", nargs="*")
    ap.add_argument("--laws", nargs="+", default=["pinned", "landing"])
    ap.add_argument("--steps", nargs="*", type=float, default=[-0.005, -0.01, -0.02, 0.005, 0.01])
    ap.add_argument("--rough-seeds", type=int, default=0)
    ap.add_argument("--survive", type=int, default=10)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    sink = open(args.out, "a") if args.out else None
    for path in args.gaits:
        gait = load_gait(path)
        for controller in args.controllers or controllers_for(gait):
            if controller not in controllers_for(gait):
                continue
            for law in args.laws:
                plan = SweepPlan(settle=10, survive=args.survive, rough_half_steps=20)
                case = Case(Path(path).stem, gait, controller, plan, extra={"gains": ControllerGains(contact=law)})
                cpu = time.process_time()
                case.settled()
                trials = [Trial("step_up" if h > 0 else "step_down", abs(h)) for h in args.steps]
                trials += [Trial("rough", 0.005, seed=s) for s in range(args.rough_seeds)]
                for trial in trials:
                    outcome, slip, lift = landing_excursion(case, trial)
                    row = {"gait": case.label, "controller": controller, "law": law, "kind": trial.kind,
                           "magnitude": trial.magnitude, "seed": trial.seed, "survived": outcome.survived,
                           "fall_mode": outcome.fall_mode, "fall_step": outcome.fall_step,
                           "half_steps": outcome.half_steps, "landing_slip_mm": round(1e3 * slip, 2),
                           "landing_lift_mm": round(1e3 * lift, 2), "energy_per_step": round(outcome.energy_per_step, 3)}
                    print(json.dumps(row), flush=True)
                    if sink:
                        sink.write(json.dumps(row) + "\n")
                        sink.flush()
                print(f"# {case.label} {controller} {law}: {time.process_time() - cpu:.1f} s CPU", flush=True)


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
