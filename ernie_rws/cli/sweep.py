"""``ernie-rws sweep``: one case swept along one axis with continuation, into a results store."""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from .optimize import add_problem_arguments, config_from_args


def register(sub) -> None:
    p = sub.add_parser("sweep", help="solve one case along one axis into a results store (re-running resumes)")
    from ..studies.study import AXES

    p.add_argument("--axis", choices=AXES, required=True,
                   help="speed: normalized speed; step-length: normalized step length; mass-ratio: body-to-leg mass "
                        "ratio (a point mass at the hip, --robot ignored); wheel-mass: added mass [kg]")
    p.add_argument("--start", type=float, required=True, help="first value along the axis")
    p.add_argument("--stop", type=float, required=True, help="last value along the axis")
    p.add_argument("--num", type=int, required=True, help="number of values, start and stop included")
    add_problem_arguments(p)
    fixed = p.add_mutually_exclusive_group()
    fixed.add_argument("--speed", type=float, metavar="FROUDE",
                       help="fixed normalized speed (axes mass-ratio, wheel-mass; default: speed and step free)")
    fixed.add_argument("--step-length", type=float, metavar="L_OVER_LEG", help="fixed normalized step length (idem)")
    p.add_argument("--store", required=True, metavar="DIR", help="results store folder (created if needed)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N", help="local worker processes")
    where.add_argument("--scheduler", metavar="ADDR", help="Dask scheduler address, e.g. tcp://host:8786")
    p.add_argument("--solver", metavar="MODULE:FUNCTION",
                   help="the optimiser, a top-level function solve(config, seed=None) -> GaitResult importable on every "
                        "worker (default: ernie_rws.solve:solve_gait)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


def solver_from_arg(value: str | None):
    """The function a ``--solver MODULE:FUNCTION`` names, or None for the default optimiser."""
    import importlib

    if value is None:
        return None
    allowed = "MODULE:FUNCTION naming an importable top-level function solve(config, seed=None) -> GaitResult"
    module_name, _, name = value.partition(":")
    if not module_name or not name:
        raise ConfigError("--solver", value, allowed)
    try:
        function = getattr(importlib.import_module(module_name), name)
    except (ImportError, AttributeError) as exc:
        raise ConfigError("--solver", value, f"{allowed} ({type(exc).__name__}: {exc})") from None
    if not callable(function):
        raise ConfigError("--solver", value, allowed)
    return function


def sweep_study(args):
    """The one-case :class:`~ernie_rws.studies.study.Study` the arguments describe."""
    from ..studies.study import Case, Study

    if not (isinstance(args.num, int) and args.num >= 1):
        raise ConfigError("--num", args.num, "a number of axis values >= 1")
    for name in ("speed", "step_length"):
        if getattr(args, name) is not None and args.axis in ("speed", "step-length"):
            raise ConfigError(f"--{name.replace('_', '-')}", getattr(args, name),
                              f"no fixed speed or step length with --axis {args.axis} (the axis sets one, the other is free)")
    config = config_from_args(args, speed=args.speed, step_length=args.step_length)
    values = tuple(float(round(x, 6)) for x in np.linspace(args.start, args.stop, args.num))
    label = config.robot if args.axis != "mass-ratio" else "point-mass"
    return Study("sweep", args.axis, values, (Case(label, config),), f"{label} along {args.axis}")


def run(args) -> int:
    from ..studies.execution.continuation import continuation_chain
    from ..studies.execution.runner import ChainError, run_chains
    from ..studies.reporting.markdown import markdown_table
    from ..studies.storage.readback import study_points
    from ..studies.storage.store import ResultStore

    study = sweep_study(args)
    solve = solver_from_arg(args.solver)
    store = ResultStore(args.store)
    report = run_chains(study.chains(), store, solve=solve, solve_chain=continuation_chain, workers=args.workers,
                        scheduler=args.scheduler, progress=not args.no_progress, raise_on_error=False)
    (points,) = study_points(store, study).values()
    rows = []
    for p in points:
        if p.solved:
            rows.append([f"{p.value:g}", p.status, f"{p.cost:.5f}", f"{p.speed:.4f}", f"{p.step_length:.4f}", p.seed, p.attempts])
        else:
            rows.append([f"{p.value:g}", p.status or p.state, p.state, "", "", "", p.attempts])
    print(markdown_table([args.axis, "status", "c_et", "v*", "d_s/l", "seed kept", "attempts"], rows))
    print(f"{report.n_solved} solved and {report.n_infeasible} infeasible in this run, {report.n_done_before} done before, "
          f"{report.elapsed:.0f} s; store {store.root}")
    if report.errors or not report.complete:
        raise ChainError(report)  # exit status 2, saying how many points are missing
    return 0
