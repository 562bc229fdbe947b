"""Least-squares fits of the stride map (``stability.regression_multipliers``) at chosen amplitudes, printed, for the
exploration behind stability.md's fit section: which amplitudes the fit needs and whether the plant's friction
changes it. Nothing is stored.

    SCALES=1,4 [MU=2.0] [ONLY=wheel_balance] python fit_scan.py GAIT.npz...

SCALES: amplitudes in units of ``stability.STEPS``; MU: the plant's friction instead of the default 0.9; ONLY: one
controller of a wheel gait (``wheel_balance`` or ``wheel_plan``).
"""

import os
import sys
import time
from pathlib import Path

import numpy as np

from ernie_rws.result import load_gait
from ernie_rws.simulate.plant import SimOptions
from ernie_rws.simulate.robustness import Case, SweepPlan
from ernie_rws.simulate.stability import TOLERANCE, regression_multipliers

scales = tuple(float(s) for s in os.environ.get("SCALES", "1,4").split(","))
extra = {"options": SimOptions(mu=float(os.environ["MU"]), tolerance=TOLERANCE)} if os.environ.get("MU") else {}
only = os.environ.get("ONLY")
t0 = time.time()
for p in sys.argv[1:]:
    gait = load_gait(p)
    for c in ("wheel_balance", "wheel_plan") if gait.config.has_wheel else ("point_mass",):
        if only and c != only:
            continue
        case = Case(Path(p).stem, gait, c, SweepPlan())
        start = time.time()
        r = regression_multipliers(case.gait, scales=scales, progress=lambda s: print(f"[{time.time() - t0:.0f} s] {s}", flush=True),
                                   **case.walker_options(), **extra)
        print(Path(p).stem, c, "residual at x0", r.residual_x0, "at x*", r.residual, r.fixed_point_stop, "spread", r.spread,
              f"{time.time() - start:.0f} s", flush=True)
        for f in r.fits:
            print("  scale", f.scale, "moduli", np.round(np.abs(f.multipliers)[:5], 3), "95 %", f.modulus_ci,
                  "R^2", round(f.r2_all, 3), "per coordinate", np.round(f.r2, 3), "falls", f.falls, flush=True)
