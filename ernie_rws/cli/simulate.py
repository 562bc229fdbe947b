"""``ernie-rws simulate``: walk a gait file in MuJoCo under the feedback controller and measure it."""

from __future__ import annotations

import argparse
import json
import math
import sys

DISTURB_STEP = 10  # the half step whose section lays the first disturbed foothold (--rough, --step-height), or K/2


class _HelpAll(argparse.Action):
    """``--help-all``: the help with the experiment switches too (they are hidden from ``--help``)."""

    def __init__(self, option_strings, dest, hidden=None, **kwargs):
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kwargs)
        self.hidden = hidden if hidden is not None else {}

    def __call__(self, parser, namespace, values, option_string=None):
        for action in parser._actions:
            if action.dest in self.hidden:
                action.help = self.hidden[action.dest]
        parser.print_help()
        parser.exit()


def _experiment(p, hidden: dict, *flags, help: str, **kwargs) -> None:
    """An experiment switch of a finished study: shown by ``--help-all`` only."""
    action = p.add_argument(*flags, help=argparse.SUPPRESS, **kwargs)
    hidden[action.dest] = help


def register(sub) -> None:
    p = sub.add_parser("simulate", help="walk a gait in MuJoCo under the walking controller; speed, energy, effort, stability")
    p.add_argument("gait", metavar="GAIT.npz", nargs="*", help="an optimal gait file (several with --robustness)")
    p.add_argument("--steps", type=int, default=50, metavar="K", help="half steps to walk (default 50)")
    p.add_argument("--push", type=float, default=None, metavar="N_S",
                   help="a horizontal impulse at the hip [N s] (positive forwards) at mid-stance of half step 10 (or K/2)")
    p.add_argument("--html", default=None, metavar="OUT.html", help="write a playback of the simulated walk, the plan ghosted beside it")
    p.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    p.add_argument("--floquet", action="store_true", help="compute the Floquet multipliers of the stride map (slower)")
    p.add_argument("--report", default=None, metavar="DIR",
                   help="solve the issue's four gaits and write the report section stability.md and its figures into DIR")
    p.add_argument("--wheel-mode", choices=("plan", "phase", "balance"), default="phase",
                   help="the wheel robot's fifth row: follow the plan, phase-rate feedback (default), or balance")
    p.add_argument("--controller", choices=("hzd", "qp"), default="hzd",
                   help="the walking controller: the virtual constraints' computed torque (hzd, default) or the whole-body "
                        "QP that keeps the stance foot's force in its friction cone (qp; ernie_rws/simulate/qp.py)")
    p.add_argument("--rough", type=float, default=None, metavar="SIGMA_M",
                   help=f"rough terrain: every foothold from half step {DISTURB_STEP} (or K/2) on at a height from N(0, SIGMA_M) [m]")
    p.add_argument("--terrain-seed", type=int, default=0, metavar="K", help="the seed of --rough (default 0)")
    p.add_argument("--step-height", type=float, default=None, metavar="H_M",
                   help=f"a step in the ground [m] (negative: down) under the foothold that ends half step {DISTURB_STEP} (or K/2)")
    p.add_argument("--robustness", action="store_true",
                   help="the robustness sweeps of issue 18 (steps, pushes, rough terrain, model errors) for each GAIT and controller, "
                        "every trial into --store DIR (resumable); then the report section into DIR")
    p.add_argument("--store", default=None, metavar="DIR", help="the trial store of --robustness (and where its report goes)")
    p.add_argument("--grid", choices=("full", "reduced", "qp"), default=None,
                   help="--robustness: the grid (robustness.GRIDS): the issue's full grids (default), the earlier reduced run's "
                        "(REDUCED_PLAN), or the QP controller's committed run (QP_PLAN)")
    p.add_argument("--baseline", default=None, metavar="DIR",
                   help="--robustness: another trial store (the hzd controller's) whose trials on the same grid points the "
                        "report compares with")
    p.add_argument("--kinds", default=None, metavar="K1,K2", help="--robustness: only these disturbance kinds")
    p.add_argument("--workers", type=int, default=1, metavar="N", help="--robustness: trials in N processes")
    p.add_argument("--time-limit", type=float, default=None, metavar="S",
                   help="--robustness: submit no new trial after S seconds (a re-run continues)")
    hidden: dict = {}
    p.add_argument("--help-all", action=_HelpAll, hidden=hidden, help="this help with the experiment switches of finished studies")
    _experiment(p, hidden, "--reduced", action="store_true",
                help="--robustness on the reduced grid of the committed run (REDUCED_PLAN) instead of the issue's full grids")
    _experiment(p, hidden, "--no-foot-falls", action="store_true",
                help="--robustness: stance-foot slip and lift-off are not falls (the diagnostic; use another --store)")
    _experiment(p, hidden, "--contact", choices=("pinned", "landing", "cone"), default="pinned",
                help="the hzd controller's contact law (ControllerGains.contact): the pinned foot (default), the landing law "
                     "(the foot force kept in a friction cone and a free landing foot driven back for 50 ms after each "
                     "touchdown), or the cone everywhere; --robustness: use another --store per law")
    _experiment(p, hidden, "--beyond", choices=("continue", "linear"), default="continue",
                help="the reference past the plan's phase range (ControllerGains.beyond): the stance leg held and the swing "
                     "leg reaching for the ground, no knee past its stop (default), or the earlier end-tangent extrapolation")
    _experiment(p, hidden, "--swing", choices=("sensed", "blind"), default="sensed",
                help="the swing path (ControllerGains.swing): shifted up to a raised foothold the controller is told of, "
                     "as by a height sensor (default), or the plan's flat-ground path")
    _experiment(p, hidden, "--floquet-dir", default=None, metavar="DIR",
                help="--robustness: also the Floquet multipliers of every case, by Newton and central differences "
                     "(DIR/floquet.json) and by least-squares fits of the stride map (DIR/floquet_fit.json)")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..errors import ConfigError
    from ..result import load_gait
    from ..simulate.measure import simulate_gait  # the sim extra: a missing one is named before any other check

    if args.robustness:
        return _robustness(args)
    if args.report is not None:
        from ..simulate.stability_report import write_stability_report

        print(f"wrote {write_stability_report(args.report)}")
        return 0
    if len(args.gait) != 1:
        raise ConfigError("GAIT.npz", args.gait, "one gait file (or --report DIR, or --robustness with several)")
    args.gait = args.gait[0]
    if not (isinstance(args.steps, int) and args.steps >= 1):
        raise ConfigError("--steps", args.steps, "an integer number of half steps >= 1")
    gait = load_gait(args.gait)
    reasons = []
    if not gait.is_optimal():
        reasons.append(f"the gait is not an optimum (status {gait.status!r}, complementarity residual "
                       f"{gait.complementarity_residual:.2e}); only optimal gaits are simulated")
    payload = {"half_steps_walked": 0, "fell": False, "failure_mode": None, "stop_reason": "not simulated (the gait is not an optimum)",
               "mean_speed": None, "planned_speed": gait.speed, "cost_of_transport_sim": None,
               "cost_of_transport_plan": gait.cost_of_transport, "feedback_effort": None, "max_floquet_modulus": None,
               "controller": args.controller}
    if not reasons:
        _walk(args, gait, reasons, payload, simulate_gait)
    for r in reasons:
        print(f"ernie-rws simulate: {r}", file=sys.stderr)
    if args.json:
        print(json.dumps(payload))
    return 1 if reasons else 0


def _walk(args, gait, reasons: list, payload: dict, simulate_gait) -> None:
    """Walk the gait (``measure.simulate_gait``) with the pushes and terrain of the arguments, print the table; the
    figures into ``payload``."""
    from ..errors import SimulationError
    from ..simulate.run import Push

    disturb = min(DISTURB_STEP, args.steps // 2)
    pushes = () if args.push is None else (Push(args.push, disturb),)
    options = {"wheel_mode": args.wheel_mode, "gains": _gains(args), "controller": args.controller}
    m, walker, log = simulate_gait(gait, args.steps, pushes=pushes, terrain=_terrain(args, disturb), **options)
    if args.floquet and not m.fell:
        from ..simulate.stability import floquet_multipliers

        try:
            m.max_floquet_modulus = float(floquet_multipliers(gait, **options).max_modulus)
        except SimulationError as exc:
            reasons.append(f"no Floquet multipliers: {exc}")
    print(m.table())
    payload.update({k: _finite(v) for k, v in m.to_json().items()})
    payload["failure_mode"] = log.fall_mode or None
    if m.fell:
        reasons.append(f"the controller could not walk the gait: {m.stop_reason}")
    if args.html is not None:
        from ..simulate.replay import write_simulation_html

        path = write_simulation_html(gait, walker, log, args.html)
        print(f"wrote {path}: the simulated walk, the plan ghosted beside it")


def _terrain(args, disturb: int) -> tuple:
    """The TerrainSteps of ``--rough`` (every foothold from half step ``disturb`` on, seeded by ``--terrain-seed``)
    and ``--step-height`` (the ground from the foothold that ends half step ``disturb`` on)."""
    from ..errors import ConfigError
    from ..simulate.run import TerrainStep, rough_terrain

    if args.rough is not None and args.step_height is not None:
        raise ConfigError("--rough/--step-height", (args.rough, args.step_height), "one of the two terrains, not both")
    if args.rough is not None:
        if not (isinstance(args.terrain_seed, int) and args.terrain_seed >= 0):
            raise ConfigError("--terrain-seed", args.terrain_seed, "an integer >= 0")
        return rough_terrain(args.rough, args.terrain_seed, disturb, max(args.steps - disturb, 0))
    if args.step_height is not None:
        return (TerrainStep(args.step_height, disturb),)
    return ()


def _gains(args):
    from ..simulate.controller import ControllerGains

    return ControllerGains(contact=args.contact, beyond=args.beyond, swing=args.swing)


def _finite(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _robustness(args) -> int:
    from pathlib import Path

    from ..errors import ConfigError
    from ..result import load_gait
    from ..simulate.robustness import GRIDS, KINDS, TrialStore, qp_trials, reduced_trials, run_sweep
    from ..simulate.robustness_report import write_robustness_report

    if not args.gait:
        raise ConfigError("GAIT.npz", args.gait, "one or more gait files with --robustness")
    if args.store is None:
        raise ConfigError("--store", None, "a folder for the trial store with --robustness")
    if not (isinstance(args.workers, int) and args.workers >= 1):
        raise ConfigError("--workers", args.workers, "an integer >= 1")
    if args.baseline is not None and not (Path(args.baseline) / "trials.jsonl").is_file():
        raise ConfigError("--baseline", args.baseline, "a folder holding a trial store (trials.jsonl)")
    gaits = {}
    for path in args.gait:
        gait = load_gait(path)
        if not gait.is_optimal():
            raise ConfigError(f"GAIT.npz {path}", gait.status, "an optimal gait (converged, complementarity within tolerance)")
        gaits[Path(path).stem] = gait
    grid = args.grid or ("reduced" if args.reduced else "full")
    if args.reduced and grid != "reduced":
        raise ConfigError("--grid", grid, "'reduced' with --reduced (or leave out --reduced)")
    plan = GRIDS[grid]
    if args.kinds:
        kinds = tuple(k.strip() for k in args.kinds.split(","))
        for k in kinds:
            if k not in KINDS:
                raise ConfigError("--kinds", k, f"any of {KINDS}")
        from dataclasses import replace

        plan = replace(plan, kinds=kinds)
    trials = {"reduced": reduced_trials, "qp": qp_trials}[grid](plan) if grid in ("reduced", "qp") else None
    from ..simulate.controller import ControllerGains

    gains = _gains(args)
    options = {"gains": gains} if gains != ControllerGains() else {}
    if args.controller != "hzd":
        options["controller"] = args.controller
    if args.no_foot_falls:
        options["foot_falls"] = False
    store = run_sweep(gaits, plan, args.store, workers=args.workers, time_limit=args.time_limit, trials=trials,
                      walker_options=options or None)
    if args.floquet_dir:
        from ..simulate.robustness_report import floquet_cases, floquet_fit_cases

        floquet_cases(gaits, Path(args.floquet_dir))
        floquet_fit_cases(gaits, Path(args.floquet_dir))
    baseline = TrialStore(args.baseline) if args.baseline else None
    print(f"wrote {write_robustness_report(store, Path(args.store), plan=plan, reduced=grid == 'reduced', grid=grid, baseline=baseline)}")
    return 0
