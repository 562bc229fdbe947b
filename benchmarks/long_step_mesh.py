"""Benchmark: do the hybrid Fig. 7's long-step values and the wheel's saving there hold on finer meshes?

For the point mass and the eta_neg 1 wheel (10 kg) at d_s/l 1.0 and 1.1, the chains study's chosen gait (uniform mesh,
N_h = 20; docs/reproduction/hybrid_chains/gaits) is solved again: on the uniform mesh with N_h = 40, and on the graded
mesh (``mesh_grading`` 0.8: intervals 0.2 h at the phase's ends, 1.8 h mid-phase) with N_h = 20 and 40, each from the
coarser one's optimum started as a feasible point (a small barrier, so that the solve stays in that basin). Per gait:
c_et, the largest local integration error, the swing clearance between the points; per step length, the wheel's
reduction 1 - c_et(wheel) / c_et(point mass) on each mesh.

    python benchmarks/long_step_mesh.py [--steps 1.0 1.1] [--store DIR]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ernie_rws.result import cached_gait, load_gait
from ernie_rws.solve import hybrid_config, solve_hybrid
from ernie_rws.studies.reporting.markdown import markdown_table
from ernie_rws.verify import clearance_between_points, integrate_gait

CHAINS = Path(__file__).resolve().parents[1] / "docs" / "reproduction" / "hybrid_chains" / "gaits"
ROBOTS = {"point mass": "point-mass", "wheel, eta_neg 1": "wheel-1"}
MESHES = (("uniform", 20, 0.0), ("uniform", 40, 0.0), ("graded 0.8", 20, 0.8), ("graded 0.8", 40, 0.8))


def refined(src, n: int, grading: float):
    """``src`` on n intervals of the given mesh, started as a feasible point."""
    return solve_hybrid(hybrid_config(src.config, n, mesh_grading=grading), src, feasible=True, wait=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=float, nargs="+", default=[1.0, 1.1])
    ap.add_argument("--store", default="long-step-mesh", help="folder for the gait files (re-running resumes)")
    args = ap.parse_args(argv)
    store = Path(args.store)
    store.mkdir(parents=True, exist_ok=True)
    rows, cost = [], {}
    for step in args.steps:
        for robot, tag in ROBOTS.items():
            previous = {}
            for mesh, n, a in MESHES:
                name = f"{tag}_{step:.2f}_{mesh.split()[0]}{n}"
                if (mesh, n) == ("uniform", 20):
                    g = load_gait(CHAINS / f"{tag}_{step:.2f}.npz")
                else:
                    src = previous[("uniform", 20)] if n == 20 or mesh == "uniform" else previous[(mesh, 20)]
                    g = cached_gait(store / f"{name}.npz", lambda src=src, n=n, a=a: refined(src, n, a))
                previous[(mesh, n)] = g
                check, gap = integrate_gait(g), clearance_between_points(g)
                cost[step, robot, mesh, n] = g.cost_of_transport if g.is_optimal() else float("nan")
                rows.append({"d_s/l": step, "robot": robot, "mesh": mesh, "N_h": n, "status": g.status, "c_et": g.cost_of_transport,
                             "v*": g.speed, "v error max": float(check.interval_v_errors.max()),
                             "clearance gap mm": 1e3 * gap["min_gap"]})
                print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    cols = ["d_s/l", "robot", "mesh", "N_h", "status", "c_et", "v*", "v error max", "clearance gap mm"]
    print(markdown_table(cols, [[f"{r[c]:.4g}" if isinstance(r[c], float) else r[c] for c in cols] for r in rows]))
    print()
    red = [[f"{s:g}", m, str(n), f"{100 * (1 - cost[s, 'wheel, eta_neg 1', m, n] / cost[s, 'point mass', m, n]):.1f} %"]
           for s in args.steps for m, n, _ in ((m, n, a) for m, n, a in MESHES)]
    print(markdown_table(["d_s/l", "mesh", "N_h", "wheel's reduction (nan: a solve did not converge)"], red))
    return 0


if __name__ == "__main__":
    from _report import report  # the script's folder, benchmarks/, is sys.path[0]

    with report("long_step_mesh"):
        code = main()
    raise SystemExit(code)
