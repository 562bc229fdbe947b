"""``ernie-rws optimize``: one energy-optimal gait, printed and saved."""

from __future__ import annotations

import json
import sys

from .. import codegen
from ..config import ENERGY_MODELS, MOTOR_ROTOR_INERTIA, RATE_RULES, TRANSCRIPTIONS, ProblemConfig, TranscriptionKind
from ..errors import ConfigError
from ..result import load_gait, save_gait
from ..robot import ROBOT_KINDS

DEFAULT_INTERVALS = 20  # ernie_rws.transcription.hybrid.DEFAULT_INTERVALS (not imported here: the CLI starts without the solver)

_DEFAULT = ProblemConfig()  # the CLI's defaults are the configuration's


def add_problem_arguments(p) -> None:
    """The robot and constraint options shared by ``optimize`` and ``sweep``."""
    p.add_argument("--robot", choices=ROBOT_KINDS, default=_DEFAULT.robot, help=f"robot variant (default: {_DEFAULT.robot})")
    p.add_argument("--wheel-mass", type=float, default=_DEFAULT.added_mass, metavar="KG",
                   help=f"added mass of the wheel or point mass [kg] (default {_DEFAULT.added_mass:g})")
    p.add_argument("--regen", type=float, default=_DEFAULT.eta_neg_wheel, metavar="FRAC",
                   help=f"regenerative efficiency of the wheel motor, eta_neg in [0, 1] (default {_DEFAULT.eta_neg_wheel:g})")
    p.add_argument("--knee-flex", type=float, default=_DEFAULT.knee_flex, metavar="DEG",
                   help=f"minimum knee flexion [deg] (default {_DEFAULT.knee_flex:g})")
    p.add_argument("--no-clearance", action="store_true", help="drop the swing-foot clearance constraint (11)")
    p.add_argument("-N", "--waypoints", type=int, default=_DEFAULT.N, help=f"waypoints of the half step (default {_DEFAULT.N})")
    p.add_argument("--energy", choices=ENERGY_MODELS, default=_DEFAULT.energy,
                   help=f"how eq. (13) enters the NLP: the exact split or the paper's blend (default {_DEFAULT.energy})")
    p.add_argument("--rate-rule", choices=RATE_RULES, default=_DEFAULT.rate_rule,
                   help=f"motor rate of eq. (14) to optimise under (default {_DEFAULT.rate_rule}; both are reported)")
    p.add_argument("--rotor-inertia", type=float, default=_DEFAULT.rotor_inertia, metavar="KG_M2",
                   help="rotor inertia of every motor [kg m^2], reflected onto its joint as J N_r^2 (default 0: the paper's "
                        f"model; an RE 40's rotor, from memory: {MOTOR_ROTOR_INERTIA:g})")


def config_from_args(args, **overrides) -> ProblemConfig:
    fields = dict(robot=args.robot, added_mass=args.wheel_mass, eta_neg_wheel=args.regen, knee_flex=args.knee_flex,
                  clearance=not args.no_clearance, N=args.waypoints, energy=args.energy, rate_rule=args.rate_rule,
                  rotor_inertia=args.rotor_inertia)
    fields.update(overrides)
    return ProblemConfig(**fields)


def register(sub) -> None:
    p = sub.add_parser("optimize", help="compute one energy-optimal gait")
    add_problem_arguments(p)
    fixed = p.add_mutually_exclusive_group()
    fixed.add_argument("--speed", type=float, metavar="FROUDE", help="fixed normalized speed v / sqrt(g l)")
    fixed.add_argument("--step-length", type=float, metavar="L_OVER_LEG", help="fixed normalized step length d_s / l")
    p.add_argument("--transcription", choices=TRANSCRIPTIONS, default="contact-implicit",
                   help="contact-implicit (the paper's; default) or hybrid (physically consistent: the contact-implicit "
                        "optimum, or the --seed gait, refined on --intervals Hermite-Simpson intervals and a rigid impact)")
    p.add_argument("--intervals", type=int, default=DEFAULT_INTERVALS, metavar="N_H",
                   help=f"collocation intervals of the hybrid transcription (default {DEFAULT_INTERVALS})")
    p.add_argument("--double-support", default="auto", metavar="N_D",
                   help="hybrid only: intervals of a double-support phase after the touchdown; 0 for none; 'auto' (default) "
                        "takes the seed's phase sequence (the contact-implicit optimum's)")
    p.add_argument("--seed", metavar="FILE", help="warm start from a gait file")
    p.add_argument("--out", metavar="FILE.npz", help="write the gait file here")
    p.add_argument("--json", action="store_true", help="print one JSON summary as the last line")
    p.set_defaults(run=run)


def _double_support(text: str) -> int | None:
    """``--double-support``: None for 'auto', else a whole number >= 0 (a clear error naming the option otherwise)."""
    if text == "auto":
        return None
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise ConfigError("--double-support", text, "'auto' or a whole number of collocation intervals >= 0")
    return value


def _progress(st) -> None:
    print(f"  stage eps={st.eps:.0e}: {st.status}, {st.iterations} iterations, {st.seconds:.1f} s, c_et {st.cost_of_transport:.5f}",
          file=sys.stderr, flush=True)


def run(args) -> int:
    from ..solve import hybrid_config, solve_gait, source_double_support

    overrides = {}
    if args.speed is not None or args.step_length is not None:
        overrides = dict(speed=args.speed, step_length=args.step_length)
    else:
        overrides = dict(speed=None, step_length=None)  # both free: the optimal gait
    config = config_from_args(args, **overrides)
    seed = load_gait(args.seed) if args.seed else None
    print(f"optimizing: {config.robot}, speed {config.speed}, step length {config.step_length}, knee flexion >= {config.knee_flex:g} deg, "
          f"clearance {'on' if config.clearance else 'off'}, N = {config.N}", file=sys.stderr, flush=True)
    hybrid = TranscriptionKind(args.transcription) is TranscriptionKind.HYBRID
    double = _double_support(args.double_support) if hybrid else 0
    if hybrid and seed is None:  # seeded by the contact-implicit optimum
        seed = solve_gait(config, progress=_progress)
        print(f"contact-implicit optimum: {'OPTIMAL' if seed.is_optimal() else 'NOT CONVERGED'}, c_et {seed.cost_of_transport:.5f}; "
              f"refining on {args.intervals} Hermite-Simpson intervals", file=sys.stderr, flush=True)
    target = hybrid_config(config, args.intervals, double_support=source_double_support(seed) if double is None else double) if hybrid else config
    result = solve_gait(target, seed, progress=_progress)
    print(result)
    if args.out:
        path = save_gait(result, args.out)
        print(f"gait saved to {path}" + ("" if result.is_optimal() else " (marked unsuccessful)"))
    if args.json:
        print(json.dumps(result.summary()))
    codegen.finish_background()  # the next run of this problem finds its library in the cache
    return 0 if result.is_optimal() else 1
