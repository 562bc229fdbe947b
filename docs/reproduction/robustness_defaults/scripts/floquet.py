"""Floquet multipliers (``stability.floquet_multipliers``: Newton fixed point, Jacobians at two step sizes) of the
wheel balancing, then of the wheel following its plan, on the given wheel gait(s), into OUT/floquet.json in the
format of ``robustness_report.floquet_cases`` (resumable per case; the balancing wheel first, so that a run cut
short has it).

    python floquet.py OUT GAIT.npz...
"""

import json
import sys
import time
from pathlib import Path

from ernie_rws.result import load_gait
from ernie_rws.simulate.robustness import Case, SweepPlan, TrialStore
from ernie_rws.simulate.robustness_report import floquet_record
from ernie_rws.simulate.stability import floquet_multipliers

out = Path(sys.argv[1])
out.mkdir(parents=True, exist_ok=True)
path = out / "floquet.json"
done = json.loads(path.read_text()) if path.exists() else {}
t0 = time.time()
for p in sys.argv[2:]:
    gait = load_gait(p)
    for controller in ("wheel_balance", "wheel_plan"):
        case = Case(Path(p).stem, gait, controller, SweepPlan())
        key = TrialStore.case_key(case.label, case.controller)
        if key in done:
            continue
        print(f"[{time.time() - t0:.0f} s] Floquet: {key}", flush=True)
        start = time.time()
        try:
            f = floquet_multipliers(case.gait, progress=lambda s: print(f"[{time.time() - t0:.0f} s] {s}", flush=True),
                                    **case.walker_options())
        except Exception as exc:  # a fall is a result here: recorded, not raised
            done[key] = {"error": str(exc)}
        else:
            done[key] = floquet_record(f)
        done[key]["wall_time"] = time.time() - start
        path.write_text(json.dumps(done, indent=1))
        print(f"[{time.time() - t0:.0f} s] {key}: {done[key].get('max_modulus', done[key].get('error'))}", flush=True)
