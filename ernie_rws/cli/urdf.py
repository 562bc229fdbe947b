"""``ernie-rws urdf``: write the URDF of a robot variant."""

from __future__ import annotations

import sys

from ..robot import ROBOT_KINDS, WHEEL, WHEEL_RADIUS, robot_urdf


def register(sub) -> None:
    p = sub.add_parser("urdf", help="write the URDF of a robot variant")
    p.add_argument("--robot", choices=ROBOT_KINDS, default=None, help="variant (default: wheel if --wheel-mass is given, else base)")
    p.add_argument("--wheel-mass", type=float, default=None, help="added mass of the wheel or point mass [kg] (default 10)")
    p.add_argument("--wheel-radius", type=float, default=WHEEL_RADIUS, help="wheel radius [m] (default 0.10)")
    p.add_argument("-o", "--out", default="-", help="output file (default: stdout)")
    p.set_defaults(run=run)


def run(args) -> int:
    kind = args.robot or (WHEEL if args.wheel_mass is not None else "base")
    mass = 10.0 if args.wheel_mass is None else args.wheel_mass
    text = robot_urdf(kind, mass, args.wheel_radius)
    if args.out == "-":
        sys.stdout.write(text)
    else:
        with open(args.out, "w") as fh:
            fh.write(text)
        print(f"wrote {args.out} ({kind}, {mass:g} kg)" if kind != "base" else f"wrote {args.out} (base)")
    return 0
