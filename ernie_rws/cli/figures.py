"""``ernie-rws figures``: redraw Figs. 4-8 (and optionally the report) from a store, without solving."""

from __future__ import annotations

from pathlib import Path

from ..errors import StoreError


def register(sub) -> None:
    p = sub.add_parser("figures", help="redraw Figs. 4-8 from a results store without solving")
    p.add_argument("store", metavar="STORE", help="results store folder (of reproduce, or any run of the paper's studies)")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for fig4.png ... fig8.svg")
    p.add_argument("--report", action="store_true", help="also write the store's report, DIR/store-report.md (the dataset's documents: ernie-rws report)")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..studies.reporting.figures import draw_figures
    from ..studies.reproduce import redraw_studies, reproduction_plan, write_reproduction_report
    from ..studies.storage.store import ResultStore

    if not Path(args.store).is_dir():
        raise StoreError(f"{args.store}: no such results store (a folder holding index.csv, gaits/ and records/)")
    store = ResultStore(args.store)
    studies = redraw_studies(store)
    paths = draw_figures(store, args.out, studies)
    for path in paths:
        print(path)
    if not paths:
        print(f"no point of the paper's studies in {store.root}: nothing drawn")
    if args.report:
        from ..studies.paper import QUICK_N

        quick = studies[0].cases[0].config.N == QUICK_N  # a store of a quick run
        print(write_reproduction_report(store, args.out, reproduction_plan(quick), figures=False))  # drawn above
    return 0
