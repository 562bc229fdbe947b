"""Rough terrain at sigma 5 mm per contact law (stores robustness_LAW/ under DIR), over the seeds every store holds for every case:
python rough_compare.py DIR."""
import json
import sys
from collections import Counter
from pathlib import Path

from ernie_rws.simulate.robustness import clopper_pearson

LAWS = [law for law in ("pinned", "landing", "cone") if (Path(sys.argv[1]) / f"robustness_{law}" / "trials.jsonl").is_file()]
stores = {law: [json.loads(x) for x in open(f"{sys.argv[1]}/robustness_{law}/trials.jsonl")] for law in LAWS}
cases = sorted({(r["label"], r["controller"]) for r in stores["landing"]})
seeds = min(len({r["seed"] for r in stores[law] if (r["label"], r["controller"]) == c and r["kind"] == "rough"})
            for law in stores for c in cases)
print(f"seeds 0-{seeds - 1}")
print("| case | controller | law | survived | 95 % CI | mean half steps | failure modes |")
print("|---|---|---|---|---|---|---|")
for c in cases:
    for law in LAWS:
        rs = [r for r in stores[law] if (r["label"], r["controller"]) == c and r["kind"] == "rough" and r["seed"] < seeds
              and abs(r["magnitude"] - 0.005) < 1e-9]
        k = sum(r["survived"] for r in rs)
        lo, hi = clopper_pearson(k, len(rs))
        modes = ", ".join(f"{m} {n}" for m, n in Counter(r["fall_mode"] for r in rs if not r["survived"]).most_common())
        mean = sum(r["half_steps"] for r in rs) / len(rs)
        print(f"| {c[0]} | {c[1]} | {law} | {k}/{len(rs)} | {lo:.2f}-{hi:.2f} | {mean:.1f} | {modes} |")
