"""The first milliseconds after a touchdown onto a step, at every control update: MuJoCo's contact forces on the
landing foot (world x, z [N]) and on the other foot (z), the landing foot's slip from its touchdown point and
its height over the ground [mm], the other foot's height, which motors saturate, the torques [N m], and the
foot force [N] that the torques need on the controller's pinned model (``WalkingController.foot_force``).

    python landing_diagnosis.py GAIT.npz CONTROLLER {step_down,step_up} HEIGHT_M [EVERY ROWS [LAW [GAIN=VALUE ...]]]

Prints the rows after the touchdown that ends the disturbed half step, and the last 60 rows before the fall.
"""
import sys

import mujoco
import numpy as np

from ernie_rws.result import load_gait
from ernie_rws.simulate.controller import ControllerGains
from ernie_rws.simulate.robustness import Case, SweepPlan

gait = load_gait(sys.argv[1])
controller, kind, magnitude = sys.argv[2], sys.argv[3], float(sys.argv[4])
every = int(sys.argv[5]) if len(sys.argv) > 5 else 2
count = int(sys.argv[6]) if len(sys.argv) > 6 else 51
law = sys.argv[7] if len(sys.argv) > 7 else "pinned"
gains = {k: float(v) for k, v in (a.split("=") for a in sys.argv[8:])}

case = Case("g", gait, controller, SweepPlan(settle=10, survive=3), extra={"gains": ControllerGains(contact=law, **gains)})
w = case.settled()
w.restore(case.section)
w.sim.set_ground_ahead(float(case.section.foot_x0) + 0.5 * w.ref.step_length, magnitude if kind == "step_up" else -magnitude)
sim, nu = w.sim, w.robot.nu
rows = []
compute = w.controller.compute


def recorded(q, v):
    u, u_ff, theta = compute(q, v)
    d = w.data
    force = {0: np.zeros(3), 1: np.zeros(3)}
    for i in range(d.ncon):
        c = d.contact[i]
        for leg in (0, 1):
            if sim.foot_geoms[leg] in (c.geom1, c.geom2):
                f = np.zeros(6)
                mujoco.mj_contactForce(sim.model, d, i, f)
                force[leg] += np.asarray(c.frame).reshape(3, 3).T @ f[:3]
    st = w.stance
    feet = [d.xpos[b].copy() for b in sim.foot_bodies]
    rows.append((float(d.time), w.step, st, force[st][0], force[st][2], force[1 - st][2], feet[st][0],
                 feet[st][2] - sim.ground_at(feet[st][0], d), feet[1 - st][0], feet[1 - st][2] - sim.ground_at(feet[1 - st][0], d),
                 *(np.abs(u) >= w.limits - 1e-9), *u, *w.controller.foot_force))
    return u, u_ff, theta


w.controller.compute = recorded
log = w.run(case.section.step + 4, record=False)
print(log.stop_reason, "| cone solves", w.controller.cone_solves, "| free-foot updates", w.controller.free_foot_updates)
rows = np.array(rows)
starts = [i for i in range(1, len(rows)) if rows[i, 1] != rows[i - 1, 1]][:1] + [max(len(rows) - 60, 0)]
print("actuators", w.robot.actuator_names, "limits", w.limits)
for i in starts:
    t0, x0 = rows[i, 0], rows[i, 6]
    print(f"--- from t = {t0:.4f} s, half step {int(rows[i, 1])}")
    print("  ms  Fx_st   Fz_st  Fz_other slip_st lift_st lift_other sat  u  | needed lam (x, z)")
    for r in rows[i:i + count:every]:
        sat = "".join("S" if s else "." for s in r[10:10 + nu])
        print(f"{1e3 * (r[0] - t0):5.1f} {r[3]:6.1f} {r[4]:7.1f} {r[5]:7.1f} {1e3 * (r[6] - x0):7.2f} {1e3 * r[7]:7.2f} "
              f"{1e3 * r[9]:7.2f} {sat} {np.round(r[10 + nu:10 + 2 * nu], 1)} | {np.round(r[10 + 2 * nu:], 0)}")
