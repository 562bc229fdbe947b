"""Record the seeded cases' optima (c_et and IPOPT iterations) of the code as it stands, so that a
refactoring can be shown to leave every result where it was (``tests/test_seeded_baseline.py``).

    python tools/seeded_baseline.py            # the fast tier's grids: N = 20, hybrid N_h = 10
    python tools/seeded_baseline.py --paper    # the paper's grid: N = 60, hybrid N_h = 20 (the slow tier's)

Solves on CasADi's virtual machine (``ERNIE_RWS_COMPILE=0``, as the fast tier does) from the built-in
seed; the hybrid cases are the contact-implicit optima refined. Writes tests/data/seeded_cases[_paper].json
with the commit it ran on.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

os.environ["ERNIE_RWS_COMPILE"] = "0"
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from problems import CASES  # noqa: E402

CONTACT_IMPLICIT = ("base", "point_mass", "wheel")
HYBRID = ("point_mass", "wheel")


def seeded_cases(N: int, N_h: int) -> dict:
    """name -> (c_et, iterations) of every seeded case on the grids (N, N_h)."""
    from ernie_rws.solve import refine_gait, solve_gait

    out, sources = {}, {}
    for name in CONTACT_IMPLICIT:
        sources[name] = solve_gait(CASES[name].replace(N=N))
        out[name] = [sources[name].cost_of_transport, sources[name].iterations, sources[name].success]
    for name in HYBRID:
        r = refine_gait(sources[name], N_h)
        out[f"hybrid_{name}"] = [r.cost_of_transport, r.iterations, r.success]
    return out


def main() -> None:
    paper = "--paper" in sys.argv
    N, N_h = (60, 20) if paper else (20, 10)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    data = {"commit": commit, "N": N, "N_h": N_h, "cases": seeded_cases(N, N_h)}
    path = ROOT / "tests" / "data" / f"seeded_cases{'_paper' if paper else ''}.json"
    path.write_text(json.dumps(data, indent=1) + "\n")
    print(path, json.dumps(data))


if __name__ == "__main__":
    main()
