"""``ernie-rws phases``: the phase-sequence study (single support, or single then double support) and its page."""

from __future__ import annotations

import sys
from datetime import datetime, timezone
from pathlib import Path

DOCUMENT = "docs/reproduction/phase_sequence.md"


def register(sub) -> None:
    p = sub.add_parser("phases", help="solve each case's hybrid optimum with and without double support; write the table")
    p.add_argument("folder", help="folder of the study's gait files (re-running resumes)")
    p.add_argument("--document", default=DOCUMENT, help=f"the page to write (default {DOCUMENT})")
    p.add_argument("--no-solve", action="store_true", help="write the page from the gait files without solving")
    p.add_argument("--check", action="store_true", help="solve nothing, write nothing; exit 1 if the page differs from what the "
                                                         "gait files write, naming its first differing line")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..studies.phase_sequence import run_study, sequence_document
    from ..studies.reporting.markdown import first_difference
    from ..version import git_commit

    command = f"ernie-rws phases {args.folder} --no-solve"
    if not (args.check or args.no_solve):
        run_study(args.folder, {"command": f"ernie-rws phases {args.folder}", "commit": git_commit(),
                                "date": datetime.now(timezone.utc).strftime("%Y-%m-%d")},
                  progress=lambda line: print(line, file=sys.stderr, flush=True))
    text = sequence_document(args.folder, command)
    path = Path(args.document)
    if args.check:
        diff = first_difference(path.read_text(encoding="utf-8") if path.exists() else "", text)
        if diff is None:
            return 0
        line, committed, generated = diff
        print(f"{path}:{line}: differs from what the gait files write\n  committed: {committed}\n  generated: {generated}", file=sys.stderr)
        return 1
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    print(f"wrote {path}")
    return 0
