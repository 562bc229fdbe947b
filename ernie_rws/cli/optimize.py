"""``ernie-rws optimize``: one energy-optimal gait, printed and saved."""

from __future__ import annotations

import json
import sys

from ..config import ProblemConfig
from ..result import GaitResult, load_gait, save_gait
from ..robot import ROBOT_KINDS


def add_problem_arguments(p) -> None:
    """The robot and constraint options shared by ``optimize`` and ``sweep``."""
    p.add_argument("--robot", choices=ROBOT_KINDS, default="wheel", help="robot variant (default: wheel)")
    p.add_argument("--wheel-mass", type=float, default=10.0, metavar="KG", help="added mass of the wheel or point mass [kg] (default 10)")
    p.add_argument("--regen", type=float, default=1.0, metavar="FRAC", help="regenerative efficiency of the wheel motor, eta_neg in [0, 1] (default 1)")
    p.add_argument("--knee-flex", type=float, default=15.0, metavar="DEG", help="minimum knee flexion [deg] (default 15)")
    p.add_argument("--no-clearance", action="store_true", help="drop the swing-foot clearance constraint (11)")
    p.add_argument("-N", "--waypoints", type=int, default=60, help="waypoints of the half step (default 60)")


def config_from_args(args, **overrides) -> ProblemConfig:
    fields = dict(robot=args.robot, added_mass=args.wheel_mass, eta_neg_wheel=args.regen, knee_flex=args.knee_flex,
                  clearance=not args.no_clearance, N=args.waypoints)
    fields.update(overrides)
    return ProblemConfig(**fields)


def register(sub) -> None:
    p = sub.add_parser("optimize", help="compute one energy-optimal gait")
    add_problem_arguments(p)
    fixed = p.add_mutually_exclusive_group()
    fixed.add_argument("--speed", type=float, metavar="FROUDE", help="fixed normalized speed v / sqrt(g l)")
    fixed.add_argument("--step-length", type=float, metavar="L_OVER_LEG", help="fixed normalized step length d_s / l")
    p.add_argument("--seed", metavar="FILE", help="warm start from a gait file")
    p.add_argument("--out", metavar="FILE.npz", help="write the gait file here")
    p.add_argument("--json", action="store_true", help="print one JSON summary as the last line")
    p.set_defaults(run=run)


def format_summary(result: GaitResult) -> str:
    s = result.summary()
    verdict = "OPTIMAL" if result.is_optimal() else "NOT CONVERGED (not an optimum)"
    lines = [
        f"{verdict}: {s['status']} after {s['iterations']} IPOPT iterations in {s['solve_time_s']:.1f} s",
        f"  robot {s['robot']} (+{s['added_mass']:g} kg), total mass {s['total_mass']:.1f} kg, seed {s['seed'] or 'built-in'}",
        f"  cost of transport c_et  {s['cost_of_transport']:.5f}   (smoothed eta: {s['cost_of_transport_smooth']:.5f})",
        f"  normalized speed        {s['speed']:.4f}",
        f"  normalized step length  {s['step_length']:.4f}   ({s['step_length_m']:.3f} m, h = {1000 * s['h']:.2f} ms)",
        f"  energy per half step    {s['energy']:.3f} J   ("
        + ", ".join(f"{k} {v:.2f}" for k, v in s["energy_per_motor"].items()) + ")",
        f"  complementarity residual {s['complementarity_residual']:.2e}, largest constraint violation {s['max_constraint_violation']:.2e}",
    ]
    return "\n".join(lines)


def run(args) -> int:
    from ..solve import solve_gait

    overrides = {}
    if args.speed is not None or args.step_length is not None:
        overrides = dict(speed=args.speed, step_length=args.step_length)
    else:
        overrides = dict(speed=None, step_length=None)  # both free: the optimal gait
    config = config_from_args(args, **overrides)
    seed = load_gait(args.seed) if args.seed else None
    print(f"optimizing: {config.robot}, speed {config.speed}, step length {config.step_length}, knee flexion >= {config.knee_flex:g} deg, "
          f"clearance {'on' if config.clearance else 'off'}, N = {config.N}", file=sys.stderr, flush=True)
    result = solve_gait(config, seed, progress=lambda st: print(
        f"  stage eps={st.eps:.0e}: {st.status}, {st.iterations} iterations, {st.seconds:.1f} s, c_et {st.cost_of_transport:.5f}",
        file=sys.stderr, flush=True))
    print(format_summary(result))
    if args.out:
        path = save_gait(result, args.out)
        print(f"gait saved to {path}" + ("" if result.is_optimal() else " (marked unsuccessful)"))
    if args.json:
        print(json.dumps(result.summary()))
    return 0 if result.is_optimal() else 1
