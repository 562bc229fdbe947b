# docs/reproduction/stability.md: the new sections (from the stores) above the walks measured at 5c3142d
import shutil
from pathlib import Path

from ernie_rws.simulate.robustness import REDUCED_PLAN, TrialStore
from ernie_rws.simulate.robustness_report import write_robustness_report

docs = Path("/work/wt-robust/docs/reproduction")
dest = docs / "robustness"
dest.mkdir(exist_ok=True)
for name in ("trials.jsonl", "floquet.json"):
    src = Path("/work/robust-run/store") / name
    if src.exists():
        shutil.copy(src, dest / name)
hops = docs / "robustness_hops"
hops.mkdir(exist_ok=True)
if (Path("/work/robust-run/store_hops") / "trials.jsonl").exists():
    shutil.copy(Path("/work/robust-run/store_hops") / "trials.jsonl", hops / "trials.jsonl")
hyb = docs / "robustness_hybrid"
hyb.mkdir(exist_ok=True)
if (Path("/work/robust-run/store_hybrid") / "trials.jsonl").exists():
    shutil.copy(Path("/work/robust-run/store_hybrid") / "trials.jsonl", hyb / "trials.jsonl")
gaits = dest / "gaits"
gaits.mkdir(exist_ok=True)
for g in Path("/work/robust-run").glob("*.npz"):
    shutil.copy(g, gaits / g.name)
scripts = dest / "scripts"
scripts.mkdir(exist_ok=True)
for sname in ("sweep.py", "sweep_hops.py", "sweep_hybrid.py", "floquet.py", "limits.py", "compose.py"):
    shutil.copy(Path("/work/robust-run") / sname, scripts / sname)
for name in ("limits_pm.log", "floquet.log"):
    shutil.copy(Path("/work/robust-run") / name, scripts / name)
main = write_robustness_report(TrialStore(dest), dest, plan=REDUCED_PLAN, reduced=True)
diag = write_robustness_report(TrialStore(hops), hops, plan=None)
hybr = write_robustness_report(TrialStore(hyb), hyb, plan=None)
print(main, diag, hybr)
