"""``ernie-rws plot``: the figures of a gait file as PNGs."""

from __future__ import annotations

from ..result import load_gait


def register(sub) -> None:
    p = sub.add_parser("plot", help="write a gait's figures (gait.png, contacts.png, power.png)")
    p.add_argument("gait", metavar="GAIT.npz", help="gait file")
    p.add_argument("--out", default=".", metavar="DIR", help="output folder (default: the current one)")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..plots import write_figures

    for path in write_figures(load_gait(args.gait), args.out).values():
        print(f"wrote {path}")
    return 0
