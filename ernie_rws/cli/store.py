"""``ernie-rws store check DIR [--repair]``: verify a results store's gait files against their records."""

from __future__ import annotations


def register(sub) -> None:
    p = sub.add_parser("store", help="inspect a results store")
    commands = p.add_subparsers(dest="store_command", required=True, metavar="STORE_COMMAND")
    check = commands.add_parser("check", help="verify every gait file against the SHA-256 in its record; list what is "
                                              "damaged or missing (exit status 1 if anything is)")
    check.add_argument("dir", metavar="DIR", help="results store folder")
    check.add_argument("--repair", action="store_true",
                       help="move damaged files aside into DIR/damaged/ (never deleted) and rebuild the index, so that "
                            "a re-run of the study re-solves exactly those points")
    check.set_defaults(run=run_check)


def run_check(args) -> int:
    from pathlib import Path

    from ..errors import StoreError
    from ..studies.storage.store import ResultStore

    if not Path(args.dir, "records").is_dir() and not Path(args.dir, "gaits").is_dir():
        raise StoreError(f"{args.dir}: not a results store (no records/ or gaits/ folder)")
    store = ResultStore(args.dir, repair=False)
    report = store.check()
    for key, reason in report.damaged:
        print(f"damaged     {key}  {reason}")
    for key, reason in report.missing:
        print(f"missing     {key}  {reason}")
    for key in report.unverified:
        print(f"unverified  {key}  record has no SHA-256 (written before hashes); the gait file loads")
    for key in report.rebuilt:
        print(f"no record   {key}  the gait file loads; its record is rebuilt from it")
    for name, reason in report.search_damaged:
        print(f"damaged     search {name}  {reason}")
    bad = len(report.damaged) + len(report.missing) + len(report.search_damaged)
    print(f"{report.n_points} points checked: {len(report.damaged)} damaged, {len(report.missing)} missing, "
          f"{len(report.unverified)} unverified (no hash), {len(report.rebuilt)} without a record"
          + (f"; {len(report.search_damaged)} search seeds damaged" if report.search_damaged else ""))
    if not args.repair:
        return 1 if bad else 0
    moved = store.repair_damage(report)
    for path in moved:
        print(f"moved aside {path}")
    if bad:
        print(f"{bad} points marked for re-solving: re-run the study to solve them again")
    if report.unverified:
        print(f"{len(report.unverified)} records got the SHA-256 of their (loading) gait file")
    return 0
