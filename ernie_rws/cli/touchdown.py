"""``ernie-rws touchdown STORE [--check]``: the energy lost at touchdown and the work each rate rule books, per
formulation at d_s/l 0.6, 1.0 and 1.25 (issue 37, item 5; :mod:`ernie_rws.studies.touchdown_losses`)."""

from __future__ import annotations

COMMAND = "touchdown"


def register(sub) -> None:
    p = sub.add_parser(COMMAND, help="solve the touchdown-energy study's gaits into STORE (resumable) and write its "
                       "document (--check: compare instead)")
    p.add_argument("store", metavar="STORE", help="the folder of gait files, e.g. docs/reproduction/touchdown")
    p.add_argument("--out", metavar="FILE", help="the document (default: touchdown.md beside STORE)")
    p.add_argument("--check", action="store_true", help="solve and write nothing; exit 1 if the committed document "
                   "differs from what STORE writes, naming the file and its first differing line")
    p.add_argument("--reuse", nargs="+", default=[], metavar="DIR", help="folders of gait files to take a "
                   "contact-implicit gait from when its configuration matches (e.g. docs/reproduction/hybrid_grid)")
    p.set_defaults(run=run)


def run(args) -> int:
    import sys
    from datetime import datetime, timezone
    from pathlib import Path

    from ..studies.touchdown_losses import (
        DOCUMENT_NAME,
        check_document,
        read_manifest,
        solve_study,
        write_document,
        write_manifest,
    )
    from ..version import git_commit

    store = Path(args.store)
    out = Path(args.out) if args.out else store.parent / DOCUMENT_NAME
    if args.check:
        problems = check_document(store, out)
        for p in problems:
            print(f"ernie-rws touchdown: {p}", file=sys.stderr)
        if not problems:
            print(f"ernie-rws touchdown: {out} is as {store} writes it")
        return 1 if problems else 0
    study, manifest = read_manifest(store)  # a store resumes the grid it was started on
    written = solve_study(study, store, args.reuse)
    if written or not manifest:
        command = " ".join(["ernie-rws", COMMAND, args.store] + (["--reuse", *args.reuse] if args.reuse else []))
        write_manifest(store, study, command, git_commit(), datetime.now(timezone.utc).strftime("%Y-%m-%d"))
    print(f"wrote {write_document(store, out)}")
    return 0
