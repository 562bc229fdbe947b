"""``ernie-rws search``: a seeded multi-start search of one configuration, into a results store."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..config import ProblemConfig
from ..errors import ConfigError
from ..result import load_gait
from .optimize import add_problem_arguments, config_from_args


def register(sub) -> None:
    from ..studies.seed_labels import SEARCH_SEEDS

    p = sub.add_parser("search", help="solve one configuration from many seeds; every result kept (re-running resumes)")
    p.add_argument("--config", metavar="FILE.json",
                   help="the configuration as JSON (ProblemConfig fields, as in a store record); overrides the problem options")
    add_problem_arguments(p)
    fixed = p.add_mutually_exclusive_group()
    fixed.add_argument("--speed", type=float, metavar="FROUDE", help="fixed normalized speed (default: speed and step free)")
    fixed.add_argument("--step-length", type=float, metavar="L_OVER_LEG", help="fixed normalized step length d_s / l")
    p.add_argument("--seeds", type=int, default=SEARCH_SEEDS, metavar="K", help=f"number of seeds (default {SEARCH_SEEDS})")
    p.add_argument("--seed", type=int, default=0, metavar="INT", help="seed of numpy.random.default_rng (default 0)")
    p.add_argument("--other", action="append", default=[], metavar="FILE.npz",
                   help="another variant's optimum as a seed after the built-in one (repeatable; a point-mass gait "
                        "seeds a wheel with the wheel idling)")
    p.add_argument("--store", required=True, metavar="DIR", help="results store folder (created if needed)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N", help="local worker processes")
    where.add_argument("--scheduler", metavar="ADDR", help="Dask scheduler address, e.g. tcp://host:8786")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


def search_config(args) -> ProblemConfig:
    """The configuration the arguments name: ``--config FILE.json``, else the problem options."""
    if args.config is None:
        return config_from_args(args, speed=args.speed, step_length=args.step_length)
    allowed = "a readable JSON file holding an object of ProblemConfig fields"
    try:
        data = json.loads(Path(args.config).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise ConfigError("--config", args.config, f"{allowed} ({type(exc).__name__}: {exc})") from None
    if isinstance(data, dict) and isinstance(data.get("config"), dict):
        data = data["config"]  # a store record
    if not isinstance(data, dict):
        raise ConfigError("--config", args.config, allowed)
    return ProblemConfig.from_dict(data)


def run(args) -> int:
    from ..studies.optima import search_summary
    from ..studies.search import run_search
    from ..studies.storage.store import ResultStore

    if not (isinstance(args.seeds, int) and args.seeds >= 1):
        raise ConfigError("--seeds", args.seeds, "a number of seeds >= 1")
    if args.seed < 0:
        raise ConfigError("--seed", args.seed, "an integer >= 0")
    if args.workers is not None and args.workers < 1:
        raise ConfigError("--workers", args.workers, "a number of worker processes >= 1")
    config = search_config(args)
    others = [load_gait(path) for path in args.other]
    store = ResultStore(args.store)
    print(f"searching: {config.robot}, eta_neg {config.eta_neg_wheel:g}, speed {config.speed}, step length "
          f"{config.step_length}, N = {config.N}, {args.seeds} seeds (seed {args.seed}), key {config.key()}",
          file=sys.stderr, flush=True)
    run_ = run_search(config, args.seeds, store, seed=args.seed, others=others, workers=args.workers, scheduler=args.scheduler,
                      progress=not args.no_progress)
    print(search_summary(store, config).table())
    print(f"{run_.n_solved} seeds solved in this run ({run_.n_converged} converged), {run_.n_done_before} stored before, "
          f"{run_.elapsed:.0f} s; store {args.store}")
    for _, trace in run_.errors:
        print(trace, file=sys.stderr)
    return 2 if run_.errors else 0
