"""The step table of stability.md from benchmarks/landing.py's JSON lines: python steps_table.py FILE.jsonl..."""
import json
import sys

rows = [json.loads(line) for f in sys.argv[1:] for line in open(f) if line.strip()]
print("| gait | controller | law | " + " | ".join(["down 5", "down 10", "down 20", "up 5", "up 10"]) + " |")
print("|---|---|---|---|---|---|---|---|")
keys = []
for r in rows:
    k = (r["gait"], r["controller"], r["law"])
    if k not in keys:
        keys.append(k)
for k in keys:
    cells = []
    for kind, m in (("step_down", 0.005), ("step_down", 0.01), ("step_down", 0.02), ("step_up", 0.005), ("step_up", 0.01)):
        rs = [r for r in rows if (r["gait"], r["controller"], r["law"]) == k and r["kind"] == kind and abs(r["magnitude"] - m) < 1e-9]
        if not rs:
            cells.append("-")
            continue
        r = rs[-1]
        out = "survived" if r["survived"] else f"{r['fall_mode']} ({r['fall_step']})"
        cells.append(f"{out}; {r['landing_slip_mm']:.1f} / {r['landing_lift_mm']:.1f}")
    print(f"| {k[0]} | {k[1]} | {k[2]} | " + " | ".join(cells) + " |")
