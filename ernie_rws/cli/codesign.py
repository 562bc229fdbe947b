"""``ernie-rws codesign``: the wheel (gear ratio, mass, radius) minimising c_et jointly with the gait, at a wheel
optimum's problem (the limits follow the motor's gear ratio)."""

from __future__ import annotations

import json

from ..result import load_gait, save_gait

# ernie_rws.studies.design.codesign.DESIGN_PARAMETERS and DESIGN_BOUNDS (the CLI starts without the solver)
DESIGN = {"wheel_motor_ratio": (10.0, 400.0), "added_mass": (0.5, 20.0), "wheel_radius": (0.05, 0.3)}


def register(sub) -> None:
    p = sub.add_parser("codesign", help="the wheel (gear ratio, mass, radius) that minimises c_et, jointly with the gait")
    p.add_argument("gait", metavar="GAIT.npz", help="a wheel optimum's gait file (saved with IPOPT's multipliers)")
    p.add_argument("--parameters", nargs="+", choices=tuple(DESIGN), default=["wheel_motor_ratio"], metavar="NAME",
                   help=f"what to choose, of {', '.join(DESIGN)} (default: the gear ratio alone); several: rounds of "
                        "one-parameter searches until a round gains less than 1e-4 of c_et")
    p.add_argument("--bounds", nargs=2, type=float, metavar=("LOW", "HIGH"),
                   help="range of the gear ratio searched (default 10 400; with one parameter: its range, defaults "
                        + ", ".join(f"{k} {lo:g}-{hi:g}" for k, (lo, hi) in DESIGN.items()) + ")")
    p.add_argument("--compare", action="store_true",
                   help="also solve the point mass of the design's mass (from the built-in seed and from the design's gait "
                        "with the wheel dropped, the cheaper kept) and print the wheel's reduction")
    p.add_argument("--hybrid", type=int, nargs="?", const=20, default=None, metavar="N_H",
                   help="also re-solve the design's optimum (and with --compare its point mass) on the hybrid "
                        "transcription, N_H intervals (default 20): physically consistent gaits at the design found")
    p.add_argument("--out", metavar="FILE.npz", help="write the optimum at the best design here")
    p.add_argument("--json", action="store_true", help="print one JSON summary as the last line")
    p.set_defaults(run=run)


def _print_point(p) -> None:
    print(f"  {p.parameter} {p.value:10.4f}: {p.status}, c_et {p.cost_of_transport:.6f}, d c_et / d ln p {p.slope:+.3e} "
          f"({p.iterations} iterations, {p.cpu_seconds:.1f} s CPU)", flush=True)


def run(args) -> int:
    from ..errors import ConfigError
    from ..studies.design.codesign import MAX_ROUNDS, optimal_wheel

    result = load_gait(args.gait)
    bounds = None
    if args.bounds is not None:
        if len(args.parameters) != 1:
            raise ConfigError("--bounds", args.bounds, "a range for one parameter (with several, each keeps its default range)")
        bounds = {args.parameters[0]: tuple(args.bounds)}
    single = len(args.parameters) == 1  # one search; several: rounds until one gains less than 1e-4
    design = optimal_wheel(result, tuple(args.parameters), bounds, rounds=1 if single else MAX_ROUNDS, progress=_print_point)
    ok = design.searches[-1].bracketed if single else design.converged
    best = design.result
    values = ", ".join(f"{k} {v:.4g}" for k, v in design.values.items())
    bounded = (f"; on the searched range's bound: {', '.join(design.on_bounds)} (there the range decides, not the robot)"
               if design.on_bounds else "")
    if single:
        rounds = "bracketed" if ok else "NOT bracketed: at a bound or a failed solve"
    else:
        rounds = "converged" if ok else "NOT converged: the last round still improved c_et by over 1e-4"
    print(f"best design {values}: c_et {best.cost_of_transport:.6f} (from {result.cost_of_transport:.6f}; {rounds}{bounded})")
    summary = {"design": design.values, "cost_of_transport": best.cost_of_transport, "converged": ok,
               "on_bounds": list(design.on_bounds),
               "points": [[p.parameter, p.value, p.cost_of_transport, p.slope] for s in design.searches for p in s.points]}
    if args.compare:
        from ..studies.design.codesign import point_mass_of

        pm = point_mass_of(best)
        if pm.success:
            reduction = 100.0 * (1.0 - best.cost_of_transport / pm.cost_of_transport)
            print(f"point mass of {best.config.added_mass:.4g} kg: c_et {pm.cost_of_transport:.6f}; the wheel's reduction {reduction:.2f} %")
            summary["point_mass_cost_of_transport"], summary["reduction_percent"] = pm.cost_of_transport, reduction
        else:
            print(f"point mass of {best.config.added_mass:.4g} kg: not converged ({pm.status}); no reduction")
    if args.hybrid is not None:
        from ..studies.design.codesign import hybrid_design

        wheel_h, pm_h = hybrid_design(best, pm if args.compare and pm.success else None, args.hybrid)
        state = "converged" if wheel_h.success else f"NOT converged ({wheel_h.status})"
        print(f"on the hybrid transcription (N_h {args.hybrid}): the design's wheel {state}, c_et {wheel_h.cost_of_transport:.6f}")
        summary["hybrid"] = {"intervals": args.hybrid, "converged": bool(wheel_h.success),
                             "cost_of_transport": wheel_h.cost_of_transport}
        if pm_h is not None:
            if pm_h.success and wheel_h.success:
                reduction = 100.0 * (1.0 - wheel_h.cost_of_transport / pm_h.cost_of_transport)
                print(f"  its point mass: c_et {pm_h.cost_of_transport:.6f}; the wheel's reduction {reduction:.2f} %")
                summary["hybrid"].update(point_mass_cost_of_transport=pm_h.cost_of_transport, reduction_percent=reduction)
            else:
                print(f"  its point mass: {'converged' if pm_h.success else 'NOT converged (' + pm_h.status + ')'}; no reduction")
        ok = ok and bool(wheel_h.success)
    if args.out:
        print(f"gait saved to {save_gait(best, args.out)}")
    if args.json:
        print(json.dumps(summary))
    return 0 if ok else 1
