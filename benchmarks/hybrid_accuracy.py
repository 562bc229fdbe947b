"""Benchmark: the hybrid transcription's accuracy and grid convergence against the contact-implicit one.

For the four 10 kg cases (point mass; wheel with eta_neg 0, 0.5, 1) at the optimal gait and at v* 0.18:
the contact-implicit optimum on N = 60 waypoints (the paper's grid), then refine_gait on N_h
Hermite-Simpson intervals, each grid seeded from the previous one. Per gait it prints c_et, the forward
integration of its torques (ernie_rws.verify.integrate: the largest local error over the intervals, the same
without the first two and the last), the stance foot's pin (drift, speed), the energy lost at touchdown and the
motors' positive work as the dynamics do it and as the trapezoid rule books it (ernie_rws.verify.touchdown).

    python benchmarks/hybrid_accuracy.py [--grids 10 20 40 80] [--cases point-mass wheel-1] [--store DIR]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from ernie_rws.config import ProblemConfig
from ernie_rws.result import cached_gait
from ernie_rws.solve import refine_gait, solve_gait
from ernie_rws.studies.reporting.markdown import markdown_table
from ernie_rws.verify import booked_work, integrate_gait, stance_pin, touchdown_energy

CASES = {
    "point-mass": dict(robot="point-mass", added_mass=10.0),
    "wheel-0": dict(robot="wheel", added_mass=10.0, eta_neg_wheel=0.0),
    "wheel-0.5": dict(robot="wheel", added_mass=10.0, eta_neg_wheel=0.5),
    "wheel-1": dict(robot="wheel", added_mass=10.0, eta_neg_wheel=1.0),
}
SPEEDS = {"optimal": None, "v*0.18": 0.18, "d_s/l1.0": None}  # the last fixes the step length instead
STEPS = {"d_s/l1.0": 1.0}


def row(label, g, check, seconds) -> dict:
    r = {"gait": label, "converged": g.is_optimal(), "iterations": g.iterations, "c_et": g.cost_of_transport,
         "v*": g.speed, "d_s/l": g.step_length_normalized, "solve s": g.solve_time, **check.summary()}
    r["interior v error"] = float(check.interval_v_errors[2:-1].max())
    r["interior q error"] = float(check.interval_q_errors[2:-1].max())
    r["interval_q_error_max"] = float(check.interval_q_errors.max())
    pinned = stance_pin(g)
    r["stance drift"], r["foot speed"] = float(pinned["drift"].max()), float(pinned["speed"].max())
    touchdown, work = touchdown_energy(g), booked_work(g)
    r["touchdown lost J"], r["touchdown motor work J"] = touchdown["lost"], touchdown["motor_work"]
    r["positive work J"] = work["dynamics_positive"]
    r["trapezoid books J"] = work.get("trapezoid_positive", float("nan"))
    return r


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grids", type=int, nargs="+", default=[10, 20, 40, 80])
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--speeds", nargs="+", default=list(SPEEDS), choices=list(SPEEDS))
    ap.add_argument("--store", default="hybrid-accuracy", help="folder for the gait files (re-running resumes)")
    ap.add_argument("--amplification", action="store_true")
    args = ap.parse_args(argv)
    store = Path(args.store)
    store.mkdir(parents=True, exist_ok=True)
    rows = []
    for speed in args.speeds:
        for case in args.cases:
            cfg = ProblemConfig(speed=SPEEDS[speed], step_length=STEPS.get(speed), **CASES[case])
            t0 = time.perf_counter()
            tag = speed.replace("/", "")
            ci = cached_gait(store / f"{case}_{tag}_ci60.npz", lambda cfg=cfg: solve_gait(cfg, wait=True))
            rows.append(row(f"{case} {speed} contact-implicit N=60", ci, integrate_gait(ci, args.amplification), time.perf_counter() - t0))
            print(json.dumps(rows[-1]), file=sys.stderr, flush=True)  # progress; the table is the report
            src = ci
            for n in args.grids:
                t0 = time.perf_counter()
                g = cached_gait(store / f"{case}_{tag}_hyb{n}.npz", lambda n=n, src=src: refine_gait(src, n, wait=True))
                rows.append(row(f"{case} {speed} hybrid N_h={n}", g, integrate_gait(g, args.amplification), time.perf_counter() - t0))
                print(json.dumps(rows[-1]), file=sys.stderr, flush=True)  # progress; the table is the report
                if g.is_optimal():
                    src = g
    cols = ["gait", "converged", "iterations", "c_et", "v*", "d_s/l", "interval_v_error_max", "interval_q_error_max",
            "interior v error", "interior q error", "stance drift", "foot speed", "touchdown lost J", "touchdown motor work J",
            "positive work J", "trapezoid books J", "solve s"]
    print(markdown_table(cols, [[f"{r[c]:.3g}" if isinstance(r[c], float) else r[c] for c in cols] for r in rows]))
    return 0


if __name__ == "__main__":
    from _report import report  # the script's folder, benchmarks/, is sys.path[0]

    with report("hybrid_accuracy"):
        code = main()
    raise SystemExit(code)
