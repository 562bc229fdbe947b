"""``ernie-rws chains``: Fig. 7 on the hybrid transcription by continuation chains and a multi-start (issue 37, item 4).

    ernie-rws chains --store DIR [--robots point-mass wheel] [--quick] [--coarse-from 1.0] [--out FOLDER] [--simulate]
    ernie-rws chains --report-only --out FOLDER     # the document again from FOLDER/attempts.csv, nothing solved

The study runs into the store folder DIR (resumable: a re-run solves only what is not stored); then FOLDER (default
DIR) gets ``attempts.csv`` (every attempt), ``gaits/`` (each point's chosen gait), with ``--simulate`` ``walks.json``
(the MuJoCo walks at d_s/l 1.0) and the document ``hybrid_fig7.md`` (or ``--document FILE``), written from those files.
"""

from __future__ import annotations

import shlex
import sys
from datetime import datetime, timezone
from pathlib import Path

from ..errors import ConfigError
from ..version import git_commit

WALK_STEPS = 30  # half steps of the walk (issue 37, item 6)


def register(sub) -> None:
    p = sub.add_parser("chains", help="Fig. 7 on the hybrid transcription: chains along d_s/l both ways and a multi-start")
    p.add_argument("--store", metavar="DIR", help="the study's store folder (created if needed; re-running resumes)")
    p.add_argument("--robots", nargs="+", default=None, metavar="ROBOT", help="point-mass and/or wheel (default both)")
    p.add_argument("--quick", action="store_true", help="quick mode: N 20, N_h 10, 4 seeds, the multi-start at d_s/l 1.0 only")
    p.add_argument("--coarse-from", type=float, default=None, metavar="L_OVER_LEG",
                   help="steps of --coarse-step (default 0.1) from this d_s/l up, instead of 0.05")
    p.add_argument("--coarse-step", type=float, default=0.1, metavar="L_OVER_LEG", help="the step above --coarse-from")
    p.add_argument("--no-multistart", action="store_true", help="the chains only")
    p.add_argument("--out", metavar="FOLDER", help="where attempts.csv, the chosen gaits, walks.json and the document go (default DIR)")
    p.add_argument("--document", metavar="FILE.md", help="the document (default FOLDER/hybrid_fig7.md)")
    p.add_argument("--simulate", action="store_true", help=f"walk the point mass and the eta_neg 1 wheel at d_s/l 1.0 in MuJoCo "
                                                           f"({WALK_STEPS} half steps) into FOLDER/walks.json (once)")
    p.add_argument("--report-only", action="store_true", help="solve nothing: the document from FOLDER/attempts.csv")
    p.add_argument("--no-document", action="store_true", help="solve (and export), but write no document")
    p.add_argument("--solve-only", action="store_true", help="solve, export nothing, write no document")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..studies import hybrid_chains as hc

    if args.report_only and args.out is None:
        raise ConfigError("--out", None, "the folder holding attempts.csv with --report-only")
    if not args.report_only and args.store is None:
        raise ConfigError("--store", None, "a store folder (or --report-only --out FOLDER)")
    out = Path(args.out if args.out is not None else args.store)
    plan = hc.chains_plan(args.quick, args.robots, args.coarse_from, args.coarse_step)
    if not args.report_only:
        stores = hc.run_chains(plan, args.store, progress=lambda m: print(m, file=sys.stderr, flush=True),
                               multistart=not args.no_multistart)
        if args.solve_only:
            return 0
    from ..studies.reporting import chains_report as cr  # after the solves: a long run reads the report's code at its end

    if not args.report_only:
        cr.export(plan, stores, out)
        print(f"wrote {out / cr.ATTEMPTS}", file=sys.stderr)
    if args.simulate:
        _simulate(out, cr)
    if args.no_document:
        return 0
    document = Path(args.document) if args.document else out / cr.DOCUMENT
    command = "ernie-rws " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv[1:2] == ["chains"] else "ernie-rws chains"
    stamp = cr.Stamp(command, git_commit(), datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"))
    path = cr.write_document(out, document, stamp)
    print(f"wrote {path}")
    return 0


def _simulate(out: Path, cr) -> None:
    """The walks of :data:`~ernie_rws.studies.reporting.chains_report.WALKED` into ``out/walks.json`` (those not there, or
    whose chosen gait changed since), with the walking controller's defaults (``ernie-rws simulate GAIT --steps 30``)."""
    from ..result import load_gait
    from ..simulate.measure import simulate_gait

    walks = cr.read_walks(out)
    for case, step in cr.WALKED:
        name = cr.walk_name(case, step)
        path = cr.chosen_gait_path(out, case, step)
        if name in walks and path.is_file() and walks[name].get("gait_sha256") == cr.sha256(path):
            continue  # walked before, and still the chosen gait
        if not path.is_file():
            walks[name] = {"case": case, "step": step, "walked": False, "reason": f"no chosen gait ({path.name} missing)"}
        else:
            gait = load_gait(path)
            m, _, log = simulate_gait(gait, WALK_STEPS)
            walks[name] = {"case": case, "step": step, "walked": True, "gait": path.name, "gait_sha256": cr.sha256(path),
                           "half_steps": WALK_STEPS, **cr.walk_figures(m.to_json(), gait, log.fall_mode)}
        cr.write_walks(out, walks)
        print(f"walk {name}: {walks[name]}", file=sys.stderr, flush=True)
