"""Benchmark: the one-off solve from process start to exit, its imports, and what a restored solver saves.

Runs ``ernie-rws optimize --robot wheel --wheel-mass 10 --regen 1 --speed 0.18 --json`` (issue 16's
one-off) ``--rounds`` times in each of two arms, interleaved so that the machine's drift hits both alike:

- **restored**: the cache holds the compiled library and the transcription without its graph, which
  the solver restores (``ernie_rws.solve.restore_numeric``): no graph is built;
- **graph built**: the stored transcription is deleted before each run, so the solver builds the
  dynamics and the graph (as every process did before) and then loads the same library.

Both arms use one cache folder, warmed by a first, untimed run (the library compiled there). Per run
it prints the wall time and the user CPU time of the process and the solve's own seconds (IPOPT's
stages, from the ``--json`` summary); then the medians, with that of the wall time outside the solve
(imports, build or restore, output: what the restore changes, and less noisy than the solve), and the import time of the command's modules
from ``python -X importtime -c "import ernie_rws.cli, ernie_rws.solve"`` (cumulative, top level).

    python benchmarks/one_off.py [--rounds 5] [--keep-cache]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ernie_rws.files import cache_dir
from ernie_rws.studies.markdown import markdown_table

CLI = ["optimize", "--robot", "wheel", "--wheel-mass", "10", "--regen", "1", "--speed", "0.18", "--json"]


def run_once(env: dict) -> dict:
    exe = Path(sys.executable).with_name("ernie-rws")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([str(exe), *CLI], capture_output=True, text=True, check=False, env=env)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    summary = json.loads(proc.stdout.strip().splitlines()[-1]) if proc.returncode == 0 else {}
    return {"wall": wall, "user": after.ru_utime - before.ru_utime, "solve": summary.get("solve_time_s", float("nan")),
            "c_et": summary.get("cost_of_transport", float("nan")), "rc": proc.returncode}


def import_seconds(env: dict) -> float:
    """Cumulative import time of the top-level modules the command imports, from ``-X importtime``."""
    proc = subprocess.run([sys.executable, "-X", "importtime", "-c", "import ernie_rws.cli, ernie_rws.solve"],
                          capture_output=True, text=True, check=True, env=env)
    total = 0
    for line in proc.stderr.splitlines():
        if line.startswith("import time:") and "|" in line:
            _, cumulative, name = line.split("|")
            if not name.startswith("  ") and cumulative.strip().isdigit():  # top level: no indentation after the bar
                total += int(cumulative)
    return total / 1e6


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--keep-cache", action="store_true", help="use ERNIE_RWS_CACHE / the user's cache instead of a new folder")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        env = {k: v for k, v in os.environ.items() if k != "ERNIE_RWS_COMPILE"}
        if not args.keep_cache:
            env["ERNIE_RWS_CACHE"] = str(Path(tmp) / "cache")
        folder = Path(env["ERNIE_RWS_CACHE"]) if env.get("ERNIE_RWS_CACHE") else cache_dir()
        first = run_once({**env, "ERNIE_RWS_COMPILE": "wait"})  # compiles the library, stores the transcription
        if first["rc"] not in (0, 1):
            print(f"the warm-up run failed (exit code {first['rc']})", file=sys.stderr)
            return 1
        runs: dict[str, list[dict]] = {"restored": [], "graph built": []}
        for k in range(args.rounds):
            for arm in runs:
                if arm == "graph built":
                    for path in folder.glob("transcription_*.npz"):
                        path.unlink()
                run = run_once(env)
                runs[arm].append(run)
                print(k, arm, run, file=sys.stderr, flush=True)
        imports = [import_seconds(env) for _ in range(3)]
    print(f"`ernie-rws {' '.join(CLI)}`, compiled cache warm; {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
          f"load average {os.getloadavg()[0]:.2f}, {args.rounds} rounds interleaved")
    rows = []
    for arm, rs in runs.items():
        rows.append([arm, " ".join(f"{r['wall']:.2f}" for r in rs), f"{statistics.median(r['wall'] for r in rs):.2f}",
                     f"{statistics.median(r['user'] for r in rs):.2f}", f"{statistics.median(r['solve'] for r in rs):.2f}",
                     f"{statistics.median(r['wall'] - r['solve'] for r in rs):.2f}",
                     " ".join(sorted({f"{r['c_et']:.7f}" for r in rs})), " ".join(sorted({str(r["rc"]) for r in rs}))])
    print(markdown_table(["arm", "wall s (each run)", "wall s median", "user CPU s median", "solve s median",
                        "outside the solve s median", "c_et", "exit"], rows))
    print(f"\nimports (`python -X importtime -c \"import ernie_rws.cli, ernie_rws.solve\"`, top-level cumulative): "
          f"{' '.join(f'{s:.3f}' for s in imports)} s")
    return 0 if all(r["rc"] == 0 for rs in runs.values() for r in rs) else 1


if __name__ == "__main__":
    raise SystemExit(main())
