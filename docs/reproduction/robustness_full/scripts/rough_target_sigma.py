"""The full rough-terrain grid at the target's sigma only (5 mm, 100 seeds x 50 half steps), for the given gaits,
into STORE (the trial keys of the full plan, so `ernie-rws simulate ... --robustness --store STORE` later walks only
the other sigmas). Used for the contact-implicit gaits, whose full grid did not fit in a session.

    python rough_target_sigma.py STORE WORKERS TIME_LIMIT_S GAIT.npz...
"""

import sys
from pathlib import Path

from ernie_rws.result import load_gait
from ernie_rws.simulate.robustness import SweepPlan, run_sweep

store, workers, limit = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
gaits = {Path(p).stem: load_gait(p) for p in sys.argv[4:]}
run_sweep(gaits, SweepPlan(rough_sigmas=(0.005,), kinds=("rough",)), store, workers=workers, time_limit=limit)
