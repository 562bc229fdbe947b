"""What limits the robustness targets (issue 18): one trial of the sweep (``robustness.run_trial``) walked with a
recorder, and the same trial with one variable changed (a counterfactual).

    python diagnose.py OUT.jsonl GAIT.npz CONTROLLER KIND MAGNITUDE_MM [--seed S] [--variant NAME]... [--series DIR]

CONTROLLER: point_mass, wheel_plan, wheel_balance. KIND: step_down, step_up or rough (MAGNITUDE_MM the height or
sigma [mm]). Variants (one variable each; ``base`` is the code's defaults):

- ``torque2``: every motor's torque limit x2 (``Walker(torque_scale=2)``: plant and controller); ``wheeltorque2``,
  ``jointtorque2``: the wheel's only, the four joints' only;
- ``mu1.5``: the plant's friction mu 0.9 -> 1.5 (``SimOptions(mu=1.5)``);
- ``slip10``, ``slip20``: the slip fall criterion 5 -> 10 / 20 mm (``Walker(fall_slip=...)``; a diagnostic only);
- ``nofootfalls``: slip and lift-off are no falls (``Walker(foot_falls=False)``);
- ``kp100``, ``kp1600``: output gains kp 400 -> 100 / 1600 with kd = 2 sqrt(kp) (critically damped);
- ``cone``, ``landing``: the controller's contact law (``ControllerGains(contact=...)``);
- ``damp3``: the plant's contact damping ratio 1 -> 3 (``SimOptions(solref=(0.002, 3.0))``; the contact model, a
  diagnostic of the impact's rebound).

Variants join with ``+`` (e.g. ``landing+torque2``): a second variable on top of a first.

Every variant walks its own settled walk (half step 10) from the plan, then the trial. At every simulation step
the recorder reads MuJoCo's contact force on the stance foot (after ``mj_step2``, world frame: tangential F_t
and normal F_n); at every control update the torques, the pinned model's foot force the torques need
(``WalkingController.foot_force``), the stance-foot slip (from ``Walker.foot_x0``, as the fall criterion), its height, and the wheel's rate. One JSON line
per run with the outcome and, from the disturbance on, per half step: the peak |F_t|/F_n (steps with F_n > 5 N,
after the impact window) and the time it first exceeds mu, the peak slip, the share of control updates each
motor is at its torque limit, the peak wheel torque and rate against their limits. The torques are the controller's,
in its canonical order (leg 1, "left", is the stance leg). ``--series DIR`` also keeps
the time series (npz).
"""

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np

from ernie_rws.result import load_gait
from ernie_rws.simulate import run as run_module
from ernie_rws.simulate.controller import ControllerGains
from ernie_rws.simulate.plant import SimOptions
from ernie_rws.simulate.robustness import REDUCED_PLAN, Case, Trial, run_trial

VARIANTS = {
    "base": {},
    "torque2": {"torque_scale": 2.0},
    "wheeltorque2": {"torque_scale": {"wheel": 2.0}},
    "jointtorque2": {"torque_scale": {"left_hip": 2.0, "left_knee": 2.0, "right_hip": 2.0, "right_knee": 2.0}},
    "mu1.5": {"options": SimOptions(mu=1.5)},
    "mu3": {"options": SimOptions(mu=3.0)},
    "slip10": {"fall_slip": 0.010},
    "slip20": {"fall_slip": 0.020},
    "nofootfalls": {"foot_falls": False},
    "kp100": {"gains": ControllerGains(kp=100.0, kd=20.0)},
    "kp1600": {"gains": ControllerGains(kp=1600.0, kd=80.0)},
    "cone": {"gains": ControllerGains(contact="cone")},
    "damp3": {"options": SimOptions(solref=(0.002, 3.0))},
    "landing": {"gains": ControllerGains(contact="landing")},
}


def variant(name: str) -> dict:
    """The Walker keywords of a variant (parts joined by '+'; their ControllerGains' changed fields merged)."""
    extra: dict = {}
    default = ControllerGains()
    for part in name.split("+"):
        for key, value in VARIANTS[part].items():
            if key == "gains" and "gains" in extra:
                changed = {f: getattr(value, f) for f in default.__dataclass_fields__ if getattr(value, f) != getattr(default, f)}
                value = replace(extra["gains"], **changed)
            extra[key] = value
    return extra


def record_trial(case: Case, trial: Trial):
    """run_trial with the recorder; returns (outcome, series dict, the disturbed half step's index)."""
    walker = case.settled()
    sim, ctrl = walker.sim, walker.controller
    m = sim.model
    rows_c, rows_s = [], []
    force = np.zeros(6)
    compute = ctrl.compute
    step2 = mujoco.mj_step2

    def stance_force(d):
        geom = sim.foot_geoms[walker.stance]
        ft = fn = 0.0
        for i in range(d.ncon):
            c = d.contact[i]
            if c.geom1 == geom or c.geom2 == geom:
                mujoco.mj_contactForce(m, d, i, force)
                f_world = c.frame.reshape(3, 3).T @ force[:3]  # the contact frame's rows are its axes
                ft += f_world[0]
                fn += f_world[2]
        return ft, fn

    def step2_rec(model, d):
        step2(model, d)
        if model is m:
            ft, fn = stance_force(d)
            rows_s.append((float(d.time), walker.step, walker.stance, walker.since_touchdown, ft, abs(fn)))

    def compute_rec(q, v):
        u, uff, theta = compute(q, v)
        d = walker.data
        foot = d.xpos[sim.foot_bodies[walker.stance]]
        slip = float(foot[0]) - walker.foot_x0
        wr = float(v[walker.iw]) if walker.iw is not None else 0.0
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, sim.foot_bodies[walker.stance], vel, 0)
        rows_c.append((float(d.time), walker.step, walker.stance, ctrl.since_touchdown, *np.abs(u) / walker.limits,
                       *ctrl.foot_force, slip, wr, float(vel[3]), float(vel[5]),
                       float(foot[2]) - sim.ground_at(float(foot[0]), d)))
        return u, uff, theta

    ctrl.compute = compute_rec
    mujoco.mj_step2 = step2_rec
    try:
        out = run_trial(case, trial)
    finally:
        ctrl.compute = compute
        mujoco.mj_step2 = step2
    names = list(walker.robot.actuator_names)
    series = {"control": np.array(rows_c), "sim": np.array(rows_s), "actuators": np.array(names),
              "limits": walker.limits, "wheel_rate_max": walker.gait.config.wheel_rate_max if walker.iw is not None else 0.0}
    return out, series, case.section.step


def summarise(series, start: int, mu: float, impact: float) -> list[dict]:
    c, s = series["control"], series["sim"]
    names = list(series["actuators"])
    nu = len(names)
    out = []
    for step in sorted(set(c[:, 1].astype(int))):
        if step < start:
            continue
        cc = c[c[:, 1] == step]
        s_step = s[s[:, 1] == step]
        t_start = float(s_step[0, 0]) if len(s_step) else 0.0
        ss = s_step[(s_step[:, 3] * 2e-4 >= impact) & (s_step[:, 5] > 5.0)]
        ratio = np.abs(ss[:, 4]) / ss[:, 5] if len(ss) else np.zeros(0)
        over = np.nonzero(ratio > 0.98 * mu)[0]
        fx, fz = cc[:, 4 + nu], cc[:, 5 + nu]
        loaded = fz > 1.0
        cmd_ratio = np.abs(fx[loaded]) / fz[loaded] if loaded.any() else np.zeros(0)
        row = {"half_step": int(step - start), "duration": float(cc[-1, 0] - cc[0, 0]),
               "peak_ratio": float(ratio.max()) if len(ratio) else None,
               "t_ratio_at_mu": float(ss[over[0], 0] - t_start) if len(over) else None,
               "share_ratio_at_mu": float(len(over) / len(ratio)) if len(ratio) else None,
               "peak_slip_mm": float(1e3 * np.abs(cc[:, 6 + nu]).max()),
               "cmd_peak_ratio": float(cmd_ratio.max()) if len(cmd_ratio) else None,
               "cmd_min_fz": float(fz.min()),
               "peak_lift_mm": float(1e3 * cc[:, 10 + nu].max()),
               "unloaded_ms": float(1e3 * np.sum(np.diff(s_step[:, 0], prepend=t_start)[s_step[:, 5] <= 0.0])),
               "saturated_share": {n: float(np.mean(cc[:, 4 + k] >= 0.999)) for k, n in enumerate(names)},
               "peak_torque_frac": {n: float(cc[:, 4 + k].max()) for k, n in enumerate(names)}}
        if "wheel" in names:
            row["peak_wheel_rate_frac"] = float(np.abs(cc[:, 7 + nu]).max() / series["wheel_rate_max"])
        out.append(row)
    return out


def main():
    p = argparse.ArgumentParser()
    p.add_argument("out")
    p.add_argument("gait")
    p.add_argument("controller")
    p.add_argument("kind")
    p.add_argument("magnitude_mm", type=float)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--variant", action="append", default=None)
    p.add_argument("--series", default=None)
    args = p.parse_args()
    gait = load_gait(args.gait)
    plan = replace(REDUCED_PLAN, survive=10, rough_half_steps=20)
    trial = Trial(args.kind, round(1e-3 * args.magnitude_mm, 9), seed=args.seed)
    for name in args.variant or ["base"]:
        extra = variant(name)
        t0 = time.time()
        case = Case(Path(args.gait).stem, gait, args.controller, plan, extra=dict(extra))
        out, series, start = record_trial(case, trial)
        mu = extra["options"].mu if "options" in extra else SimOptions().mu
        rec = {"gait": Path(args.gait).stem, "controller": args.controller, "trial": trial.key(), "variant": name,
               "survived": out.survived, "fall_mode": out.fall_mode, "fall_step": out.fall_step,
               "half_steps": out.half_steps, "stop_reason": out.stop_reason, "energy_per_step": out.energy_per_step,
               "wall_time": time.time() - t0, "mu": mu,
               "half_step_stats": summarise(series, start, mu,
                                            run_module.IMPACT_WINDOW)}
        with open(args.out, "a") as fh:
            fh.write(json.dumps(rec) + "\n")
        print(f"{rec['gait']} {args.controller} {trial.key()} {name}: "
              f"{'survived' if out.survived else out.fall_mode + ' in half step ' + str(out.fall_step)} "
              f"({rec['wall_time']:.0f} s)", flush=True)
        if args.series:
            Path(args.series).mkdir(parents=True, exist_ok=True)
            np.savez_compressed(Path(args.series) / f"{rec['gait']}_{args.controller}_{trial.key().replace(':', '_')}_{name}.npz",
                                **series)


if __name__ == "__main__":
    main()
