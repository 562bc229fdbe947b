"""Floquet multipliers (``robustness_report.floquet_cases``: Newton fixed point, Jacobians at two step sizes) of
every case of the given gaits - for the hybrid wheel gait, the wheel following its plan and the wheel balancing -
into OUT/floquet.json (resumable per case).

    python floquet.py OUT GAIT.npz...
"""

import sys
import time
from pathlib import Path

from ernie_rws.result import load_gait
from ernie_rws.simulate.robustness_report import floquet_cases

out, paths = Path(sys.argv[1]), sys.argv[2:]
t0 = time.time()
print(floquet_cases({Path(p).stem: load_gait(p) for p in paths}, out,
                    progress=lambda s: print(f"[{time.time() - t0:.0f} s] {s}", flush=True)))
