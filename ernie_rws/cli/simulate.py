"""``ernie-rws simulate``: walk a gait file in MuJoCo under the feedback controller and measure it."""

from __future__ import annotations

import json
import math
import sys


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
    p.add_argument("--robustness", action="store_true",
                   help="the robustness sweeps of issue 18 (steps, pushes, rough terrain, model errors) for each GAIT and controller, "
                        "every trial into --store DIR (resumable); then the report section into DIR")
    p.add_argument("--store", default=None, metavar="DIR", help="the trial store of --robustness (and where its report goes)")
    p.add_argument("--reduced", action="store_true", help="--robustness on the reduced grid of the committed run (REDUCED_PLAN) "
                                                          "instead of the issue's full grids")
    p.add_argument("--kinds", default=None, metavar="K1,K2", help="--robustness: only these disturbance kinds")
    p.add_argument("--workers", type=int, default=1, metavar="N", help="--robustness: trials in N processes")
    p.add_argument("--time-limit", type=float, default=None, metavar="S",
                   help="--robustness: submit no new trial after S seconds (a re-run continues)")
    p.add_argument("--no-foot-falls", action="store_true",
                   help="--robustness: stance-foot slip and lift-off are not falls (the diagnostic; use another --store)")
    p.add_argument("--contact", choices=("pinned", "landing", "cone"), default="pinned",
                   help="the controller's contact law (ControllerGains.contact): the pinned foot (default), the landing law "
                        "(the foot force kept in a friction cone and a free landing foot driven back for 50 ms after each "
                        "touchdown), or the cone everywhere; --robustness: use another --store per law")
    p.add_argument("--beyond", choices=("continue", "linear"), default="continue",
                   help="the reference past the plan's phase range (ControllerGains.beyond): the stance leg held and the swing "
                        "leg reaching for the ground, no knee past its stop (default), or the earlier end-tangent extrapolation")
    p.add_argument("--swing", choices=("sensed", "blind"), default="sensed",
                   help="the swing path (ControllerGains.swing): shifted up to a raised foothold the controller is told of, "
                        "as by a height sensor (default), or the plan's flat-ground path")
    p.add_argument("--floquet-dir", default=None, metavar="DIR",
                   help="--robustness: also the Floquet multipliers of every case, by Newton and central differences "
                        "(DIR/floquet.json) and by least-squares fits of the stride map (DIR/floquet_fit.json)")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..errors import ConfigError, SimulationError
    from ..result import load_gait
    from ..simulate.measure import simulate_gait
    from ..simulate.run import Push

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
    payload = {"half_steps_walked": 0, "fell": False, "stop_reason": "not simulated (the gait is not an optimum)", "mean_speed": None, "planned_speed": gait.speed,
               "cost_of_transport_sim": None, "cost_of_transport_plan": gait.cost_of_transport, "feedback_effort": None,
               "max_floquet_modulus": None}
    if not reasons:
        pushes = () if args.push is None else (Push(args.push, min(10, args.steps // 2)),)

        options = {"wheel_mode": args.wheel_mode, "gains": _gains(args)}
        m, walker, log = simulate_gait(gait, args.steps, pushes=pushes, **options)
        if args.floquet and not m.fell:
            from ..simulate.stability import floquet_multipliers

            try:
                m.max_floquet_modulus = float(floquet_multipliers(gait, **options).max_modulus)
            except SimulationError as exc:
                reasons.append(f"no Floquet multipliers: {exc}")
        print(m.table())
        payload.update({k: _finite(v) for k, v in m.to_json().items()})
        if m.fell:
            reasons.append(f"the controller could not walk the gait: {m.stop_reason}")
        if args.html is not None:
            from ..simulate.replay import write_simulation_html

            path = write_simulation_html(gait, walker, log, args.html)
            print(f"wrote {path}: the simulated walk, the plan ghosted beside it")
    for r in reasons:
        print(f"ernie-rws simulate: {r}", file=sys.stderr)
    if args.json:
        print(json.dumps(payload))
    return 1 if reasons else 0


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
    from ..simulate.robustness import KINDS, REDUCED_PLAN, SweepPlan, reduced_trials, run_sweep
    from ..simulate.robustness_report import write_robustness_report

    if not args.gait:
        raise ConfigError("GAIT.npz", args.gait, "one or more gait files with --robustness")
    if args.store is None:
        raise ConfigError("--store", None, "a folder for the trial store with --robustness")
    if not (isinstance(args.workers, int) and args.workers >= 1):
        raise ConfigError("--workers", args.workers, "an integer >= 1")
    gaits = {}
    for path in args.gait:
        gait = load_gait(path)
        if not gait.is_optimal():
            raise ConfigError(f"GAIT.npz {path}", gait.status, "an optimal gait (converged, complementarity within tolerance)")
        gaits[Path(path).stem] = gait
    plan = REDUCED_PLAN if args.reduced else SweepPlan()
    if args.kinds:
        kinds = tuple(k.strip() for k in args.kinds.split(","))
        for k in kinds:
            if k not in KINDS:
                raise ConfigError("--kinds", k, f"any of {KINDS}")
        from dataclasses import replace

        plan = replace(plan, kinds=kinds)
    trials = reduced_trials(plan) if args.reduced else None
    from ..simulate.controller import ControllerGains

    gains = _gains(args)
    options = {"gains": gains} if gains != ControllerGains() else {}
    if args.no_foot_falls:
        options["foot_falls"] = False
    store = run_sweep(gaits, plan, args.store, workers=args.workers, time_limit=args.time_limit, trials=trials,
                      walker_options=options or None)
    if args.floquet_dir:
        from ..simulate.robustness_report import floquet_cases, floquet_fit_cases

        floquet_cases(gaits, Path(args.floquet_dir))
        floquet_fit_cases(gaits, Path(args.floquet_dir))
    print(f"wrote {write_robustness_report(store, Path(args.store), plan=plan, reduced=args.reduced)}")
    return 0
