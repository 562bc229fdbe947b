"""Benchmark: what the compiled NLP library costs to build, and what it saves in a solve, per structure.

Per problem structure (the base biped, the 10 kg point mass and the 10 kg wheel at v* = 0.18, N = 60;
``--hybrid`` the hybrid transcription's; ``--elastic`` also each one's elastic problem, that of the
feasibility verdicts, :mod:`ernie_rws.solve.elastic`) and per way of taking the NLP's derivatives:

- ``assembled`` (the package's): the constraint Jacobian and the Lagrangian's Hessian assembled by the
  chain rule from the SX Jacobian and Hessian of each mapped function
  (:mod:`ernie_rws.transcription.assembly`);
- ``AD``: ``casadi.nlpsol``'s automatic differentiation of the whole MX graph (the package's path
  before the assembly),

it prints ``C MB`` (the library's generated C, :func:`ernie_rws.codegen.generate_source`), ``gen s``
(CasADi's generation, wall), ``cc LEVEL s`` (the C compiler's CPU seconds, one core, at each level of
``--levels``), ``solve LEVEL s`` / ``solve VM s`` (one cold solve's CPU seconds on that library and on
CasADi's virtual machine) with ``fn ... s`` the part of it in the NLP's functions (the rest is IPOPT,
mostly MUMPS), the solves' ``iterations`` and ``c_et``.

    python benchmarks/compile.py [--N 60] [--cases wheel] [--levels O1] [--hybrid] [--elastic] [--no-solve]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import casadi as ca

from ernie_rws import codegen
from ernie_rws.config import ProblemConfig
from ernie_rws.dynamics import build_dynamics
from ernie_rws.model import model_of
from ernie_rws.solve import hybrid_config
from ernie_rws.solve import solver as solve_module
from ernie_rws.solve.elastic import elastic_nlp
from ernie_rws.studies.reporting.markdown import markdown_table
from ernie_rws.transcription import contact_implicit as problem
from ernie_rws.transcription import hybrid

CASES = {
    "base": dict(robot="base"),
    "point-mass": dict(robot="point-mass", added_mass=10.0),
    "wheel": dict(robot="wheel", added_mass=10.0, eta_neg_wheel=1.0),
}
PATHS = ("assembled", "AD")  # the NLP's derivatives: assembled by the chain rule, or nlpsol's AD of the MX graph


def bare(nlp: dict) -> dict:
    """``nlp`` without its assembled derivative functions: nlpsol differentiates it (the ``AD`` path)."""
    return {k: nlp[k] for k in ("x", "p", "f", "g")}


def _compile_seconds(cc: str, source: Path, flags: tuple[str, ...], out: Path) -> float:
    """CPU seconds (user + system) of the C compiler on ``source``."""
    before = os.times()
    subprocess.run([cc, *flags, str(source), "-o", str(out), "-lm"], check=True)
    after = os.times()
    return (after.children_user - before.children_user) + (after.children_system - before.children_system)


def _solve(cfg: ProblemConfig, path: str, library: str | None) -> tuple[float, float, int, float]:
    """CPU seconds of one cold solve, of it in the NLP's functions, iterations, c_et: on ``library``, or on
    the virtual machine (None) with the derivatives of ``path``."""
    solve_module._SOLVERS.clear()
    solver = solve_module.build_solver(cfg, compiled=False)
    if path == "AD":
        solver.transcription.nlp = bare(solver.transcription.nlp)
    solver.library = library
    solver._solvers.clear()
    solver._shared.clear()
    t0 = time.process_time()  # CPU time: the machine's load moves wall time, not this
    result = solver.solve(cfg)
    seconds = time.process_time() - t0
    functions = sum(st.get("function_cpu_seconds", 0.0) for st in result.stages)
    return seconds, functions, result.iterations, result.cost_of_transport if result.success else float("nan")


def bench(name: str, N: int, solve: bool, levels, workdir: Path, form: str = "contact-implicit",
          elastic: bool = False) -> list[dict]:
    """The rows of one case: one per derivative path (and with ``elastic`` one per path of its elastic problem)."""
    cfg = ProblemConfig(speed=0.18, N=N, **CASES[name])
    if form == "hybrid":
        cfg = hybrid_config(cfg, N=N)
    robot = model_of(cfg)
    build = hybrid.build_hybrid_transcription if form == "hybrid" else problem.build_transcription
    tr = build(cfg, robot, build_dynamics(robot, None))
    rows = []
    for path in PATHS:
        folder = workdir / f"{name}-{form}-{path}"
        folder.mkdir()
        row = {"case": name, "form": form, "N": N, "derivatives": path}
        t0 = time.perf_counter()
        source = codegen.generate_source(tr.nlp if path == "assembled" else bare(tr.nlp), folder)
        row["gen s"] = time.perf_counter() - t0
        row["C MB"] = source.stat().st_size / 1e6
        for level in levels:
            lib = folder / f"library{level}.so"
            row[f"cc {level} s"] = _compile_seconds(codegen.compiler(), source, (level, "-fPIC", "-shared"), lib)
            if solve and form == "contact-implicit":
                row[f"solve {level} s"], row[f"fn {level} s"], row["iterations"], row["c_et"] = _solve(cfg, path, str(lib))
        if solve and form == "contact-implicit":
            row["solve VM s"], row["fn VM s"], it, cet = _solve(cfg, path, None)
            row["iterations VM"], row["c_et VM"] = it, cet
        rows.append(row)
        print(row, file=sys.stderr, flush=True)
    if elastic:  # the feasibility verdicts' problem (solve/elastic.py) on this transcription: sizes and compiles
        nlp = elastic_nlp(SimpleNamespace(transcription=tr))
        for path in PATHS:
            folder = workdir / f"{name}-{form}-elastic-{path}"
            folder.mkdir()
            row = {"case": name, "form": f"{form} elastic", "N": N, "derivatives": path}
            t0 = time.perf_counter()
            source = codegen.generate_source(nlp if path == "assembled" else bare(nlp), folder)
            row["gen s"], row["C MB"] = time.perf_counter() - t0, source.stat().st_size / 1e6
            for level in levels:
                row[f"cc {level} s"] = _compile_seconds(codegen.compiler(), source, (level, "-fPIC", "-shared"),
                                                        folder / f"library{level}.so")
            rows.append(row)
            print(row, file=sys.stderr, flush=True)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--N", type=int, default=60)
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--no-solve", action="store_true", help="sizes and compile times only")
    ap.add_argument("--hybrid", action="store_true", help="the hybrid transcription's libraries too (sizes and compiles)")
    ap.add_argument("--elastic", action="store_true", help="each form's elastic problem too (sizes and compiles)")
    ap.add_argument("--levels", nargs="*", default=["O1"], help="optimisation levels of the compiles: O0 Og O1 ...")
    args = ap.parse_args(argv)
    levels = [f"-{lv.lstrip('-')}" for lv in args.levels]
    if codegen.compiler() is None:
        print("no C compiler found", file=sys.stderr)
        return 1
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.cases:
            for form in ("contact-implicit", "hybrid") if args.hybrid else ("contact-implicit",):
                rows.extend(bench(name, args.N, not args.no_solve, levels, Path(tmp), form, args.elastic))
    cols = ["case", "form", "N", "derivatives", "C MB", "gen s", *[f"cc {lv} s" for lv in levels]]
    if not args.no_solve:
        cols += [*[f"solve {lv} s" for lv in levels], *[f"fn {lv} s" for lv in levels], "solve VM s", "fn VM s",
                 "iterations", "iterations VM", "c_et", "c_et VM"]
    print(f"load average {os.getloadavg()[0]:.2f}, CPU affinity {sorted(os.sched_getaffinity(0))}, CasADi {ca.__version__}, "
          f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    print("(C MB of the library; gen: CasADi's generation, wall s; cc: the compiler's CPU s; solve: one cold solve's CPU s, "
          "fn: of it in the NLP's functions; the hybrid form's libraries and the elastic problems are not solved here)")

    def fmt(row, col):
        value = row.get(col, "")
        return f"{value:.7f}" if col.startswith("c_et") and isinstance(value, float) else f"{value:.2f}" if isinstance(value, float) else value

    print(markdown_table(cols, [[fmt(r, c) for c in cols] for r in rows]))
    return 0


if __name__ == "__main__":
    from _report import report  # the script's folder, benchmarks/, is sys.path[0]

    with report("compile"):
        code = main()
    raise SystemExit(code)
