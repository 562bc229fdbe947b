# the diagnostic run: the same reduced trials with stance-foot slip and lift-off left out of the fall criteria
import sys
from pathlib import Path

from ernie_rws.result import load_gait
from ernie_rws.simulate.robustness import REDUCED_PLAN, reduced_trials, run_sweep

paths = ["/work/robust-run/point_mass_10kg_optimal.npz", "/work/robust-run/wheel_10kg_optimal.npz"]
gaits = {Path(p).stem: load_gait(p) for p in paths}
trials = [t for t in reduced_trials() if t.kind in ("rough", "step_down", "step_up") and (t.kind != "rough" or t.magnitude == 0.005)]
# steps every 4 mm first (the targets' 20 mm down and 10 mm up lie on it... 10 mm: the 2 mm grid's 0.010 is added), then rough terrain
steps = [t for t in trials if t.kind != "rough" and (round(t.magnitude * 1e3) % 4 == 0 or round(t.magnitude * 1e3) == 10)]
trials = steps + [t for t in trials if t.kind == "rough"]
run_sweep(gaits, REDUCED_PLAN, "/work/robust-run/store_hops", workers=1, time_limit=float(sys.argv[1]), trials=trials,
          walker_options={"foot_falls": False})
