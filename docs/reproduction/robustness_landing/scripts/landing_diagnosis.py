# Diagnose the first 50 ms after the touchdown onto a step: contact forces, foot slip/lift, saturation.
import sys
import mujoco
import numpy as np
from ernie_rws.result import load_gait
from ernie_rws.simulate.robustness import Case, SweepPlan, Trial, CONTROLLERS
from ernie_rws.simulate.run import Walker
import ernie_rws.simulate.run as run

gait = load_gait(sys.argv[1]); ctrl = sys.argv[2]; kind = sys.argv[3]; mag = float(sys.argv[4])
plan = SweepPlan(settle=10, survive=3)
from ernie_rws.simulate.controller import ControllerGains
law = sys.argv[7] if len(sys.argv) > 7 else "pinned"
case = Case("g", gait, ctrl, plan, extra={"gains": ControllerGains(contact=law, **{k: float(v) for k, v in (a.split("=") for a in sys.argv[8:])})})
w = case.settled(); w.restore(case.section)
height = mag if kind == "step_up" else -mag
w.sim.set_ground_ahead(float(case.section.foot_x0) + 0.5 * w.ref.step_length, height)
# instrument: wrap mj_step2 via controller compute to log per control update
rows = []
orig = w.controller.compute
sim = w.sim
def compute(q, v):
    u, uff, th = orig(q, v)
    d = w.data
    # contact forces per foot
    f = {0: np.zeros(3), 1: np.zeros(3)}
    for i in range(d.ncon):
        c = d.contact[i]
        for leg in (0, 1):
            if sim.foot_geoms[leg] in (c.geom1, c.geom2):
                fr = np.zeros(6); mujoco.mj_contactForce(sim.model, d, i, fr)
                f[leg] += np.asarray(c.frame).reshape(3, 3).T @ fr[:3]
    st = w.stance
    feet = [d.xpos[b].copy() for b in sim.foot_bodies]
    rows.append((float(d.time), w.step, st, f[st][0], f[st][2], f[1-st][2], feet[st][0], feet[st][2] - sim.ground_at(feet[st][0], d),
                 feet[1-st][0], feet[1-st][2] - sim.ground_at(feet[1-st][0], d), *(np.abs(u) >= w.limits - 1e-9), *u, *w.controller.foot_force))
    return u, uff, th
w.controller.compute = compute
log = w.run(case.section.step + 1 + plan.survive, record=False)
print(log.stop_reason, "cone solves", w.controller.cone_solves, "half steps", len(log.half_steps))
rows = np.array(rows)
# touchdown rows: step changes
i_td = [i for i in range(1, len(rows)) if rows[i, 1] != rows[i-1, 1]]
nu = w.robot.nu
print("actuators", w.robot.actuator_names, "limits", w.limits)
i_td.append(len(rows) - 60)
for i in i_td[:3]:
    t0 = rows[i, 0]
    x0 = rows[i, 6]
    print(f"--- touchdown at t={t0:.4f}, step {int(rows[i,1])}")
    print(" ms Ft_new Fn_new  Fn_old  slip_new[mm] lift_new[mm] lift_old[mm] sat  u")
    step = int(sys.argv[5]) if len(sys.argv) > 5 else 2
    for r in rows[i:i+int(sys.argv[6]) if len(sys.argv) > 6 else i+51:step]:
        sat = "".join("S" if s else "." for s in r[10:10+nu])
        print(f"{1e3*(r[0]-t0):5.1f} {r[3]:6.1f} {r[4]:7.1f} {r[5]:7.1f} {1e3*(r[6]-x0):7.2f} {1e3*r[7]:7.2f} {1e3*r[9]:7.2f} {sat} {np.round(r[10+nu:10+2*nu],1)} lam {np.round(r[10+2*nu:],0)}")
