"""``ernie-rws report DATA [--check]``: every results document from a dataset (its module is named for what it
writes: ``report.py`` is the store report's module in ``studies/reporting/``)."""

from __future__ import annotations

COMMAND = "report"


def register(sub) -> None:
    p = sub.add_parser(COMMAND, help="write every results document from a results dataset (--check: compare instead)")
    p.add_argument("data", metavar="DATA", help="the dataset folder (points.csv, manifest.json), e.g. docs/reproduction/data")
    p.add_argument("--out", metavar="DIR", help="where the documents go (default: DATA's parent folder)")
    p.add_argument("--check", action="store_true", help="write nothing; exit 1 if a committed document differs "
                   "from what the dataset writes, naming the file and its first differing line")
    p.add_argument("--readme", metavar="FILE", help="also the results block of this README (between "
                   "<!-- results:begin --> and <!-- results:end -->; left alone without them)")
    p.add_argument("--build", nargs="+", metavar="NAME=PATH", help="first build DATA from these sources: a store "
                   "folder or an index.csv each, e.g. main=docs/reproduction/data/sources/main/index.csv")
    p.set_defaults(run=run)


def build(data: str, sources: list[str]) -> None:
    from datetime import datetime, timezone
    from pathlib import Path

    from ..errors import ConfigError
    from ..studies.reporting.dataset import DatasetStore, build_dataset, copy_gaits, load_dataset
    from ..studies.reporting.documents import gait_keys
    from ..studies.storage.store import ResultStore
    from ..version import STAMP, git_commit

    pairs = dict(s.split("=", 1) for s in sources if "=" in s)
    if len(pairs) != len(sources):
        raise ConfigError("--build", sources, "NAME=PATH pairs (a store folder or an index.csv each)")
    build_dataset(data, pairs, command="ernie-rws report DATA --build " + " ".join(sources), commit=git_commit(),
                  date=datetime.now(timezone.utc).strftime("%Y-%m-%d"), code=STAMP)
    stores = {name: ResultStore(path, repair=False) for name, path in pairs.items() if Path(path).is_dir()}
    copy_gaits(data, stores, gait_keys(DatasetStore(load_dataset(data))))  # the gaits a claim or a figure reads


def run(args) -> int:
    import sys
    from pathlib import Path

    from ..studies.reporting.documents import check_documents, write_documents

    if args.build:
        build(args.data, args.build)
    out = Path(args.out) if args.out else Path(args.data).resolve().parent
    if args.check:
        problems = check_documents(args.data, out, args.readme)
        for p in problems:
            print(f"ernie-rws report: {p}", file=sys.stderr)
        if not problems:
            print("ernie-rws report: every document is as the dataset writes it")
        return 1 if problems else 0
    for path in write_documents(args.data, out, args.readme):
        print(f"wrote {path}")
    return 0
