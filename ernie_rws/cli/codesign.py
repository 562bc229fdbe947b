"""``ernie-rws codesign``: the wheel gear ratio minimising c_et at a wheel optimum's problem (limits following the motor)."""

from __future__ import annotations

import json

from ..result import load_gait, save_gait


def register(sub) -> None:
    p = sub.add_parser("codesign", help="the wheel's gear ratio that minimises c_et, jointly with the gait")
    p.add_argument("gait", metavar="GAIT.npz", help="a wheel optimum's gait file (saved with IPOPT's multipliers)")
    p.add_argument("--bounds", nargs=2, type=float, default=(10.0, 400.0), metavar=("LOW", "HIGH"),
                   help="range of the gear ratio searched (default 10 400)")
    p.add_argument("--out", metavar="FILE.npz", help="write the optimum at the best ratio here")
    p.add_argument("--json", action="store_true", help="print one JSON summary as the last line")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..codesign import optimal_ratio

    result = load_gait(args.gait)
    search = optimal_ratio(result, tuple(args.bounds), progress=lambda p: print(
        f"  N_r {p.ratio:8.3f}: {p.status}, c_et {p.cost_of_transport:.6f}, d c_et / d ln N_r {p.slope:+.3e} "
        f"({p.iterations} iterations, {p.cpu_seconds:.1f} s CPU)", flush=True))
    best = search.best
    print(f"best N_r {best.ratio:.3f}: c_et {best.cost_of_transport:.6f} (from {result.cost_of_transport:.6f} at "
          f"{search.points[0].ratio:g}; {'bracketed' if search.bracketed else 'NOT bracketed: at a bound or a failed solve'})")
    if args.out and best.result is not None:
        print(f"gait saved to {save_gait(best.result, args.out)}")
    if args.json:
        print(json.dumps({"ratio": best.ratio, "cost_of_transport": best.cost_of_transport, "bracketed": search.bracketed,
                          "points": [[p.ratio, p.cost_of_transport, p.slope] for p in search.points]}))
    return 0 if search.bracketed else 1
