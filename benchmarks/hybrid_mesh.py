"""Benchmark: the hybrid transcription's mesh at the phase ends, uniform against graded (issue 37, item 2).

For the 10 kg point mass at the optimal gait, at v* 0.18 and at d_s/l 1.0: the contact-implicit optimum on N = 60
waypoints, then the hybrid problem on N_h intervals with the uniform mesh and with the graded one
(``mesh_grading`` a: intervals (1 - a) h at the phase's ends, (1 + a) h mid-phase), each solved twice: from the
contact-implicit optimum directly ("direct") and from the same mesh's optimum on the next coarser grid ("chained");
above ``--direct-max`` only from the coarser grid's optimum, started as a feasible point ("chained-feasible": a small
barrier, so that the solve stays in that optimum's basin); a graded mesh also from the uniform mesh's optimum on the
same grid, as a feasible start ("from-uniform": does that optimum survive the denser ends?).
Per gait: c_et, the forward integration of its torques (ernie_rws.verify.integrate: each interval from the plan's
own state, the largest error at its end; the first, the last and the largest interior one), and the swing clearance
(11) between the points (ernie_rws.verify.clearance_between_points: the lowest height above c(s) along the collocation
polynomial, negative below it).

    python benchmarks/hybrid_mesh.py [--grids 20 40 80] [--gradings 0.0 0.8] [--direct-max 40] [--no-clearance] [--store DIR]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ernie_rws.config import ProblemConfig
from ernie_rws.result import cached_gait
from ernie_rws.solve import hybrid_config, refine_gait, solve_gait, solve_hybrid
from ernie_rws.studies.reporting.markdown import markdown_table
from ernie_rws.verify import clearance_between_points, integrate_gait

CASES = {"optimal": dict(speed=None, step_length=None), "v*0.18": dict(speed=0.18, step_length=None),
         "d_s/l1.0": dict(speed=None, step_length=1.0)}
ROBOT = dict(robot="point-mass", added_mass=10.0)


def row(case: str, grading: float, n: int, protocol: str, g) -> dict:
    check = integrate_gait(g)
    v = check.interval_v_errors
    return {"case": case, "mesh": "uniform" if grading == 0.0 else f"graded {grading:g}", "N_h": n, "start": protocol,
            "status": g.status, "iterations": g.iterations, "c_et": g.cost_of_transport, "v*": g.speed,
            "d_s/l": g.step_length_normalized, "v error first": float(v[0]), "v error last": float(v[-1]),
            "v error interior": float(v[1:-1].max()), "v error max": float(v.max()),
            "q error max": float(check.interval_q_errors.max()), "clearance gap mm": 1e3 * clearance_between_points(g)["min_gap"]}


def solve(src, n: int, grading: float, protocol: str, clearance: bool = True):
    """The hybrid optimum on n intervals from ``src``: refined (a nearby gait's start), or from a coarser grid's optimum
    as a feasible point (a small barrier, so that the solve stays in its basin)."""
    if protocol not in ("chained-feasible", "from-uniform"):
        return refine_gait(src, n, mesh_grading=grading, double_support=0, clearance=clearance, wait=True)
    config = hybrid_config(src.config, n, mesh_grading=grading, clearance=clearance)  # a hybrid source's bounds, rescaled
    return solve_hybrid(config, src, feasible=True, wait=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grids", type=int, nargs="+", default=[20, 40])
    ap.add_argument("--gradings", type=float, nargs="+", default=[0.0, 0.8])
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--direct-max", type=int, default=40, help="solve from the contact-implicit optimum up to this grid (finer: chained only)")
    ap.add_argument("--no-clearance", action="store_true", help="drop the swing clearance (11) from the hybrid problems (the "
                    "contact-implicit sources keep it); the report is hybrid_mesh_no_clearance")
    ap.add_argument("--store", default="hybrid-mesh", help="folder for the gait files (re-running resumes)")
    args = ap.parse_args(argv)
    store = Path(args.store)
    store.mkdir(parents=True, exist_ok=True)
    rows = []
    for case in args.cases:
        tag = case.replace("/", "").replace("*", "")
        ci = cached_gait(store / f"{tag}_ci60.npz", lambda case=case: solve_gait(ProblemConfig(**ROBOT, **CASES[case]), wait=True))
        uniform = {}  # the uniform mesh's cheaper converged optimum on each grid
        for a in args.gradings:
            previous = None  # the cheaper converged optimum of this mesh on the coarser grid
            for n in args.grids:
                solved = []
                starts = (("direct", ci), ("chained", previous)) if n <= args.direct_max else (("chained-feasible", previous),)
                if a != 0.0:  # the same grid's uniform optimum as a feasible start: does it survive this mesh?
                    starts += (("from-uniform", uniform.get(n)),)
                for protocol, src in starts:
                    if src is None:
                        continue
                    suffix = "_nc" if args.no_clearance else ""
                    g = cached_gait(store / f"{tag}_g{a:g}_hyb{n}_{protocol}{suffix}.npz",
                                    lambda src=src, n=n, a=a, p=protocol: solve(src, n, a, p, not args.no_clearance))
                    rows.append(row(case, a, n, protocol, g))
                    print(json.dumps(rows[-1]), file=sys.stderr, flush=True)  # progress; the table is the report
                    solved.append(g)
                converged = [g for g in solved if g.is_optimal()]
                previous = min(converged, key=lambda g: g.cost_of_transport) if converged else None
                if a == 0.0:
                    uniform[n] = previous
    cols = ["case", "mesh", "N_h", "start", "status", "iterations", "c_et", "v*", "d_s/l", "v error first", "v error last",
            "v error interior", "v error max", "q error max", "clearance gap mm"]
    print(markdown_table(cols, [[f"{r[c]:.4g}" if isinstance(r[c], float) else r[c] for c in cols] for r in rows]))
    return 0


if __name__ == "__main__":
    from _report import report  # the script's folder, benchmarks/, is sys.path[0]

    with report("hybrid_mesh_no_clearance" if "--no-clearance" in sys.argv else "hybrid_mesh"):
        code = main()
    raise SystemExit(code)
