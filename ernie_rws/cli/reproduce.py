"""``ernie-rws reproduce``: every study of the paper into DIR/store, the figures, DIR/store-report.md, the run's
dataset DIR/data and DIR/report.md written from it (``ernie-rws report DIR/data``)."""

from __future__ import annotations


def register(sub) -> None:
    p = sub.add_parser("reproduce", help="run every study of the paper, draw Figs. 4-8, write the report (resumes)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder: DIR/store, DIR/fig*.png|svg, "
                   "DIR/store-report.md, DIR/data (the dataset), DIR/report.md (from the dataset)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N", help="local worker processes (default: one per CPU)")
    where.add_argument("--scheduler", metavar="ADDR", help="Dask scheduler address, e.g. tcp://host:8786")
    p.add_argument("--quick", action="store_true", help="coarse grids (minutes, for CI) instead of the paper's resolution")
    p.add_argument("--search-seeds", type=int, metavar="K", help="seeds per configuration of the multi-start search "
                   "(default 64; quick mode 4); a later run with more resumes the search")
    p.add_argument("--only", metavar="PARTS", help="run only these parts, comma-separated: paper, rules, sensitivity, "
                   "formulation, search, limits, convergence, refine, hybrid-grid, hybrid-search (e.g. paper,refine: the paper's studies and the "
                   "refine pass; refine: the refine pass over whatever the store holds); default all")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


def run(args) -> int:
    import sys
    from pathlib import Path

    from ..errors import ConfigError
    from ..studies.reproduce import STORE_DIR, parse_parts, reproduce, reproduction_plan
    from ..studies.storage.store import ResultStore

    if args.search_seeds is not None and args.search_seeds < 1:
        raise ConfigError("--search-seeds", args.search_seeds, "a number of seeds >= 1")
    parts = parse_parts(args.only)
    path = reproduce(args.out, workers=args.workers, scheduler=args.scheduler, quick=args.quick,
                     progress=not args.no_progress, search_seeds=args.search_seeds, parts=parts)
    text = path.read_text(encoding="utf-8")
    start = text.index("## Claims")
    print(text[start:text.index("\n## ", start + 1)].strip())
    print(f"\nreport: {path}")
    store = ResultStore(Path(args.out) / STORE_DIR)
    keys = {c.key() for chain in reproduction_plan(args.quick, parts).chains() for c in chain}
    missing = sum(not store.has(key) for key in keys)
    if missing:
        print(f"ernie-rws reproduce: error: {missing} of {len(keys)} points did not reach the store {store.root}; "
              "re-run to resume", file=sys.stderr)
        return 2
    return 0
