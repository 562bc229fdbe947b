# the study on the hybrid (physically consistent) gaits, a subset of the reduced trials
import sys
from pathlib import Path

from ernie_rws.result import load_gait
from ernie_rws.simulate.robustness import REDUCED_PLAN, Trial, run_sweep

paths = [p for p in sys.argv[2:]]
gaits = {Path(p).stem: load_gait(p) for p in paths}
trials = [Trial("step_down", 0.0)] + [Trial("rough", 0.005, seed=s) for s in range(10)]
trials += [Trial(k, h) for h in (0.002, 0.004, 0.006, 0.01, 0.02) for k in ("step_down", "step_up")]
trials += [Trial(k, p, phase=0.5) for p in (2.5, 5.0, 10.0) for k in ("push_forward", "push_backward")]
run_sweep(gaits, REDUCED_PLAN, "/work/robust-run/store_hybrid", workers=1, time_limit=float(sys.argv[1]), trials=trials)
