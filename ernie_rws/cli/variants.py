"""``ernie-rws variants``: load every robot variant and print its mass, DOF and frames."""

from __future__ import annotations

from ..model import build_model
from ..robot import ROBOT_KINDS


def describe_variants(mass: float = 10.0) -> str:
    lines = []
    for kind in ROBOT_KINDS:
        m = build_model(kind=kind, mass=mass)
        frames = [f.name for f in m.model.frames if f.name != "universe"]
        lines.append(f"{kind:<11} {m.description.name:<22} mass {m.total_mass:6.2f} kg  nq {m.model.nq}  nv {m.nv}  "
                     f"actuators {', '.join(m.actuator_names)}")
        lines.append(f"{'':<11} frames: {', '.join(frames)}")
    return "\n".join(lines)


def register(sub) -> None:
    p = sub.add_parser("variants", help="print every robot variant's mass, DOF and frames")
    p.add_argument("--wheel-mass", type=float, default=10.0, help="added mass [kg]")
    p.set_defaults(run=lambda args: print(describe_variants(args.wheel_mass)))
