# Floquet multipliers of the committed run's cases (the same call as `ernie-rws simulate GAITS --robustness ... --floquet-dir DIR`)
from pathlib import Path

from ernie_rws.result import load_gait
from ernie_rws.simulate.robustness_report import floquet_cases

paths = ["/work/robust-run/point_mass_10kg_optimal.npz", "/work/robust-run/wheel_10kg_optimal.npz"]
floquet_cases({Path(p).stem: load_gait(p) for p in paths}, Path("/work/robust-run/store"))
