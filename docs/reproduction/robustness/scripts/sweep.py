# the committed reduced run: the same calls as `ernie-rws simulate GAITS --robustness --reduced --store DIR --workers 2`
import sys
from pathlib import Path

from ernie_rws.result import load_gait
from ernie_rws.simulate.robustness import REDUCED_PLAN, reduced_trials, run_sweep

paths = ["/work/robust-run/point_mass_10kg_optimal.npz", "/work/robust-run/wheel_10kg_optimal.npz"]
gaits = {Path(p).stem: load_gait(p) for p in paths}
run_sweep(gaits, REDUCED_PLAN, "/work/robust-run/store", workers=2, time_limit=float(sys.argv[1]), trials=reduced_trials())
