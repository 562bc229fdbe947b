"""Wall time of the whole reproduction (every study, the figures, the report) with 1 and 2 workers.

Each run starts from a fresh temporary store. Prints a markdown table (workers, points solved,
points infeasible, retries = attempts beyond the first per point, wall time) and the claims table
of the last run's report.

    python benchmarks/reproduce.py            # the paper's grids (long)
    python benchmarks/reproduce.py --quick    # the CI grids
    python benchmarks/reproduce.py --workers 2 --keep out/   # one run, keep its store and report
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

from ernie_rws.studies.reporting.claims import all_points, count_points
from ernie_rws.studies.reproduce import STORE_DIR, reproduce, reproduction_plan
from ernie_rws.studies.storage.store import ResultStore


def run_once(workers: int, quick: bool, out: Path, progress: bool) -> dict:
    """One reproduction into ``out`` (which must not hold a store); its counts and wall time [s]."""
    t0 = time.perf_counter()
    report = reproduce(out, workers=workers, quick=quick, progress=progress)
    wall = time.perf_counter() - t0
    counts = count_points(all_points(ResultStore(out / STORE_DIR), reproduction_plan(quick).runs()))
    return {"workers": workers, "solved": counts.solved, "infeasible": counts.infeasible, "retries": counts.retries,
            "attempts": counts.attempts, "wall": wall, "report": report}


def claims_section(report: Path) -> str:
    text = report.read_text(encoding="utf-8")
    start = text.index("## Claims")
    return text[start:text.index("\n## ", start + 1)].strip()


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the coarse CI grids")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2], help="worker counts to time (default 1 2)")
    parser.add_argument("--keep", metavar="DIR", help="keep the last run's output (store, figures, report) in DIR")
    parser.add_argument("--progress", action="store_true", help="show the progress bar")
    args = parser.parse_args(argv)

    rows = []
    for workers in args.workers:
        with tempfile.TemporaryDirectory(prefix=f"reproduce-{workers}w-") as tmp:
            row = run_once(workers, args.quick, Path(tmp), args.progress)
            row["claims"] = claims_section(row["report"])
            if args.keep and workers == args.workers[-1]:
                shutil.copytree(tmp, args.keep, dirs_exist_ok=True)
            rows.append(row)
        print(f"{workers} worker(s): {row['wall']:.0f} s", flush=True)

    mode = "quick" if args.quick else "full"
    print(f"\n### Reproduction ({mode} grids)\n")
    print("| workers | points solved | points infeasible | retries | attempts | wall time [s] |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['workers']} | {r['solved']} | {r['infeasible']} | {r['retries']} | {r['attempts']} | {r['wall']:.0f} |")
    print(f"\n{rows[-1]['claims']}")


if __name__ == "__main__":
    from _report import report  # the script's folder, benchmarks/, is sys.path[0]

    with report("reproduce"):
        main()
