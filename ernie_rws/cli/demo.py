"""``ernie-rws demo``: the main job - the default wheel gait at v* = 0.18, printed, saved, replayable."""

from __future__ import annotations

import os
from pathlib import Path

from .. import codegen
from ..config import ProblemConfig
from ..result import save_gait
from .variants import describe_variants


def register(sub) -> None:
    p = sub.add_parser("demo", help="optimise the default wheel gait at v* = 0.18, save it and its playback")
    p.add_argument("--out", default="out", help="output folder (default: out)")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..solve import solve_gait

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print("robot variants:")
    print(describe_variants())
    config = ProblemConfig()  # 10 kg wheel, 100 % regeneration, v* = 0.18
    print(f"\noptimizing the 10 kg reaction-wheel biped at normalized speed {config.speed} ...", flush=True)
    result = solve_gait(config, progress=lambda st: print(
        f"  stage eps={st.eps:.0e}: {st.status}, {st.iterations} iterations, {st.seconds:.1f} s", flush=True))
    print(result)
    gait = save_gait(result, out / "wheel_gait.npz")
    print(f"gait saved to {gait}")
    try:
        from ..playback import write_html
    except ImportError:
        write_html = None
    if write_html is not None:
        html = write_html([result], out / "wheel_gait.html", steps=4)
        print(f"playback saved to {html} (open it in a browser: file://{os.path.abspath(html)})")
    codegen.finish_background()  # the next run finds the library in the cache
    return 0 if result.is_optimal() else 1
