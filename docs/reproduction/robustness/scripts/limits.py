# What limits the margins: the same step trials with the friction cone widened (mu 3) or the torque limits tripled.
import json
import sys

from ernie_rws.result import load_gait
from ernie_rws.simulate.plant import SimOptions
from ernie_rws.simulate.robustness import Case, SweepPlan, Trial, run_trial
from ernie_rws.simulate.run import Walker

gait = load_gait(sys.argv[1])
controller = sys.argv[2]
out = {}
for variant in ("nominal", "mu3", "torque3"):
    plan = SweepPlan(settle=10, survive=10)
    case = Case("g", gait, controller, plan)
    opts = SimOptions(mu=3.0) if variant == "mu3" else SimOptions()
    case.walker = Walker(gait, options=opts, **case.walker_options())
    if variant == "torque3":
        w = case.walker
        w.limits = w.limits * 3
        w.controller.limits = w.limits
        w.sim.model.actuator_ctrlrange[:] = w.sim.model.actuator_ctrlrange * 3
    case.walker.reset_to_plan()
    log = case.walker.run(plan.settle + 1, record=False, stop_at_section=plan.settle)
    case.section = log.mid_stance[-1]
    for kind, mag in (("step_down", 0.01), ("step_up", 0.01), ("step_down", 0.02)):
        o = run_trial(case, Trial(kind, mag))
        out[f"{variant} {kind} {mag}"] = (o.survived, o.fall_mode, o.fall_step)
        print(variant, kind, mag, o.survived, o.fall_mode, o.fall_step, flush=True)
print(json.dumps(out))
