"""Figs. 5 and 8 on the hybrid transcription: c_et over speed of the point mass and the wheels of one
mass (--mass, 10 kg by default), and the wheels' reduction, contact-implicit (N = 60) beside hybrid
(refine_gait, N_h intervals).

Each speed's contact-implicit optimum is seeded from the previous speed's (continuation), and refined;
the gait files go to --store (re-running resumes).

    python benchmarks/hybrid_speed_sweep.py [--speeds 0.10 0.14 0.18 0.22 0.26] [--regen 1] [--mass 10] [--intervals 20] [--store DIR]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ernie_rws.config import ProblemConfig
from ernie_rws.refine import refine_gait
from ernie_rws.result import cached_gait
from ernie_rws.solve import solve_gait


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speeds", type=float, nargs="+", default=[0.10, 0.14, 0.18, 0.22, 0.26])
    ap.add_argument("--regen", type=float, nargs="+", default=[1.0], help="the wheels' eta_neg")
    ap.add_argument("--mass", type=float, default=10.0, help="the wheel's and the point mass's mass [kg]")
    ap.add_argument("--intervals", type=int, default=20)
    ap.add_argument("--store", default="hybrid-speed-sweep")
    args = ap.parse_args(argv)
    store = Path(args.store)
    store.mkdir(parents=True, exist_ok=True)
    cases = {"point mass": dict(robot="point-mass", added_mass=args.mass)}
    cases.update({f"wheel eta_neg {r:g}": dict(robot="wheel", added_mass=args.mass, eta_neg_wheel=r) for r in args.regen})
    table: dict[tuple[str, float], tuple] = {}
    for name, fields in cases.items():
        prev = None
        for v in args.speeds:
            tag = f"{name.replace(' ', '_')}_m{args.mass:g}_v{v:.2f}"
            ci = cached_gait(store / f"{tag}_ci.npz", lambda v=v, prev=prev, fields=fields: solve_gait(ProblemConfig(speed=v, **fields), prev, wait=True))
            hy = cached_gait(store / f"{tag}_hyb{args.intervals}.npz", lambda ci=ci: refine_gait(ci, args.intervals, wait=True))
            table[name, v] = (ci, hy)
            print(f"{name} v* {v:.2f}: contact-implicit {ci.cost_of_transport:.5f} ({ci.status}), "
                  f"hybrid {hy.cost_of_transport:.5f} ({hy.status})", flush=True)
            prev = ci if ci.is_optimal() else prev
    print("\n| v* | " + " | ".join(f"{n}: CI / hybrid" for n in cases) + " | " +
          " | ".join(f"reduction {n}: CI / hybrid" for n in list(cases)[1:]) + " |")
    print("|---|" + "---|" * (2 * len(cases) - 1))
    for v in args.speeds:
        cells = []
        for n in cases:
            ci, hy = table[n, v]
            cells.append(f"{ci.cost_of_transport:.5f} / {hy.cost_of_transport:.5f}" + ("" if ci.is_optimal() and hy.is_optimal() else " (not converged)"))
        base_ci, base_hy = table["point mass", v]
        for n in list(cases)[1:]:
            ci, hy = table[n, v]
            cells.append(f"{100 * (1 - ci.cost_of_transport / base_ci.cost_of_transport):.1f} % / "
                         f"{100 * (1 - hy.cost_of_transport / base_hy.cost_of_transport):.1f} %")
        print(f"| {v:.2f} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
