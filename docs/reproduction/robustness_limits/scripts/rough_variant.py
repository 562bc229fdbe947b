"""Rough terrain at sigma 5 mm, seeds 0..N-1, 20 half steps (as the robustness_ground run), for one case under a
variant of diagnose.py (e.g. ``damp3``): ``robustness.run_sweep`` into STORE (resumable, one settled walk).

    python rough_variant.py STORE GAIT.npz CONTROLLER VARIANT [--seeds 12] [--time-limit S]
"""

import argparse
import sys
from dataclasses import replace
from pathlib import Path

from ernie_rws.result import load_gait
from ernie_rws.simulate.robustness import REDUCED_PLAN, Trial, run_sweep

sys.path.insert(0, str(Path(__file__).parent))
from diagnose import variant  # noqa: E402

p = argparse.ArgumentParser()
p.add_argument("store")
p.add_argument("gait")
p.add_argument("controller")
p.add_argument("variant")
p.add_argument("--seeds", type=int, default=12)
p.add_argument("--time-limit", type=float, default=None)
args = p.parse_args()
plan = replace(REDUCED_PLAN, kinds=("rough",), rough_sigmas=(0.005,), rough_seeds=args.seeds, rough_half_steps=20)
gait = load_gait(args.gait)
run_sweep({f"{Path(args.gait).stem} [{args.variant}]": gait}, plan, args.store, controllers=(args.controller,),
          trials=[Trial("rough", 0.005, seed=s) for s in range(args.seeds)], walker_options=variant(args.variant),
          time_limit=args.time_limit)
