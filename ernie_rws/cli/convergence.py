"""``ernie-rws convergence``: c_et and the wheel's reduction of the headline gaits at N = 30 ... 240, both rate rules."""

from __future__ import annotations


def register(sub) -> None:
    p = sub.add_parser("convergence", help="grid convergence of the headline configurations (N = 30, 60, 120, 240)")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for store/, convergence.md and convergence.png")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: one per CPU)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="a Dask scheduler address instead of local workers")
    p.add_argument("--quick", action="store_true", help="N = 20 and 30 only (CI)")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..studies.reproduce import run_convergence

    path = run_convergence(args.out, workers=args.workers, scheduler=args.scheduler, quick=args.quick)
    print(path.read_text())
    print(f"written: {path} and {path.with_suffix('.png')}")
    return 0
