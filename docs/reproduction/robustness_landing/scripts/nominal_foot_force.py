"""The foot force (x, z) [N] the controller's torques need on its pinned model over an undisturbed 8-half-step walk,
by phase progress: python nominal_foot_force.py GAIT.npz WHEEL_MODE LAW."""
import sys

import numpy as np

from ernie_rws.result import load_gait
from ernie_rws.simulate.controller import ControllerGains
from ernie_rws.simulate.run import Walker

gait, mode, law = load_gait(sys.argv[1]), sys.argv[2], sys.argv[3]
w = Walker(gait, wheel_mode=mode, gains=ControllerGains(contact=law))
w.reset_to_plan()
rows = []
orig = w.controller.compute
def compute(q, v):
    out = orig(q, v)
    rows.append((w.step, w.progress(), *w.controller.foot_force))
    return out
w.controller.compute = compute
log = w.run(8, record=False)
print(log.stop_reason, "cone solves", w.controller.cone_solves, "E/step", log.energy / max(1, len(log.half_steps)))
r = np.array(rows)
r = r[r[:, 0] >= 4]  # half steps 4-7: past the start
ratio = np.abs(r[:, 2]) / np.maximum(r[:, 3], 1e-9)
for lo, hi in ((0, .05), (.05, .1), (.1, .5), (.5, .9), (.9, .95), (.95, 1.01)):
    m = (r[:, 1] >= lo) & (r[:, 1] < hi)
    if m.any():
        print(f"s in [{lo},{hi}): lam_z min {r[m,3].min():7.1f} max {r[m,3].max():7.1f}  |lam_x|/lam_z max {ratio[m].max():.3f}")
