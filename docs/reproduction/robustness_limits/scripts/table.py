"""The diagnosis table of docs/reproduction/stability.md from diagnose.py's JSON lines: per run, the outcome and,
in the half step the trial fell in (or, for a survivor, the stance on the disturbed foothold, half step 1 of
steps; the one with the longest unloaded time otherwise), what the recorder measured. The joints are named by
their role (the controller's canonical order: leg 1 in stance).

    python table.py DIAGNOSIS.jsonl
"""

import json
import sys

rows = [json.loads(line) for line in open(sys.argv[1]) if line.strip()]
print("gait | controller | trial | variant | outcome | half step | F_n = 0 after the impact [ms] | peak lift [mm] | "
      "share of F_t/F_n at mu | pinned model's least F_n [N] | joints at their limit (most) | wheel at its limit | "
      "wheel rate / limit | wall [s]")
print("---|---|---|---|---|---|---|---|---|---|---|---|---|---")
for r in rows:
    stats = {h["half_step"]: h for h in r["half_step_stats"]}
    if r["survived"]:
        cands = [h for k, h in stats.items() if k >= 1]
        h = max(cands, key=lambda h: h.get("unloaded_ms", 0.0)) if cands else None
        outcome = "survived"
    else:
        h = stats.get(r["fall_step"])
        slip = r["stop_reason"].split("slid ")[-1] if "slid" in r["stop_reason"] else ""
        outcome = f"{r['fall_mode']} {slip}".strip()
    if h is None:
        continue
    sat = h["saturated_share"]
    # the recorder reads the controller's canonical torques: leg 1 ("left") is the stance leg
    canon = {"left_hip": "stance hip", "left_knee": "stance knee", "right_hip": "swing hip", "right_knee": "swing knee"}
    joints = max((v, canon.get(k, k)) for k, v in sat.items() if k != "wheel")
    ratio = "no load" if h["share_ratio_at_mu"] is None else f"{h['share_ratio_at_mu']:.2f}"
    trial = r["trial"].split(":")
    tname = f"{trial[0]} {1e3 * float(trial[1]):g} mm" + (f" seed {trial[3]}" if trial[0] == "rough" else "")
    print(f"{r['gait']} | {r['controller']} | {tname} | {r['variant']} | {outcome} | {h['half_step']} | "
          f"{h.get('unloaded_ms', float('nan')):.0f} | {h.get('peak_lift_mm', float('nan')):.2f} | {ratio} | "
          f"{h['cmd_min_fz']:.0f} | {f'{joints[0]:.2f} ({joints[1]})' if joints[0] > 0 else '0'} | {sat.get('wheel', float('nan')):.2f} | "
          f"{h.get('peak_wheel_rate_frac', float('nan')):.2f} | {r['wall_time']:.0f}")
