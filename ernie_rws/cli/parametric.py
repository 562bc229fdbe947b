"""``ernie-rws parametric``: d c_et / d (wheel mass, wheel gear ratio, R_a / k_t^2, wheel radius) at a gait file's optimum."""

from __future__ import annotations

import json

from ..result import load_gait

# ernie_rws.studies.design.parametric.ALL_PARAMETERS (the CLI starts without the solver)
PARAMETERS = ("added_mass", "wheel_reduction", "ra_over_kt2", "wheel_motor_ratio", "wheel_radius")


def register(sub) -> None:
    p = sub.add_parser("parametric", help="parametric sensitivities of an optimum's c_et, from the NLP's multipliers")
    p.add_argument("gait", metavar="GAIT.npz", help="an optimum's gait file (saved with IPOPT's multipliers, as optimize --out does)")
    p.add_argument("--parameters", nargs="+", choices=PARAMETERS, metavar="NAME",
                   help=f"of {', '.join(PARAMETERS)} (default: the first three the robot has; wheel_motor_ratio: "
                        "the wheel's gear ratio with its torque and rate limits following the motor; wheel_radius: the radius of "
                        "the wheel's mass, its axle inertia m r^2)")
    p.add_argument("--check", action="store_true", help="also a central finite difference of re-solved optima (two solves each)")
    p.add_argument("--json", action="store_true", help="print one JSON line per parameter")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..studies.design.parametric import UNITS, finite_difference, parametric_sensitivities

    result = load_gait(args.gait)
    sens = parametric_sensitivities(result, args.parameters)
    print(f"{result.config.robot}, {result.config.extra_mass:g} kg, c_et {result.cost_of_transport:.6f}")
    for name, s in sens.items():
        row = {"parameter": name, "value": s.value, "derivative": s.derivative, "elasticity": s.elasticity}
        text = f"  d c_et / d {name} = {s.derivative:+.6e} per {UNITS[name]} at {s.value:g} (elasticity {s.elasticity:+.4f})"
        if args.check:
            fd = finite_difference(result, name)
            row.update(finite_difference=fd.derivative, step=fd.step, statuses=list(fd.statuses))
            text += f"; central difference {fd.derivative:+.6e} (step {fd.step:g}, relative difference {fd.derivative / s.derivative - 1:+.1e})"
        print(json.dumps(row) if args.json else text)
    return 0
