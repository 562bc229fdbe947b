"""``ernie-rws demo``: the main job - the default wheel gait at v* = 0.18 on both transcriptions, printed,
saved, replayed side by side.

The contact-implicit optimum (the paper's transcription) seeds the hybrid one (collocated single support,
a rigid impact), the gait the toolkit trusts for what the robot spends; both are saved, and the playback
shows them in two lanes, each label naming its transcription.
"""

from __future__ import annotations

import os
from pathlib import Path

from .. import codegen
from ..config import ProblemConfig
from ..result import save_gait
from .variants import describe_variants


def register(sub) -> None:
    p = sub.add_parser("demo", help="optimise the default wheel gait at v* = 0.18 (contact-implicit, then hybrid), save both "
                                    "and their playback")
    p.add_argument("--out", default="out", help="output folder (default: out)")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..solve import refine_gait, solve_gait

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print("robot variants:")
    print(describe_variants())
    config = ProblemConfig()  # 10 kg wheel, 100 % regeneration, v* = 0.18
    print(f"\noptimizing the 10 kg reaction-wheel biped at normalized speed {config.speed} "
          "on the contact-implicit transcription (the paper's) ...", flush=True)
    result = solve_gait(config, progress=lambda st: print(
        f"  stage eps={st.eps:.0e}: {st.status}, {st.iterations} iterations, {st.seconds:.1f} s", flush=True))
    print(result)
    gait = save_gait(result, out / "wheel_gait.npz")
    print(f"gait saved to {gait}")
    hybrid = None
    if result.is_optimal():
        print("\nrefining it on the hybrid transcription (collocated single support, rigid impact: "
              "the physically consistent gait) ...", flush=True)
        hybrid = refine_gait(result)
        print(hybrid)
        print(f"hybrid gait saved to {save_gait(hybrid, out / 'wheel_gait_hybrid.npz')}")
        print(f"\nc_et: contact-implicit {result.cost_of_transport:.4f}, hybrid {hybrid.cost_of_transport:.4f} "
              "(the hybrid gait is the one a walking robot can follow; see the documentation's transcriptions page)")
    try:
        from ..playback import write_html
    except ImportError:
        write_html = None
    if write_html is not None:
        gaits = [result] if hybrid is None else [hybrid, result]
        html = write_html(gaits, out / "wheel_gait.html", steps=4)
        print(f"playback saved to {html} (open it in a browser: file://{os.path.abspath(html)})")
    codegen.finish_background()  # the next run finds the libraries in the cache
    return 0 if result.is_optimal() and hybrid is not None and hybrid.is_optimal() else 1
